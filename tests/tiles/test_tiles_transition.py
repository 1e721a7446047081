"""Transition tiles (issue 15): `build-transition LIB walk run` joins a walk
tile and a run lane tile. Oracle: networkx over the joined entry/exit graph
of a small layout (walk block, transition, run lane, transition, walk block),
the neighbour's entry found by position, heading and pose (as the portals
are copies), independently of the builder; and the runtime crossing the
same layout (walk -> run -> walk). Marked slow: building the walk tile, the
run lanes of 144 takes and the transitions takes minutes (the default pass
crosses types on the embedded sample, tests/crowd/test_crowd_transitions.py).
Each is built once per module (the walk tile once per session), and the
patches' arrays are read once (every Patch property is a copy)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from transition_fixtures import assert_crowd_crosses_walk_run_walk
from motionpatch.props import merge_into
from motionpatch.transitions import build_transition
from tiles_fixtures import real_tile, subset_paths  # noqa: F401  (session fixture)

pytestmark = pytest.mark.slow

SIDES = {"south": 0, "east": 1, "north": 2, "west": 3}
STEP = {0: (0, -1), 1: (1, 0), 2: (0, 1), 3: (-1, 0)}


def run_takes(mocap_dir: Path) -> list[str]:
    files = [str(p) for p in mp.take_files(Path(mocap_dir) / "bandai_namco" / "dataset-2" / "run", "*.bvh")]
    if len(files) < 100 or len(subset_paths(mocap_dir)) < 45:
        pytest.skip("the Bandai Namco walk and run takes of the full set are missing")
    return files


@pytest.fixture(scope="module")
def walk_run(mocap_dir, real_tile):
    """A library with the full walk tile (the session's) and a run lane tile of all 144 run takes
    (the lane cannot be used alone)."""
    runs = run_takes(mocap_dir)
    run = mp.build_tile(runs, 1.6, name="run", motion_type="run", allow_unusable=True)
    return merge_into(real_tile[0], run)


@pytest.fixture(scope="module")
def joined(walk_run):
    lib, report = build_transition(walk_run, "walk", "run")
    return lib, report


def patches_by_name(lib):
    return {lib.patch(i).name: lib.patch(i) for i in range(lib.patch_count)}


def side_types(name: str) -> dict:
    """Side -> tile type of a cell playing patch `name` (tiles: every side theirs)."""
    if ">" not in name:
        return {s: name for s in range(4)}
    pair, side = name.split("@")
    a, b = pair.split(">")
    return {SIDES[side]: a, (SIDES[side] + 2) % 4: b}


# Row 0: walk walk T(walk west) run run T(walk east) walk walk; row 1: walk blocks at both ends.
ROW0 = ["walk", "walk", "walk>run@west", "run", "run", "walk>run@east", "walk", "walk"]
ROW1 = ["walk", "walk", None, None, None, None, "walk", "walk"]


def layout_cells():
    return {(i, 0): n for i, n in enumerate(ROW0)} | {(i, 1): n for i, n in enumerate(ROW1) if n}


def open_mask(cells, at) -> int:
    """Side s is open when the neighbour's facing side plays the same tile type as this side."""
    mine = side_types(cells[at])
    m = 0
    for s in range(4):
        nb = (at[0] + STEP[s][0], at[1] + STEP[s][1])
        if nb in cells and s in mine and side_types(cells[nb]).get((s + 2) % 4) == mine[s]:
            m |= 1 << s
    return m


def entry_key(side, x, y, heading, frame, size):
    along = y if side in (1, 3) else x
    return (int(side), round(float(along) * 1e4), frame, round(math.atan2(math.sin(heading), math.cos(heading)) * 1e3))


def portal_rows(portals):
    """A portal array as plain lists (side, x, y, heading, pose_frame), read once."""
    return [portals[f].tolist() for f in ("side", "x", "y", "heading", "pose_frame")]


def joined_graph(lib):
    """networkx DiGraph over the layout: ('n', cell, entry) -> ('x', cell, exit) per
    connection valid in the cell's mask, ('x', cell, exit) -> the neighbour's matching entry."""
    ps = patches_by_name(lib)
    cells = layout_cells()
    size = float(ps["walk"].size[0])
    keys, arrays = {}, {}
    for name in set(cells.values()):
        p = ps[name]
        side, x, y, heading, frame = portal_rows(p.entries)
        keys[name] = {entry_key(side[k], x[k], y[k], heading[k], frame[k], size): k for k in range(len(side))}
        c = p.connections
        arrays[name] = (p.entries["side"], portal_rows(p.exits), c["entry"], c["exit"], c["valid_masks"])
    edges = []
    unmatched = 0
    for at, name in cells.items():
        m = open_mask(cells, at)
        entry_side, (x_side, x_x, x_y, x_heading, x_frame), conn_in, conn_out, valid = arrays[name]
        s_in, s_out = entry_side[conn_in], np.asarray(x_side)[conn_out]
        usable = ((valid.astype(np.int64) >> m) & 1).astype(bool) & (((m >> s_in) & 1) == 1) & (((m >> s_out) & 1) == 1)
        for e, x in zip(conn_in[usable].tolist(), conn_out[usable].tolist()):
            s = x_side[x]
            nb = (at[0] + STEP[s][0], at[1] + STEP[s][1])
            # The neighbour sees the crossing point shifted by one cell, on its opposite side.
            nx_, ny_ = x_x[x] - STEP[s][0] * size, x_y[x] - STEP[s][1] * size
            k = keys[cells[nb]].get(entry_key((s + 2) % 4, nx_, ny_, x_heading[x], x_frame[x], size))
            if k is None:
                unmatched += 1  # the neighbour has no such entry: this connection cannot be played here
                continue
            edges += [(("n", at, e), ("x", at, x)), (("x", at, x), ("n", nb, k))]
    g = nx.DiGraph()
    g.add_edges_from(edges)
    return g, cells, unmatched


@pytest.fixture(scope="module")
def graph(joined):
    return joined_graph(joined[0])


def test_transitions_complete_both_ways_and_copy_the_tiles_portals(joined, walk_run):
    lib, report = joined
    ps = patches_by_name(lib)
    assert [o["name"] for o in report["orientations"]] == [f"walk>run@{s}" for s in SIDES]
    tile_entries = {n: ps[n].entries for n in ("walk", "run")}
    for name in (f"walk>run@{s}" for s in SIDES):
        t = ps[name]
        assert t.kind == "transition"
        types = side_types(name)
        entries, exits, conns = t.entries, t.exits, t.connections
        # Every entry has a way out, through the opposite side into the other type.
        for k in range(len(entries)):
            out = conns[conns["entry"] == k]
            assert len(out) >= 1
            assert ((exits["side"][out["exit"]] + 2) % 4 == entries["side"][k]).all()
        # Portals are the tiles' own: every entry of side s is an entry of the tile of that type there.
        for e in entries:
            src = tile_entries[types[int(e["side"])]]
            hit = (src["side"] == e["side"]) & (src["pose_frame"] == e["pose_frame"]) & \
                  (np.abs(src["x"] - e["x"]) < 1e-6) & (np.abs(src["y"] - e["y"]) < 1e-6)
            assert hit.any()
        for d in (report["orientations"][0]["walk_to_run"], report["orientations"][0]["run_to_walk"]):
            assert d["connections"] > 0 and 0 < d["entries_kept"] <= d["entries_available"]


def test_transition_segments_play_walk_then_run_and_stay_smooth(joined):
    lib, _ = joined
    ps = patches_by_name(lib)
    walk_frames = set(ps["walk"].samples["frame"].tolist())
    run_frames = set(ps["run"].samples["frame"].tolist())
    t = ps["walk>run@west"]
    size = float(t.size[0])
    samples, entries = t.samples, t.entries
    steps_source = max(np.hypot(np.diff(ps[n].samples["x"]), np.diff(ps[n].samples["y"]))[
        np.hypot(np.diff(ps[n].samples["x"]), np.diff(ps[n].samples["y"])) < 0.5].max() for n in ("walk", "run"))
    for c in t.connections:
        run = samples[c["first_sample"]:c["first_sample"] + c["sample_count"]]
        e = entries[c["entry"]]
        assert np.hypot(run["x"][0] - e["x"], run["y"][0] - e["y"]) < 1e-5  # starts exactly at the entry
        assert abs(math.cos(run["yaw"][0] - e["heading"]) - 1) < 1e-6
        first = walk_frames if e["side"] == 3 else run_frames
        second = run_frames if e["side"] == 3 else walk_frames
        frames = run["frame"].tolist()
        switch = next(i for i, f in enumerate(frames) if f not in first)
        assert switch > 0 and all(f in second for f in frames[switch:])  # one type, then the other
        # No teleport: the blended path never steps further than the tiles' own paths plus the switch offset.
        steps = np.hypot(np.diff(run["x"]), np.diff(run["y"]))
        assert steps.max() <= steps_source + 0.1 + 1e-4
        assert run["x"].min() >= -0.05 - 1e-4 and run["x"].max() <= size + 0.05 + 1e-4


def test_joined_graph_is_one_component_across_types_without_dead_ends(joined, graph):
    lib, _ = joined
    g, cells, unmatched = graph
    entries = [v for v in g if v[0] == "n"]
    dead = [v for v in entries if g.out_degree(v) == 0]
    big = max(nx.strongly_connected_components(g), key=len)
    types_in_big = {cells[v[1]] for v in big}
    assert types_in_big == set(ROW0), types_in_big
    # Every entry a character can reach in the big component has a way on (0 dead ends) ...
    reachable = set(big)
    for v in list(big):
        reachable |= nx.descendants(g, v)
        break
    assert not [v for v in reachable if v[0] == "n" and g.out_degree(v) == 0]
    # ... and everything it can reach it can come back from: one component across types.
    assert reachable == big, (len(reachable), len(big))
    assert not dead, dead[:5]
    # Both run cells are crossed both ways.
    run_sides = patches_by_name(lib)["run"].entries["side"]
    for i in (3, 4):
        sides = {int(run_sides[v[2]]) for v in big if v[1] == (i, 0) and v[0] == "n"}
        assert sides == {1, 3}, sides


def test_random_walk_over_the_joined_graph_crosses_walk_run_walk(graph):
    g, cells, _ = graph
    big = max(nx.strongly_connected_components(g), key=len)
    rng = np.random.default_rng(5)
    succ = {v: list(g.successors(v)) for v in g}
    v = next(iter(sorted(n for n in big if n[0] == "n" and n[1] == (0, 0))))
    dead_ends = 0
    crossings = 0  # walk block west -> run lane -> walk block east, or back
    last_block = "west"
    for _ in range(50_000):  # a crossing takes a few dozen steps; the count only bounds the search
        nxt = succ[v]
        if not nxt:
            dead_ends += 1
            break
        v = nxt[rng.integers(len(nxt))]
        block = "west" if v[1][0] <= 1 else "east" if v[1][0] >= 6 else None
        if block and block != last_block:
            crossings += 1
            last_block = block
    assert dead_ends == 0
    assert crossings >= 2  # there and back through both transitions


def test_build_transition_cli_rebuilds_in_place_and_fails_in_words(joined, tmp_path, capsys):
    """One CLI build (each takes a while on the full data): adding them is the joined fixture's
    build_transition, which the CLI calls."""
    path = tmp_path / "walkrun.mpl"
    joined[0].save(str(path))
    before = path.read_bytes()
    assert main(["build-transition", str(path), "walk", "jog"]) == 1
    err = capsys.readouterr().err
    assert "no tile named 'jog'" in err and "'walk', 'run'" in err
    assert path.read_bytes() == before  # nothing written
    # A rebuild replaces the transitions in place (same patches, same order).
    assert main(["build-transition", str(path), "walk", "run", "--blend", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["patches"] == ["walk", "run"] + [f"walk>run@{s}" for s in SIDES]
    back = _core.load_library(str(path))
    assert back.patch_count == 6
    info = json.loads(back.build_info)["transitions"]["walk>run"]
    assert info["from"] == "walk" and info["blend_seconds"] == 0.2


@pytest.mark.parametrize("kw, words", [
    ({"blend_seconds": 0}, "blend_seconds must be in (0, 10] s"),
    ({"switch_begin": 0.5, "switch_end": 0.4}, "switch_end must be in (switch_begin, 1]"),
    ({"max_connections_per_entry": 0}, "max_connections_per_entry must be in [1, 1000]"),
    ({"bogus": 1}, "unknown parameter 'bogus'"),
    ({}, "no tile named 'walk' (its tiles: none)"),
])
def test_bad_transition_parameters_fail_in_words(kw, words):
    with pytest.raises(_core.MotionPatchError) as e:
        _core.build_transition(_core.Library(), "walk", "run", **kw)
    assert words in str(e.value)


def test_runtime_crowd_crosses_walk_run_walk_to_its_goal(joined):
    """The runtime plays the layout above: a goal crowd spawned in the west walk block reaches
    the east block through the run lane, and a 10^6-move walk of its moves has no dead end."""
    lib, _ = joined
    layout = assert_crowd_crosses_walk_run_walk(lib)
    names = [lib.patch(k).name for k in range(lib.patch_count)]
    assert [names[k] for k in layout.resolve_tiles(lib)[0]] == ROW0
