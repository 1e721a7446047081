"""Identity, round trip, floor and foot IK on real takes."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from motionpatch import retargeting as rt
from motionpatch.mocap import read_takes
from retarget_fixtures import BANDAI_WALK, MB_01_01, MB_05_20, DAZ_05_20, ankle_sliding, load, source_contacts


def quat_angle_deg(a, b):
    return np.degrees(2.0 * np.arccos(np.clip(np.abs((a * b).sum(-1)), 0.0, 1.0)))


@pytest.mark.parametrize("rel", [MB_05_20, DAZ_05_20, "bandai_namco/dataset-1/dataset-1_walk_normal_001.bvh",
                                 "sfu_motionviewer/JumpOverObstacle001.bvh"])
def test_identity_reproduces_input(mocap_dir, rel):
    src = load(mocap_dir, rel)
    out = rt.retarget(src, rt.target_from_database(src), place_on_floor=False)
    assert out.joint_names == src.joint_names and out.frame_count == src.frame_count
    height = src.skeleton.offsets[:, 1].clip(min=0).sum()
    # Float precision (Bandai's per-joint position channels repeat OFFSET to 6 digits).
    assert np.abs(out.world_positions() - src.world_positions()).max() <= 1e-6 * height + 2e-5
    assert quat_angle_deg(out.world_rotations(), src.world_rotations()).max() < 1e-4


def test_identity_with_floor_only_shifts_vertically(mocap_dir):
    src = load(mocap_dir, "sfu_motionviewer/HopOverObstacle001.bvh")
    out, rep = rt.retarget(src, rt.target_from_database(src), return_report=True)
    d = out.world_positions(z_up=True) - src.world_positions(z_up=True)
    assert np.abs(d[..., :2]).max() < 1e-9
    assert np.ptp(d[..., 2]) < 1e-9
    # SFU's floor is 1.5-3 inches above zero (README): found and removed.
    assert 1.5 <= rep.source_floor[0] <= 3.0
    assert d[0, 0, 2] == pytest.approx(rep.floor_shift[0]) and -3.0 <= rep.floor_shift[0] <= -1.5


def test_bandai_onto_cmu_and_back(mocap_dir):
    ban = load(mocap_dir, BANDAI_WALK, scale=0.01)
    cmu = rt.target_from_bvh(mocap_dir / MB_01_01)
    on_cmu = rt.retarget(ban, cmu)
    assert on_cmu.joint_names == cmu.joint_names
    back = rt.retarget(on_cmu, rt.target_from_database(ban))
    # joint_Root is a static root above the pelvis: it stays where it is.
    p0, p1 = ban.world_positions(z_up=True)[:, 1:], back.world_positions(z_up=True)[:, 1:]
    offset = np.median(p1[..., 2] - p0[..., 2])  # floors are placed at 0: one constant
    p1[..., 2] -= offset
    assert abs(offset) < 0.08
    err = np.linalg.norm(p1 - p0, axis=-1)
    assert np.median(err) < 0.002 and err.max() < 0.03, (np.median(err), err.max())
    # Thighs, shins, upper arms and forearms (twist from the knee/elbow
    # flexion axis) come back exactly. The other bones take their twist from
    # each side's motion (body forward seen in the joint's frame, averaged):
    # measured on the CMU side's slightly different hips and shoulders, it
    # comes back within a degree or two, one constant per bone. The spine
    # chain (Bandai 2 joints, CMU 3) is resampled by arc length twice.
    ang = quat_angle_deg(back.world_rotations(), ban.world_rotations())
    names = ban.joint_names
    hinged = [names.index(n) for n in ("UpperLeg_L", "LowerLeg_L", "UpperArm_R", "LowerArm_R")]
    assert ang[:, hinged].max() < 1e-3
    twisted = [names.index(n) for n in ("Hips", "Chest", "Head", "Hand_L", "Foot_L", "Foot_R", "Toes_R")]
    assert ang[:, twisted].max() < 2.0, ang[:, twisted].max(axis=0)
    assert np.median(ang[:, names.index("Spine")]) < 3.0


def test_units_and_leg_ratio(mocap_dir):
    cmu = rt.target_from_bvh(mocap_dir / MB_01_01)
    assert cmu.unit_scale == pytest.approx(0.0254 / 0.45)
    ban = load(mocap_dir, BANDAI_WALK)  # centimetres, unscaled
    out, rep = rt.retarget(ban, cmu, return_report=True)
    pelvis_height = np.median(out.world_positions(z_up=True)[:, 0, 2])
    assert 0.75 < pelvis_height < 1.05  # metres on the CMU body
    assert rep.leg_ratio == pytest.approx(motionpatch._core.leg_length(cmu.skeleton, cmu.roles) /
                                          motionpatch._core.leg_length(ban.skeleton, rt.find_roles(ban.skeleton)[0]))


@pytest.mark.parametrize("rel", [BANDAI_WALK, "sfu_motionviewer/HopOverObstacle001.bvh"])
def test_foot_ik_sliding_no_worse_than_source(mocap_dir, rel):
    src = load(mocap_dir, rel)
    roles, _ = rt.find_roles(src.skeleton)
    src = src.scaled(motionpatch.mocap.guess_units(str(mocap_dir / rel))["scale"])
    contacts = source_contacts(src, roles)
    assert contacts["left"].sum() > 20 and contacts["right"].sum() > 20
    target = rt.target_from_bvh(mocap_dir / DAZ_05_20)
    off, r_off = rt.retarget(src, target, return_report=True)
    on, r_on = rt.retarget(src, target, foot_ik=True, return_report=True)
    s_src = ankle_sliding(src, roles, contacts)
    s_off = ankle_sliding(off, target.roles, contacts)
    s_on = ankle_sliding(on, target.roles, contacts)
    ratio = r_on.leg_ratio
    print(f"\n{rel}: ankle sliding during contacts [m/s]: source {s_src:.4f}, retargeted IK off {s_off:.4f}, "
          f"IK on {s_on:.4f} (leg ratio {ratio:.3f}, IK frames {r_on.ik_frames})")
    assert r_on.ik_frames > 0
    assert s_on <= s_src * ratio
    # IK only touches legs: arms and spine are unchanged.
    names = on.joint_names
    for n in ("lShldr", "rForeArm", "chest", "head", "hip"):
        j = names.index(n)
        assert np.abs(on.local_rotations[:, j] - off.local_rotations[:, j]).max() < 1e-12
    # Bone lengths are kept (IK rotates, never stretches).
    p = on.world_positions()
    knee, ankle = names.index("lShin"), names.index("lFoot")
    lengths = np.linalg.norm(p[:, ankle] - p[:, knee], axis=1)
    assert np.ptp(lengths) < 1e-9


def _rotate(q, v):
    w, u = q[..., :1], q[..., 1:]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_knee_twist_from_motion(mocap_dir):
    """Bandai's right leg rest frame is turned 180 degrees about the bone: with
    the flexion-axis estimate the CMU thighs keep their forward axis to the front
    (within the swing of walking); from the rest pose alone the right one faces back."""
    ban = load(mocap_dir, BANDAI_WALK)
    cmu = rt.target_from_bvh(mocap_dir / MB_01_01)
    res = {}
    for hinge in (True, False):
        out = rt.retarget(ban, cmu, hinge_twist=hinge)
        rot = out.world_rotations(z_up=False)
        names = out.joint_names
        fwd = _rotate(rot[:, names.index("Hips")], np.array([0.0, 0.0, 1.0]))
        for j in ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"):
            a = _rotate(rot[:, names.index(j)], np.array([0.0, 0.0, 1.0]))
            res[hinge, j] = np.median(np.degrees(np.arccos(np.clip((a * fwd).sum(1), -1, 1))))
    assert all(res[True, j] < 60.0 for j in ("LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg")), res
    assert res[False, "RightUpLeg"] > 120.0, res


def test_load_retargeted_mixes_skeletons(mocap_dir):
    cmu = rt.target_from_bvh(mocap_dir / MB_01_01)
    files = [mocap_dir / BANDAI_WALK, mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh",
             mocap_dir / "cmu_iclone_dragonforged/007_12.bvh"]
    db, reports = rt.load_retargeted(files, cmu, fps=30.0)
    # The first file's rate as it gives it (0.033333 s: 30.00003 fps is 30 fps, kept, not relabelled).
    first_rate = read_takes([mocap_dir / BANDAI_WALK])[0][0].fps
    assert db.joint_names == cmu.joint_names and db.fps == first_rate == pytest.approx(30.0, rel=1e-4)
    assert len(db.takes) == 3
    assert len(reports) == 3
    rec = json.loads(reports[2].to_json())
    assert rec["mapping"]["source"]["roles"]["left_thigh"] == "CC_Base_L_Thigh"
    # iClone's position channels add to OFFSET (found automatically): the hips stand at hip height.
    first, count = db.takes[2][1], db.takes[2][2]
    z = db.world_positions(z_up=True)[first:first + count, 0, 2]
    assert 0.7 < np.median(z) < 1.1


def _flexion_axis(db, upper, lower, end):
    """Mean knee/elbow flexion axis in the upper bone's own frame (NumPy)."""
    p = db.world_positions(z_up=False)
    r = db.world_rotations(z_up=False)
    n = db.joint_names
    a = p[:, n.index(lower)] - p[:, n.index(upper)]
    b = p[:, n.index(end)] - p[:, n.index(lower)]
    c = np.cross(a / np.linalg.norm(a, axis=1, keepdims=True), b / np.linalg.norm(b, axis=1, keepdims=True))
    q = r[:, n.index(upper)] * np.array([1.0, -1.0, -1.0, -1.0])  # inverse rotation
    h = _rotate(q, c).sum(axis=0)
    return h / np.linalg.norm(h)


def test_flexion_axes_match_the_targets_own(mocap_dir):
    """Twist oracle: Bandai walking on the CMU skeleton bends knees and elbows
    about the same bone-local axes as CMU's own capture does."""
    cmu = load(mocap_dir, MB_01_01)
    out = rt.retarget(load(mocap_dir, BANDAI_WALK), rt.target_from_database(cmu))
    for side in ("Left", "Right"):
        for chain in ((f"{side}Arm", f"{side}ForeArm", f"{side}Hand"), (f"{side}UpLeg", f"{side}Leg", f"{side}Foot")):
            own, ours = _flexion_axis(cmu, *chain), _flexion_axis(out, *chain)
            assert np.degrees(np.arccos(np.clip(own @ ours, -1, 1))) < 5.0, (chain, own, ours)


def _local_twist_deg(db, joint):
    """Twist of a joint's local rotation about its bone (towards its first child), degrees per frame."""
    names, parents = db.joint_names, list(db.parents)
    j = names.index(joint)
    axis = np.asarray(db.skeleton.offsets)[parents.index(j)]
    axis = axis / np.linalg.norm(axis)
    q = np.asarray(db.local_rotations, float)[:, j]
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    return np.degrees(2 * np.arctan2(q[:, 1:] @ axis, q[:, 0]))


@pytest.mark.parametrize("source", ["sfu_motionviewer/HopOverObstacle001.bvh", MB_01_01])
def test_twist_follows_the_targets_own_motion(mocap_dir, source):
    # Bandai Namco's captured frames hold the spine twisted by about 90 degrees
    # against its rest pose (and the shoulders by about -70): motion retargeted
    # onto that skeleton must carry the same twist, or its frames are a
    # quarter turn from native ones in rotation (similarity, pose tests).
    ban = load(mocap_dir, BANDAI_WALK, scale=0.01)
    out, _ = rt.load_retargeted([str(mocap_dir / source)], rt.target_from_database(ban), fps=30.0)
    for joint, tolerance in (("Spine", 10.0), ("Chest", 10.0), ("Neck", 10.0), ("Shoulder_L", 25.0),
                             ("Shoulder_R", 25.0), ("Foot_L", 20.0), ("Foot_R", 20.0)):
        native = np.median(_local_twist_deg(ban, joint))
        ours = np.median(_local_twist_deg(out, joint))
        assert abs(ours - native) < tolerance, (joint, native, ours)
