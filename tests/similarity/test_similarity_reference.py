"""Frame similarity against an independent NumPy implementation on real
Bandai Namco data (tests/similarity_fixtures.py), plus the rules: no self
neighbours, no velocities across take boundaries, heading invariance,
exclusion window, top-k."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from similarity_fixtures import (load_cut_takes, qmul, reference_distance_matrix, reference_features,
                                 truncated_bvh_text, TAKES)

THRESHOLD = 0.1


@pytest.fixture(scope="module")
def db(mocap_dir):
    return load_cut_takes(mocap_dir)


@pytest.fixture(scope="module")
def reference(db):
    return reference_distance_matrix(reference_features(db))


def rows(index):
    off, nb, dist = index.offsets, index.neighbours, index.distances
    return [(nb[off[f]:off[f + 1]], dist[off[f]:off[f + 1]]) for f in range(index.frame_count)]


def test_default_weights_match_reference(db):
    w = np.array(motionpatch.default_joint_weights(db.skeleton))
    ref = reference_features(db)["weights"]
    np.testing.assert_allclose(w, ref, rtol=1e-12)
    names = db.joint_names
    assert w[names.index("joint_Root")] == 0  # above the pelvis
    assert w[names.index("Hips")] == w.max()
    for leaf in ("Head", "Hand_L", "Toes_R"):
        assert w[names.index(leaf)] == 0


def test_identical_neighbour_sets_to_numpy(db, reference):
    assert db.frame_count == 300
    index = motionpatch.similarity(db, threshold=THRESHOLD)
    assert index.frame_count == db.frame_count
    ref = reference.copy()
    np.fill_diagonal(ref, np.inf)
    total = 0
    for f, (nb, dist) in enumerate(rows(index)):
        expected = np.flatnonzero(ref[f] <= THRESHOLD)
        np.testing.assert_array_equal(nb, expected, err_msg=f"frame {f}")
        np.testing.assert_allclose(dist, ref[f, expected], rtol=1e-5, atol=1e-6)
        total += len(expected)
    # The test only means something if the threshold keeps some pairs and drops most.
    assert 0.005 * 300 * 299 < total < 0.5 * 300 * 299
    # Neighbours across takes exist (all takes together).
    takes = np.repeat(np.arange(3), 100)
    cross = sum(np.count_nonzero(takes[nb] != takes[f]) for f, (nb, _) in enumerate(rows(index)))
    assert cross > 0


def test_brute_force_and_pruned_agree_and_are_symmetric(db):
    fast = motionpatch.similarity(db, threshold=0.12, threads=2)
    slow = motionpatch.similarity(db, threshold=0.12, brute_force=True, threads=1)
    np.testing.assert_array_equal(fast.offsets, slow.offsets)
    np.testing.assert_array_equal(fast.neighbours, slow.neighbours)
    np.testing.assert_array_equal(fast.distances, slow.distances)
    for f, (nb, _) in enumerate(rows(fast)):
        assert f not in nb
        assert np.all(np.diff(nb) > 0)
        for n in nb[:5]:
            assert f in fast.neighbours[fast.offsets[n]:fast.offsets[n + 1]]


def test_frame_distance_matches_reference(db, reference):
    rng = np.random.default_rng(3)
    for a, b in list(rng.integers(0, db.frame_count, size=(20, 2))) + [(0, 99), (99, 100), (199, 200), (0, 299)]:
        assert motionpatch.frame_distance(db, int(a), int(b)) == pytest.approx(reference[a, b], rel=1e-9, abs=1e-12)


def test_velocities_do_not_cross_take_boundaries(mocap_dir):
    """The same take twice: frame f and its copy have distance 0 even at the
    ends; a velocity taken across the boundary would make them differ."""
    text = truncated_bvh_text(mocap_dir / TAKES[0], 60, 10)
    db = motionpatch._core.parse_bvh(text, source="a", scale=0.01)
    db.append(motionpatch._core.parse_bvh(text, source="b", scale=0.01))
    for f in (0, 1, 30, 58, 59):
        assert motionpatch.frame_distance(db, f, f + 60) == pytest.approx(0.0, abs=1e-9)
    index = motionpatch.similarity(db, threshold=0.02)
    for f in range(120):
        nb = index.neighbours[index.offsets[f]:index.offsets[f + 1]]
        assert (f + 60) % 120 in nb


def test_heading_and_horizontal_position_do_not_count(mocap_dir):
    text = truncated_bvh_text(mocap_dir / TAKES[1], 50, 0)
    db = motionpatch._core.parse_bvh(text, source="a", scale=0.01)
    db.append(motionpatch._core.parse_bvh(text, source="b", scale=0.01))
    rot = db.local_rotations
    pos = db.local_translations
    # Turn and move the second copy about the file's up axis (Y) at the top joint.
    yaw = np.array([np.cos(0.9), 0.0, np.sin(0.9), 0.0])
    rot[50:, 0] = qmul(np.broadcast_to(yaw, (50, 4)), rot[50:, 0].copy())
    pos[50:, 0] += np.array([3.0, 0.0, -2.0])
    for f in (0, 10, 49):
        assert motionpatch.frame_distance(db, f, f + 50) == pytest.approx(0.0, abs=1e-7)
    # ... but a tilt does count.
    tilt = np.array([np.cos(0.1), np.sin(0.1), 0.0, 0.0])
    rot[50:, 0] = qmul(np.broadcast_to(tilt, (50, 4)), rot[50:, 0].copy())
    assert motionpatch.frame_distance(db, 10, 60) > 0.05


def test_exclusion_window_and_top_k(db, reference):
    index = motionpatch.similarity(db, threshold=THRESHOLD, exclude_window=5)
    takes = np.repeat(np.arange(3), 100)
    ref = reference.copy()
    np.fill_diagonal(ref, np.inf)
    for f, (nb, _) in enumerate(rows(index)):
        same = (takes == takes[f]) & (np.abs(np.arange(300) - f) <= 5)
        expected = np.flatnonzero((ref[f] <= THRESHOLD) & ~same)
        np.testing.assert_array_equal(nb, expected)
    top = motionpatch.similarity(db, threshold=THRESHOLD, top_k=3)
    for f, (nb, dist) in enumerate(rows(top)):
        candidates = np.flatnonzero(ref[f] <= THRESHOLD)
        nearest = candidates[np.lexsort((candidates, ref[f, candidates]))][:3]
        np.testing.assert_array_equal(nb, np.sort(nearest))


def test_bad_parameters_are_clear_errors(db):
    with pytest.raises(motionpatch.MotionPatchError, match="threshold"):
        motionpatch.similarity(db, threshold=0)
    with pytest.raises(motionpatch.MotionPatchError, match="joint_weights"):
        motionpatch.similarity(db, joint_weights=[1.0, 2.0])
    with pytest.raises(motionpatch.MotionPatchError, match="Nope"):
        motionpatch.similarity(db, ignored_joints=["Nope"])
    with pytest.raises(motionpatch.MotionPatchError, match="every joint weight"):
        motionpatch.similarity(db, joint_weights=[0.0] * db.joint_count)
