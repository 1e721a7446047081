"""The library skeleton and a simple body as USD needs them, in NumPy only
(no pxr here): rest and bind transforms in Z-up metres, and one tapered box
per bone skinned rigidly to its joint (the USD twin of the add-on's
generated body, blender_addon/body_mesh.py, with the same widths and the
same body variants).

Joint frames are the skeleton's own (as LibraryMotion and CrowdResult): the
crowd's joint rotations are written unchanged and only joint 0 carries the
Y-up -> Z-up turn (its rest orientation is pose_math.Y_UP_TO_Z_UP), so a
joint's world position is root + Q0 (offset_1 + R1 (offset_2 + ...)), exactly
CrowdResult.joint_positions.
"""
from __future__ import annotations

import re

import numpy as np

from .pose_math import Y_UP_TO_Z_UP

_INVALID = re.compile(r"[^A-Za-z0-9_]")


def joint_tokens(names, parents) -> list:
    """UsdSkel joint paths ("root/pelvis/hip_l"): each name made a valid prim
    name (other characters -> '_', a leading digit prefixed), and made unique
    among its siblings."""
    elems: list = []
    used: dict = {}
    for j, name in enumerate(names):
        e = _INVALID.sub("_", str(name)) or "joint"
        if e[0].isdigit():
            e = "_" + e
        taken = used.setdefault(int(parents[j]), set())
        base, k = e, 1
        while e in taken:
            e, k = f"{base}_{k}", k + 1
        taken.add(e)
        elems.append(e)
    tokens: list = []
    for j, e in enumerate(elems):
        p = int(parents[j])
        tokens.append(e if p < 0 else f"{tokens[p]}/{e}")
    return tokens


def rest_heads(offsets, parents) -> np.ndarray:
    """(J, 3) joint positions at rest in file axes (accumulated offsets)."""
    offsets = np.asarray(offsets, np.float64)
    heads = np.zeros_like(offsets)
    for j in range(len(offsets)):
        p = int(parents[j])
        heads[j] = offsets[j] if p < 0 else heads[p] + offsets[j]
    return heads


def _rigid(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 in USD's row-vector layout (p' = p M): rotation transposed, translation in the last row."""
    m = np.eye(4)
    m[:3, :3] = rotation.T
    m[3, :3] = translation
    return m


def rest_transforms(offsets, parents) -> np.ndarray:
    """(J, 4, 4) local rest transforms: joint 0 turned Y-up -> Z-up, the others at their offsets."""
    offsets = np.asarray(offsets, np.float64)
    out = np.empty((len(offsets), 4, 4))
    for j in range(len(offsets)):
        if int(parents[j]) < 0:
            out[j] = _rigid(Y_UP_TO_Z_UP, Y_UP_TO_Z_UP @ offsets[j])
        else:
            out[j] = _rigid(np.eye(3), offsets[j])
    return out


def bind_transforms(offsets, parents) -> np.ndarray:
    """(J, 4, 4) world rest (bind) transforms, Z-up: every joint turned like joint 0."""
    heads = rest_heads(offsets, parents) @ Y_UP_TO_Z_UP.T
    return np.stack([_rigid(Y_UP_TO_Z_UP, h) for h in heads])


def _tails(heads: np.ndarray, parents, end_sites) -> np.ndarray:
    """Bone tails as the add-on's armature builds them (io_anim_bvh's rule): the
    End Site, else the only child's head, else the mean of the children's heads."""
    J = len(heads)
    children = [[c for c in range(J) if int(parents[c]) == j] for j in range(J)]
    tails = heads.copy()
    for j in range(J):
        end = None if end_sites is None else np.asarray(end_sites[j], np.float64)
        if end is not None and np.all(np.isfinite(end)) and not children[j]:
            tails[j] = heads[j] + end
        elif children[j]:
            tails[j] = heads[children[j]].mean(axis=0)
    return tails


def _box_width(j, length, typical, children, parents, pelvis, girth) -> float:
    """Half-width of joint j's box: body_mesh.build_body_mesh's rule."""
    scale = typical / 0.25  # the widths are for a ~1.7 m person with ~0.25 m bones
    w = min(max(0.22 * length, 0.03 * scale), 0.16 * scale)
    p = int(parents[j])
    if j == pelvis:
        return 0.13 * scale
    if len(children[j]) >= 2:
        return 0.15 * scale * girth
    is_head = not children[j] and p >= 0 and len(children[p]) == 1 and int(parents[p]) >= 0 and \
        len(children[int(parents[p])]) >= 3
    return max(w, 0.1 * scale) if is_head else w * girth


def _box(head, tail, w) -> np.ndarray:
    """8 corners of a box from head to tail, half-width w at the head and 0.75 w at the tail."""
    axis = (tail - head) / np.linalg.norm(tail - head)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(axis, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, axis)
    corners = [end + (x * sx + z * sz) * (w * k) for end, k in ((head, 1.0), (tail, 0.75))
               for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return np.array(corners)


_QUADS = ((0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0))


def body_mesh(offsets, parents, pelvis: int, end_sites=None, girth: float = 1.0) -> dict:
    """A box per bone (joints above the pelvis get none), rigidly skinned.
    Returns points (V, 3) Z-up metres at rest, face_counts, face_indices and
    joint_indices (V,) (one influence per vertex, weight 1)."""
    parents = [int(p) for p in parents]
    heads = rest_heads(offsets, parents)
    tails = _tails(heads, parents, end_sites)
    J = len(parents)
    children = [[c for c in range(J) if parents[c] == j] for j in range(J)]
    above = set()
    p = parents[pelvis] if 0 <= pelvis < J else -1
    while p >= 0:
        above.add(p)
        p = parents[p]
    lengths = np.linalg.norm(tails - heads, axis=1)
    bones = [j for j in range(J) if j not in above and lengths[j] >= 1e-6]
    typical = float(np.median(lengths[bones])) if bones else 1.0
    points, joint_indices, faces = [], [], []
    for j in bones:
        w = _box_width(j, lengths[j], typical, children, parents, pelvis, girth)
        faces.extend(tuple(len(points) * 8 + i for i in q) for q in _QUADS)
        points.append(_box(heads[j], tails[j], w))
        joint_indices.append(np.full(8, j))
    if not points:
        return {"points": np.zeros((0, 3)), "face_counts": np.zeros(0, int), "face_indices": np.zeros(0, int),
                "joint_indices": np.zeros(0, int)}
    return {"points": np.concatenate(points) @ Y_UP_TO_Z_UP.T, "face_counts": np.full(len(faces), 4),
            "face_indices": np.array(faces).reshape(-1), "joint_indices": np.concatenate(joint_indices)}


# --------------------------------------------------------------------------- a rig posed by bone channels

def _normalised(m: np.ndarray):
    """(..., 4, 4) column-vector matrices of a uniform scale times a rotation
    -> (rotations (..., 3, 3), translations (..., 3)), the scale taken out of
    the rotation only (positions stay where the scaled matrix puts them)."""
    r = m[..., :3, :3]
    s = np.cbrt(np.linalg.det(r))[..., None, None]
    return r / s, m[..., :3, 3]


def channel_bind(rest: np.ndarray, object_matrix: np.ndarray) -> np.ndarray:
    """(J, 4, 4) USD bind transforms (world rest, row-vector layout, rigid) of
    bones whose armature-space rest matrices are `rest` (Blender's
    Bone.matrix_local, column vectors) on an object at `object_matrix`."""
    r, t = _normalised(np.asarray(object_matrix, np.float64) @ np.asarray(rest, np.float64))
    return np.stack([_rigid(r[j], t[j]) for j in range(len(r))])


def channel_pose(rest: np.ndarray, parents, quats: np.ndarray, locs: np.ndarray, object_matrix: np.ndarray):
    """One character's bone channels (Blender's pose-bone rotation_quaternion
    (F, J, 4) wxyz and location (F, J, 3), each relative to the bone's rest
    `rest` (J, 4, 4) armature-space matrix_local) on an object at
    `object_matrix` (uniform scale times rotation plus translation) as USD
    joint-local rotations (F, J, 4) wxyz and translations (F, J, 3): the
    armature's pose (matrix = parent matrix @ parent rest^-1 @ rest @
    T(location) @ R(rotation)) in world metres with the scale taken out of
    the joint frames, so skinning by channel_bind's transforms deforms
    exactly as Blender's Armature modifier does."""
    from .pose_math import matrix_from_quat, quat_from_matrix
    rest = np.asarray(rest, np.float64)
    parents = [int(p) for p in parents]
    F, J = quats.shape[:2]
    basis = np.zeros((F, J, 4, 4))
    basis[..., :3, :3] = matrix_from_quat(np.asarray(quats, np.float64))
    basis[..., :3, 3] = np.asarray(locs, np.float64)
    basis[..., 3, 3] = 1.0
    pose = np.empty_like(basis)
    for j, p in enumerate(parents):
        pose[:, j] = rest[j] @ basis[:, j] if p < 0 else pose[:, p] @ (np.linalg.inv(rest[p]) @ rest[j]) @ basis[:, j]
    r, t = _normalised(np.asarray(object_matrix, np.float64) @ pose)
    local_r, local_t = r.copy(), t.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            rpt = np.swapaxes(r[:, p], -1, -2)
            local_r[:, j] = rpt @ r[:, j]
            local_t[:, j] = np.einsum("fab,fb->fa", rpt, t[:, j] - t[:, p])
    return quat_from_matrix(local_r), local_t


def rest_from_bind(bind: np.ndarray, parents) -> np.ndarray:
    """(J, 4, 4) local rest transforms (row-vector layout) of USD bind transforms."""
    out = np.array(bind, np.float64)
    for j, p in enumerate(parents):
        if int(p) >= 0:
            out[j] = bind[j] @ np.linalg.inv(bind[int(p)])
    return out
