"""NumPy forward kinematics of crowd output and library motion: the
independent oracle the crowd and props tests measure poses with."""
from __future__ import annotations

import numpy as np

from bvh_reference import quat_mul, quat_rotate


def world_positions(rotations, roots, parents, offsets):
    """(..., J, 3) world joint positions: joint 0's rotation is world, the others local."""
    rot = rotations.astype(np.float64)
    world = np.empty_like(rot)
    pos = np.empty(rot.shape[:-1] + (3,))
    world[..., 0, :], pos[..., 0, :] = rot[..., 0, :], roots
    for j in range(1, rot.shape[-2]):
        p = parents[j]
        world[..., j, :] = quat_mul(world[..., p, :], rot[..., j, :])
        pos[..., j, :] = pos[..., p, :] + quat_rotate(world[..., p, :], np.broadcast_to(offsets[j], pos[..., p, :].shape))
    return pos


def body_joints(lib):
    """The pelvis and its descendants (the joints the motion measures read)."""
    parents, pelvis = list(lib.motion.parents), lib.motion.skeleton.pelvis
    inside = [False] * len(parents)
    for j in range(len(parents)):
        inside[j] = j == pelvis or (parents[j] >= 0 and inside[parents[j]])
    return [j for j in range(len(parents)) if inside[j]]


def connection_steps(lib, patches=None, every: int = 1) -> np.ndarray:
    """Pose steps of the library motion as its connections play it
    (unsmoothed, consecutive capture frames only): per frame the largest
    change of a body joint relative to the pelvis [m]. `patches`: indices
    (default all); `every`: every n-th connection of those (a spread sample)."""
    m = lib.motion
    parents, offsets = np.asarray(m.parents), np.asarray(m.skeleton.offsets, np.float64)
    local = world_positions(np.asarray(m.rotations), np.asarray(m.root_offsets), parents, offsets)
    pel, body = m.skeleton.pelvis, body_joints(lib)
    rel = (local - local[:, pel:pel + 1])[:, body]
    out, seen = [], 0
    for k in range(lib.patch_count) if patches is None else patches:
        patch = lib.patch(k)
        samples = np.asarray(patch.samples)
        for c in np.asarray(patch.connections):
            seen += 1
            if (seen - 1) % every:
                continue
            s = samples[c["first_sample"]:c["first_sample"] + c["sample_count"]]
            f = s["frame"].astype(np.int64)
            ok = np.nonzero(f[1:] == f[:-1] + 1)[0]
            if len(ok) == 0:
                continue
            yaw = s["yaw"].astype(np.float64)
            q = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)[:, None, :]
            r = quat_rotate(q, rel[f])
            out.append(np.linalg.norm(r[ok + 1] - r[ok], axis=-1).max(-1))
    return np.concatenate(out) if out else np.zeros(0)
