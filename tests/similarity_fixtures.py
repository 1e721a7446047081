"""Real Bandai Namco takes cut to a few hundred frames, and an independent
NumPy implementation of the similarity distance of docs/similarity.md (it
shares no code with the C++ core: quaternion algebra, FK of the pelvis
chain, heading removal and velocities are written out here)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import motionpatch
from bvh_reference import take_text

TAKES = [
    "bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh",
    "bandai_namco/dataset-2/walk-turn-left/dataset-2_walk-turn-left_normal_001.bvh",
    "bandai_namco/dataset-2/walk-turn-right/dataset-2_walk-turn-right_normal_001.bvh",
]


def truncated_bvh_text(path: Path, frames: int, start: int = 0) -> str:
    """The BVH file with only motion lines start .. start+frames-1."""
    lines = take_text(path).splitlines()
    m = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    body = [line for line in lines[m + 3:] if line.strip()]
    keep = body[start:start + frames]
    head = lines[:m + 1] + [f"Frames: {len(keep)}", lines[m + 2]]
    return "\n".join(head + keep) + "\n"


def load_cut_takes(mocap_dir: Path, frames_per_take: int = 100, starts=(60, 0, 0)) -> motionpatch.Database:
    db = None
    for rel, start in zip(TAKES, starts):
        text = truncated_bvh_text(mocap_dir / rel, frames_per_take, start)
        take = motionpatch._core.parse_bvh(text, source=rel, scale=0.01)
        if db is None:
            db = take
        else:
            db.append(take)
    return db


# ---- quaternions (w, x, y, z), vectorised over leading axes ----------------

def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def qconj(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrotate(q, v):
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return qmul(qmul(q, qv), qconj(q))[..., 1:]


def rotation_vector(q):
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(s > 1e-300, q[..., 1:] * angle / s, 0.0)


def geodesic_angle(a, b):
    r = qmul(qconj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0]))


# ---- the distance ------------------------------------------------------------

def reference_weights(parents):
    parents = list(parents)
    n = len(parents)
    children = [[c for c in range(n) if parents[c] == j] for j in range(n)]
    pelvis = next((j for j in range(n) if len(children[j]) >= 3), 0)
    w = np.zeros(n)
    for j in range(n):
        depth, k = 0, j
        while k != pelvis and k >= 0:
            k = parents[k]
            depth += 1
        if k != pelvis:
            continue  # not below the pelvis
        if j != pelvis and not children[j]:
            continue  # end effector
        w[j] = 1.0 / (1.0 + depth)
    return w / w.sum(), pelvis


def reference_features(db, velocity_weight=0.1, root_velocity_weight=0.1):
    """Per-frame rotations, angular velocities and root velocity, as the
    docs describe them, plus the weights."""
    parents = list(db.parents)
    w, pelvis = reference_weights(parents)
    R = np.array(db.local_rotations, dtype=float)
    T = np.array(db.local_translations, dtype=float)
    F = R.shape[0]
    chain = []
    j = pelvis
    while j >= 0:
        chain.append(j)
        j = parents[j]
    chain.reverse()
    to_z_up = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])
    q = np.broadcast_to(to_z_up, (F, 4)).copy()
    p = np.zeros((F, 3))
    for j in chain:
        p = p + qrotate(q, T[:, j])
        q = qmul(q, R[:, j])
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    twist = np.stack([q[:, 0], 0 * q[:, 0], 0 * q[:, 0], q[:, 3]], axis=-1)
    twist /= np.linalg.norm(twist, axis=-1, keepdims=True)
    level = qmul(qconj(twist), q)

    joints = [j for j in range(len(parents)) if w[j] > 0]
    rot = R[:, joints].copy()
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    full = rot.copy()  # orientation that is differentiated
    k_pelvis = joints.index(pelvis)
    rot[:, k_pelvis] = level
    full[:, k_pelvis] = q

    prev = np.arange(F) - 1
    nxt = np.arange(F) + 1
    for _, first, count in db.takes:
        prev[first] = first
        nxt[first + count - 1] = first + count - 1
    dt = (nxt - prev) / db.fps
    with np.errstate(invalid="ignore", divide="ignore"):
        omega = rotation_vector(qmul(qconj(full[prev]), full[nxt])) / dt[:, None, None]
        vel = qrotate(qconj(twist), (p[nxt] - p[prev])) / dt[:, None]
    omega[dt == 0] = 0
    vel[dt == 0] = 0
    return dict(rot=rot, omega=omega, vel=vel, w=w[joints], nu=velocity_weight, mu=root_velocity_weight,
                weights=w)


def reference_distance_matrix(feat):
    rot, omega, vel, w = feat["rot"], feat["omega"], feat["vel"], feat["w"]
    F = rot.shape[0]
    d2 = np.zeros((F, F))
    for k in range(rot.shape[1]):
        theta = geodesic_angle(rot[:, None, k], rot[None, :, k])
        dw = omega[:, None, k] - omega[None, :, k]
        d2 += w[k] * (theta ** 2 + feat["nu"] ** 2 * np.sum(dw ** 2, axis=-1))
    dv = vel[:, None] - vel[None, :]
    d2 += feat["mu"] ** 2 * np.sum(dv ** 2, axis=-1)
    return np.sqrt(d2)


# ---- larger and adversarial data sets for the pruned search ----------------

def mirror_in_place(db: motionpatch.Database) -> motionpatch.Database:
    """The motion reflected across the file's x = 0 plane: x of every local
    translation negated, rotations conjugated by the reflection
    ((w, x, y, z) -> (w, x, -y, -z)) and the *_L / *_R (Left / Right) joints'
    channels swapped. Joint angles, angular speeds and root speeds keep their
    sizes, so the copy's frames are as similar among themselves as the
    originals are; where the skeleton's local axes are not mirror images
    (Bandai's bones run along local x) it is not an anatomical mirror and its
    frames are far from the originals. Benchmarks use it to grow a data set
    beyond the captured takes with the same density of similar frames."""
    rot, pos = db.local_rotations, db.local_translations
    rot[..., 2:] *= -1.0
    pos[..., 0] *= -1.0
    names = db.joint_names
    for j, name in enumerate(names):
        for left, right in (("_L", "_R"), ("Left", "Right")):
            if left in name and name.replace(left, right) in names:
                k = names.index(name.replace(left, right))
                rot[:, [j, k]] = rot[:, [k, j]]
                pos[:, [j, k]] = pos[:, [k, j]]
    return db


def synthetic_bvh(frames: int, seed: int, *, turn_scale: float = 180.0, offset_scale: float = 1.0,
                  frame_time: float = 1 / 30, repeat_every: int = 0) -> str:
    """A seven-joint biped (hips, spine chain, two legs) whose channels walk
    randomly: each frame turns every rotation channel by up to +-turn_scale
    degrees and moves the root by up to +-offset_scale metres; with repeat_every > 0 every such frame repeats the
    one before (exact duplicates, distance 0)."""
    rng = np.random.default_rng(seed)
    joints = [("Hips", None, (0, 1, 0)), ("Spine", "Hips", (0, 0.2, 0)), ("Chest", "Spine", (0, 0.2, 0)),
              ("Leg_L", "Hips", (0.1, -0.1, 0)), ("Knee_L", "Leg_L", (0, -0.4, 0)),
              ("Leg_R", "Hips", (-0.1, -0.1, 0)), ("Knee_R", "Leg_R", (0, -0.4, 0))]
    children = {name: [c for c, p, _ in joints if p == name] for name, _, _ in joints}
    lines = ["HIERARCHY"]

    def emit(name, depth):
        off = next(o for n, _, o in joints if n == name)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]} {off[1]} {off[2]}")
        chans = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if depth == 0 else \
            "3 Zrotation Xrotation Yrotation"
        lines.append(f"{pad}  CHANNELS {chans}")
        for c in children[name]:
            emit(c, depth + 1)
        if not children[name]:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0 -0.1 0", pad + "  }"])
        lines.append(pad + "}")

    emit("Hips", 0)
    # Random walks: neighbouring frames are close, far ones are not.
    values = np.cumsum(np.concatenate([rng.uniform(-offset_scale, offset_scale, (frames, 3)),
                                       rng.uniform(-turn_scale, turn_scale, (frames, 3 * len(joints)))], axis=1),
                       axis=0)
    if repeat_every:
        for f in range(repeat_every, frames, repeat_every):
            values[f] = values[f - 1]
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time!r}"]
    lines += [" ".join(repr(float(v)) for v in row) for row in values]
    return "\n".join(lines) + "\n"
