"""A library with two tile types and the transition tiles between them,
built from the embedded sample in about half a minute (so the crossing tests
run in the default pass): the omni walk tile of the sample's 45 normal-style
walk and turn takes, and a straight-lane tile "lane" of its 15 straight walk
takes. The lane tile's frames are merged in as frames of their own, so the
two tiles share no portal: only the transitions join them (as walk and run
tiles are joined; tests/tiles/test_tiles_transition.py builds those from the
full set's run takes)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import motionpatch as mp
from motionpatch.props import merge_into
from motionpatch.transitions import build_transition
from tiles_fixtures import subset_paths

SIDES = ("south", "east", "north", "west")
STEP = ((0, -1), (1, 0), (0, 1), (-1, 0))

# A walk block west and east, one lane row between, a transition at each end of the lane
# (rows north first; 't' = the transition oriented from its neighbours).
CROSSING_LEGEND = {"r": {"type": "walkable", "tile": "lane"}, "t": {"type": "walkable", "tile": "walk>lane"}}
CROSSING_ROWS = ["..     ..", "..trrrt.."]

_cache: dict = {}


def walk_lane_library():
    """(library with walk, lane and walk>lane@{south,east,north,west}, transition report)."""
    if "lib" not in _cache:
        sample = Path(mp.sample_mocap_dir())
        walk = mp.build_tile(subset_paths(sample), 1.6)
        straight = [str(p) for p in mp.take_files(sample / "bandai_namco" / "dataset-2" / "walk", "*_normal_*.bvh")]
        lane = mp.build_tile(straight, 1.6, name="lane", motion_type="lane", allow_unusable=True)
        _cache["lib"] = build_transition(merge_into(walk, lane), "walk", "lane")
    return _cache["lib"]


def crossing_layout(rows=None):
    return mp.Layout.from_json({"legend": CROSSING_LEGEND, "rows": rows or CROSSING_ROWS})


def assert_crowd_crosses_walk_run_walk(lib):
    """On a walk | walk>run | run | run | walk>run | walk row of `lib` (tiles
    named walk, run and the transitions walk>run): a 200,000-move random walk
    has no dead end and plays the run lane and both transitions, and a goal
    crowd spawned in the west walk block reaches the east block through the
    run lane."""
    legend = {"r": {"type": "walkable", "tile": "run"}, "t": {"type": "walkable", "tile": "walk>run"}}
    layout = mp.Layout.from_json({"legend": legend, "rows": ["..    ..", "..trrt.."]})
    walk = mp.crowd.layout_random_walk(lib, layout, 200_000, 3)
    per = {p["name"]: p["transitions"] for p in walk["patches"]}
    assert walk["dead_ends"] == 0 and per["run"] > 0 and per["walk>run@west"] > 0 and per["walk>run@east"] > 0
    crowd = mp.Crowd(lib, layout, characters=3, seed=4, behaviour="goal", goal=(7, 1),
                     spawn_cells=[(0, 0), (0, 1), (1, 1)])
    seen_run = np.zeros(3, bool)
    for _ in range(int(40 * lib.motion.fps)):
        crowd.step(1, poses=False)
        cells = crowd.character_cells()
        seen_run |= (cells[:, 1] == 0) & (cells[:, 0] >= 3) & (cells[:, 0] <= 4)
    assert seen_run.all()
    assert crowd.stats["goal_reached"] == 3 and crowd.stats["dead_ends"] == 0
    return layout
