"""The far level's pose correction (no bpy): what library frames lack.

A far character shows the library frame it plays (far_poses); the runtime
shows that frame plus what the crowd adds: the junction blends' decaying
offsets, the foot lock's legs, the pelvis tilt of the blend. In the pose's
own frame (pelvis at the origin, its heading out) that difference is a
displacement of four points per bone (bone_points: its head, its tail and
two points beside its head), r (4J x 3). Four points fix a bone's whole
transform, and a linear blend skinned vertex is a fixed linear mix of its
bones' points (vertex_map), so what fits the points fits the mesh. Its values are few
in kind (a blend or a lock moves the body in a few ways), so the crowd's
own differences are fitted by a small basis shared by every far character:
the leading principal directions of r over all far characters and frames
(its 12J x 12J second moment over every SAMPLE-th character-frame, a block of characters at a time).
The far level stores the basis once, as extra atlas entries (each shape
carried to the body's vertices by vertex_map), and per character and frame
only its coefficients (the projection of r onto the basis): position =
atlas[pose] + sum_i c_i atlas[shape i]. The number of shapes is the
smallest whose joint error p99 is under TARGET_P99 (at most MAX_SHAPES),
measured on the crowd itself (every SAMPLE-th character-frame), so a
library whose crowd adds little gets few shapes and one that adds more
gets more.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import far_poses

#: At most this many shapes (each costs two lookups per drawn vertex per frame and a float per table row).
MAX_SHAPES = 12
#: The joint error p99 [m] the shape count is picked for (the drawn vertices add vertex_map's approximation).
TARGET_P99 = 0.01
#: Character-frames posed at once (the block's joints are a few hundred bytes each).
BLOCK_ROWS = 40_000
#: The shapes and their count come from every SAMPLE-th character-frame (the coefficients are every one's).
SAMPLE = 4
#: Histogram of joint errors [m]: bins of 0.1 mm up to 1 m (the p99 read from it).
_BINS = np.linspace(0.0, 1.0, 10001)


@dataclass
class Correction:
    """The fitted basis and coefficients of a crowd's far characters."""
    shapes: np.ndarray        # (k, J, 3) joint displacements per shape
    coefficients: np.ndarray  # (C, F, k) float32
    p99_m: float              # joint error p99 left with the k shapes
    max_m: float              # its max
    p99_uncorrected_m: float  # without any shape


def _blocks(C: int, F: int):
    per = max(1, BLOCK_ROWS // max(1, F))
    return [(a, min(C, a + per)) for a in range(0, C, per)]


def bone_frames(heads: np.ndarray, tails: np.ndarray) -> np.ndarray:
    """(J, 3, 3) per rest bone three offsets from its head: to its tail and
    to two points beside the head, square to it and each other, as far as
    the bone is long."""
    heads, tails = np.asarray(heads, np.float64), np.asarray(tails, np.float64)
    axis = tails - heads
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    unit = axis / np.maximum(length, 1e-9)
    other = np.where(np.abs(unit[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    side = np.cross(unit, other)
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    return np.stack((axis, side * length, np.cross(unit, side) * length), axis=1)


def bone_points(rot: np.ndarray, pos: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """(..., 4J, 3) every bone's head (its joint, pos (..., J, 3)), then its
    three bone_frames offsets carried by the joint's rotation (..., J, 4)
    (far_poses.library_joints' convention), each block of J in joint order."""
    g_inv = far_poses.pose_math.qconj(far_poses.pose_math.quat_from_matrix(far_poses.pose_math.Y_UP_TO_Z_UP))
    turn = far_poses.pose_math.qmul(rot, g_inv)
    out = [pos]
    for k in range(3):
        out.append(pos + far_poses.pose_math.qrotate(turn, np.broadcast_to(frames[:, k], pos.shape)))
    return np.concatenate(out, axis=-2)


def residuals(rotations, characters, pose, lib_points, parents, heads, frames, anchor, a: int, b: int,
              step: int = 1) -> np.ndarray:
    """(rows, 4J * 3) the runtime's anchored bone points minus the shown
    pose's for every step-th character-frame of far characters a..b:
    rotations (C_all, F, J, 4) the runtime's (joint 0 world, others local),
    characters (C,) their rows in it, pose (C, F) their atlas poses,
    lib_points (K, 4J, 3) the poses' bone_points."""
    rot = np.asarray(rotations[np.asarray(characters[a:b])])
    J = rot.shape[2]
    rot = rot.reshape(-1, J, 4)[::step].astype(np.float64)
    q, got = far_poses.library_joints(rot, parents, heads, anchor)
    points = bone_points(q, got, frames)
    points -= lib_points[np.asarray(pose[a:b]).reshape(-1)[::step]]
    return points.reshape(len(rot), 4 * J * 3)


def fit(rotations, characters, pose, lib_rot, lib_pos, parents, heads, tails, anchor, target: float = TARGET_P99,
        max_shapes: int = MAX_SHAPES) -> Correction:
    """The Correction of far characters (see residuals; lib_rot, lib_pos:
    the poses' far_poses.library_joints; heads, tails (J, 3) the rig's rest
    bones): two passes over blocks of characters (the second moment, then
    the coefficients and the error each shape count leaves). The second
    pass poses the sampled rows again rather than keeping them from the
    first: kept, they would be a quarter of all far character-frames at 12J
    doubles each (about 1 GB at 1,000 characters x 60 s), for a fifth of the
    forward kinematics saved."""
    C, F = np.asarray(pose).shape
    J = 4 * lib_pos.shape[1]
    frames = bone_frames(heads, tails)
    lib_points = bone_points(lib_rot, lib_pos, frames)
    moment = np.zeros((3 * J, 3 * J))
    for a, b in _blocks(C, F):  # the directions from a sample; every row gets its coefficients below
        r = residuals(rotations, characters, pose, lib_points, parents, heads, frames, anchor, a, b, SAMPLE)
        moment += r.T @ r
    _, vectors = np.linalg.eigh(moment)
    basis = vectors[:, ::-1][:, :max(0, min(int(max_shapes), 3 * J))]  # (3J, m), leading first
    m = basis.shape[1]
    coefficients = np.zeros((C, F, m), np.float32)
    hist = np.zeros((m + 1, len(_BINS) - 1), np.int64)
    top = np.zeros(m + 1)
    for a, b in _blocks(C, F):
        r = residuals(rotations, characters, pose, lib_points, parents, heads, frames, anchor, a, b)
        c = r @ basis
        coefficients[a:b] = c.reshape(b - a, F, m)
        _count_errors(r[::SAMPLE], c[::SAMPLE], basis, hist, top)
    p99 = np.array([_percentile(h, 99.0) for h in hist])
    k = next((k for k in range(m + 1) if p99[k] <= target), m)
    shapes = basis[:, :k].T.reshape(k, J, 3)
    return Correction(shapes, np.ascontiguousarray(coefficients[..., :k]), float(p99[k]), float(top[k]),
                      float(p99[0]))


def _count_errors(r: np.ndarray, c: np.ndarray, basis: np.ndarray, hist: np.ndarray, top: np.ndarray) -> None:
    """Adds to hist[k] (and top[k]) the point errors of rows r (n, 3P) with
    the first k shapes of basis (3P, m) at coefficients c (n, m), k = 0..m."""
    left = r.copy()
    width = _BINS[1] - _BINS[0]
    for k in range(basis.shape[1] + 1):
        if k:
            left -= np.outer(c[:, k - 1], basis[:, k - 1])
        e = np.sqrt(np.einsum("npa,npa->np", *(left.reshape(len(left), -1, 3),) * 2)).ravel()
        hist[k] += np.bincount(np.minimum((e / width).astype(np.int64), hist.shape[1] - 1), minlength=hist.shape[1])
        top[k] = max(top[k], float(e.max()) if e.size else 0.0)


def _percentile(hist: np.ndarray, q: float) -> float:
    """The upper edge of the histogram bin holding percentile q."""
    total = int(hist.sum())
    if not total:
        return 0.0
    i = int(np.searchsorted(np.cumsum(hist), q / 100.0 * total))
    return float(_BINS[min(i + 1, len(_BINS) - 1)])


def corrected_joints(lib_pos: np.ndarray, pose: np.ndarray, correction: Correction | None) -> np.ndarray:
    """(C, F, J, 3) the anchored joints (bone heads) the far level shows."""
    shown = lib_pos[pose]
    if correction is None or not len(correction.shapes):
        return shown
    J = lib_pos.shape[1]
    return shown + np.einsum("cfk,kja->cfja", correction.coefficients, correction.shapes[:, :J])


def vertex_map(rest: np.ndarray, weights: np.ndarray, heads: np.ndarray, tails: np.ndarray) -> np.ndarray:
    """(V, 4J) each rest vertex as a linear mix of the bone points
    (bone_points' order): per bone (weights normalised, as skin()) the
    vertex's coordinates in the bone's rest frame (bone_frames), so any
    bone transform moves the mix exactly as it moves the vertex."""
    rest = np.asarray(rest, np.float64)
    w = np.asarray(weights, np.float64)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 0.0)
    heads = np.asarray(heads, np.float64)
    frames = bone_frames(heads, tails)
    J = len(heads)
    out = np.zeros((len(rest), 4 * J))
    for j in np.flatnonzero(w.any(axis=0)):
        abc = np.linalg.solve(frames[j].T, (rest - heads[j]).T).T  # (V, 3)
        out[:, j] += w[:, j] * (1.0 - abc.sum(axis=1))
        for k in range(3):
            out[:, (k + 1) * J + j] += w[:, j] * abc[:, k]
    return out


def vertex_shapes(correction: Correction, vmap: np.ndarray) -> np.ndarray:
    """(k, V, 3) the shapes carried to the body's vertices."""
    return np.einsum("vj,kja->kva", vmap, correction.shapes)
