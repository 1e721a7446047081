"""Lane tiles (issue 15): straight-only data (Bandai runs) cannot make an
omni tile, so the builder keeps the kinds the data supports: straight lanes
along both axes (through the rotated copies). Checked against a networkx
pruning of the same graph and on the real run takes."""
from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from motionpatch.tile_report import family_words, kinds_problem


def networkx_lane_pruning(n, exit_side, ce, cx):
    """The lane rule without the builder's code: connections that turn are
    dropped; an entry (side = opposite of its partner exit's) needs straight
    on and back; per axis only the strongly connected component holding
    most of that axis' entries and exits stays."""
    entry_side = (exit_side + 2) % 4
    lane = (exit_side[cx] % 2) == (entry_side[ce] % 2)
    alive = np.ones(n, bool)
    while True:
        changed = False
        conn = lane & alive[ce] & alive[cx]
        for e in np.flatnonzero(alive):
            sides = set(exit_side[cx[conn & (ce == e)]].tolist())
            if not {int(entry_side[e]), int((entry_side[e] + 2) % 4)} <= sides:
                alive[e] = False
                changed = True
        conn = lane & alive[ce] & alive[cx]
        g = nx.DiGraph()
        members = np.flatnonzero(alive)
        g.add_nodes_from(("n", int(i)) for i in members)
        g.add_nodes_from(("x", int(i)) for i in members)
        g.add_edges_from((("n", int(a)), ("x", int(b))) for a, b in zip(ce[conn], cx[conn]))
        g.add_edges_from((("x", int(i)), ("n", int(i))) for i in members)
        keep = np.zeros(n, bool)
        components = list(nx.strongly_connected_components(g))
        for axis in (0, 1):
            def share(comp):
                return sum(1 for _, i in comp if entry_side[i] % 2 == axis)
            if components and max(map(share, components)) > 0:
                best = max(components, key=share)
                for i in members:
                    if entry_side[i] % 2 == axis:
                        keep[i] = ("n", int(i)) in best and ("x", int(i)) in best
        if (alive & ~keep).any():
            alive &= keep
            changed = True
        if not changed:
            return alive


def random_lane_graph(rng, n=120, m=700, turn_share=0.3):
    exit_side = rng.integers(0, 4, n)
    entry_side = (exit_side + 2) % 4
    ce = rng.integers(0, n, m)
    # mostly straight on or back (exits on the entry's axis), some turns
    cx = rng.integers(0, n, m)
    for k in range(m):
        axis = int(entry_side[ce[k]]) % 2
        if rng.random() > turn_share:
            same_axis = np.flatnonzero(exit_side % 2 == axis)
            cx[k] = rng.choice(same_axis)
    return exit_side, ce, cx


def test_lane_pruning_matches_networkx_and_keeps_both_axes():
    rng = np.random.default_rng(5)
    kept_axes = set()
    for trial in range(6):
        exit_side, ce, cx = random_lane_graph(rng, m=500 + 150 * trial)
        ours = _core.prune_for_completeness(len(exit_side), exit_side.tolist(), ce.tolist(), cx.tolist(), lanes=True)
        theirs = networkx_lane_pruning(len(exit_side), exit_side, ce, cx)
        assert (ours["pair_alive"] == theirs).all(), trial
        alive_sides = set(((exit_side[theirs] + 2) % 4 % 2).tolist())
        kept_axes.add(len(alive_sides))
    assert 2 in kept_axes  # one network per axis is kept, not only the largest overall


def run_takes(mocap_dir: Path) -> list[str]:
    files = [str(p) for p in mp.take_files(mocap_dir / "bandai_namco" / "dataset-2" / "run", "*.bvh")]
    if len(files) < 100:
        pytest.skip("the Bandai Namco run takes of the full set are missing")
    return files


@pytest.fixture(scope="module")
def run_tile(mocap_dir):
    return mp.build_tile(run_takes(mocap_dir), 1.6, name="run", motion_type="run", allow_unusable=True)


def test_run_takes_make_straight_lanes_in_both_axes_and_directions(run_tile):
    t = run_tile.patch(0)
    counts = json.loads(run_tile.build_info)["counts"]
    assert counts["family"] == "straight lanes"  # no entry leaves by all four sides, none turns back
    e_side = t.entries["side"][t.connections["entry"]]
    x_side = t.exits["side"][t.connections["exit"]]
    assert len(t.connections) > 1000
    assert ((x_side - e_side) % 4 == 2).all()  # every connection runs straight across
    assert [int((t.entries["side"] == s).sum()) > 0 for s in range(4)] == [True] * 4  # both axes, both ways
    check = _core.check_tile(run_tile, 0, 0.1)
    assert check["lanes"] and check["ok"], check
    assert check["expected_components"] == 4 == check["components"]
    # networkx: one strongly connected network per direction of travel
    from tiles_fixtures import entry_exit_graph

    g = entry_exit_graph(t)
    assert nx.number_strongly_connected_components(g) == 4
    for mask in (5, 10):
        assert (t.complete_masks >> mask) & 1
        assert _core.random_walk(run_tile, 50_000, seed=2, mask=mask)["dead_ends"] == 0


def test_run_lanes_are_reported_in_words_and_not_written_alone(mocap_dir, tmp_path, capsys, run_tile):
    words = family_words(run_tile)
    assert "straight lanes" in words and "no omni tile" in words
    problem = kinds_problem(run_tile)
    assert problem and "no layout can use it" in problem
    out = tmp_path / "run.mpl"
    assert main(["build-tile", *run_takes(mocap_dir), "--name", "run", "--out", str(out), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert not out.exists()
    assert "tile family:" in captured.out and "straight lanes" in captured.out
    assert "straight-on rule" in captured.out
    # the complete kinds (omni among them: lanes in every direction) are
    # followed by why they serve no layout alone
    assert "complete kinds: omni" in captured.out and "no layout of this tile alone" in captured.out


def test_omni_family_refuses_lanes(mocap_dir, run_tile):
    omni = mp.build_tile(run_takes(mocap_dir), 1.6, family="omni", allow_unusable=True)
    assert len(omni.patch(0).entries) == 0  # the old behaviour: the omni rule prunes straight runs away
    assert "family" not in json.loads(omni.build_info)["counts"]  # omni builds keep the report they had
    with pytest.raises(mp.MotionPatchError, match="family"):
        mp.build_tile(run_takes(mocap_dir)[:2], 1.6, family="diagonal")
