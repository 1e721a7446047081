"""Planning on threads (docs/runtime.md, Planning on threads): a frame's
decisions are proposed on the crowd's threads from the state before that
frame's commits, then committed in character order, each proposal made again
where an earlier commit of the frame changed a cell it read. The result must
be the character order's, bit for bit, whatever the thread count."""
from __future__ import annotations

import hashlib

import motionpatch as mp
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401  (fixtures)

PLANNING_KEYS = ("decisions", "close_encounters", "close_pair_frames", "min_distance", "avoidance_failures",
                 "segments", "junctions", "dead_ends", "forbidden_entries", "forbidden_character_frames",
                 "prop_block_escapes")


def _run(lib, threads, characters, side, frames=(1, 20, 7, 32)):
    # Dense enough that avoidance fails often and that a frame has more than
    # the 64 decisions from which they are made on threads.
    c = mp.Crowd(lib, mp.Layout.grid(side, side), characters=characters, seed=11, threads=threads, measure=False)
    subset = list(range(0, characters, 7))
    h = hashlib.sha256()
    for n in frames:
        r = c.step(n, poses_for=subset)
        h.update(r.root_positions.tobytes())
        h.update(r.rotations.tobytes())
        h.update(c.character_cells().tobytes())
        h.update(c.segment_kinds().tobytes())
    return h.hexdigest(), c.stats


def _check_same(lib, characters, side):
    digest, one = _run(lib, 1, characters, side)
    assert one["decisions_on_threads"] == 0  # one thread: in order
    assert one["avoidance_failures"] > 0
    for threads in (2, 3):
        d, s = _run(lib, threads, characters, side)
        # Both ways of the commit phase were taken: proposals kept, and
        # proposals made again after an earlier commit changed their cells.
        assert 0 < s["decisions_redone"] < s["decisions_on_threads"] <= s["decisions"], threads
        for key in PLANNING_KEYS:
            assert s[key] == one[key], (threads, key)
        assert d == digest, threads


def test_decisions_on_threads_match_the_character_order(synthetic_lib):
    _check_same(synthetic_lib, 3000, 36)


def test_decisions_on_threads_match_on_a_captured_tile(walk_tile_library):
    _check_same(walk_tile_library, 2500, 40)


def test_few_decisions_per_frame_stay_in_order(synthetic_lib):
    c = mp.Crowd(synthetic_lib, mp.Layout.grid(8, 8), characters=40, seed=11, threads=2, measure=False)
    c.step(60, poses=False)
    assert c.stats["decisions"] > 0
    assert c.stats["decisions_on_threads"] == 0
