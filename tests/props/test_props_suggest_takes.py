"""Every prop take of the mocap (the embedded sample, the full set when
present) boxed by its own suggestion, and unseen-like variants of each
(mirrored, turned and moved, resampled to 120 fps, stored in metres): the
take's joints, by NumPy forward kinematics of the BVH file itself
(bvh_reference: no code shared with the C++ clearance), stay out of
the suggested solids within 2 cm, the solids lie where the still feet were,
and the suggestion moves with the take."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import props
from addon_props_fixtures import mocap_file
from bvh_reference import forward_kinematics, read_bvh, take_text

# (take, kind): the CMU playground and SFU obstacle takes of docs/props.md.
TAKES = [("cmu_iclone_dragonforged/001_14.bvh", "box"), ("cmu_iclone_dragonforged/001_08.bvh", "box"),
         ("cmu_iclone_dragonforged/001_08.bvh", "seat"), ("sfu_motionviewer/HopOverObstacle001.bvh", "obstacle"),
         ("sfu_motionviewer/JumpOverObstacle001.bvh", "obstacle")]
VARIANTS = ["captured", "mirrored", "turned", "120fps", "metres"]
TURN = (math.radians(50.0), 3.0, -2.0)  # yaw about the vertical, shift in the ground plane [m]


def mirrored_text(text: str) -> str:
    """The take reflected across its file's YZ plane: OFFSET x and the
    Xposition, Yrotation and Zrotation channels negated (M R M for M =
    diag(-1, 1, 1) keeps X rotations and turns Y and Z ones back)."""
    head, motion = text.split("MOTION", 1)
    flip = []
    for m in re.finditer(r"CHANNELS\s+\d+((?:\s+[XYZ](?:position|rotation))+)", head):
        flip += [c in ("Xposition", "Yrotation", "Zrotation") for c in m.group(1).split()]
    head = re.sub(r"OFFSET\s+(\S+)", lambda m: f"OFFSET {-float(m.group(1)):.6f}", head)
    lines = motion.strip().splitlines()
    out = lines[:2]
    sign = np.where(flip, -1.0, 1.0)
    for line in lines[2:]:
        v = np.array(line.split(), float) * sign
        out.append(" ".join(f"{x:.6f}" for x in v))
    return head + "MOTION\n" + "\n".join(out) + "\n"


def turned(db, yaw: float, dx: float, dz: float):
    """The take turned about the file's vertical (+Y) and moved: joint 0's
    rotation and translation (file axes)."""
    db = db.copy()
    q, t = db.local_rotations, db.local_translations
    h = np.array([math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0])
    w0, v0 = h[0], h[1:]
    w1, v1 = q[:, 0, 0].copy(), q[:, 0, 1:].copy()
    q[:, 0, 0] = w0 * w1 - v1 @ v0
    q[:, 0, 1:] = w0 * v1 + w1[:, None] * v0 + np.cross(v0, v1)
    c, s = math.cos(yaw), math.sin(yaw)
    x, z = t[:, 0, 0].copy(), t[:, 0, 2].copy()
    t[:, 0, 0], t[:, 0, 2] = c * x + s * z + dx, -s * x + c * z + dz
    return db


def turn_point(x, y, yaw=TURN[0], dx=TURN[1], dz=TURN[2]):
    """A Blender-axes ground point of the take -> the turned take's (BVH (x, y, z) -> (x, -z, y))."""
    c, s = math.cos(yaw), math.sin(yaw)
    fx, fz = x, -y
    return c * fx + s * fz + dx, -(-s * fx + c * fz + dz)


class Case:
    def __init__(self, path, kind, variant, tmp):
        source, units = mp.read_takes(str(path))[0]
        mode, scale = units["position_mode"], units["scale"]
        if variant == "captured":
            file = str(path)
        elif variant == "mirrored":
            file = str(tmp / "mirrored.bvh")
            Path(file).write_text(mirrored_text(take_text(path)))
        else:
            file = str(tmp / f"{variant}.bvh")
            db = turned(source, *TURN) if variant == "turned" else source.resample(120.0) if variant == "120fps" \
                else source
            scale = 1.0 if variant == "metres" else scale
            db.write_bvh(file, scale=scale)
        self.file, self.kind, self.source = file, kind, str(path)
        self.proposal = props.suggest_box(props.load_prop_takes(file), 0, kind)
        ref = read_bvh(file)
        self.fps = 1.0 / ref.frame_time
        self.world = forward_kinematics(ref, mode) * scale
        self.names = [j.name for j in ref.joints]


@pytest.fixture(scope="module", params=[(t, k, v) for t, k in TAKES for v in VARIANTS],
                ids=lambda p: f"{p[0].split('/')[-1][:-4]}-{p[1]}-{p[2]}")
def case(request, tmp_path_factory):
    take, kind, variant = request.param
    return Case(mocap_file(take), kind, variant, tmp_path_factory.mktemp("variant"))


def to_box_frame(box, pts):
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    dx, dy = pts[..., 0] - box.cx, pts[..., 1] - box.cy
    return np.stack([c * dx + s * dy + 0.5 * box.sx, -s * dx + c * dy + 0.5 * box.sy,
                     pts[..., 2] - (box.cz - 0.5 * box.sz)], axis=-1)


def depth(solid, q):
    x0, y0, _, x1, y1, z1 = solid
    return np.minimum.reduce([q[..., 0] - x0, x1 - q[..., 0], q[..., 1] - y0, y1 - q[..., 1], z1 - q[..., 2]])


def still_raised_feet(case, raised=0.2):
    """Per frame and foot: the lowest foot joint (box frame) where it is
    still and more than `raised` above the floor."""
    q = to_box_frame(case.proposal.box, case.world)
    out = []
    for side in ("L", "R"):
        feet = [i for i, n in enumerate(case.names) if re.search(rf"(^|_|\b){side}(eft)?_?.*(Foot|Toe)", n) or
                re.match(rf"{'Left' if side == 'L' else 'Right'}(Foot|Toe)", n)]
        low = q[np.arange(len(q))[:, None], np.array(feet)[None, :]]
        low = low[np.arange(len(q)), np.argmin(low[..., 2], axis=1)]
        speed = np.linalg.norm(np.gradient(low, axis=0), axis=-1) * case.fps
        out.append(low[(speed < 0.2) & (low[:, 2] > raised)])
    return np.concatenate(out)


def test_joints_stay_out_of_the_suggested_solids(case):
    p = case.proposal
    assert p.kind == case.kind and p.solids, p.describe()
    q = to_box_frame(p.box, case.world)
    worst = max(float(depth(s, q).max()) for s in p.solids)
    assert worst <= 0.02, f"a joint goes {100 * worst:.1f} cm into the solids\n{p.describe()}"


def test_solids_lie_where_the_feet_were(case):
    """Box kinds: every solid is within reach of still raised feet (no solid
    away from the evidence); where the feet stood on tops (001_08's steps)
    over half of them stand on one within 3 cm (the rest stood where the
    legs passed lower at other times: the suggestion lowers those levels)."""
    p = case.proposal
    if p.kind != "box":
        pytest.skip("seats and obstacles are placed from the pelvis and the crossings")
    feet = still_raised_feet(case)
    assert len(feet) > 10
    for s in p.solids:
        cx, cy = 0.5 * (s[0] + s[3]), 0.5 * (s[1] + s[4])
        assert np.hypot(feet[:, 0] - cx, feet[:, 1] - cy).min() < 0.5 + 0.5 * max(s[3] - s[0], s[4] - s[1]), \
            p.describe()
    on_top = [any(s[0] - 0.03 <= x <= s[3] + 0.03 and s[1] - 0.03 <= y <= s[4] + 0.03 and abs(z - s[5]) < 0.03
                  for s in p.solids) for x, y, z in feet]
    if "001_14" in case.source:
        # The body landed right under where the feet pressed (bars, not a box): said, not hidden.
        assert "WARNING" in p.notes and np.mean(on_top) < 0.5, p.describe()
    else:
        assert np.mean(on_top) > 0.5, f"{np.mean(on_top):.0%} of still raised feet on a top\n{p.describe()}"


def world_footprint(p):
    """(min x, min y, max x, max y) of the solids' corners in the world, and the highest top."""
    b = p.box
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    pts = []
    for x0, y0, _, x1, y1, _ in p.solids:
        for u, v in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
            u, v = u - 0.5 * b.sx, v - 0.5 * b.sy
            pts.append((b.cx + c * u - s * v, b.cy + s * u + c * v))
    pts = np.array(pts)
    return pts, max(s[5] for s in p.solids)


@pytest.mark.parametrize("take,kind", TAKES, ids=[f"{t.split('/')[-1][:-4]}-{k}" for t, k in TAKES])
def test_suggestion_moves_with_the_take(take, kind, tmp_path):
    path = mocap_file(take)
    captured = Case(path, kind, "captured", tmp_path)
    pts, top = world_footprint(captured.proposal)
    for variant in ("turned", "120fps", "metres", "mirrored"):
        other = Case(path, kind, variant, tmp_path)
        mine, my_top = world_footprint(other.proposal)
        assert my_top == pytest.approx(top, abs=0.03), (variant, other.proposal.describe())
        ref = np.array([turn_point(x, y) for x, y in pts]) if variant == "turned" else \
            pts * [-1, 1] if variant == "mirrored" else pts
        # The centre of the solids' footprint moves with the take (within 10 cm:
        # the carving grid turns with the travel frame, a few cells differ).
        centre, my_centre = 0.5 * (ref.min(axis=0) + ref.max(axis=0)), 0.5 * (mine.min(axis=0) + mine.max(axis=0))
        assert np.hypot(*(centre - my_centre)) < 0.1, (variant, centre, my_centre, other.proposal.describe())
