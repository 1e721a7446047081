"""Fixtures of the add-on retarget tests (and scripts/bench_addon_retarget.py):
the crowd in the runtime's output convention from real Bandai Namco takes, a
NumPy FK oracle, and two user rigs (the CMU MotionBuilder skeleton through
Blender's own BVH importer; a hand-made Mixamo-style rig as an FBX import
leaves it)."""
from __future__ import annotations

import math
import tempfile

import numpy as np

import motionpatch
from addon_fixtures import bpy
from bvh_reference import plain_copy
from retarget_fixtures import MIXAMO  # noqa: F401  (the rig's bones, bpy-free)

BANDAI = ["bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh",
          "bandai_namco/dataset-2/walk-turn-left/dataset-2_walk-turn-left_normal_001.bvh",
          "bandai_namco/dataset-2/walk-turn-right/dataset-2_walk-turn-right_normal_002.bvh"]
CMU_MB = "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh"
CMU_SCALE = 0.06  # Blender importer Scale: the CMU rig's legs come out ~1.1 x Bandai's
DAZ = "cmu_daz_creativeinquiry/05_20-daz.bvh"  # the same capture on the Daz skeleton (43 joints)
DAZ_SCALE = 0.0085  # legs ~0.87 x Bandai's (a shorter character)
LIMBS = [("left_thigh", "left_shin"), ("right_thigh", "right_shin"), ("left_shin", "left_foot"),
         ("right_shin", "right_foot"), ("left_upper_arm", "left_forearm"), ("right_upper_arm", "right_forearm"),
         ("left_forearm", "left_hand"), ("right_forearm", "right_hand")]
SPINE = ("pelvis", "head")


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


def crowd_from_takes(dbs, frames, spacing=2.5):
    """Character c plays take c (looped when shorter than `frames`), shifted
    c x spacing along X, with per-frame joint translations folded into the
    root as the library does. Returns {motion, skeleton, names, positions
    (NumPy FK, C x F x J x 3), db}."""
    from motion_patches import bake as bake_mod
    sk = dbs[0].skeleton
    names = list(sk.joint_names)
    pelvis = sk.pelvis
    rot = np.empty((len(dbs), frames, len(names), 4))
    root = np.empty((len(dbs), frames, 3))
    for c, db in enumerate(dbs):
        idx = np.arange(frames) % db.frame_count
        wr = np.asarray(db.world_rotations(True))[idx]
        wp = np.asarray(db.world_positions(True))[idx]
        rot[c] = np.asarray(db.local_rotations)[idx]
        rot[c, :, 0] = wr[:, 0]
        # Root placed so that the pelvis lands where the take has it with rest offsets.
        root[c] = wp[:, pelvis] - np.einsum("fab,b->fa", _qmat(wr[:, 0]), sk.offsets[pelvis]) + [spacing * c, 0, 0]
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

def cmu_rig(context, mocap_dir, path=CMU_MB, scale=CMU_SCALE):
    """The CMU MotionBuilder skeleton (or another BVH's) as Blender's own importer builds it."""
    before = set(bpy.data.objects)
    plain = plain_copy(mocap_dir / path, tempfile.mkdtemp(prefix="cmu_rig_"))  # Blender reads plain BVH only
    assert bpy.ops.import_anim.bvh(filepath=str(plain), global_scale=scale) == {'FINISHED'}
    return next(o for o in bpy.data.objects if o.type == 'ARMATURE' and o not in before)


MIXAMO_UNUSED = ["mixamorig:HeadTop_End", "mixamorig:LeftHandIndex1", "mixamorig:RightHandIndex1"]


def mixamo_rig(context, root_bone=False):
    """A Mixamo-style rig as an FBX import leaves it: bones in cm, Y up,
    object rotated +90 deg about X and scaled 0.01; rolls turned per bone.
    root_bone: a game-rig 'root' bone on the floor above the hips, and a
    second root-level bone (an IK target no role uses)."""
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
    if root_bone:
        root = data.edit_bones.new("root")
        root.head, root.tail, root.roll = (0, 0, 0), (0, 0, 20), 0.4
        made["Hips"].parent = root
        ik = data.edit_bones.new("ik_hand_target")
        ik.head, ik.tail = (60, 100, 30), (60, 110, 30)
    bpy.ops.object.mode_set(mode='OBJECT')
    ob.rotation_euler = (math.pi / 2, 0.0, 0.0)
    ob.scale = (0.01, 0.01, 0.01)
    context.view_layer.update()
    return ob


RIGS = {"cmu": lambda ctx, mocap: cmu_rig(ctx, mocap), "mixamo": lambda ctx, mocap: mixamo_rig(ctx),
        "daz": lambda ctx, mocap: cmu_rig(ctx, mocap, DAZ, DAZ_SCALE),
        "mixamo_root": lambda ctx, mocap: mixamo_rig(ctx, root_bone=True)}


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


