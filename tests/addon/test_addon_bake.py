"""Crowd bake: objects, actions, evaluated poses vs the native FK; re-bake
hygiene; save and reopen."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bone_heads, bpy  # noqa: F401

SFU = "sfu_motionviewer/HopOverObstacle001.bvh"  # positions on the root only


def crowd_from_database(db, characters, frames, spacing=2.0):
    """A Database's own motion in the crowd output convention: joint 0 world
    orientation in Blender axes, other joints local; root world positions.
    Character c is shifted by c * spacing along X and starts c*7 frames later."""
    wr = np.asarray(db.world_rotations(True))
    wp = np.asarray(db.world_positions(True))
    rot = np.empty((characters, frames, db.joint_count, 4), np.float32)
    pos = np.empty((characters, frames, 3), np.float32)
    expect = np.empty((characters, frames, db.joint_count, 3))
    for c in range(characters):
        sl = slice(c * 7, c * 7 + frames)
        rot[c] = db.local_rotations[sl]
        rot[c, :, 0] = wr[sl, 0]
        shift = np.array([c * spacing, 0.0, 0.0])
        pos[c] = wp[sl, 0] + shift
        expect[c] = wp[sl] + shift
    return rot, pos, expect


@pytest.fixture
def sfu(mocap_dir):
    import motionpatch
    return motionpatch.load_bvh(mocap_dir / SFU, scale=0.0254)


def bake(context, db, rot, pos, rig=None, **options):
    from motion_patches import bake as bake_mod, body_mesh
    motion = bake_mod.CrowdMotion(rot, pos, db.fps, list(db.joint_names))
    bake_mod.clear_crowd(context.scene)
    if rig is None:
        rig = bake_mod.rig_from_skeleton(context, db.joint_names, db.parents, db.skeleton.offsets)
    body = body_mesh.build_body_mesh(rig)
    return bake_mod.bake_crowd(context, motion, rig, bake_mod.BakeOptions(**options), body=body)


def characters():
    return sorted((o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")),
                  key=lambda o: o.name)


def action_keys(ob) -> int:
    """Keys of the object's action: its slot's channelbag (4.4+; 5.0 has no
    action.fcurves) or the legacy curves."""
    ad = ob.animation_data
    if getattr(ad, "action_slot", None) is not None:
        bag = ad.action.layers[0].strips[0].channelbag(ad.action_slot)
        return sum(len(fc.keyframe_points) for fc in bag.fcurves)
    return sum(len(fc.keyframe_points) for fc in ad.action.fcurves)


def own_fcurves(ob):
    ad = ob.animation_data
    if getattr(ad, "action_slot", None) is not None:
        return list(ad.action.layers[0].strips[0].channelbag(ad.action_slot).fcurves)
    return list(ad.action.fcurves)


def check_poses(context, expect, frames_to_check, names, tol=2e-4):
    chars = characters()
    assert len(chars) == expect.shape[0]
    for f in frames_to_check:
        context.scene.frame_set(f + 1)
        for c, ob in enumerate(chars):
            heads = bone_heads(ob)
            got = np.array([tuple(heads[n]) for n in names])
            err = np.abs(got - expect[c, f]).max()
            assert err < tol, (ob.name, f, err)


def test_bake_poses_equal_native_fk(blank, sfu):
    rot, pos, expect = crowd_from_database(sfu, 3, 200)
    stats = bake(blank, sfu, rot, pos)
    chars = characters()
    assert [o.name for o in chars] == ["MP_Character_000", "MP_Character_001", "MP_Character_002"]
    assert len({o.data.name for o in chars}) == 1            # one shared armature
    assert len({o.animation_data.action.name for o in chars}) == 3  # own actions
    bodies = [o for o in bpy.data.objects if o.type == 'MESH' and o.get("motion_patches_generated")]
    assert len(bodies) == 3 and len({b.data.name for b in bodies}) == 1
    assert all(b.parent in chars and b.modifiers[0].object == b.parent for b in bodies)
    assert len(bodies[0].vertex_groups) > 10
    coll = bpy.data.collections["Motion Patches Crowd"]
    assert set(coll.objects) == set(chars) | set(bodies)
    # Every bone channel keyed every frame, plus root motion on the object
    # (x, y, heading; thinned Bezier keys, far fewer than frames).
    object_keys = [len(fc.keyframe_points) for ob in chars for fc in own_fcurves(ob)
                   if not fc.data_path.startswith("pose.")]
    assert len(object_keys) == 3 * 3 and sum(object_keys) < 3 * 200
    assert stats.keys == 3 * 200 * (3 + 4 * sfu.joint_count) + sum(object_keys)
    ad = chars[0].animation_data
    if hasattr(ad, "action_slot"):
        assert ad.action_slot is not None and ad.action.layers[0].strips[0].channelbag(ad.action_slot)
    check_poses(blank, expect, [0, 1, 57, 123, 199], list(sfu.joint_names))


def test_bake_with_imported_armature_as_character(blank, sfu, mocap_dir):
    """The character is any armature with the joint names (here the mocap
    import in metres): its rest pose differs from the generated rig (End Site
    tails), the evaluated heads must still match; the user's armature and
    action are left as they were."""
    blank.scene.motion_patches.import_scale = 0.0254
    bpy.ops.motion_patches.import_bvh(filepath=str(mocap_dir / SFU))
    user = blank.scene.motion_patches.sources[0].armature
    user_action = user.animation_data.action
    keys_before = action_keys(user)
    rest_before = [tuple(b.tail_local) for b in user.data.bones]
    rot, pos, expect = crowd_from_database(sfu, 2, 120)
    bake(blank, sfu, rot, pos, rig=user.data)
    check_poses(blank, expect, [0, 60, 119], list(sfu.joint_names))
    assert all(o.data != user.data for o in characters())
    assert user.animation_data.action == user_action
    assert action_keys(user) == keys_before
    assert [tuple(b.tail_local) for b in user.data.bones] == rest_before
    assert not user.get("motion_patches_generated")


def test_rebake_replaces_only_its_own_data(blank, sfu):
    user_ob = bpy.data.objects.new("UserCube", bpy.data.meshes.new("UserMesh"))
    blank.scene.collection.objects.link(user_ob)
    user_action = bpy.data.actions.new("UserAction")
    user_action.use_fake_user = True
    rot, pos, _ = crowd_from_database(sfu, 4, 60)
    bake(blank, sfu, rot, pos)
    counts = (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures), len(bpy.data.meshes),
              len(bpy.data.collections))
    rot, pos, expect = crowd_from_database(sfu, 4, 60, spacing=3.0)
    bake(blank, sfu, rot, pos)
    assert (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures), len(bpy.data.meshes),
            len(bpy.data.collections)) == counts
    check_poses(blank, expect, [0, 59], list(sfu.joint_names))
    assert bpy.data.objects.get("UserCube") is user_ob and bpy.data.actions.get("UserAction") is user_action
    from motion_patches import bake as bake_mod
    bake_mod.clear_crowd(blank.scene)
    assert not characters() and not [a for a in bpy.data.actions if a.get("motion_patches_generated")]
    assert bpy.data.objects.get("UserCube") is user_ob and bpy.data.meshes.get("UserMesh")


def test_frame_step_and_still_channels(blank, sfu):
    rot, pos, expect = crowd_from_database(sfu, 1, 101)
    leaf = next(j for j in range(sfu.joint_count) if j not in set(int(p) for p in sfu.parents))
    rot[:, :, leaf] = rot[:, :1, leaf]  # freeze a leaf (moves no head): its curves collapse to one key
    stats = bake(blank, sfu, rot, pos, frame_step=4, tolerance=1e-6)
    full = 101 * (3 + 4 * sfu.joint_count)
    assert stats.keys < full / 3.5
    check_poses(blank, expect, [0, 4, 52, 100], list(sfu.joint_names), tol=2e-4)


def test_save_reopen_keeps_animation(blank, sfu, tmp_path):
    rot, pos, expect = crowd_from_database(sfu, 2, 80)
    bake(blank, sfu, rot, pos)
    path = tmp_path / "crowd.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert not characters()
    bpy.ops.wm.open_mainfile(filepath=str(path))
    check_poses(bpy.context, expect, [0, 40, 79], list(sfu.joint_names))


def test_bad_arrays_raise_and_change_nothing(blank, sfu):
    from motion_patches import bake as bake_mod
    rig = bake_mod.rig_from_skeleton(blank, sfu.joint_names, sfu.parents, sfu.skeleton.offsets)
    n_obj = len(bpy.data.objects)
    motion = bake_mod.CrowdMotion(np.zeros((2, 10, 3, 4)), np.zeros((2, 10, 3)), 30.0, list(sfu.joint_names))
    with pytest.raises(ValueError, match="rotations"):
        bake_mod.bake_crowd(blank, motion, rig)
    motion = bake_mod.CrowdMotion(np.zeros((2, 10, sfu.joint_count, 4)), np.zeros((2, 10, 3)), 30.0,
                                  ["nope"] + list(sfu.joint_names)[1:])
    with pytest.raises(ValueError, match="lacks bones"):
        bake_mod.bake_crowd(blank, motion, rig)
    assert len(bpy.data.objects) == n_obj


def test_user_mesh_is_shared_by_every_character(blank, sfu, mocap_dir):
    from motion_patches import bake as bake_mod
    blank.scene.motion_patches.import_scale = 0.0254
    bpy.ops.motion_patches.import_bvh(filepath=str(mocap_dir / SFU))
    user = blank.scene.motion_patches.sources[0].armature
    mesh = bpy.data.meshes.new("UserBody")
    mesh.from_pydata([(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0)], [], [(0, 1, 2)])
    body = bpy.data.objects.new("UserBody", mesh)
    blank.scene.collection.objects.link(body)
    body.parent = user
    body.location = (0.0, 0.0, 0.5)
    rot, pos, _ = crowd_from_database(sfu, 3, 30)
    motion = bake_mod.CrowdMotion(rot, pos, sfu.fps, list(sfu.joint_names))
    bake_mod.bake_crowd(blank, motion, user.data, user_meshes=[body])
    chars = characters()
    kids = [c for ob in chars for c in ob.children]
    assert len(kids) == 3 and all(k.data == mesh for k in kids)
    assert all(tuple(k.location) == (0.0, 0.0, 0.5) and k.modifiers[0].object == k.parent for k in kids)
    assert body.parent == user and len(body.modifiers) == 0  # the user's object untouched
