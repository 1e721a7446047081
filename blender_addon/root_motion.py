"""Root motion on the object (no bpy): the character object carries the
ground projection and heading of joint 0, the root bone only what is left.

A game engine's root motion: the object moves over the floor (location x, y)
and turns about the vertical (rotation_euler z); the armature's root bone
plays the rest (height, sway, lean) in the object's frame. The object's
curves are thinned by bake_keys.cubic_keys within OBJECT_LOCATION_TOLERANCE
and OBJECT_HEADING_TOLERANCE, so their keys grow with the path's turns, not
with its frames, and the root bone is computed against what those curves
EVALUATE to (bake_keys.hermite_evaluate), so the thinning adds no pose error:
object and root bone together give the runtime's joint 0 at every frame.

Heading = the twist about world Z of joint 0's world rotation (swing-twist:
q = twist * swing, twist from (w, z)), unwrapped over time; a rig whose
joint 0 is the game-engine kind (the runtime's floor root) then has a root
bone that never turns, one whose joint 0 is the pelvis keeps the stride's
yaw sway on the object (it stays exact either way).
"""
from __future__ import annotations

import numpy as np

from motionpatch import pose_math

from . import bake_keys

#: Object location keys reproduce the ground projection within this [m].
OBJECT_LOCATION_TOLERANCE = 0.005
#: Object heading keys reproduce the heading within this [rad] (0.5 degree).
OBJECT_HEADING_TOLERANCE = np.radians(0.5)

#: The object's channels: (data path, index) of x, y, heading.
CHANNELS = (("location", 0), ("location", 1), ("rotation_euler", 2))


def heading(root_rotations: np.ndarray) -> np.ndarray:
    """(..., F, 4) world rotations wxyz, Blender axes -> (..., F) heading [rad],
    the twist about Z, continuous over the frames."""
    q = np.asarray(root_rotations, dtype=np.float64)
    return np.unwrap(2.0 * np.arctan2(q[..., 3], q[..., 0]), axis=-1)


def object_rows(root_rotations: np.ndarray, root_positions: np.ndarray) -> np.ndarray:
    """(C, F, 4), (C, F, 3) -> (C, 3, F): x, y, heading per character."""
    pos = np.asarray(root_positions, dtype=np.float64)
    return np.stack((pos[..., 0], pos[..., 1], heading(root_rotations)), axis=1)


def tolerances(count: int) -> np.ndarray:
    """(count * 3,) key tolerances of `count` characters' object rows."""
    return np.tile([OBJECT_LOCATION_TOLERANCE, OBJECT_LOCATION_TOLERANCE, OBJECT_HEADING_TOLERANCE], count)


def fit(rows: np.ndarray):
    """(C, 3, F) object rows -> (slopes, keep, evaluated), each (C * 3, F):
    the keys' frames and what Blender plays between them."""
    values = rows.reshape(-1, rows.shape[-1])
    slope = bake_keys.slopes(values)
    keep = bake_keys.cubic_keys(values, slope, tolerances(rows.shape[0]))
    return slope, keep, bake_keys.hermite_evaluate(values, slope, keep)


def in_object_frame(root_rotations: np.ndarray, root_positions: np.ndarray, played: np.ndarray):
    """Joint 0's world rotation (..., F, 4) and position (..., F, 3) seen from
    the object whose evaluated x, y, heading are `played` (..., 3, F)."""
    h = played[..., 2, :]
    turn_back = np.stack((np.cos(-h / 2), np.zeros_like(h), np.zeros_like(h), np.sin(-h / 2)), axis=-1)
    rot = pose_math.qmul(turn_back, np.asarray(root_rotations, dtype=np.float64))
    d = np.asarray(root_positions, dtype=np.float64).copy()
    d[..., 0] -= played[..., 0, :]
    d[..., 1] -= played[..., 1, :]
    c, s = np.cos(h), np.sin(h)
    pos = np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]), axis=-1)
    return rot, pos
