"""A share of the crowd starting on one tile type (motionpatch.spawn_share,
`simulate --start-on`, docs/runtime.md "Where characters start"): the asked
count starts on that type's cells, the rest anywhere exactly as without the
option, the same per seed; a bad share or tile type is a clear error before
anything runs or is written."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import cli
from motionpatch.spawn_share import cells_of_type, start_cells, start_count
from crowd_fixtures import synthetic_lib  # noqa: F401

LANE = "synthetic_walk"  # the synthetic library's tile, painted by name on the lane cells


def lane_layout():
    """8 x 6 walkable cells, row 1 from i = 1 to 6 painted with the tile by name (the 'lane')."""
    layout = mp.Layout.grid(8, 6)
    for i in range(1, 7):
        layout.set_cell(i, 1, "walkable", LANE)
    return layout


def started_cells(lib, layout, **kw):
    crowd = mp.Crowd(lib, layout, measure=False, **kw)
    crowd.step(1, poses=False)
    return [tuple(int(v) for v in c) for c in crowd.character_cells()]


@pytest.mark.parametrize("characters, share, want", [(40, 0.25, 10), (40, 0.2, 8), (7, 0.5, 4), (10, 0.01, 1),
                                                     (10, 1.0, 10), (10, 0.0, 0)])
def test_the_share_starts_on_the_tile_types_cells(synthetic_lib, characters, share, want):
    layout = lane_layout()
    lane = set(cells_of_type(layout, LANE))
    assert lane == {(i, 1) for i in range(1, 7)}
    cells = start_cells(layout, LANE, share, characters, seed=5)
    assert start_count(share, characters) == want
    if want == 0:
        assert cells is None
        return
    placed = [k for k, c in enumerate(cells) if c is not None]
    assert len(cells) == characters and len(placed) == want
    assert all(cells[k] in lane for k in placed)
    got = started_cells(synthetic_lib, layout, characters=characters, seed=5, spawn_cells=cells)
    assert all(got[k] in lane for k in placed)  # each placed character starts where it was put
    assert sum(c in lane for c in got) >= want  # (the free ones may start there by chance too)
    # Spread over the lane: no lane cell gets two before every one has one.
    per_cell = np.bincount([sorted(lane).index(cells[k]) for k in placed], minlength=len(lane))
    assert per_cell.max() - per_cell.min() <= 1


def test_the_others_start_as_without_the_option(synthetic_lib):
    """Free characters (None) draw their start exactly as with no spawn
    cells: a list of only None is the same crowd bit for bit (the core once
    refused any entry that was not a cell)."""
    layout = lane_layout()
    free = started_cells(synthetic_lib, layout, characters=12, seed=9, spawn_cells=[None] * 12)
    assert free == started_cells(synthetic_lib, layout, characters=12, seed=9)
    a = mp.Crowd(synthetic_lib, layout, characters=12, seed=9, spawn_cells=[None] * 12).simulate(2.0)
    b = mp.Crowd(synthetic_lib, layout, characters=12, seed=9).simulate(2.0)
    assert np.array_equal(a.root_positions, b.root_positions) and np.array_equal(a.rotations, b.rotations)


def test_the_same_seed_gives_the_same_starts(synthetic_lib):
    layout = lane_layout()
    one = start_cells(layout, LANE, 0.3, 30, seed=11)
    assert one == start_cells(layout, LANE, 0.3, 30, seed=11)
    assert started_cells(synthetic_lib, layout, characters=30, seed=11, spawn_cells=one) == \
        started_cells(synthetic_lib, layout, characters=30, seed=11, spawn_cells=start_cells(layout, LANE, 0.3, 30, 11))
    chosen = [{k for k, c in enumerate(start_cells(layout, LANE, 0.3, 30, seed=s)) if c} for s in range(6)]
    assert len({frozenset(c) for c in chosen}) > 1  # the seed picks who
    big = start_cells(layout, LANE, 0.3, 30, seed=(1 << 64) - 1)  # the whole seed range
    assert sum(c is not None for c in big) == 9


@pytest.mark.parametrize("share", [-0.1, 1.5, float("nan"), float("inf"), "lots", None])
def test_a_share_outside_0_to_1_is_refused(share):
    with pytest.raises(mp.MotionPatchError, match="start share must be a number from 0 to 1"):
        start_cells(lane_layout(), LANE, share, 10, 1)


def test_an_unknown_tile_type_is_refused_naming_the_painted_ones():
    with pytest.raises(mp.MotionPatchError, match=r"tile type 'run'.*no walkable cell.*'synthetic_walk'"):
        start_cells(lane_layout(), "run", 0.2, 10, 1)
    with pytest.raises(mp.MotionPatchError, match="no walkable cell.*none"):
        start_cells(mp.Layout.grid(3, 3), "run", 0.2, 10, 1)
    layout = lane_layout()
    layout.set_cell(3, 1, "forbidden", LANE)
    assert (3, 1) not in cells_of_type(layout, LANE)  # only walkable cells are starts
    with pytest.raises(mp.MotionPatchError, match="needs a tile type"):
        start_cells(layout, "", 0.5, 10, 1)


def layout_file(tmp_path):
    path = tmp_path / "lane.json"
    path.write_text(json.dumps(lane_layout().to_json()))
    return path


def test_simulate_start_on(tmp_path, synthetic_lib, capsys):
    lib = tmp_path / "synthetic.mpl"
    synthetic_lib.save(str(lib))
    layout = layout_file(tmp_path)
    base = ["simulate", "--library", str(lib), "--layout", str(layout), "--characters", "20", "--seconds", "0.5",
            "--seed", "4"]
    out = tmp_path / "crowd.npz"
    assert cli.main(base + ["--start-on", f"{LANE}=0.5", "--out", str(out)]) == 0
    placed = start_cells(mp.Layout.from_json(str(layout)), LANE, 0.5, 20, 4)
    assert sum(c is not None for c in placed) == 10
    want = mp.Crowd(synthetic_lib, mp.Layout.from_json(str(layout)), characters=20, seed=4,
                    spawn_cells=placed).simulate(0.5)
    free = mp.Crowd(synthetic_lib, mp.Layout.from_json(str(layout)), characters=20, seed=4).simulate(0.5)
    got = np.load(out)["root_positions"]
    assert np.array_equal(got, want.root_positions)  # the CLI's crowd is the API's with those start cells
    assert not np.array_equal(got, free.root_positions)
    capsys.readouterr()
    for bad, words in ((f"{LANE}=1.5", "from 0 to 1"), ("run=0.2", "tile type 'run'"), (LANE, "TILE_TYPE=SHARE"),
                       (f"{LANE}=half", "not a number")):
        target = tmp_path / "bad.npz"
        assert cli.main(base + ["--start-on", bad, "--out", str(target)]) != 0
        err = capsys.readouterr().err
        assert "--start-on" in err and words in err, err
        assert not target.exists()
