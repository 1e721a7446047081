"""Independent NumPy reference implementations for the foundation tests: a
plain-Python BVH parser, Euler -> matrix, forward kinematics and slerp. They
share no code with the C++ core (no quaternions at all in the FK), so a test
comparing the two can fail."""
from __future__ import annotations

import gzip
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class RefJoint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    end_site: np.ndarray | None = None


@dataclass
class RefBvh:
    joints: list[RefJoint]
    frame_time: float
    values: np.ndarray  # frames x channels

    @property
    def parents(self) -> list[int]:
        return [j.parent for j in self.joints]


def parse_bvh_text(text: str) -> RefBvh:
    """A simple, trusting parser (for well-formed files only)."""
    lines = text.splitlines()
    joints: list[RefJoint] = []
    stack: list[int] = []
    i = 0
    in_end = False
    while i < len(lines):
        words = lines[i].split()
        i += 1
        if not words:
            continue
        key = words[0].upper()
        if key in ("ROOT", "JOINT"):
            name = lines[i - 1].strip()[len(words[0]):].strip()
            joints.append(RefJoint(name, stack[-1] if stack else -1, np.zeros(3)))
        elif key == "END":
            in_end = True
        elif key == "{":
            if not in_end:
                stack.append(len(joints) - 1)
        elif key == "}":
            if in_end:
                in_end = False
            else:
                stack.pop()
        elif key == "OFFSET":
            v = np.array([float(x) for x in words[1:4]])
            if in_end:
                joints[stack[-1]].end_site = v
            else:
                joints[-1].offset = v
        elif key == "CHANNELS":
            joints[-1].channels = words[2:2 + int(words[1])]
        elif key == "MOTION":
            break
    rest = [ln for ln in lines[i:] if ln.strip()]
    frames = int(rest[0].split()[1])
    frame_time = float(rest[1].split()[2])
    rows = [ln.split() for ln in rest[2:]]
    values = np.array(rows, dtype=np.float64)
    assert values.shape[0] == frames
    return RefBvh(joints, frame_time, values)


def take_text(path: str | Path) -> str:
    """A take's BVH text: the file, or decompressed (stdlib gzip) for `.bvh.gz`,
    with line ends read as Path.read_text reads them ("\r\n" and "\r" become
    "\n"), so helpers that edit lines see the same text for either form."""
    path = Path(path)
    data = gzip.decompress(path.read_bytes()) if path.name.lower().endswith(".gz") else path.read_bytes()
    return data.decode().replace("\r\n", "\n").replace("\r", "\n")


def plain_name(path: str | Path) -> str:
    """A take's file name as plain BVH (`x.bvh` for `x.bvh.gz`)."""
    name = Path(path).name
    return name[:-3] if name.lower().endswith(".bvh.gz") else name


def plain_copy(path: str | Path, folder: str | Path) -> Path:
    """The take as a plain BVH file, for readers of plain files only
    (Blender's importer): `path` itself, or for `.bvh.gz` its text written
    to `folder` under its plain name."""
    path = Path(path)
    if plain_name(path) == path.name:
        return path
    out = Path(folder) / plain_name(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(take_text(path))
    return out


def read_bvh(path: str | Path) -> RefBvh:
    return parse_bvh_text(take_text(path))


def axis_matrix(axis: str, degrees: np.ndarray) -> np.ndarray:
    """frames x 3 x 3 rotation matrices about X, Y or Z."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    u, v = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    w = "XYZ".index(axis)
    m[..., w, w] = 1.0
    m[..., u, u] = c
    m[..., u, v] = -s
    m[..., v, u] = s
    m[..., v, v] = c
    return m


def local_transforms(bvh: RefBvh, mode: str = "replace"):
    """Per joint: frames x 3 x 3 local rotations (channels applied left to
    right) and frames x 3 local translations under the position rule."""
    frames = bvh.values.shape[0]
    rots, trans = [], []
    col = 0
    for j in bvh.joints:
        r = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
        t = np.broadcast_to(j.offset, (frames, 3)).copy()
        for ch in j.channels:
            v = bvh.values[:, col]
            col += 1
            axis = ch[0].upper()
            if ch.lower().endswith("position"):
                k = "XYZ".index(axis)
                t[:, k] = v if mode == "replace" else j.offset[k] + v
            else:
                r = r @ axis_matrix(axis, v)
        rots.append(r)
        trans.append(t)
    return rots, trans


Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # (x, y, z) -> (x, -z, y)


def forward_kinematics(bvh: RefBvh, mode: str = "replace", z_up: bool = True) -> np.ndarray:
    """frames x joints x 3 world joint positions, matrices only."""
    rots, trans = local_transforms(bvh, mode)
    frames = bvh.values.shape[0]
    base = Y_UP_TO_Z_UP if z_up else np.eye(3)
    world_r, world_p = [], []
    for j, joint in enumerate(bvh.joints):
        if joint.parent < 0:
            R = np.broadcast_to(base, (frames, 3, 3)) @ rots[j]
            p = trans[j] @ base.T
        else:
            Rp = world_r[joint.parent]
            p = world_p[joint.parent] + np.einsum("fij,fj->fi", Rp, trans[j])
            R = Rp @ rots[j]
        world_r.append(R)
        world_p.append(p)
    return np.stack(world_p, axis=1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) w, x, y, z unit quaternions -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) w, x, y, z quaternions."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) vectors rotated by (..., 4) w, x, y, z unit quaternions."""
    u, w = q[..., 1:], q[..., :1]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Shortest-arc slerp of (..., 4) quaternions, textbook sin formula."""
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1, 1))
    s = np.sin(theta)
    small = s < 1e-9
    a = np.where(small, 1 - t, np.sin((1 - t) * theta) / np.where(small, 1, s))
    b = np.where(small, t, np.sin(t * theta) / np.where(small, 1, s))
    q = a * q0 + b * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_angle(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Angle between rotations given as (..., 4) unit quaternions [rad]."""
    d = np.clip(np.abs(np.sum(q0 * q1, axis=-1)), 0, 1)
    return 2 * np.arccos(d)


def rest_height(db) -> float:
    """Vertical (file Y) extent of the rest pose including End Sites."""
    offsets = np.asarray(db.skeleton.offsets)
    ends = np.asarray(db.skeleton.end_sites)
    parents = list(db.parents)
    pos = np.zeros_like(offsets)
    ys = []
    for j, p in enumerate(parents):
        pos[j] = offsets[j] + (pos[p] if p >= 0 else 0)
        ys.append(pos[j, 1])
        if not np.isnan(ends[j, 0]):
            ys.append(pos[j, 1] + ends[j, 1])
    return float(max(ys) - min(ys))
