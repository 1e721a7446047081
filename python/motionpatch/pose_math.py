"""Quaternion and pose arithmetic on NumPy arrays, for turning whole crowds
and takes into Blender pose-bone channels (the add-on's bake,
retargeting.pose_bone_basis). The arithmetic is the core's
(native/motion/quat_arrays.h, on motion/quat.h); this module only shapes the
arrays: everything broadcasts over leading axes, so a whole crowd
(characters x frames x joints) is converted in one call.

Quaternions are stored (w, x, y, z), as in the core and in Blender.
"""
from __future__ import annotations

import numpy as np

from . import _core
from ._core import MotionPatchError

#: BVH Y-up file axes -> Blender Z-up: +90 degrees about X, (x, y, z) -> (x, -z, y).
#: Blender's BVH importer uses the same matrix (axis_forward='-Z', axis_up='Y').
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _trailing(a, shape: tuple, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim < len(shape) or a.shape[a.ndim - len(shape):] != shape:
        wanted = " x ".join(["..."] + [str(n) for n in shape])
        raise MotionPatchError(f"{what} must be {wanted}, not shape {a.shape}")
    return a


def _broadcast(a: np.ndarray, b: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """a (..., m) and b (..., n) with their leading axes broadcast together."""
    try:
        lead = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    except ValueError:
        raise MotionPatchError(f"{what}: shapes {a.shape} and {b.shape} do not broadcast") from None
    return np.broadcast_to(a, lead + a.shape[-1:]), np.broadcast_to(b, lead + b.shape[-1:])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (rotation b first, then a)."""
    a, b = _broadcast(_trailing(a, (4,), "qmul: a"), _trailing(b, (4,), "qmul: b"), "qmul")
    return _core.quat_multiply(a.reshape(-1, 4), b.reshape(-1, 4)).reshape(a.shape)


def qconj(q: np.ndarray) -> np.ndarray:
    """The conjugate (the inverse of a unit quaternion): a sign change, no arithmetic."""
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., 1:] *= -1.0
    return out


def qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors v (..., 3) turned by unit quaternions q (..., 4)."""
    q, v = _broadcast(_trailing(q, (4,), "qrotate: q"), _trailing(v, (3,), "qrotate: v"), "qrotate")
    return _core.quat_rotate(q.reshape(-1, 4), v.reshape(-1, 3)).reshape(v.shape)


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4), w >= 0."""
    m = _trailing(m, (3, 3), "quat_from_matrix")
    return _core.quat_from_matrix(m.reshape(-1, 3, 3)).reshape(m.shape[:-2] + (4,))


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) -> rotation matrices (..., 3, 3)."""
    q = _trailing(q, (4,), "matrix_from_quat")
    return _core.quat_to_matrix(q.reshape(-1, 4)).reshape(q.shape[:-1] + (3, 3))


def make_continuous(q: np.ndarray, axis: int) -> np.ndarray:
    """Flip signs along `axis` (time) so consecutive quaternions have a
    non-negative dot product: linear key interpolation then never takes the
    long way round between two frames."""
    q = _trailing(q, (4,), "make_continuous")
    if not -q.ndim <= axis < q.ndim - 1 or axis == -1:
        raise MotionPatchError(f"make_continuous: axis {axis} is not a time axis of shape {q.shape}")
    moved = np.moveaxis(q, axis, 0)
    count = int(np.prod(moved.shape[1:-1]))
    out = _core.quat_make_continuous(moved.reshape(moved.shape[0], count, 4))
    return np.moveaxis(out.reshape(moved.shape), 0, axis)


def pose_rotations(local: np.ndarray, rest_file: np.ndarray) -> np.ndarray:
    """Blender pose-bone rotations from BVH-style local rotations.

    local: (..., J, 4) joint rotations relative to the parent, file axes.
    rest_file: (J, 3, 3) bone rest matrices (Bone.matrix_local 3x3) in file axes.
    Returns rest^-1 @ R @ rest per joint, as io_anim_bvh computes it.
    """
    rest = _trailing(rest_file, (3, 3), "pose_rotations: rest_file")
    local = _trailing(local, (4,), "pose_rotations: local")
    if rest.ndim != 3 or local.ndim < 2 or local.shape[-2] != rest.shape[0]:
        raise MotionPatchError(f"pose_rotations: local ({local.shape}) must be ... x J x 4 for J = {rest.shape[0]} "
                               f"rest matrices, rest_file J x 3 x 3 (got {rest.shape})")
    joints = rest.shape[0]
    return _core.pose_rotations(local.reshape(-1, joints, 4), rest).reshape(local.shape)


def pose_locations(translation_minus_rest: np.ndarray, rest_file: np.ndarray) -> np.ndarray:
    """rest^-1 @ (translation - rest offset), file axes (..., J, 3) -> (..., J, 3)."""
    inv = np.swapaxes(rest_file, -1, -2)  # rotation matrices: inverse = transpose
    return np.einsum("jab,...jb->...ja", inv, translation_minus_rest)
