"""Quaternion arithmetic over arrays (native/motion/quat_arrays.h through
motionpatch.pose_math): checked against Blender's own mathutils (single
precision: the conventions, w x y z order, product order, matrix layout) and
a plain NumPy reference written here (double precision), on random
rotations; broadcasting over leading axes; bad shapes refused by name."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core, pose_math

RNG = np.random.default_rng(12)


def random_quats(*shape) -> np.ndarray:
    q = RNG.normal(size=shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# The NumPy reference (test only): the textbook formulas, one per operation.
def ref_mul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack((aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw), -1)


def ref_matrix(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack((np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
                     np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
                     np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1)), -2)


def same_rotation(a, b, tol):
    """a and b the same rotations (q and -q are one rotation)."""
    dots = np.abs(np.sum(a * b, axis=-1))
    assert np.all(np.abs(dots - 1.0) < tol), np.max(np.abs(dots - 1.0))


def test_products_rotations_and_matrices_match_the_numpy_reference():
    a, b = random_quats(50), random_quats(50)
    v = RNG.normal(size=(50, 3))
    np.testing.assert_allclose(pose_math.qmul(a, b), ref_mul(a, b), atol=1e-14)
    m = ref_matrix(a)
    np.testing.assert_allclose(pose_math.matrix_from_quat(a), m, atol=1e-14)
    np.testing.assert_allclose(pose_math.qrotate(a, v), np.einsum("nij,nj->ni", m, v), atol=1e-13)
    back = pose_math.quat_from_matrix(m)
    assert np.all(back[:, 0] >= 0) and np.allclose(np.linalg.norm(back, axis=-1), 1.0, atol=1e-14)
    same_rotation(back, a, 1e-13)


def test_conventions_agree_with_blender_mathutils():
    pytest.importorskip("bpy")
    import mathutils

    a, b = random_quats(20), random_quats(20)
    v = RNG.normal(size=(20, 3))
    ours_mul, ours_mat, ours_rot = pose_math.qmul(a, b), pose_math.matrix_from_quat(a), pose_math.qrotate(a, v)
    for i in range(20):
        qa, qb = mathutils.Quaternion(a[i]), mathutils.Quaternion(b[i])
        np.testing.assert_allclose(ours_mul[i], np.array(qa @ qb), atol=1e-6)
        np.testing.assert_allclose(ours_mat[i], np.array(qa.to_matrix()), atol=1e-6)
        np.testing.assert_allclose(ours_rot[i], np.array(qa @ mathutils.Vector(v[i])), atol=1e-5)
        theirs = np.array(mathutils.Matrix(ours_mat[i].tolist()).to_quaternion())
        same_rotation(pose_math.quat_from_matrix(ours_mat[i]), theirs, 1e-6)


def test_leading_axes_broadcast():
    q = random_quats(3, 5, 7)
    one = random_quats()
    out = pose_math.qmul(one, q)  # (4,) with (3, 5, 7, 4)
    assert out.shape == (3, 5, 7, 4)
    np.testing.assert_allclose(out, ref_mul(np.broadcast_to(one, q.shape), q), atol=1e-14)
    v = RNG.normal(size=(3,))
    assert pose_math.qrotate(q, v).shape == (3, 5, 7, 3)
    assert pose_math.matrix_from_quat(q).shape == (3, 5, 7, 3, 3)
    assert pose_math.quat_from_matrix(ref_matrix(q)).shape == (3, 5, 7, 4)


def test_make_continuous_flips_only_signs_along_time():
    q = random_quats(40, 6)
    q[1:] = q[:1] + 0.05 * RNG.normal(size=(39, 6, 4))  # near each other, then random signs
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q *= RNG.choice([-1.0, 1.0], size=(40, 6, 1))
    for axis, data in ((0, q), (1, np.swapaxes(q, 0, 1))):
        out = pose_math.make_continuous(data, axis=axis)
        t = np.moveaxis(out, axis, 0)
        assert np.all(np.sum(t[1:] * t[:-1], axis=-1) >= 0)
        assert np.allclose(np.abs(out), np.abs(data), atol=0) and out.shape == data.shape
    np.testing.assert_array_equal(pose_math.make_continuous(q[:0], axis=0), q[:0])


def test_pose_rotations_are_rest_inverse_local_rest():
    rest = ref_matrix(random_quats(4))
    local = random_quats(10, 4)
    r = pose_math.quat_from_matrix(rest)
    expect = ref_mul(ref_mul(r * [1, -1, -1, -1], local), r)
    np.testing.assert_allclose(pose_math.pose_rotations(local, rest), expect, atol=1e-13)
    np.testing.assert_allclose(pose_math.pose_rotations(local.reshape(2, 5, 4, 4), rest).reshape(10, 4, 4), expect,
                               atol=1e-13)


@pytest.mark.parametrize("call, words", [
    (lambda: pose_math.qmul(np.zeros((3, 3)), np.zeros((3, 4))), r"qmul: a must be \.\.\. x 4, not shape \(3, 3\)"),
    (lambda: pose_math.qmul(np.zeros((2, 4)), np.zeros((3, 4))), r"qmul: shapes \(2, 4\) and \(3, 4\) do not broadcast"),
    (lambda: pose_math.quat_from_matrix(np.zeros((2, 3, 4))), r"quat_from_matrix must be \.\.\. x 3 x 3"),
    (lambda: pose_math.make_continuous(np.zeros((5, 4)), axis=1), r"make_continuous: axis 1 is not a time axis"),
    (lambda: pose_math.pose_rotations(np.zeros((5, 3, 4)), np.zeros((4, 3, 3))), r"pose_rotations: local"),
    (lambda: _core.quat_multiply(np.zeros((2, 4)), np.zeros((3, 4))), r"quat_multiply: a and b must hold as many"),
    (lambda: _core.quat_rotate(np.zeros((2, 4)), np.zeros((2, 4))), r"quat_rotate: v must be N x 3, not 2 x 4"),
    (lambda: _core.quat_to_matrix(np.float64(1.0)), r"quat_to_matrix: q must be N x 4, not a scalar"),
    (lambda: _core.pose_rotations(np.zeros((5, 3, 4)), np.zeros((4, 3, 3))),
     r"pose_rotations: local must be N x 4 x 4, not 5 x 3 x 4"),
])
def test_bad_shapes_are_refused_by_name(call, words):
    with pytest.raises(mp.MotionPatchError, match=words):
        call()
