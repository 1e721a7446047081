"""The crowd on the user's own rig (bpy wheel, real data).

The crowd: real Bandai Namco walk/turn takes (22 joints, the library skeleton)
in the crowd runtime's output convention. The rigs: the CMU MotionBuilder
05_20 skeleton imported with Blender's own BVH importer (other names, rest
pose, rolls, proportions) and a hand-made Mixamo-style rig (mixamorig: names,
T-pose in centimetres with Y up, object rotated 90 deg about X and scaled 0.01
as FBX imports are, rolls turned, finger and end bones no role uses).
Oracles: Blender's evaluated pose (depsgraph pose-bone matrices) against a
NumPy forward kinematics of the crowd arrays; leg lengths from the rigs'
own bones."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bpy, registered_addon  # noqa: F401
from addon_retarget_fixtures import (BANDAI, LIMBS, MIXAMO_UNUSED, RIGS, SPINE, _leg, angle, bake_onto, characters,
                                     cmu_rig, crowd_from_takes, evaluated_heads, library_leg, mixamo_rig, snapshot)

FRAMES = 100
CHECK = [0, 33, 71, 99]
# Blender's own BVH importer (io_anim_bvh) leaves the file open; its
# ResourceWarning surfaces at garbage collection.
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning",
                                        "ignore::ResourceWarning")


@pytest.fixture(scope="module")
def crowd(mocap_dir):
    """3 characters (walk, turn left, turn right), 100 frames, 2.5 m apart."""
    registered_addon()
    return crowd_from_takes([motionpatch.load_bvh(mocap_dir / p, scale=0.01) for p in BANDAI], FRAMES)


# --------------------------------------------------------------------------- tests

@pytest.mark.parametrize("which", ["cmu", "daz", "mixamo", "mixamo_root"])
def test_limbs_and_root_follow_the_crowd(blank, crowd, mocap_dir, which):
    rig = RIGS[which](blank, mocap_dir)
    user_action = rig.animation_data.action if rig.animation_data else None
    rest_before = [tuple(b.matrix_local.col[3]) for b in rig.data.bones]
    ch, stats = bake_onto(blank, crowd, rig, place_on_floor=False)
    m = ch.report.mapping
    chars = characters()
    assert len(chars) == 3 and all(o.data != rig.data for o in chars)
    # The leg ratio from the rig's own bones (world lengths) over the library's.
    mw = np.array(rig.matrix_world)
    rest = {b.name: (mw @ np.append(np.array(b.head_local), 1.0))[:3] for b in rig.data.bones}
    k = _leg(lambda r: rest[m.target_roles[r]]) / library_leg(crowd)
    assert ch.leg_ratio == pytest.approx(k, rel=1e-6)
    assert abs(k - 1.0) > 0.05  # the test means something only with other proportions
    names, pos = crowd["names"], crowd["positions"]
    src = {r: names.index(v) for r, v in m.source_roles.items() if isinstance(v, str)}
    errs = {a: [] for a, _ in LIMBS + [SPINE]}
    for f in CHECK:
        blank.scene.frame_set(f + 1)
        for c, ob in enumerate(chars):
            heads = evaluated_heads(blank, ob)
            for a, b in LIMBS + [SPINE]:
                errs[a].append(angle(heads[m.target_roles[b]] - heads[m.target_roles[a]],
                                     pos[c, f, src[b]] - pos[c, f, src[a]]))
            # Root: the pelvis ground track is the crowd's, its height k x the crowd's.
            pelvis = heads[m.target_roles["pelvis"]]
            want = pos[c, f, src["pelvis"]]
            assert np.abs(pelvis[:2] - want[:2]).max() < 1e-3, (ob.name, f, pelvis, want)
            assert pelvis[2] == pytest.approx(k * want[2], abs=2e-3), (ob.name, f)
            if which == "mixamo_root":  # a bone above the pelvis stays in rest at the object origin
                assert np.abs(heads["root"]).max() < 1e-6
                for n in ("root", "ik_hand_target"):  # as does a second root-level bone; no curves
                    assert np.allclose(np.array(ob.pose.bones[n].matrix_basis), np.eye(4), atol=1e-6)
                    assert not [fc for fc in _fcurves(ob) if f'"{n}"' in fc.data_path]
                assert np.allclose(heads["ik_hand_target"], [0.6, -0.3, 1.0], atol=1e-6)
    for limb, e in errs.items():
        assert max(e) < (4.0 if limb == "pelvis" else 1.0), (which, limb, np.round(e, 2))
    # The user's armature and action are untouched.
    assert [tuple(b.matrix_local.col[3]) for b in rig.data.bones] == rest_before
    assert (rig.animation_data.action if rig.animation_data else None) == user_action
    assert not rig.get("motion_patches_generated")


def test_stride_root_path_scales_displacement(blank, crowd):
    rig = mixamo_rig(blank)
    ch, _ = bake_onto(blank, crowd, rig, root_path='STRIDE', place_on_floor=False)
    m, k = ch.report.mapping, ch.leg_ratio
    p = crowd["names"].index(m.source_roles["pelvis"])
    pos = crowd["positions"]
    for f in CHECK:
        blank.scene.frame_set(f + 1)
        for c, ob in enumerate(characters()):
            got = evaluated_heads(blank, ob)[m.target_roles["pelvis"]]
            want = pos[c, 0, p, :2] + k * (pos[c, f, p, :2] - pos[c, 0, p, :2])
            assert np.abs(got[:2] - want).max() < 1e-3, (ob.name, f, got, want)


def test_unmapped_bones_keep_rest_and_feet_on_floor(blank, crowd):
    rig = mixamo_rig(blank)
    ch, _ = bake_onto(blank, crowd, rig)  # place_on_floor on
    unused = set(MIXAMO_UNUSED)
    mapped = {n for v in ch.report.mapping.target_roles.values() for n in ([v] if isinstance(v, str) else v or [])}
    assert unused.isdisjoint(mapped) and "mixamorig:LeftUpLeg" in mapped
    ob = characters()[0]
    bag_paths = {fc.data_path for fc in _fcurves(ob)}
    for n in unused:
        assert not any(f'"{n}"' in p for p in bag_paths), n
    lowest = []
    for f in CHECK:
        blank.scene.frame_set(f + 1)
        ev = ob.evaluated_get(blank.evaluated_depsgraph_get())
        for n in unused:
            pb, bone = ev.pose.bones[n], ev.data.bones[n]
            assert np.allclose(np.array(pb.matrix_basis), np.eye(4), atol=1e-6)
            # Rest relative to the parent in the evaluated pose.
            rel = np.linalg.inv(np.array(pb.parent.matrix)) @ np.array(pb.matrix)
            rest = np.linalg.inv(np.array(bone.parent.matrix_local)) @ np.array(bone.matrix_local)
            assert np.abs(rel - rest).max() < 1e-4
        heads = evaluated_heads(blank, ob)
        lowest.append(min(heads[f"mixamorig:{s}ToeBase"][2] for s in ("Left", "Right")))
    # Feet on the floor: the lower toe stays within a few cm of z = 0 while walking.
    assert max(abs(z) for z in lowest) < 0.05, lowest


def _fcurves(ob):
    ad = ob.animation_data
    if hasattr(ad, "action_slot") and ad.action_slot is not None:
        return ad.action.layers[0].strips[0].channelbag(ad.action_slot).fcurves
    return ad.action.fcurves


def test_rebake_onto_rig_does_not_duplicate(blank, crowd, mocap_dir):
    rig = cmu_rig(blank, mocap_dir)
    bake_onto(blank, crowd, rig)
    before = snapshot()
    bake_onto(blank, crowd, rig)
    assert snapshot() == before
    assert len(characters()) == 3


# --------------------------------------------------------------------------- operators: mapping panel

@pytest.fixture
def library_file(crowd, tmp_path):
    """A library file on the crowd's skeleton (no patches: the mapping only needs the skeleton)."""
    sk, db = crowd["skeleton"], crowd["db"]
    rot = np.asarray(db.local_rotations, np.float32)[:10]
    lib = motionpatch.Library.from_arrays(sk.joint_names, list(sk.parents), np.asarray(sk.offsets), db.fps, rot,
                                          np.zeros((10, 3), np.float32), [], "retarget test")
    path = tmp_path / "skeleton.mpl"
    lib.save(str(path))
    return path


@pytest.fixture
def mapped(blank, library_file):
    rig = mixamo_rig(blank)
    s = blank.scene.motion_patches
    s.library_path = str(library_file)
    s.character = rig
    assert bpy.ops.motion_patches.mapping_auto() == {'FINISHED'}
    return rig


def rows(ob):
    return {r.role: (r.library, r.bone, r.status) for r in ob.motion_patches_mapping.rows}


def test_picking_a_rig_fills_its_mapping(blank, library_file):
    s = blank.scene.motion_patches
    rig = mixamo_rig(blank)
    s.character = rig  # no library yet: nothing filled, no error
    assert len(rig.motion_patches_mapping.rows) == 0
    s.character = None
    s.library_path = str(library_file)
    s.character = rig
    assert rows(rig)["left_thigh"] == ("UpperLeg_L", "mixamorig:LeftUpLeg", 'OK')


def test_auto_map_fills_and_flags_rows(mapped):
    r = rows(mapped)
    assert r["left_thigh"] == ("UpperLeg_L", "mixamorig:LeftUpLeg", 'OK')
    assert r["right_forearm"][1] == "mixamorig:RightForeArm"
    assert r["spine"][1] == "mixamorig:Spine, mixamorig:Spine1" and r["chest"][1] == "mixamorig:Spine2"
    assert len(r) == len(motionpatch.retargeting.ROLE_KEYS)
    row = next(x for x in mapped.motion_patches_mapping.rows if x.role == "left_toe")
    row.bone = ""
    assert row.status == 'UNMAPPED'
    row.bone = "NoSuchBone"
    assert row.status == 'MISSING' and "NoSuchBone" in row.note


def test_mapping_preset_round_trip(mapped, tmp_path, monkeypatch):
    from motion_patches import retarget_mapping
    monkeypatch.setattr(retarget_mapping, "preset_folder", lambda create=False: str(tmp_path))
    saved = rows(mapped)
    rt = bpy.context.scene.motion_patches_retarget
    rt.preset_name = "mixamo"
    assert bpy.ops.motion_patches.mapping_save(filepath="") == {'FINISHED'}
    data = json.loads((tmp_path / "mixamo.json").read_text())
    assert data["format"] == "motionpatch-retarget-mapping"
    assert data["target"]["roles"]["left_thigh"] == "mixamorig:LeftUpLeg"
    assert motionpatch.Mapping.load(tmp_path / "mixamo.json").target_roles["head"] == "mixamorig:Head"
    # Edit: unmap the toes, move the head onto the neck.
    for x in mapped.motion_patches_mapping.rows:
        if x.role in ("left_toe", "right_toe"):
            x.bone = ""
        if x.role == "head":
            x.bone = "mixamorig:HeadTop_End"
    assert rows(mapped) != saved
    assert "mixamo" in retarget_mapping.preset_names()
    rt.preset = "mixamo"
    assert bpy.ops.motion_patches.mapping_load(filepath="") == {'FINISHED'}
    assert rows(mapped) == saved
    # Save As / Open with an explicit file (e.g. next to the .blend) round-trips too.
    other = tmp_path / "beside_the_blend.json"
    assert bpy.ops.motion_patches.mapping_save(filepath=str(other)) == {'FINISHED'}
    assert motionpatch.Mapping.load(other).to_json() == motionpatch.Mapping.load(tmp_path / "mixamo.json").to_json()


def test_mapping_naming_missing_bones_errors_and_changes_nothing(mapped, crowd, tmp_path):
    from motion_patches import retarget_rig
    # A file naming bones the rig does not have: clear error, rows unchanged.
    bad = motionpatch.Mapping.load
    path = tmp_path / "bad.json"
    bpy.ops.motion_patches.mapping_save(filepath=str(path))
    data = json.loads(path.read_text())
    data["target"]["roles"]["left_thigh"] = "Thigh_L_missing"
    data["target"]["roles"]["head"] = "NoHead"
    path.write_text(json.dumps(data))
    before = rows(mapped)
    with pytest.raises(RuntimeError, match="Thigh_L_missing") as e:
        bpy.ops.motion_patches.mapping_load(filepath=str(path))
    assert "NoHead" in str(e.value)
    assert rows(mapped) == before and bad(path)  # the file itself is valid JSON
    # A bake with a row naming a missing bone: clear error naming it, the old bake stays.
    bake_onto(bpy.context, crowd, mapped)
    snap = snapshot()
    row = next(x for x in mapped.motion_patches_mapping.rows if x.role == "right_shin")
    row.bone = "mixamorig:RightKnee"
    with pytest.raises(ValueError, match="right_shin: 'mixamorig:RightKnee'"):
        retarget_rig.channels_for_character(bpy.context, crowd["motion"], _result(crowd), mapped)
    assert snapshot() == snap


def _result(crowd):
    """The parts of a motionpatch CrowdResult the bake reads."""
    sk = crowd["skeleton"]

    class R:
        joint_names, parents, offsets = list(sk.joint_names), np.asarray(sk.parents), np.asarray(sk.offsets)
    return R


def test_mapping_operators_undo(mapped):
    """Undo after Auto Map / Clear Mapping returns the rows as they were.
    (Headless, the steps an UNDO operator gets in the UI are pushed by hand.)"""
    from motion_patches.operators import retarget as ops
    assert all('UNDO' in c.bl_options for c in ops.classes)
    name = mapped.name
    saved = rows(mapped)
    bpy.ops.ed.undo_push(message="mapped")
    assert bpy.ops.motion_patches.mapping_clear() == {'FINISHED'}
    bpy.ops.ed.undo_push(message="Clear Mapping")
    assert len(bpy.data.objects[name].motion_patches_mapping.rows) == 0
    bpy.ops.ed.undo()
    assert rows(bpy.data.objects[name]) == saved
    bpy.ops.ed.redo()
    assert len(bpy.data.objects[name].motion_patches_mapping.rows) == 0


def test_foot_ik_keeps_planted_feet_on_the_layout_path(blank, crowd):
    """Layout path + legs 1.1 x the library's: without IK the rig's ankles
    slide during the library's foot contacts; with IK they stay put (ankle
    speed measured on Blender's evaluated pose)."""
    names, pos, fps = crowd["names"], crowd["positions"], crowd["motion"].fps
    roles, _ = motionpatch.find_roles(crowd["skeleton"])
    ankles = [names.index(roles[f"{s}_foot"]) for s in ("left", "right")]
    leg = library_leg(crowd)
    flags = [[motionpatch._core.foot_contacts(pos[c], a, 0.0, fps, leg, 2, 0.06, 0.5, 0.05) for a in ankles]
             for c in range(pos.shape[0])]
    speeds = {}
    for ik in (False, True):
        rig = mixamo_rig(blank)
        ch, _ = bake_onto(blank, crowd, rig, foot_ik=ik)
        bones = [ch.report.mapping.target_roles[f"{s}_foot"] for s in ("left", "right")]
        tracks = np.empty((pos.shape[0], 2, FRAMES, 3))
        for f in range(FRAMES):
            blank.scene.frame_set(f + 1)
            for c, ob in enumerate(characters()):
                heads = evaluated_heads(blank, ob)
                tracks[c, :, f] = [heads[b] for b in bones]
        v = np.linalg.norm(np.diff(tracks[..., :2], axis=2), axis=-1) * fps
        planted = np.array([[fl[1:] & fl[:-1] for fl in per_char] for per_char in flags])
        assert planted.sum() > 50
        speeds[ik] = float(v[planted].mean())
        bpy.data.objects.remove(rig)
    assert speeds[True] < 0.2 * speeds[False], speeds
    assert speeds[False] > 0.03, speeds  # the proportions really make the feet slide without IK


@pytest.mark.parametrize("which", ["cmu", "mixamo_root"])
def test_pose_channels_equal_core_pose_bone_basis(blank, crowd, mocap_dir, which):
    """The add-on's quaternion conversion gives the core's pose_bone_basis numbers."""
    from motion_patches import retarget_rig
    rig = RIGS[which](blank, mocap_dir)
    target = retarget_rig.armature_target(rig)
    db = motionpatch.retarget(retarget_rig.crowd_database(crowd["motion"], crowd["skeleton"]), target)
    q, loc = motionpatch.retargeting.pose_channels(db, target)
    q_core, loc_core = target.pose_bone_basis(db)
    assert np.abs(np.abs((q * q_core).sum(-1)) - 1).max() < 1e-7
    assert np.abs(loc - loc_core).max() < 1e-6 * np.abs(loc_core).max()  # float32 bone matrices


def test_doubtful_joint_is_flagged(blank, library_file):
    """A second thigh-named bone under the thigh: the automatic mapping takes
    the shallower one and the row says which other bone also matched."""
    rig = mixamo_rig(blank)
    blank.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode='EDIT')
    eb = rig.data.edit_bones
    twist = eb.new("mixamorig:LeftUpLeg2")
    twist.head, twist.tail, twist.parent = eb["mixamorig:LeftUpLeg"].head, (10, 80, 0), eb["mixamorig:LeftUpLeg"]
    bpy.ops.object.mode_set(mode='OBJECT')
    s = blank.scene.motion_patches
    s.library_path = str(library_file)
    s.character = rig
    row = next(x for x in rig.motion_patches_mapping.rows if x.role == "left_thigh")
    assert (row.bone, row.status) == ("mixamorig:LeftUpLeg", 'DOUBTFUL')
    assert "mixamorig:LeftUpLeg2" in row.note
    assert sum(x.status != 'OK' for x in rig.motion_patches_mapping.rows) == 1


def test_save_reopen_keeps_mapping_and_retargeted_bake(mapped, crowd, tmp_path):
    bake_onto(bpy.context, crowd, mapped)
    bpy.context.scene.frame_set(40)
    before = {ob.name: evaluated_heads(bpy.context, ob) for ob in characters()}
    saved = rows(mapped)
    path = tmp_path / "rig.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(path))
    assert rows(bpy.data.objects["MixamoRig"]) == saved
    bpy.context.scene.frame_set(40)
    for ob in characters():
        heads = evaluated_heads(bpy.context, ob)
        assert max(np.abs(heads[n] - before[ob.name][n]).max() for n in heads) < 1e-5
    assert len(before) == len(characters()) == 3
