"""motionpatch.crowd_playback: the library frame every character plays.

Oracle: with junction smoothing off, every joint below the pelvis plays its
library rotation unchanged (docs/runtime.md, Synthesis), so the output's
local rotations must equal the library's at the reported frame."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401
from motionpatch.crowd_playback import PlayedRun, played_frames, simulate_played


def body_joints(lib):
    """Joints below the pelvis (not joint 0, not the chain down to the pelvis)."""
    parents = list(lib.motion.parents)
    chain, j = {0}, lib.motion.skeleton.pelvis
    while j > 0:
        chain.add(j)
        j = parents[j]
    return [j for j in range(len(parents)) if j not in chain]


def same_rotation(a, b):
    """|dot| of unit quaternions (q and -q are one rotation)."""
    return np.abs(np.sum(a.astype(np.float64) * b.astype(np.float64), axis=-1))


@pytest.mark.parametrize("which", ["synthetic", "walk"])
def test_played_frames_are_the_library_frames_shown(which, synthetic_lib, request):
    lib = synthetic_lib if which == "synthetic" else request.getfixturevalue("walk_tile_library")
    crowd = mp.Crowd(lib, mp.Layout.grid(5, 4, "walkable"), characters=6, seed=2, blend_halflife=0,
                     foot_lock=False)  # locking rewrites the legs
    assert np.all(played_frames(crowd) == -2)  # nothing played yet
    result, played = simulate_played(crowd, 6.0)
    assert played.shape == result.rotations.shape[:2] and played.dtype == np.int32
    assert played.min() >= 0 and played.max() < lib.motion.frame_count
    lib_rot = np.asarray(lib.motion.rotations)
    body = body_joints(lib)
    dots = same_rotation(result.rotations[:, :, body], lib_rot[played][:, :, body])
    assert dots.min() > 1 - 1e-6
    # Runs of consecutive frames (segments), not one frame each.
    steps = np.diff(played, axis=1) == 1
    assert steps.mean() > 0.9


def test_simulate_played_is_simulate(walk_tile_library):
    layout = mp.Layout.grid(5, 5, "walkable")
    ref = mp.Crowd(walk_tile_library, layout, characters=5, seed=9).simulate(4.0)
    result, played = simulate_played(mp.Crowd(walk_tile_library, layout, characters=5, seed=9), 4.0)
    assert np.array_equal(ref.rotations, result.rotations)
    assert np.array_equal(ref.root_positions, result.root_positions)
    # Timings, and the memory held, which is measured on container capacities
    # and so depends on how many frames each step asked for.
    timing = {"ms_per_frame", "synthesis_seconds", "planning_seconds", "character_frames_per_second", "seconds",
              "bytes_per_character"}
    assert {k: v for k, v in ref.stats.items() if k not in timing} == \
        {k: v for k, v in result.stats.items() if k not in timing}
    # With smoothing on, frames away from junctions still show their library
    # frame (but for the legs the foot lock holds: tests/test_crowd_foot_lock.py).
    lib_rot = np.asarray(walk_tile_library.motion.rotations)
    legs = {j for leg in mp.Crowd(walk_tile_library, layout, characters=1)._core.foot_contacts()["legs"] for j in leg}
    body = [j for j in body_joints(walk_tile_library) if j not in legs]
    dots = same_rotation(result.rotations[:, :, body], lib_rot[played][:, :, body]).min(axis=-1)
    assert np.mean(dots > 1 - 1e-6) > 0.3


def test_played_run_in_pieces_and_bounds(synthetic_lib):
    layout = mp.Layout.grid(4, 4, "walkable")
    whole, played = simulate_played(mp.Crowd(synthetic_lib, layout, characters=3, seed=4), 2.0)
    run = PlayedRun(mp.Crowd(synthetic_lib, layout, characters=3, seed=4), 2.0)
    while not run.done:
        run.advance(7)
    assert np.array_equal(run.played, played) and np.array_equal(run.result.rotations, whole.rotations)
    with pytest.raises(mp.MotionPatchError, match="seconds"):
        PlayedRun(mp.Crowd(synthetic_lib, layout, characters=1), float("nan"))
