"""A prop's solids from the motion (several boxes: a step is two support
levels), checked with independent NumPy oracles: forward kinematics of the
BVH file itself (bvh_reference) for the take, and of the library's
own frames placed at the patch samples for the patch motion. The two-level
block take is generated (props_step_take) so the truth is known; it is
moved and turned in the plane to check the suggestion moves with it."""
from __future__ import annotations

import math
import struct
import subprocess
import sys

import numpy as np
import pytest

import motionpatch

import motionpatch as mp
from motionpatch import props
import props_step_take as step
from bvh_reference import forward_kinematics, read_bvh

PLACEMENTS = [(0.0, 0.0, 0.0), (0.7, 3.0, -2.0), (-2.0, -5.0, 4.0), (math.pi / 2, 1.5, 6.0)]
FEET = ("LeftFoot", "LeftToe", "RightFoot", "RightToe")


class Placed:
    def __init__(self, path, placement):
        self.path, self.placement = str(path), placement
        self.db = props.load_prop_takes(self.path)
        self.proposal = props.suggest_box(self.db, 0)
        ref = read_bvh(self.path)
        self.names = [j.name for j in ref.joints]
        self.world = forward_kinematics(ref) * 0.01  # centimetre file
        self.fps = 1.0 / ref.frame_time


@pytest.fixture(scope="module", params=PLACEMENTS, ids=lambda p: f"yaw{p[0]:.1f}_at_{p[1]}_{p[2]}")
def placed(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("step") / "step.bvh"
    step.write_step_take(path, *request.param)
    return Placed(path, request.param)


@pytest.fixture(scope="module")
def canonical(tmp_path_factory):
    path = tmp_path_factory.mktemp("step0") / "step.bvh"
    step.write_step_take(path)
    return Placed(path, (0.0, 0.0, 0.0))


def to_box_frame(box, pts: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> the box frame (origin at its min corner, z from its bottom)."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    dx, dy = pts[..., 0] - box.cx, pts[..., 1] - box.cy
    return np.stack([c * dx + s * dy + 0.5 * box.sx, -s * dx + c * dy + 0.5 * box.sy,
                     pts[..., 2] - (box.cz - 0.5 * box.sz)], axis=-1)


def depth(solid, q: np.ndarray) -> np.ndarray:
    """Depth inside a box standing on the floor (no bottom face), <= 0 outside."""
    x0, y0, _, x1, y1, z1 = solid
    return np.minimum.reduce([q[..., 0] - x0, x1 - q[..., 0], q[..., 1] - y0, y1 - q[..., 1], z1 - q[..., 2]])


def world_solids(proposal):
    """Each solid as (centre x, centre y, sorted footprint sizes, top above the floor) in the world."""
    b = proposal.box
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    out = []
    for x0, y0, _, x1, y1, z1 in proposal.solids:
        u, v = 0.5 * (x0 + x1) - 0.5 * b.sx, 0.5 * (y0 + y1) - 0.5 * b.sy
        out.append((b.cx + c * u - s * v, b.cy + s * u + c * v, *sorted((x1 - x0, y1 - y0)), z1))
    return sorted(out, key=lambda t: t[4])


def test_two_support_levels_along_the_travel(placed):
    p = placed.proposal
    assert p.kind == "box"
    assert len(p.solids) == 2, p.describe()
    tops = sorted(s[5] for s in p.solids)
    assert tops == pytest.approx([step.LOWER[4], step.UPPER[4]], abs=0.03), p.describe()
    # Travel over the block is along the take's X (both crossings within ~6 deg of it), turned with the take.
    off = (p.box.yaw - placed.placement[0]) % math.pi
    assert min(off, math.pi - off) < math.radians(6), p.describe()
    assert p.box.cz - 0.5 * p.box.sz == pytest.approx(0.0, abs=0.02)  # stands on the floor of the take
    # Evidence from both crossings (the walker stood on each level twice).
    frames = sorted(e["first"] for e in p.evidence if e["what"] == "raised support")
    assert frames[-1] - frames[0] > 4 * props.DEFAULT_MARGIN["box"] * 30  # seconds apart, not one crossing


def test_solids_lie_on_the_true_block(placed):
    truth = step.block_boxes(*placed.placement)
    for (cx, cy, a, b, top), (tx, ty, tsx, tsy, ttop, tyaw) in zip(world_solids(placed.proposal), truth):
        assert top == pytest.approx(ttop, abs=0.03)
        # Inside the true level's footprint grown by 10 cm (the feet never stood beyond it).
        c, s = math.cos(tyaw), math.sin(tyaw)
        u, v = c * (cx - tx) + s * (cy - ty), -s * (cx - tx) + c * (cy - ty)
        assert abs(u) + 0.5 * min(a, b) <= 0.5 * tsx + 0.1 or abs(u) + 0.5 * max(a, b) <= 0.5 * tsx + 0.1
        assert abs(v) <= 0.5 * tsy + 0.1


def test_take_keeps_out_of_its_solids_and_stands_on_their_tops(placed):
    p = placed.proposal
    q = to_box_frame(p.box, placed.world)
    worst = max(float(depth(s, q).max()) for s in p.solids)
    assert worst <= 0.02, f"a joint goes {100 * worst:.1f} cm into the solids"
    assert worst == pytest.approx(p.worst_depth, abs=0.01)  # (the suggestion saw the take at 30 fps, this at 60)
    # Still feet above the floor stand on a top within 3 cm: each foot's lowest joint.
    feet = [placed.names.index(n) for n in FEET]
    lowest = np.stack([q[np.arange(len(q)), np.array(feet[:2])[np.argmin(q[:, feet[:2], 2], axis=1)]],
                       q[np.arange(len(q)), np.array(feet[2:])[np.argmin(q[:, feet[2:], 2], axis=1)]]], axis=1)
    speed = np.linalg.norm(np.gradient(lowest, axis=0), axis=-1) * placed.fps
    checked = 0
    for f, side in zip(*np.nonzero((speed < 0.2) & (lowest[..., 2] > 0.1))):
        x, y, z = lowest[f, side]
        tops = [s[5] for s in p.solids if s[0] - 0.05 <= x <= s[3] + 0.05 and s[1] - 0.05 <= y <= s[4] + 0.05]
        assert tops, f"frame {f}: a still foot {z:.2f} m up over no solid"
        assert min(abs(z - t) for t in tops) < 0.03, f"frame {f}: still foot at {z:.3f} m, tops {tops}"
        checked += 1
    assert checked > 100


def test_suggestion_moves_with_the_take(placed, canonical):
    yaw, dx, dy = placed.placement
    c, s = math.cos(yaw), math.sin(yaw)
    for mine, ref in zip(world_solids(placed.proposal), world_solids(canonical.proposal)):
        moved = (c * ref[0] - s * ref[1] + dx, s * ref[0] + c * ref[1] + dy, *ref[2:])
        assert mine == pytest.approx(moved, abs=0.03)


def library_joint_positions(lib) -> np.ndarray:
    """NumPy forward kinematics of every LibraryMotion frame in its pelvis
    ground frame (patch.h: joint 0 relative to that frame in Blender axes,
    other joints local, rest offsets as translations, root_offsets = joint 0)."""
    m = lib.motion
    q = np.asarray(m.rotations, float)  # frames x joints x 4 (w, x, y, z)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    parents = [int(p) for p in m.parents]
    offsets = np.asarray(m.skeleton.offsets, float)
    F, J = q.shape[:2]
    pos, rot = np.zeros((F, J, 3)), np.zeros((F, J, 3, 3))
    for j in range(J):
        if parents[j] < 0:
            rot[:, j], pos[:, j] = R[:, j], np.asarray(m.root_offsets, float)
        else:
            p = parents[j]
            rot[:, j] = rot[:, p] @ R[:, j]
            pos[:, j] = pos[:, p] + np.einsum("fij,j->fi", rot[:, p], offsets[j])
    return pos


def test_patch_motion_keeps_out_of_solid_boxes(canonical):
    lib, report = props.build_patch(canonical.db, "box", [canonical.proposal])
    patch = lib.patch(0)
    boxes = patch.solid_boxes()
    assert len(boxes) == 2 and boxes == patch.solids  # solids stored: solid_boxes() reads them
    # `solid` is their bounding box.
    lo, hi = np.min(np.array(boxes)[:, :3], axis=0), np.max(np.array(boxes)[:, 3:], axis=0)
    assert patch.solid == pytest.approx((*lo, *hi), abs=1e-6)
    pos = library_joint_positions(lib)
    s = patch.samples
    c, sn = np.cos(s["yaw"]), np.sin(s["yaw"])
    p = pos[s["frame"]]
    placed = np.stack([c[:, None] * p[..., 0] - sn[:, None] * p[..., 1] + s["x"][:, None],
                       sn[:, None] * p[..., 0] + c[:, None] * p[..., 1] + s["y"][:, None], p[..., 2]], axis=-1)
    worst = max(float(depth(b, placed).max()) for b in boxes)
    assert worst < 0.02, f"the patch motion goes {100 * worst:.1f} cm into its solids"
    feet = report["build"]["feet"]
    assert feet["worst_joint_depth_cm"] < 2.0
    assert feet["top_contacts"] > 20 and feet["top_error_cm_median"] < 3.0
    assert len(patch.connections) >= 2  # both crossings


def test_library_file_keeps_solids(canonical, tmp_path, data_dir):
    lib, _ = props.build_patch(canonical.db, "box", [canonical.proposal])
    path = tmp_path / "step.mpl"
    lib.save(str(path))
    back = mp.load_library(str(path))
    np.testing.assert_array_equal(back.patch(0).solids, lib.patch(0).solids)
    assert back.patch(0).solid == pytest.approx(lib.patch(0).solid)
    # Older files have no solids table: the one solid stands for the prop.
    old = mp.load_library(str(data_dir / "library_v1.mpl"))
    for p in old.patches:
        assert p.solids == []
        assert p.solid_boxes() == ([] if p.kind == "tile" else [p.solid])
    # A bad solid is refused (libraries are validated when made and before they are written).
    bad = back.patch(0)
    bad.solids = [(0.0, 0.0, 0.0, -1.0, 1.0, 1.0)]
    m = back.motion
    with pytest.raises(mp.MotionPatchError, match="patch 0 'box': solids 0 must be finite"):
        mp.Library.from_arrays(list(m.joint_names), list(m.parents), np.asarray(m.skeleton.offsets), m.fps,
                               np.asarray(m.rotations), np.asarray(m.root_offsets), [bad], "", list(m.sources))


def test_solids_outside_the_box_are_refused(canonical):
    box = canonical.proposal.box
    with pytest.raises(mp.MotionPatchError, match="is not inside the box"):
        props.build_patch(canonical.db, "box", [(box, [(0, 0, 0, box.sx + 0.5, box.sy, box.sz)])])


def test_cli_suggests_and_builds_with_solids(canonical, tmp_path):
    r = subprocess.run([sys.executable, "-m", "motionpatch", "build-patch", canonical.path, "--kind", "box",
                        "--suggest"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    options = next(line for line in r.stdout.splitlines() if "options:" in line).split("options:")[1].split()
    assert sum(o.startswith("--solid=") for o in options) == 2
    out = tmp_path / "lib.mpl"
    r = subprocess.run([sys.executable, "-m", "motionpatch", "build-patch", canonical.path, "--kind", "box",
                        *options, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(mp.load_library(str(out)).patch(0).solids) == 2


def test_obstacle_on_a_step_says_what_the_feet_did(canonical):
    with pytest.raises(mp.MotionPatchError, match="use --kind box") as e:
        props.suggest_box(canonical.db, 0, "obstacle")
    said = float(str(e.value).split("rose up to ")[1].split(" m")[0])
    feet = [canonical.names.index(n) for n in FEET]
    highest_foot = max(canonical.world[:, feet[:2], 2].min(axis=1).max(),
                       canonical.world[:, feet[2:], 2].min(axis=1).max())
    assert said == pytest.approx(highest_foot, abs=0.05)


def test_truncated_solids_table_is_named(canonical):
    from library_fixtures import reseal
    lib, _ = props.build_patch(canonical.db, "box", [canonical.proposal])
    data = bytearray(lib.to_bytes())
    table = struct.pack("<II", 2, 24)  # two solids of 24 bytes, the last table of the prop's PTCH chunk
    at = data.rindex(table)
    struct.pack_into("<I", data, at, 3)
    with pytest.raises(mp.MotionPatchError, match="cut.mpl.*truncated: 3 solids of 24 bytes"):
        mp.Library.from_bytes(reseal(bytes(data)), "cut.mpl")


@pytest.mark.parametrize("take", ["HopOverObstacle001.bvh", "JumpOverObstacle001.bvh"])
def test_obstacle_lifts_on_the_sfu_hops_match_forward_kinematics(take):
    path = mp.shared_mocap_dir() / "sfu_motionviewer" / take
    if not path.is_file():
        pytest.skip("shared mocap missing")
    db = props.load_prop_takes(str(path))
    crossings = [e for e in props.suggest_box(db, 0, "obstacle").evidence if e["what"] == "obstacle crossing"]
    assert len(crossings) == 3  # the takes cross the obstacle three times
    ref = read_bvh(path)
    w = forward_kinematics(ref) * motionpatch.guess_units(str(path))["scale"]
    names = [j.name for j in ref.joints]
    feet = [[names.index(n) for n in names if n.startswith(side) and ("Foot" in n or "Toe" in n)]
            for side in ("Left", "Right")]
    low = np.stack([w[:, f, 2].min(axis=1) for f in feet], axis=1)  # each foot's lowest joint
    floor = np.percentile(low, 5)
    ratio = (1.0 / ref.frame_time) / db.fps
    for e in crossings:
        a, b = int(e["first"] * ratio) - 2, int((e["last"] + 1) * ratio) + 2
        highest = float(low[a:b].max() - floor)
        assert highest > 0.4  # hops clear the obstacle by far more than the 0.25 m threshold
        assert 0.6 * highest - 0.02 <= e["height"] <= highest + 0.02, (e, highest)


def test_floor_of_a_take_mostly_on_the_block(tmp_path):
    """Cut from the step take: 1.8 s, nearly all of it on the block, the
    feet on the floor only for a moment at the end; the floor is still the
    floor (not the lower level) and both levels are found."""
    head, motion = step.step_take_text().split("MOTION\n")
    lines = motion.splitlines()
    frames = lines[2:][270:380]  # 60 fps frames: lower level, upper level, down
    path = tmp_path / "cut.bvh"
    path.write_text(head + "MOTION\n" + f"Frames: {len(frames)}\n" + lines[1] + "\n" + "\n".join(frames) + "\n")
    p = props.suggest_box(props.load_prop_takes(str(path)), 0, "box")
    assert p.floor_z == pytest.approx(0.0, abs=0.02), p.describe()
    assert sorted(s[5] for s in p.solids) == pytest.approx([step.LOWER[4], step.UPPER[4]], abs=0.03), p.describe()


def lifted_take(path, dz_cm: float) -> str:
    """The canonical step take with its root raised by dz_cm (a capture whose floor is not at z = 0)."""
    lines = step.step_take_text().splitlines()
    start = next(i for i, t in enumerate(lines) if t.startswith("Frame Time:")) + 1
    for i in range(start, len(lines)):
        v = lines[i].split()
        v[1] = f"{float(v[1]) + dz_cm:.5f}"  # Yposition (Y up, centimetres)
        lines[i] = " ".join(v)
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def placed_depth(lib) -> float:
    """Deepest joint of the patch's played library frames (placed at its samples) in its solids [m]."""
    patch = lib.patch(0)
    pos = library_joint_positions(lib)
    s = patch.samples
    c, sn = np.cos(s["yaw"]), np.sin(s["yaw"])
    p = pos[s["frame"]]
    placed = np.stack([c[:, None] * p[..., 0] - sn[:, None] * p[..., 1] + s["x"][:, None],
                       sn[:, None] * p[..., 0] + c[:, None] * p[..., 1] + s["y"][:, None], p[..., 2]], axis=-1)
    return max(float(depth(b, placed).max()) for b in patch.solid_boxes())


def test_one_floor_for_suggestion_feet_check_and_played_patch(canonical, tmp_path):
    """The box's bottom is the take's floor for the suggestion, the solids,
    the feet check and the frames the patch plays: a take captured 7 cm
    above z = 0 builds the same patch motion (heights from the box bottom)
    and the feet report's worst joint is the played frames' (NumPy FK of the
    library frames at the patch samples), for both."""
    lifted = props.load_prop_takes(lifted_take(tmp_path / "lifted.bvh", 7.0))
    proposal = props.suggest_box(lifted, 0)
    assert proposal.box.cz - 0.5 * proposal.box.sz == pytest.approx(
        canonical.proposal.box.cz - 0.5 * canonical.proposal.box.sz + 0.07, abs=2e-3)
    built = [props.build_patch(canonical.db, "box", [canonical.proposal]),
             props.build_patch(lifted, "box", [proposal])]
    z = [np.asarray(lib.motion.root_offsets, float)[:, 2] for lib, _ in built]
    assert len(z[0]) == len(z[1]) and np.abs(z[0] - z[1]).max() < 2e-3  # was 7 cm apart
    for lib, report in built:
        feet = report["build"]["feet"]
        assert feet["worst_joint_depth_cm"] == pytest.approx(100 * max(placed_depth(lib), 0.0), abs=0.3)
