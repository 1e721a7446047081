"""The far level's pose correction (no bpy): what library frames lack.

A far character shows the library frame it plays (far_poses); the runtime
shows that frame plus what the crowd adds: the junction blends' decaying
offsets, the foot lock's legs, the pelvis tilt of the blend. In the pose's
own frame (pelvis at the origin, its heading out) that difference is a
joint displacement per character and frame, r (J x 3). Its values are few
in kind (a blend or a lock moves the body in a few ways), so the crowd's
own differences are fitted by a small basis shared by every far character:
the leading principal directions of r over all far characters and frames
(its 3J x 3J second moment, accumulated a block of characters at a time).
The far level stores the basis once, as extra atlas entries (each shape
carried to the body's vertices by vertex_map), and per character and frame
only its coefficients (the projection of r onto the basis): position =
atlas[pose] + sum_i c_i atlas[shape i]. The number of shapes is the
smallest whose joint error p99 is under TARGET_P99 (at most MAX_SHAPES),
measured on the crowd itself, so a library whose crowd adds little gets
few shapes and one that adds more gets more.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import far_poses

#: At most this many shapes (each costs two lookups per drawn vertex per frame and a float per table row).
MAX_SHAPES = 12
#: The joint error p99 [m] the shape count is picked for (the drawn vertices add vertex_map's approximation).
TARGET_P99 = 0.015
#: Character-frames posed at once (the block's joints are a few hundred bytes each).
BLOCK_ROWS = 100_000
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


def residuals(rotations, characters, pose, lib_pos, parents, heads, anchor, a: int, b: int) -> np.ndarray:
    """(b - a, F, J * 3) the runtime's anchored joints minus the shown pose's
    for far characters a..b: rotations (C_all, F, J, 4) the runtime's
    (joint 0 world, others local), characters (C,) their rows in it,
    pose (C, F) their atlas poses, lib_pos (K, J, 3) the poses' joints."""
    rot = np.asarray(rotations[np.asarray(characters[a:b])], dtype=np.float64)
    n, F, J = rot.shape[:3]
    _, got = far_poses.library_joints(rot.reshape(n * F, J, 4), parents, heads, anchor)
    return (got - lib_pos[np.asarray(pose[a:b]).reshape(-1)]).reshape(n, F, J * 3)


def fit(rotations, characters, pose, lib_pos, parents, heads, anchor, target: float = TARGET_P99,
        max_shapes: int = MAX_SHAPES) -> Correction:
    """The Correction of far characters (see residuals for the arguments):
    two passes over blocks of characters (the second moment, then the
    coefficients and the error each shape count leaves)."""
    C, F = np.asarray(pose).shape
    J = lib_pos.shape[1]
    moment = np.zeros((3 * J, 3 * J))
    for a, b in _blocks(C, F):
        r = residuals(rotations, characters, pose, lib_pos, parents, heads, anchor, a, b).reshape(-1, 3 * J)
        moment += r.T @ r
    _, vectors = np.linalg.eigh(moment)
    basis = vectors[:, ::-1][:, :max(0, min(int(max_shapes), 3 * J))]  # (3J, m), leading first
    m = basis.shape[1]
    coefficients = np.zeros((C, F, m), np.float32)
    hist = np.zeros((m + 1, len(_BINS) - 1), np.int64)
    top = np.zeros(m + 1)
    for a, b in _blocks(C, F):
        r = residuals(rotations, characters, pose, lib_pos, parents, heads, anchor, a, b).reshape(-1, 3 * J)
        c = r @ basis
        coefficients[a:b] = c.reshape(b - a, F, m)
        left = r.copy()
        for k in range(m + 1):
            if k:
                left -= np.outer(c[:, k - 1], basis[:, k - 1])
            e = np.linalg.norm(left.reshape(-1, J, 3), axis=-1).ravel()
            hist[k] += np.histogram(np.minimum(e, _BINS[-1]), _BINS)[0]
            top[k] = max(top[k], float(e.max()) if e.size else 0.0)
    p99 = np.array([_percentile(h, 99.0) for h in hist])
    k = next((k for k in range(m + 1) if p99[k] <= target), m)
    shapes = basis[:, :k].T.reshape(k, J, 3)
    return Correction(shapes, np.ascontiguousarray(coefficients[..., :k]), float(p99[k]), float(top[k]),
                      float(p99[0]))


def _percentile(hist: np.ndarray, q: float) -> float:
    """The upper edge of the histogram bin holding percentile q."""
    total = int(hist.sum())
    if not total:
        return 0.0
    i = int(np.searchsorted(np.cumsum(hist), q / 100.0 * total))
    return float(_BINS[min(i + 1, len(_BINS) - 1)])


def corrected_joints(lib_pos: np.ndarray, pose: np.ndarray, correction: Correction | None) -> np.ndarray:
    """(C, F, J, 3) the anchored joints the far level shows."""
    shown = lib_pos[pose]
    if correction is None or not len(correction.shapes):
        return shown
    return shown + np.einsum("cfk,kja->cfja", correction.coefficients, correction.shapes)


def vertex_map(rest: np.ndarray, weights: np.ndarray, heads: np.ndarray, parents) -> np.ndarray:
    """(V, J) how each rest vertex moves with joint displacements: by its
    bones' weights (normalised, as skin()), each bone moving as the point
    of its segment nearest the vertex between its head and its children's
    heads' mean (the bone's rigid turn is left out: the shapes are small)."""
    rest = np.asarray(rest, np.float64)
    w = np.asarray(weights, np.float64)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 0.0)
    heads = np.asarray(heads, np.float64)
    J = len(heads)
    children = [[c for c in range(J) if int(parents[c]) == j] for j in range(J)]
    out = np.zeros((len(rest), J))
    for j in range(J):
        if not w[:, j].any():
            continue
        if not children[j]:
            out[:, j] += w[:, j]
            continue
        tail = heads[children[j]].mean(axis=0)
        axis = tail - heads[j]
        s = np.clip((rest - heads[j]) @ axis / max(float(axis @ axis), 1e-12), 0.0, 1.0)
        out[:, j] += w[:, j] * (1.0 - s)
        for c in children[j]:
            out[:, c] += w[:, j] * s / len(children[j])
    return out


def vertex_shapes(correction: Correction, vmap: np.ndarray) -> np.ndarray:
    """(k, V, 3) the shapes carried to the body's vertices."""
    return np.einsum("vj,kja->kva", vmap, correction.shapes)
