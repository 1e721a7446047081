"""The pruned similarity search (k-d tree boxes, projected and embedded
bounds, batched exact distances) returns exactly what comparing every pair
returns: the same neighbour lists and the same float distances, bit for bit.
On real Bandai takes with their mirrored copies, and on adversarial synthetic
motion: exact copies, thresholds equal to pair distances (ties), joints
that roam the whole rotation group, extreme root speeds."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from similarity_fixtures import TAKES, mirror_in_place, synthetic_bvh, truncated_bvh_text


def same_as_brute_force(db, **params):
    fast = motionpatch.similarity(db, threads=2, **params)
    slow = motionpatch.similarity(db, threads=2, brute_force=True, **params)
    np.testing.assert_array_equal(fast.offsets, slow.offsets)
    np.testing.assert_array_equal(fast.neighbours, slow.neighbours)
    assert fast.distances.tobytes() == slow.distances.tobytes()
    return fast


def parse(text, source):
    return motionpatch._core.parse_bvh(text, source=source, scale=1.0)


@pytest.fixture(scope="module")
def walks_and_mirrors(mocap_dir):
    """Three real takes (400 frames each) and their mirrored copies."""
    def takes():
        db = None
        for rel in TAKES:
            take = motionpatch._core.parse_bvh(truncated_bvh_text(mocap_dir / rel, 400, 0), source=rel, scale=0.01)
            db = take if db is None else (db.append(take) or db)
        return db
    db = takes()
    db.append(mirror_in_place(takes()))
    return db


def test_mirrored_copy_is_a_different_motion_of_the_same_kind(walks_and_mirrors):
    db = walks_and_mirrors
    half = db.frame_count // 2
    assert min(motionpatch.frame_distance(db, f, f + half) for f in range(0, half, 97)) > 0.5
    index = motionpatch.similarity(db, threshold=0.15)
    nb = [index.neighbours[index.offsets[f]:index.offsets[f + 1]] for f in range(db.frame_count)]
    originals = sum(np.count_nonzero(n < half) for n in nb[:half])
    mirrored = sum(np.count_nonzero(n >= half) for n in nb[half:])
    assert originals > 10 * half
    assert abs(mirrored - originals) <= 0.01 * originals  # the same density of similar frames


@pytest.mark.parametrize("threshold", [0.08, 0.15, 0.3])
def test_real_takes_and_mirrors(walks_and_mirrors, threshold):
    fast = same_as_brute_force(walks_and_mirrors, threshold=threshold)
    frames = walks_and_mirrors.frame_count
    st = fast.stats
    assert fast.pair_count > frames // 2  # not vacuous
    assert st["window_pairs"] < frames * (frames - 1) // 2  # the boxes pruned something
    assert st["embedded_survivors"] <= st["projected_survivors"] <= st["window_pairs"]


def test_exclusion_window_and_top_k(walks_and_mirrors):
    same_as_brute_force(walks_and_mirrors, threshold=0.15, exclude_window=6)
    same_as_brute_force(walks_and_mirrors, threshold=0.15, top_k=5)


def test_exact_duplicates():
    """One take three times over, with repeated frames inside it: many
    distances are ~0 and many tree boxes coincide."""
    text = synthetic_bvh(300, seed=1, turn_scale=3.0, offset_scale=0.01, repeat_every=7)
    db = parse(text, "a")
    db.append(parse(text, "b"))
    db.append(parse(text, "c"))
    fast = same_as_brute_force(db, threshold=0.05)
    # Every frame has its two copies at distance ~0 (1e-18: the heading is
    # taken off the pelvis in floating point).
    assert np.count_nonzero(fast.distances < 1e-9) >= 2 * 900


def check_ties(db, seed, pairs):
    """The threshold set to the exact distance of pairs (and one ulp to either
    side): a pair lands on the limit, where any bound without its rounding
    margin would lose it. The distance rounds differently with the two frames
    swapped (conj(p) q against conj(q) p); only such pairs are picked, with
    both values as thresholds, so a search that took a pair in the other
    order than the reference (lower frame first) differs at the smaller one."""
    rng = np.random.default_rng(seed)
    picked = 0
    for a, b in rng.integers(0, db.frame_count, size=(400, 2)):
        a, b = sorted((int(a), int(b)))
        if b - a < 2:
            continue
        d, swapped = motionpatch.frame_distance(db, a, b), motionpatch.frame_distance(db, b, a)
        if not 0 < d < 0.5 or d == swapped:
            continue
        for thr in (d, swapped, np.nextafter(d, 0), np.nextafter(d, np.inf)):
            assert same_as_brute_force(db, threshold=float(thr)).pair_count > 0
        picked += 1
        if picked == pairs:
            return
    pytest.fail(f"only {picked} of {pairs} pairs found")


def test_thresholds_equal_to_pair_distances_synthetic():
    check_ties(parse(synthetic_bvh(600, seed=2, turn_scale=2.0, offset_scale=0.02), "ties"), seed=5, pairs=6)


def test_thresholds_equal_to_pair_distances_real(walks_and_mirrors):
    check_ties(walks_and_mirrors, seed=6, pairs=8)


def test_joints_roaming_the_whole_rotation_group():
    """Large random turns: quaternions far from every joint's mean, so the
    embedding falls back to its sign-free bound."""
    db = parse(synthetic_bvh(700, seed=3, turn_scale=25.0, offset_scale=0.05), "roam")
    fast = same_as_brute_force(db, threshold=0.8)
    assert fast.stats["joints_using_abs"] > 0
    assert fast.pair_count > 0


def test_extreme_root_speeds_and_frame_rate():
    """10,000 fps and kilometre-sized root steps: velocities near 1e7 m/s
    make the projection's float rounding margin large."""
    db = parse(synthetic_bvh(500, seed=4, turn_scale=0.02, offset_scale=1000.0, frame_time=1e-4), "fast")
    for thr in (0.5, 1e3, 1e6):
        same_as_brute_force(db, threshold=thr)
    same_as_brute_force(db, threshold=1e6, velocity_weight=0.0, root_velocity_weight=0.0)


@pytest.mark.parametrize("threshold, exclude_window", [(0.15, 0), (0.3, 4)])
def test_some_rows_equal_the_brute_force_rows(walks_and_mirrors, threshold, exclude_window):
    """rows=: the listed frames' lists equal those of comparing every pair
    (same neighbours, same float distances); every other row is empty."""
    db = walks_and_mirrors
    frames = db.frame_count
    rng = np.random.default_rng(7)
    rows = sorted(set(rng.choice(frames, frames // 10, replace=False).tolist()) | set(range(200, 260)))
    some = motionpatch.similarity(db, threshold=threshold, exclude_window=exclude_window, threads=2, rows=rows)
    full = motionpatch.similarity(db, threshold=threshold, exclude_window=exclude_window, threads=2, brute_force=True)
    wanted = np.zeros(frames, bool)
    wanted[rows] = True
    assert some.listed_count == len(rows)
    assert [some.row_listed(f) for f in range(frames)] == wanted.tolist()
    lengths = np.diff(some.offsets)
    assert not lengths[~wanted].any()
    np.testing.assert_array_equal(lengths[wanted], np.diff(full.offsets)[wanted])
    for f in rows:
        a, b = some.offsets[f], some.offsets[f + 1]
        c, d = full.offsets[f], full.offsets[f + 1]
        np.testing.assert_array_equal(some.neighbours[a:b], full.neighbours[c:d])
        assert some.distances[a:b].tobytes() == full.distances[c:d].tobytes()
    assert some.pair_count > 10 * len(rows)  # not vacuous
    assert some.stats["window_pairs"] < motionpatch.similarity(db, threshold=threshold, threads=2).stats["window_pairs"]


def test_rows_out_of_range_are_refused(walks_and_mirrors):
    with pytest.raises(motionpatch.MotionPatchError, match="out of range"):
        motionpatch.similarity(walks_and_mirrors, rows=[0, walks_and_mirrors.frame_count])
