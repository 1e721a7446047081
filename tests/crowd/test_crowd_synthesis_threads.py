"""Pose synthesis over threads and the synthesis state it holds
(docs/runtime.md, Determinism and Statistics: bytes_per_character).

Synthesis hands rows out in chunks of 64 to whichever thread is free, so a
crowd needs more than 64 posed rows before a second thread does any of it."""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import walk_tile_library  # noqa: F401  (fixture)

CHARACTERS = 300  # 5 chunks of rows


def _run(lib, threads, subset=None, foot_lock=True):
    c = mp.Crowd(lib, mp.Layout.grid(14, 14), characters=CHARACTERS, seed=3, threads=threads, measure=True,
                 foot_lock=foot_lock)
    h = hashlib.sha256()
    for frames in (1, 30, 7, 45):
        r = c.step(frames, poses_for=subset)
        h.update(r.rotations.tobytes())
        h.update(r.root_positions.tobytes())
    return h.hexdigest(), c.stats


@pytest.mark.parametrize("foot_lock", [True, False])
def test_chunks_on_any_thread_count_give_the_same_poses_and_statistics(walk_tile_library, foot_lock):
    subset = np.random.default_rng(5).permutation(CHARACTERS)[:150].tolist()  # rows in any order
    for rows in (None, subset):
        digest, stats = _run(walk_tile_library, 1, rows, foot_lock)
        assert stats["motion"]["junction_step"]["count"] > 0
        for threads in (2, 3):
            d, s = _run(walk_tile_library, threads, rows, foot_lock)
            assert d == digest, (threads, rows is None)
            assert s["motion"] == stats["motion"]
            for key in ("junctions", "jumps", "decisions", "close_encounters", "locked_leg_frames"):
                assert s.get(key) == stats.get(key), key


def test_planned_only_characters_hold_no_synthesis_state(walk_tile_library):
    c = mp.Crowd(walk_tile_library, mp.Layout.grid(14, 14), characters=CHARACTERS, seed=3, measure=False)
    c.step(30)
    posed = c.stats["bytes_per_character"]
    c.step(30, poses=False)
    planned = c.stats["bytes_per_character"]
    # A posed character holds its last two poses and its offsets (56 B per
    # joint); a step without poses restarts everybody, and a restarted state
    # is a fresh one, so it is freed (before: kept, 2,026 B against 1,976 B posed).
    assert posed - planned > 56 * c.joints
    # The planning state alone (segment, random stream, avoidance and
    # measurement arrays, the pointer to a synthesis state): 288 B here; the
    # goal is <= 1 KB (it was 692 B, a whole blending state's header per character).
    assert planned <= 400
    c.step(30)  # posed again: the state is back (within the segment windows' growth)
    assert abs(c.stats["bytes_per_character"] - posed) < 64
