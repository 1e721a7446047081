"""Quaternion and pose arithmetic on NumPy arrays: the one Python copy
(the core's is native/motion/quat.h), for turning whole crowds and takes
into Blender pose-bone channels (the add-on's bake, retargeting.pose_bone_basis).

Quaternions are stored (w, x, y, z), as in the core and in Blender. Everything
broadcasts over leading axes, so a whole crowd (characters x frames x joints)
is converted in one call.
"""
from __future__ import annotations

import numpy as np

#: BVH Y-up file axes -> Blender Z-up: +90 degrees about X, (x, y, z) -> (x, -z, y).
#: Blender's BVH importer uses the same matrix (axis_forward='-Z', axis_up='Y').
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (rotation b first, then a)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def qconj(q: np.ndarray) -> np.ndarray:
    out = np.array(q, copy=True)
    out[..., 1:] *= -1.0
    return out


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4), w >= 0."""
    m = np.asarray(m, dtype=np.float64)
    t = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        (
            np.stack((1 + t, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]), -1),
            np.stack((m[..., 2, 1] - m[..., 1, 2], 1 + 2 * m[..., 0, 0] - t, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]), -1),
            np.stack((m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0], 1 + 2 * m[..., 1, 1] - t, m[..., 1, 2] + m[..., 2, 1]), -1),
            np.stack((m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], 1 + 2 * m[..., 2, 2] - t), -1),
        ),
        axis=-2,
    )
    # Pick the numerically best of the four classic formulas per matrix.
    diag = np.stack((t, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]), -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        axis=-2,
    )


def make_continuous(q: np.ndarray, axis: int) -> np.ndarray:
    """Flip signs along `axis` (time) so consecutive quaternions have a
    non-negative dot product: linear key interpolation then never takes the
    long way round between two frames."""
    q = np.moveaxis(np.array(q, dtype=np.float64, copy=True), axis, 0)
    if q.shape[0] > 1:
        dots = np.sum(q[1:] * q[:-1], axis=-1)
        flips = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
        q[1:] *= flips[..., None]
    return np.moveaxis(q, 0, axis)


def pose_rotations(local: np.ndarray, rest_file: np.ndarray) -> np.ndarray:
    """Blender pose-bone rotations from BVH-style local rotations.

    local: (..., J, 4) joint rotations relative to the parent, file axes.
    rest_file: (J, 3, 3) bone rest matrices (Bone.matrix_local 3x3) in file axes.
    Returns rest^-1 @ R @ rest per joint, as io_anim_bvh computes it.
    """
    r = quat_from_matrix(rest_file)
    return qmul(qmul(qconj(r), local), r)


def pose_locations(translation_minus_rest: np.ndarray, rest_file: np.ndarray) -> np.ndarray:
    """rest^-1 @ (translation - rest offset), file axes (..., J, 3) -> (..., J, 3)."""
    inv = np.swapaxes(rest_file, -1, -2)  # rotation matrices: inverse = transpose
    return np.einsum("jab,...jb->...ja", inv, translation_minus_rest)
