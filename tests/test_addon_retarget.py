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
import math

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bpy, registered_addon  # noqa: F401

BANDAI = ["bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh",
          "bandai_namco/dataset-2/walk-turn-left/dataset-2_walk-turn-left_normal_001.bvh",
          "bandai_namco/dataset-2/walk-turn-right/dataset-2_walk-turn-right_normal_002.bvh"]
CMU_MB = "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh"
CMU_SCALE = 0.06  # Blender importer Scale: the CMU rig's legs come out ~1.1 x Bandai's
FRAMES = 100
CHECK = [0, 33, 71, 99]
LIMBS = [("left_thigh", "left_shin"), ("right_thigh", "right_shin"), ("left_shin", "left_foot"),
         ("right_shin", "right_foot"), ("left_upper_arm", "left_forearm"), ("right_upper_arm", "right_forearm"),
         ("left_forearm", "left_hand"), ("right_forearm", "right_hand")]
SPINE = ("pelvis", "head")
# Blender's own BVH importer (io_anim_bvh) leaves the file open; its
# ResourceWarning surfaces at garbage collection.
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning",
                                        "ignore::ResourceWarning")


# --------------------------------------------------------------------------- the crowd (library skeleton)

def _qmat(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def crowd_fk(rot, root, offsets, parents):
    """NumPy oracle: joint world positions (Blender axes) of crowd arrays
    (joint 0 = world orientation in Blender axes, others local in file axes)."""
    C, F, J, _ = rot.shape
    m = _qmat(rot.astype(np.float64))
    world = np.empty_like(m)
    pos = np.empty((C, F, J, 3))
    for j, p in enumerate(parents):
        if p < 0:
            world[:, :, j], pos[:, :, j] = m[:, :, j], root
        else:
            world[:, :, j] = world[:, :, p] @ m[:, :, j]
            pos[:, :, j] = pos[:, :, p] + np.einsum("cfab,b->cfa", world[:, :, p], offsets[j])
    return pos


@pytest.fixture(scope="module")
def crowd(mocap_dir):
    """3 characters (walk, turn left, turn right), 100 frames, 2.5 m apart,
    with per-frame joint translations folded into the root as the library does."""
    registered_addon()
    from motion_patches import bake as bake_mod
    dbs = [motionpatch.load_bvh(mocap_dir / p, scale=0.01) for p in BANDAI]
    sk = dbs[0].skeleton
    names = list(sk.joint_names)
    pelvis = names.index("Hips")
    rot = np.empty((len(dbs), FRAMES, len(names), 4))
    root = np.empty((len(dbs), FRAMES, 3))
    for c, db in enumerate(dbs):
        wr = np.asarray(db.world_rotations(True))[:FRAMES]
        wp = np.asarray(db.world_positions(True))[:FRAMES]
        rot[c] = np.asarray(db.local_rotations)[:FRAMES]
        rot[c, :, 0] = wr[:, 0]
        # Root placed so that the pelvis lands where the take has it with rest offsets.
        root[c] = wp[:, pelvis] - np.einsum("fab,b->fa", _qmat(wr[:, 0]), sk.offsets[pelvis]) + [2.5 * c, 0, 0]
    motion = bake_mod.CrowdMotion(rot.astype(np.float32), root.astype(np.float32), dbs[0].fps, names)
    pos = crowd_fk(np.asarray(motion.rotations), np.asarray(motion.root_positions, np.float64),
                   np.asarray(sk.offsets), list(sk.parents))
    return {"motion": motion, "skeleton": sk, "names": names, "positions": pos, "db": dbs[0]}


def library_leg(crowd):
    sk, names = crowd["skeleton"], crowd["names"]
    roles, _ = motionpatch.find_roles(sk)
    heads = crowd_fk(np.tile([1.0, 0, 0, 0], (1, 1, len(names), 1)), np.zeros((1, 1, 3)),
                     np.asarray(sk.offsets), list(sk.parents))[0, 0]
    return _leg(lambda r: heads[names.index(roles[r])])


def _leg(head):
    return 0.5 * sum(np.linalg.norm(head(f"{s}_shin") - head(f"{s}_thigh")) +
                     np.linalg.norm(head(f"{s}_foot") - head(f"{s}_shin")) for s in ("left", "right"))


# --------------------------------------------------------------------------- user rigs

def cmu_rig(context, mocap_dir):
    """The CMU MotionBuilder skeleton as Blender's own importer builds it."""
    assert bpy.ops.import_anim.bvh(filepath=str(mocap_dir / CMU_MB), global_scale=CMU_SCALE) == {'FINISHED'}
    return next(o for o in bpy.data.objects if o.type == 'ARMATURE')


MIXAMO = [  # name, parent, head (cm, Y up, facing +Z), tail
    ("Hips", None, (0, 100, 0), (0, 110, 0)),
    ("Spine", "Hips", (0, 110, 0), (0, 122, 1)),
    ("Spine1", "Spine", (0, 122, 1), (0, 134, 1)),
    ("Spine2", "Spine1", (0, 134, 1), (0, 148, 0)),
    ("Neck", "Spine2", (0, 148, 0), (0, 158, 1)),
    ("Head", "Neck", (0, 158, 1), (0, 175, 2)),
    ("HeadTop_End", "Head", (0, 175, 2), (0, 185, 2)),
]
for side, sx in (("Left", 1), ("Right", -1)):
    MIXAMO += [
        (f"{side}Shoulder", "Spine2", (sx * 3, 144, 0), (sx * 15, 145, -1)),
        (f"{side}Arm", f"{side}Shoulder", (sx * 15, 145, -1), (sx * 44, 145, -2)),
        (f"{side}ForeArm", f"{side}Arm", (sx * 44, 145, -2), (sx * 70, 145, 0)),
        (f"{side}Hand", f"{side}ForeArm", (sx * 70, 145, 0), (sx * 79, 145, 1)),
        (f"{side}HandIndex1", f"{side}Hand", (sx * 79, 145, 2), (sx * 83, 145, 2)),
        (f"{side}UpLeg", "Hips", (sx * 10, 96, 0), (sx * 11, 51, 1)),
        (f"{side}Leg", f"{side}UpLeg", (sx * 11, 51, 1), (sx * 11, 8, -2)),
        (f"{side}Foot", f"{side}Leg", (sx * 11, 8, -2), (sx * 11, 1, 12)),
        (f"{side}ToeBase", f"{side}Foot", (sx * 11, 1, 12), (sx * 11, 1, 20)),
    ]
MIXAMO_UNUSED = ["mixamorig:HeadTop_End", "mixamorig:LeftHandIndex1", "mixamorig:RightHandIndex1"]


def mixamo_rig(context):
    """A Mixamo-style rig as an FBX import leaves it: bones in cm, Y up,
    object rotated +90 deg about X and scaled 0.01; rolls turned per bone."""
    data = bpy.data.armatures.new("MixamoRig")
    ob = bpy.data.objects.new("MixamoRig", data)
    context.scene.collection.objects.link(ob)
    context.view_layer.objects.active = ob
    bpy.ops.object.mode_set(mode='EDIT')
    made = {}
    for k, (name, parent, head, tail) in enumerate(MIXAMO):
        eb = data.edit_bones.new("mixamorig:" + name)
        eb.head, eb.tail = head, tail
        eb.roll = 0.37 * k - 1.5  # local axes unlike the library's
        if parent:
            eb.parent = made[parent]
            eb.use_connect = tuple(made[parent].tail) == tuple(head)
        made[name] = eb
    bpy.ops.object.mode_set(mode='OBJECT')
    ob.rotation_euler = (math.pi / 2, 0.0, 0.0)
    ob.scale = (0.01, 0.01, 0.01)
    context.view_layer.update()
    return ob


RIGS = {"cmu": lambda ctx, mocap: cmu_rig(ctx, mocap), "mixamo": lambda ctx, mocap: mixamo_rig(ctx)}


# --------------------------------------------------------------------------- helpers

def characters():
    return sorted((o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")),
                  key=lambda o: o.name)


def bake_onto(context, crowd, rig, **options):
    from motion_patches import bake as bake_mod, retarget_rig
    ch = retarget_rig.retarget_crowd(crowd["motion"], crowd["skeleton"], rig,
                                     options=retarget_rig.RetargetOptions(**options))
    bake_mod.clear_crowd(context.scene)
    stats = bake_mod.bake_channels(context, rig.data, ch.names, ch.quats, ch.locs, loc_mask=ch.loc_mask,
                                   rot_mask=ch.rot_mask, object_matrix=ch.object_matrix)
    return ch, stats


def evaluated_heads(context, ob):
    """{bone: world head} from the depsgraph's evaluated pose."""
    ev = ob.evaluated_get(context.evaluated_depsgraph_get())
    mw = np.array(ev.matrix_world)
    return {pb.name: (mw @ np.append(np.array(pb.matrix)[:3, 3], 1.0))[:3] for pb in ev.pose.bones}


def angle(a, b):
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def snapshot():
    return tuple(len(c) for c in (bpy.data.objects, bpy.data.actions, bpy.data.armatures, bpy.data.meshes,
                                  bpy.data.collections))


# --------------------------------------------------------------------------- tests

@pytest.mark.parametrize("which", ["cmu", "mixamo"])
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
    for limb, e in errs.items():
        assert max(e) < (4.0 if limb == "pelvis" else 1.0), (which, limb, np.round(e, 2))
    # The user's armature and action are untouched.
    assert [tuple(b.matrix_local.col[3]) for b in rig.data.bones] == rest_before
    assert (rig.animation_data.action if rig.animation_data else None) == user_action
    assert not rig.get("motion_patches_generated")


def test_stride_root_path_scales_displacement(blank, crowd, mocap_dir):
    rig = mixamo_rig(blank)
    ch, _ = bake_onto(blank, crowd, rig, root_path='STRIDE', place_on_floor=False)
    m, k = ch.report.mapping, ch.leg_ratio
    p = crowd["names"].index(m.source_roles["pelvis"])
    pos = crowd["positions"]
    starts = {}
    for f in [0] + CHECK[1:]:
        blank.scene.frame_set(f + 1)
        for c, ob in enumerate(characters()):
            got = evaluated_heads(blank, ob)[m.target_roles["pelvis"]]
            if f == 0:
                starts[c] = got
                assert np.abs(got[:2] - pos[c, 0, p, :2]).max() < 1e-3
            else:
                want = pos[c, 0, p, :2] + k * (pos[c, f, p, :2] - pos[c, 0, p, :2])
                assert np.abs(got[:2] - want).max() < 1e-3, (ob.name, f)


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
