"""The far level's poses and table (no bpy): what far_instances.py stores.

A far character is drawn as one instance per frame of a pre-posed mesh: the
library frame it plays (Crowd played frames), posed with the anchor joint
at the origin and its heading taken out, placed at the runtime's anchor
position and turned by the runtime's anchor heading (root_motion.heading).
The anchor is the pelvis, the end of the root chain the shared bake keys
from the runtime (bake_shared.root_chain): joint 0 can be a floor root
whose heading follows the path, not the body, and anchoring there turns
the whole body by their difference (measured: p99 55 cm against 6 cm on
the walk tile). So the instance's pelvis position and heading are the
runtime's exactly; what it lacks is what is not in library frames
(junction blends, foot locks): `pose_error` measures it against the
runtime's own joints, and far_correction.py fits it.

Posing is forward kinematics in Blender axes on the rig's rest heads (the
library's local rotations, as the shared bake plays them on that rig), and
linear blend skinning with the mesh's vertex-group weights (normalised per
vertex, as Blender's Armature modifier does).
"""
from __future__ import annotations

import numpy as np

from motionpatch import pose_math

from . import root_motion

#: The far level refuses more poses than this (they bound its atlas and the bake's memory).
MAX_POSES = 20000
#: Doubles of per-bone positions skin() holds at once (32 MB).
SKIN_BLOCK = 4_000_000


def z_turn(h: np.ndarray) -> np.ndarray:
    """(...,) angles -> (..., 4) wxyz rotations about Blender Z."""
    h = np.asarray(h, dtype=np.float64)
    return np.stack((np.cos(h / 2), np.zeros_like(h), np.zeros_like(h), np.sin(h / 2)), axis=-1)


def chain(parents, joint: int) -> list:
    """The joints from joint 0's child down to `joint`, in order."""
    out = []
    j = int(joint)
    while j > 0:
        out.insert(0, j)
        j = int(parents[j])
    return out


def anchor_path(rotations, root_positions: np.ndarray, parents, heads: np.ndarray, anchor: int):
    """World rotation (..., 4) and position (..., 3) of joint `anchor` from
    rotations (..., J, 4) (joint 0 world, others local: the runtime's and the
    library's convention; only joint 0 and the chain to `anchor` are read,
    one at a time) and joint 0 positions (..., 3), on the rig's rest heads
    (J, 3) in Blender axes."""
    g_inv = pose_math.qconj(pose_math.quat_from_matrix(pose_math.Y_UP_TO_Z_UP))
    q = np.asarray(rotations[..., 0, :], dtype=np.float64)
    pos = np.asarray(root_positions, dtype=np.float64)
    for j in chain(parents, anchor):
        # q maps file-rest vectors to Blender world: the Blender-axes offset goes back to file axes first.
        offset = np.broadcast_to(heads[j] - heads[parents[j]], pos.shape)
        pos = pos + pose_math.qrotate(pose_math.qmul(q, g_inv), offset)
        q = pose_math.qmul(q, np.asarray(rotations[..., j, :], dtype=np.float64))
    return q, pos


def library_joints(local_rotations: np.ndarray, parents, heads: np.ndarray, anchor: int):
    """Library frames as far poses. local_rotations (K, J, 4) wxyz
    (Library.motion.rotations: file axes, joint 0 in the pelvis ground frame,
    Blender axes, as the runtime's joint 0), heads (J, 3) the rig's rest
    heads in armature space (Blender axes). Returns (world rotations
    (K, J, 4) in the runtime's convention (Blender world of the file-rest
    frame), joint positions (K, J, 3)), with joint `anchor` at the origin
    and its heading 0."""
    local = np.asarray(local_rotations, dtype=np.float64)
    heads = np.asarray(heads, dtype=np.float64)
    K, J = local.shape[:2]
    g_inv = pose_math.qconj(pose_math.quat_from_matrix(pose_math.Y_UP_TO_Z_UP))
    rot = np.empty((K, J, 4))
    pos = np.zeros((K, J, 3))
    rot[:, 0] = local[:, 0]
    for j in range(1, J):
        p = int(parents[j])
        if not 0 <= p < j:
            raise ValueError(f"joint {j}'s parent {p} does not come before it: the far level needs parents first")
        rot[:, j] = pose_math.qmul(rot[:, p], local[:, j])
        pos[:, j] = pos[:, p] + pose_math.qrotate(pose_math.qmul(rot[:, p], g_inv), heads[j] - heads[p])
    back = z_turn(-root_motion.heading(rot[:, anchor][None])[0])  # one angle per frame: no unwrap needed
    rot = pose_math.qmul(back[:, None], rot)
    pos = pose_math.qrotate(np.broadcast_to(back[:, None], (K, J, 4)), pos - pos[:, anchor:anchor + 1])
    return rot, pos


def deform_matrices(rot: np.ndarray, pos: np.ndarray, heads: np.ndarray) -> np.ndarray:
    """(K, J, 3, 4) per bone the matrix taking rest armature space to the pose."""
    g_inv = pose_math.qconj(pose_math.quat_from_matrix(pose_math.Y_UP_TO_Z_UP))
    lin = pose_math.matrix_from_quat(pose_math.qmul(rot, g_inv))  # (K, J, 3, 3)
    out = np.empty(rot.shape[:2] + (3, 4))
    out[..., :3] = lin
    out[..., 3] = pos - np.einsum("kjab,jb->kja", lin, np.asarray(heads, dtype=np.float64))
    return out


def skin(vertices: np.ndarray, weights: np.ndarray, matrices: np.ndarray) -> np.ndarray:
    """(V, 3) rest vertices, (V, J) weights, (K, J, 3, 4) -> (K, V, 3) posed
    (vertices without weight stay where they are)."""
    v = np.asarray(vertices, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 0.0)
    out = np.empty((len(matrices), len(v), 3))
    # Poses a block at a time: the per-bone positions (block, J, V, 3) stay near SKIN_BLOCK doubles.
    block = max(1, SKIN_BLOCK // max(1, matrices.shape[1] * len(v) * 3))
    for a in range(0, len(matrices), block):
        m = matrices[a:a + block]
        per_bone = np.einsum("kjab,vb->kjva", m[..., :3], v) + m[:, :, None, :, 3]
        out[a:a + block] = np.einsum("vj,kjva->kva", w, per_bone)
    return out + (1.0 - w.sum(axis=1))[None, :, None] * v[None]


def kept_frames(used: np.ndarray, step: int) -> np.ndarray:
    """Of the sorted library frames `used`, those that get a pose:
    every `step`-th of each run of consecutive frames, from its first (so a
    frame's pose is never another take's)."""
    used = np.asarray(used, dtype=np.int64)
    if step <= 1 or not len(used):
        return used
    starts = np.concatenate(([True], np.diff(used) != 1))
    first = np.flatnonzero(starts)[np.cumsum(starts) - 1]
    return used[(np.arange(len(used)) - first) % int(step) == 0]


def pose_table(played: np.ndarray, anchor_rotations: np.ndarray, anchor_positions: np.ndarray, step: int = 1):
    """Per far character and frame (C, F) its pose index, (C, F, 3) position
    and (C, F) heading, and the library frames (K,) the pose indices point
    to (sorted). anchor_rotations (C, F, 4), anchor_positions (C, F, 3): the
    runtime's anchor joint (anchor_path). step > 1 quantises the poses
    (kept_frames): a frame shows the last kept frame at or before it, up to
    step - 1 frames early (fewer poses, more error)."""
    played = np.asarray(played, dtype=np.int64)
    kept = kept_frames(np.unique(played), step)
    if len(kept) > MAX_POSES:
        raise ValueError(f"the far characters play {len(kept)} library frames, more than the far level's "
                         f"{MAX_POSES} poses: raise the far pose step, shorten the shot or use the "
                         f"decimated far level")
    index = np.searchsorted(kept, played, side='right') - 1
    heading = root_motion.heading(np.asarray(anchor_rotations, dtype=np.float64))
    return index.astype(np.int32), np.asarray(anchor_positions, np.float64), heading, kept


def instanced_joints(lib_pos: np.ndarray, pose: np.ndarray, position: np.ndarray, heading: np.ndarray):
    """(C, F, J, 3) the joints the far level shows: pose `pose` (C, F) of
    lib_pos (K, J, 3) turned by `heading` and moved to `position`."""
    q = z_turn(heading)[:, :, None]  # (C, F, 1, 4)
    p = lib_pos[pose]  # (C, F, J, 3)
    return pose_math.qrotate(np.broadcast_to(q, p.shape[:3] + (4,)), p) + position[:, :, None]


def pose_error(runtime_joints: np.ndarray, shown_joints: np.ndarray) -> dict:
    """p99 and max joint distance [cm] between the runtime and the far level."""
    d = np.linalg.norm(np.asarray(runtime_joints) - np.asarray(shown_joints), axis=-1).ravel() * 100.0
    return {"p99_cm": float(np.percentile(d, 99)) if d.size else 0.0, "max_cm": float(d.max()) if d.size else 0.0}


def subpixel_distance(error_m: float, sensor_fit_fov: float, pixels: int) -> float:
    """Camera distance [m] beyond which `error_m` spans less than one pixel
    (a pinhole camera whose field of view `sensor_fit_fov` [rad] spans
    `pixels`): error * pixels / (2 tan(fov / 2))."""
    return float(error_m) * pixels / (2.0 * np.tan(sensor_fit_fov / 2.0))
