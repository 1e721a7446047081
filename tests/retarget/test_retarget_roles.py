"""Joint roles from names: every skeleton in the shared mocap, common naming
schemes (Mixamo, Rigify), mapping files, and bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from motionpatch import _core
from motionpatch import retargeting as rt
from retarget_fixtures import DAZ_05_20, MB_05_20, load

EXPECTED = {
    "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh": {
        "pelvis": "Hips", "spine": ["LowerBack", "Spine"], "chest": "Spine1", "neck": ["Neck", "Neck1"],
        "left_clavicle": "LeftShoulder", "left_upper_arm": "LeftArm", "left_thigh": "LeftUpLeg",
        "left_shin": "LeftLeg", "right_toe": "RightToeBase"},
    "cmu_daz_creativeinquiry/05_20-daz.bvh": {
        "pelvis": "hip", "spine": ["abdomen"], "chest": "chest", "head": "head", "left_clavicle": "lCollar",
        "left_upper_arm": "lShldr", "right_forearm": "rForeArm", "left_thigh": "lThigh", "right_shin": "rShin",
        "left_toe": None},
    "bandai_namco/dataset-1/dataset-1_walk_normal_001.bvh": {
        "pelvis": "Hips", "chest": "Chest", "left_clavicle": "Shoulder_L", "left_upper_arm": "UpperArm_L",
        "right_forearm": "LowerArm_R", "left_thigh": "UpperLeg_L", "right_toe": "Toes_R"},
    "cmu_iclone_dragonforged/001_01.bvh": {
        "pelvis": "CC_Base_Hip", "spine": ["CC_Base_Waist", "CC_Base_Spine01"], "chest": "CC_Base_Spine02",
        "neck": ["CC_Base_NeckTwist01", "CC_Base_NeckTwist02"], "left_thigh": "CC_Base_L_Thigh",
        "left_shin": "CC_Base_L_Calf", "right_upper_arm": "CC_Base_R_Upperarm", "left_toe": "CC_Base_L_ToeBase"},
    "cmu_iclone_dragonforged/002_03.bvh": {"pelvis": "CC_Base_Hip", "left_thigh": "CC_Base_L_Thigh"},
    "cmu_3dsmax_bvh11/131_01.bvh": {
        "left_clavicle": "LeftCollar", "left_upper_arm": "LeftShoulder", "left_forearm": "LeftElbow",
        "left_hand": "LeftWrist", "left_thigh": "LeftHip", "left_shin": "LeftKnee", "left_foot": "LeftAnkle",
        "left_toe": "LeftToe", "chest": "Chest2"},
    "sfu_motionviewer/HopOverObstacle001.bvh": {"pelvis": "Hips", "chest": "Spine1", "left_hand": "LeftHand"},
    "pymo_sample/AV_8Walk_Meredith_HVHA_Rep1.bvh": {"chest": "Spine", "spine": [], "neck": [], "head": "Head"},
}


@pytest.mark.parametrize("rel", sorted(EXPECTED))
def test_roles_of_every_exporter(mocap_dir, rel):
    db = motionpatch.load_bvh(mocap_dir / rel)
    roles, doubtful = rt.find_roles(db.skeleton)
    for key, want in EXPECTED[rel].items():
        assert roles[key] == want, (key, roles[key], want)
    assert doubtful == []


@pytest.mark.parametrize("name,side,base", [
    ("mixamorig:LeftUpLeg", "left", "upleg"), ("thigh.L", "left", "thigh"), ("upper_arm.R", "right", "upperarm"),
    ("DEF-shin.L", "left", "shin"), ("spine.001", None, "spine"), ("CC_Base_R_Forearm", "right", "forearm"),
    ("lThigh", "left", "thigh"), ("LHipJoint", "left", "hipjoint"), ("Foot_l", "left", "foot"),
    ("hand_r", "right", "hand"), ("LeftHandIndex1", "left", "handindex"), ("joint_Root", None, "root"),
])
def test_split_joint_name(name, side, base):
    assert _core.split_joint_name(name) == (side, base)


def synthetic(names_parents_offsets):
    names = [n for n, _, _ in names_parents_offsets]
    parents = [names.index(p) if p else -1 for _, p, _ in names_parents_offsets]
    offs = np.array([o for _, _, o in names_parents_offsets], dtype=float)
    return _core.make_skeleton(names, parents, offs, np.full((len(names), 3), np.nan))


def rigify_metarig():
    # Blender's human metarig names (head is spine.006, clavicles are "shoulder").
    s = []
    s += [("spine", None, (0, 1.0, 0)), ("spine.001", "spine", (0, 0.1, 0)), ("spine.002", "spine.001", (0, 0.12, 0)),
          ("spine.003", "spine.002", (0, 0.15, 0)), ("spine.004", "spine.003", (0, 0.15, 0)),
          ("spine.005", "spine.004", (0, 0.05, 0)), ("spine.006", "spine.005", (0, 0.05, 0))]
    for side, sx in (("L", 1), ("R", -1)):
        s += [(f"shoulder.{side}", "spine.003", (sx * 0.02, 0.1, 0)), (f"upper_arm.{side}", f"shoulder.{side}", (sx * 0.15, 0, 0)),
              (f"forearm.{side}", f"upper_arm.{side}", (sx * 0.28, 0, 0)), (f"hand.{side}", f"forearm.{side}", (sx * 0.25, 0, 0)),
              (f"thigh.{side}", "spine", (sx * 0.1, 0, 0)), (f"shin.{side}", f"thigh.{side}", (0, -0.45, 0)),
              (f"foot.{side}", f"shin.{side}", (0, -0.42, 0)), (f"toe.{side}", f"foot.{side}", (0, -0.05, 0.12))]
    return synthetic(s)


def test_rigify_and_mixamo_names():
    roles, _ = rt.find_roles(rigify_metarig())
    assert roles["pelvis"] == "spine" and roles["head"] == "spine.006" and roles["chest"] == "spine.003"
    assert roles["left_clavicle"] == "shoulder.L" and roles["right_upper_arm"] == "upper_arm.R"
    assert roles["left_toe"] == "toe.L" and roles["neck"] == ["spine.004", "spine.005"]
    mixamo = synthetic([(f"mixamorig:{n}", f"mixamorig:{p}" if p else None, o) for n, p, o in [
        ("Hips", None, (0, 1, 0)), ("Spine", "Hips", (0, .1, 0)), ("Spine1", "Spine", (0, .1, 0)),
        ("Spine2", "Spine1", (0, .1, 0)), ("Neck", "Spine2", (0, .15, 0)), ("Head", "Neck", (0, .1, 0)),
        ("LeftShoulder", "Spine2", (.05, .1, 0)), ("LeftArm", "LeftShoulder", (.1, 0, 0)),
        ("LeftForeArm", "LeftArm", (.28, 0, 0)), ("LeftHand", "LeftForeArm", (.25, 0, 0)),
        ("RightShoulder", "Spine2", (-.05, .1, 0)), ("RightArm", "RightShoulder", (-.1, 0, 0)),
        ("RightForeArm", "RightArm", (-.28, 0, 0)), ("RightHand", "RightForeArm", (-.25, 0, 0)),
        ("LeftUpLeg", "Hips", (.1, 0, 0)), ("LeftLeg", "LeftUpLeg", (0, -.45, 0)), ("LeftFoot", "LeftLeg", (0, -.42, 0)),
        ("LeftToeBase", "LeftFoot", (0, -.05, .12)), ("RightUpLeg", "Hips", (-.1, 0, 0)),
        ("RightLeg", "RightUpLeg", (0, -.45, 0)), ("RightFoot", "RightLeg", (0, -.42, 0)),
        ("RightToeBase", "RightFoot", (0, -.05, .12))]])
    roles, _ = rt.find_roles(mixamo)
    assert roles["spine"] == ["mixamorig:Spine", "mixamorig:Spine1"] and roles["chest"] == "mixamorig:Spine2"
    assert roles["right_shin"] == "mixamorig:RightLeg"


def test_mapping_json_round_trip_and_edit(mocap_dir, tmp_path):
    mb = load(mocap_dir, MB_05_20)
    target = rt.target_from_bvh(mocap_dir / DAZ_05_20)
    m = rt.auto_mapping(mb.skeleton, target)
    path = tmp_path / "map.json"
    m.save(path)
    back = rt.Mapping.load(path)
    assert back.source_roles == m.source_roles and back.target_roles == m.target_roles
    # Edit: drop the source clavicles -> the target clavicles keep their rest pose.
    data = json.loads(path.read_text())
    data["source"]["roles"]["left_clavicle"] = None
    path.write_text(json.dumps(data))
    edited = rt.Mapping.load(path)
    out, rep = rt.retarget(mb, target, edited, return_report=True)
    j = out.joint_names.index("lCollar")
    assert np.abs(out.local_rotations[:, j] - [1, 0, 0, 0]).max() < 1e-12
    assert "lCollar" in rep.unmapped_target
    # A partial mapping file only overrides what it names.
    partial = rt.Mapping.from_json(json.dumps({"source": {"roles": {"head": "Neck1"}}}))
    mm = rt.auto_mapping(mb.skeleton, target, partial)
    assert mm.source_roles["head"] == "Neck1" and mm.source_roles["neck"] == ["Neck"]


def test_bad_input_errors_list_names(mocap_dir, tmp_path):
    mb = load(mocap_dir, MB_05_20)
    before = mb.local_rotations.copy()
    target = rt.target_from_bvh(mocap_dir / DAZ_05_20)
    # A mapping naming joints the skeleton does not have.
    bad = rt.Mapping({"left_thigh": "LeftThighX", "head": "Skull"}, {})
    with pytest.raises(motionpatch.MotionPatchError, match=r"'LeftThighX'.*'Skull'|'Skull'.*'LeftThighX'"):
        rt.retarget(mb, target, bad)
    # Unknown role names.
    with pytest.raises(motionpatch.MotionPatchError, match="unknown roles: 'tail'"):
        rt.retarget(mb, target, rt.Mapping({"tail": "Hips"}, {}))
    # A non-humanoid target (a 3-joint chain): error lists what is missing and its joint names.
    chain = synthetic([("base", None, (0, 0, 0)), ("arm1", "base", (0, 1, 0)), ("arm2", "arm1", (0, 1, 0))])
    with pytest.raises(motionpatch.MotionPatchError, match=r"not humanoid.*left thigh.*\(base, arm1, arm2\)"):
        rt.retarget(mb, _core.rest_database(chain, 30.0))
    # No common joints: a source whose names match nothing humanoid.
    renamed = synthetic([(f"j{i}", f"j{p}" if p >= 0 else None, tuple(o))
                         for i, (p, o) in enumerate(zip(mb.parents, mb.skeleton.offsets))])
    with pytest.raises(motionpatch.MotionPatchError, match=r"not humanoid.*j0, j1"):
        rt.retarget(_core.rest_database(renamed, 30.0), target)
    # A mapping that breaks the hierarchy.
    with pytest.raises(motionpatch.MotionPatchError, match=r"left shin 'LeftArm' is not below 'LeftUpLeg'"):
        rt.retarget(mb, target, rt.Mapping({"left_shin": "LeftArm"}, {}))
    # Bad JSON names the file and line.
    p = tmp_path / "broken.json"
    p.write_text('{"source":\n {"roles": }}')
    with pytest.raises(motionpatch.MotionPatchError, match=r"broken.json:2: not valid JSON"):
        rt.Mapping.load(p)
    assert np.array_equal(mb.local_rotations, before)
