"""The `transitions` kind of the motion statistics (docs/runtime.md "Motion
statistics"): frames played through transition tiles, measured apart and
also among the tiles'. Oracle: the frames counted by hand, one output frame
at a time, from the patch each character plays (transition tiles are the
patches of kind 'transition')."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.cli import main
from transition_fixtures import CROSSING_LEGEND, CROSSING_ROWS, crossing_layout, walk_lane_library


@pytest.fixture(scope="module")
def lib():
    return walk_lane_library()[0]


def transition_patches(lib):
    return np.array([lib.patch(k).kind == "transition" for k in range(lib.patch_count)] + [False])


def counted_run(lib, layout, frames, **kw):
    """(crowd, character-frames played in transition tiles, counted per output frame)."""
    crowd = mp.Crowd(lib, layout, characters=6, seed=7, **kw)
    is_transition = transition_patches(lib)
    counted = 0
    for _ in range(frames):
        crowd.step(1, poses=False)
        counted += int(np.sum(is_transition[crowd._core.character_patches()]))  # -1 (bridge): the last, False
    return crowd, counted


def test_transition_frames_are_counted_on_a_crossing_crowd(lib):
    frames = int(30 * lib.motion.fps)
    crowd, counted = counted_run(lib, crossing_layout(), frames, behaviour="goal", goal=(7, 1),
                                 spawn_cells=[(0, 0), (0, 1), (1, 1)])
    kinds = crowd.stats["motion"]["kinds"]
    out = kinds["transitions"]["output"]
    assert counted > 0 and out["frames"] == counted
    # a transition tile is a floor tile: its frames are the tiles' too, and every frame is somebody's kind
    assert kinds["tiles"]["output"]["frames"] > counted
    assert kinds["all"]["output"]["frames"] == 6 * frames == sum(
        kinds[k]["output"]["frames"] for k in ("tiles", "bridges", "patches"))
    assert out["junction_step"]["count"] > 0 and out["contact_frames"] > 0
    assert kinds["transitions"]["unlocked"]["frames"] == counted  # foot locking is on by default


def test_a_single_type_layout_plays_no_transition_frames(lib):
    frames = int(10 * lib.motion.fps)
    crowd, counted = counted_run(lib, mp.Layout.grid(4, 3, "walkable"), frames)
    kinds = crowd.stats["motion"]["kinds"]
    assert counted == 0
    assert kinds["transitions"]["output"]["frames"] == 0 and kinds["transitions"]["output"]["contact_frames"] == 0
    assert kinds["tiles"]["output"]["frames"] == 6 * frames


def test_simulate_json_reports_the_transitions_kind(lib, tmp_path, capsys):
    path, lay = tmp_path / "walk_lane.mpl", tmp_path / "crossing.json"
    lib.save(str(path))
    lay.write_text(json.dumps({"legend": CROSSING_LEGEND, "rows": CROSSING_ROWS}))
    assert main(["simulate", "--library", str(path), "--layout", str(lay), "--characters", "20", "--seconds", "20",
                 "--json"]) == 0
    kinds = json.loads(capsys.readouterr().out)["stats"]["motion"]["kinds"]
    assert set(kinds) == {"tiles", "bridges", "patches", "transitions", "all"}
    assert 0 < kinds["transitions"]["output"]["frames"] < kinds["tiles"]["output"]["frames"]
