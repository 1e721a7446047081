"""Walking styles on a layout of several tile types (docs/runtime.md "Styles"):
a style with a lane tile of its own ('lane-b', motion type 'lane') plays, in
a transition cell 'walk>lane@west', the transition between its own tiles
('walk>lane-b@west': its portals are lane-b's, so it meets lane-b's cells);
without that transition the crowd is refused naming the cell and the
build-transition to run. Oracle: a crowd of style b alone moves exactly as
a crowd without styles on the layout painted by hand with b's tiles."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.props import merge_into
from motionpatch.transitions import build_transition
from transition_fixtures import CROSSING_LEGEND, crossing_layout, walk_lane_library

Error = mp.MotionPatchError
LANE_CELLS = {(3, 0), (4, 0), (5, 0)}
_cache: dict = {}


def lane_b():
    """Walk, lane, walk>lane and a second lane style 'lane-b' (other takes, another grid: other portals)."""
    if "lib" not in _cache:
        sample = Path(mp.sample_mocap_dir()) / "bandai_namco" / "dataset-2" / "walk"
        straight = [str(p) for p in mp.take_files(sample, "*_normal_*.bvh")]
        tile = mp.build_tile(straight[::2] + straight[1::4], 1.6, name="lane-b", motion_type="lane",
                             allow_unusable=True, grid_offsets=3)
        _cache["lib"] = merge_into(walk_lane_library()[0], tile)
    return _cache["lib"]


def lane_b_joined():
    if "joined" not in _cache:
        _cache["joined"] = build_transition(lane_b(), "walk", "lane-b")[0]
    return _cache["joined"]


def test_a_style_whose_tile_a_transition_joins_needs_its_own_transition():
    lib = lane_b()
    assert mp.library_styles(lib) == ["default", "b"]
    with pytest.raises(Error) as e:
        mp.Crowd(lib, crossing_layout(), characters=4, style_weights={"default": 1, "b": 1})
    text = str(e.value)
    assert "style 'b'" in text and "layout cell (2, 0) holds transition 'walk>lane@west'" in text
    assert "plays 'walk' and 'lane-b'" in text and "build-transition LIB walk lane-b" in text
    # One style only (the layout's own tiles): nothing of b is played, nothing refused.
    mp.Crowd(lib, crossing_layout(), characters=4, style_weights={"default": 1})


def cells_over_time(crowd, seconds):
    out = []
    for _ in range(int(seconds * crowd.library.motion.fps)):
        crowd.step(1, poses=False)
        out.append(crowd.character_cells().copy())
    return np.stack(out)


def test_a_style_plays_the_transitions_between_its_own_tiles():
    lib = lane_b_joined()
    goal = dict(behaviour="goal", goal=(8, 1), spawn_cells=[(0, 0), (0, 1), (1, 1), (1, 0)])
    alone = mp.Crowd(lib, crossing_layout(), characters=3, seed=3, style_weights={"b": 1}, **goal)
    legend = CROSSING_LEGEND | {"r": {"type": "walkable", "tile": "lane-b"},
                                "t": {"type": "walkable", "tile": "walk>lane-b"}}
    painted = mp.Crowd(lib, mp.Layout.from_json({"legend": legend, "rows": ["..     ..", "..trrrt.."]}),
                       characters=3, seed=3, **goal)
    a, p = cells_over_time(alone, 30), cells_over_time(painted, 30)
    assert (a == p).all()  # style b's world is the layout of b's tiles, move for move
    assert alone.stats["goal_reached"] == 3 and alone.stats["dead_ends"] == 0


def test_a_crowd_of_two_styles_crosses_walk_lane_walk_to_its_goal():
    lib = lane_b_joined()
    crowd = mp.Crowd(lib, crossing_layout(), characters=6, seed=5, behaviour="goal", goal=(8, 1),
                     spawn_cells=[(0, 0), (0, 1), (1, 1), (1, 0)], style_weights={"default": 1, "b": 1})
    assert set(crowd.character_styles().tolist()) == {0, 1}
    track = cells_over_time(crowd, 40)
    for k in range(6):
        cells = [tuple(c) for c in track[:, k]]
        lane = next(t for t, c in enumerate(cells) if c in LANE_CELLS)
        assert any(c == (8, 1) for c in cells[lane:])
    assert crowd.stats["goal_reached"] == 6 and crowd.stats["dead_ends"] == 0


def test_a_transition_built_the_other_way_round_serves_the_style_too():
    """'lane-b>walk@east' (lane-b on the east) is 'walk>lane-b@west' turned round: it stands in for
    'walk>lane@west' as well."""
    lib = build_transition(lane_b(), "lane-b", "walk")[0]
    goal = dict(behaviour="goal", goal=(8, 1), spawn_cells=[(0, 0), (0, 1), (1, 1), (1, 0)])
    alone = mp.Crowd(lib, crossing_layout(), characters=3, seed=3, style_weights={"b": 1}, **goal)
    legend = CROSSING_LEGEND | {"r": {"type": "walkable", "tile": "lane-b"},
                                "w": {"type": "walkable", "tile": "lane-b>walk@east"},
                                "e": {"type": "walkable", "tile": "lane-b>walk@west"}}
    painted = mp.Crowd(lib, mp.Layout.from_json({"legend": legend, "rows": ["..     ..", "..wrrre.."]}),
                       characters=3, seed=3, **goal)
    assert (cells_over_time(alone, 20) == cells_over_time(painted, 20)).all()
    assert alone.stats["dead_ends"] == 0
