"""Poses for a subset of the characters (Crowd.step(poses_for=...)): all
characters are planned, only the asked ones are posed, and their poses are
those of a run that poses everybody (docs/runtime.md, Output contract)."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.crowd_playback import played_frames
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401  (fixtures)

PLANNING_KEYS = ("decisions", "close_encounters", "close_pair_frames", "min_distance", "avoidance_failures",
                 "segments", "junctions", "dead_ends", "forbidden_character_frames")


def _crowd(lib, n=12, threads=1, measure=False, seed=3):
    return mp.Crowd(lib, mp.Layout.grid(5, 5), characters=n, seed=seed, threads=threads, measure=measure)


@pytest.mark.parametrize("threads", [1, 2])
def test_posed_characters_match_a_full_run_bit_for_bit(walk_tile_library, threads):
    full, part = _crowd(walk_tile_library), _crowd(walk_tile_library, threads=threads)
    subset = [9, 2, 5, 11]  # any order: rows follow it
    for frames in (7, 30, 1, 45):
        a = full.step(frames)
        b = part.step(frames, poses_for=subset)
        assert b.rotations.shape == (len(subset), frames, full.joints, 4)
        assert b.posed.tolist() == subset
        assert b.rotations.tobytes() == a.rotations[subset].tobytes()
        assert b.root_positions.tobytes() == a.root_positions[subset].tobytes()
    # Everybody was planned alike: the same statistics and played frames.
    for key in PLANNING_KEYS:
        assert part.stats[key] == full.stats[key], key
    pf_full = played_frames(full)
    pf_part = played_frames(part)
    assert (pf_part[subset] == pf_full[subset]).all()
    assert (pf_full >= 0).all()


def test_motion_statistics_follow_the_posed_characters(synthetic_lib):
    # With measure=True the motion statistics cover the posed characters only.
    full = _crowd(synthetic_lib, n=6, measure=True)
    none = _crowd(synthetic_lib, n=6, measure=True)
    full.step(60)
    none.step(60, poses_for=[])
    assert full.stats["motion"]["junction_step"]["count"] > 0
    assert none.stats["motion"]["junction_step"]["count"] == 0
    assert none.stats["decisions"] == full.stats["decisions"]


def test_character_left_out_restarts_its_blending(walk_tile_library):
    # Oracle: a crowd stepped without poses (every character restarts, the
    # behaviour before subsets), then posed. A character left out of the
    # first steps and then posed must show exactly those poses.
    k = 4
    others = [i for i in range(12) if i != k]
    a, b = _crowd(walk_tile_library), _crowd(walk_tile_library)
    for frames in (20, 33):
        a.step(frames, poses_for=others)
        b.step(frames, poses=False)
    ra = a.step(40, poses_for=[k, 0])
    rb = b.step(40)
    assert ra.rotations[0].tobytes() == rb.rotations[k].tobytes()
    assert ra.root_positions[0].tobytes() == rb.root_positions[k].tobytes()
    # Character 0 was posed all along: it is not restarted, so it differs from b's.
    assert ra.rotations[1].tobytes() != rb.rotations[0].tobytes()


def test_synthesis_state_is_held_for_posed_characters_only(walk_tile_library):
    full, part = _crowd(walk_tile_library, n=20), _crowd(walk_tile_library, n=20)
    for _ in range(3):
        full.step(30)
        part.step(30, poses_for=[0, 1])
    held_full = full.stats["bytes_per_character"]
    held_part = part.stats["bytes_per_character"]
    # Blend state is ~56 bytes per joint per posed character.
    assert held_full - held_part > 0.8 * 56 * full.joints * 18 / 20
    part.step(30)  # everybody posed again: the state is back (within the growth of shared arrays)
    assert abs(part.stats["bytes_per_character"] - held_full) < 16


@pytest.mark.parametrize("bad, words", [([12], "poses_for[0] = 12 is not a character"),
                                        ([1, -1], "poses_for[1] = -1"),
                                        ([3, 3], "more than once"),
                                        ([[1, 2]], "1-D sequence"),
                                        ([0.5], "1-D sequence")])
def test_bad_subsets_are_refused_and_change_nothing(synthetic_lib, bad, words):
    c = _crowd(synthetic_lib)
    c.step(5)
    with pytest.raises(mp.MotionPatchError, match=words.replace("[", r"\[").replace("]", r"\]")):
        c.step(10, poses_for=bad)
    assert c.frame == 5


def test_native_step_checks_the_subset_too(synthetic_lib):
    # The core refuses what the Python layer would (callers of CrowdCore directly).
    c = _crowd(synthetic_lib)
    with pytest.raises(mp.MotionPatchError, match="twice"):
        c._core.step(3, None, None, [1, 1])
    with pytest.raises(mp.MotionPatchError, match="is not a character"):
        c._core.step(3, None, None, [40])
    rot = np.empty((2, 3, c.joints, 4), np.float32)
    with pytest.raises(Exception, match="rotations"):
        c._core.step(3, rot, None, [1])  # rows must match the subset
    assert c.frame == 0


def test_threaded_measurement_counts_the_same(synthetic_lib):
    # From 16,384 characters on, positions and encounter pairs are measured on
    # `threads` threads (crowd_encounters.h): the statistics must not change.
    def run(threads):
        c = mp.Crowd(synthetic_lib, mp.Layout.grid(120, 120), characters=17000, seed=5, threads=threads,
                     measure=False)
        c.step(12, poses=False)
        return c.stats
    a, b = run(1), run(2)
    assert a["close_pair_frames"] > 0
    for key in PLANNING_KEYS:
        assert a[key] == b[key], key


def test_simulate_takes_the_subset_too(synthetic_lib):
    a = _crowd(synthetic_lib).simulate(2.0)
    b = _crowd(synthetic_lib).simulate(2.0, poses_for=[3, 1])
    assert b.posed.tolist() == [3, 1]
    assert b.rotations.tobytes() == a.rotations[[3, 1]].tobytes()
