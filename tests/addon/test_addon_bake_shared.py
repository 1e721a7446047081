"""The shared bake (issue #13): the library's motion stored once, characters
as NLA strips of it plus their own keys.

Oracles: the runtime's output simulated again through the public API (same
seed, same output) and its joint positions by NumPy forward kinematics
(CrowdResult.joint_positions); Blender's own evaluation of the saved file in
a process without the add-on or motionpatch."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionpatch
from addon_fixtures import ADDON_DIR, addon, blank, bone_heads, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401

SHARED = "MP Library Motion"


def setup(scene, library, characters, motion='SHARED', seed=3, duration=3.0):
    from motion_patches import layout_grid
    s = scene.motion_patches
    s.library_path = str(library)
    if s.grid_object is None:
        s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed, s.duration = characters, seed, duration
    s.bake_motion = motion
    return s


def bake_op():
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    return characters()


def characters():
    return sorted((o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")),
                  key=lambda o: o.name)


def runtime(scene, library):
    """The crowd the bake played, simulated again through the public API."""
    from motion_patches import engine, layout_grid
    s = scene.motion_patches
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    lib = motionpatch.load_library(str(library))
    return engine.simulate(lib, engine.layout_from_cells(w, h, kinds, origin), s)


def joint_positions(result):
    """(C, F, J, 3) by NumPy forward kinematics of the runtime's output."""
    return np.stack([result.joint_positions(j) for j in range(len(result.joint_names))], axis=2)


def pose_errors(result, chars, frames):
    expect = joint_positions(result)
    names = list(result.joint_names)
    errs = []
    for f in frames:
        bpy.context.scene.frame_set(f + 1)
        for c, ob in enumerate(chars):
            heads = bone_heads(ob)
            got = np.array([tuple(heads[n]) for n in names])
            errs.append(np.linalg.norm(got - expect[c, f], axis=1))
    return np.concatenate(errs)


def own_keys(ob) -> int:
    ad = ob.animation_data
    if getattr(ad, "action_slot", None) is not None:
        bag = ad.action.layers[0].strips[0].channelbag(ad.action_slot)
        return sum(len(fc.keyframe_points) for fc in bag.fcurves)
    return sum(len(fc.keyframe_points) for fc in ad.action.fcurves)


def test_shared_bake_plays_the_runtime(blank, tile_library):
    s = setup(blank.scene, tile_library, 6)
    chars = bake_op()
    assert len(chars) == 6
    shared = bpy.data.actions[SHARED]
    for ob in chars:  # every character plays the one shared action through its strips
        ad = ob.animation_data
        assert ad.action is not shared and ad.action_blend_type == 'COMBINE'
        strips = [st for tr in ad.nla_tracks for st in tr.strips]
        assert strips and all(st.action == shared for st in strips)
    result = runtime(blank.scene, tile_library)
    frames = range(0, result.rotations.shape[1], 2)
    errs = pose_errors(result, chars, frames)
    assert np.percentile(errs, 99) <= 0.03 and errs.max() < 0.05, (np.percentile(errs, 99), errs.max())
    shared_own = sum(own_keys(o) for o in chars)

    s.bake_motion = 'HERO'
    hero = bake_op()
    assert SHARED not in bpy.data.actions  # re-bake replaced the shared crowd whole
    assert not any(o.animation_data.nla_tracks for o in hero)
    assert shared_own * 3 < sum(own_keys(o) for o in hero)


def test_shared_bake_without_tolerance_is_exact(blank, tile_library):
    """Tolerance 0: every correction and key kept, so what Blender evaluates
    is the runtime's pose to float32 rounding (the mechanism is exact)."""
    s = setup(blank.scene, tile_library, 3, duration=2.0)
    s.shared_tolerance = 0.0
    chars = bake_op()
    result = runtime(blank.scene, tile_library)
    errs = pose_errors(result, chars, range(result.rotations.shape[1]))
    assert errs.max() < 1e-3, errs.max()


def _object_curves(ob):
    ad = ob.animation_data
    bag = ad.action.layers[0].strips[0].channelbag(ad.action_slot) if getattr(ad, "action_slot", None) else ad.action
    return {(fc.data_path, fc.array_index): fc for fc in bag.fcurves if not fc.data_path.startswith("pose.")}


@pytest.mark.parametrize("motion", ['SHARED', 'HERO'])
def test_root_motion_is_on_the_object(blank, tile_library, motion):
    """The character object carries joint 0's ground projection and heading
    (keys thinned, far fewer than frames); the root bone only the rest, so
    the pose stays the runtime's (old bake: every object stood at the
    origin; hero bakes did until #13's last step)."""
    from motion_patches import root_motion
    setup(blank.scene, tile_library, 4, duration=4.0, motion=motion)
    chars = bake_op()
    result = runtime(blank.scene, tile_library)
    F = result.rotations.shape[1]
    want_xy = np.asarray(result.root_positions)[:, :, :2]
    want_heading = root_motion.heading(np.asarray(result.rotations)[:, :, 0])
    for c, ob in enumerate(chars):
        curves = _object_curves(ob)
        assert set(curves) == {("location", 0), ("location", 1), ("rotation_euler", 2)}
        assert all(len(fc.keyframe_points) < F / 3 for fc in curves.values()), [len(fc.keyframe_points)
                                                                               for fc in curves.values()]
        for f in range(0, F, 3):
            blank.scene.frame_set(f + 1)
            m = ob.matrix_world
            assert np.allclose(m.translation[:2], want_xy[c, f], atol=root_motion.OBJECT_LOCATION_TOLERANCE + 1e-4)
            assert abs(m.translation[2]) < 1e-6
            yaw = np.arctan2(m[1][0], m[0][0])
            off = (yaw - want_heading[c, f] + np.pi) % (2 * np.pi) - np.pi
            assert abs(off) <= root_motion.OBJECT_HEADING_TOLERANCE + 1e-4, (c, f, off)
    errs = pose_errors(result, chars, range(0, F, 2))
    assert np.percentile(errs, 99) <= 0.03 and errs.max() < 0.05, (np.percentile(errs, 99), errs.max())


def test_by_count_picks_hero_then_shared(blank, tile_library):
    s = setup(blank.scene, tile_library, 3, motion='AUTO', duration=1.0)
    s.hero_max = 3
    assert not any(o.animation_data.nla_tracks for o in bake_op())
    s.characters = 4
    assert all(o.animation_data.nla_tracks for o in bake_op())


def _user_data(scene):
    """The user's own armature with an action of theirs, and a mesh."""
    arm = bpy.data.armatures.new("UserRig")
    ob = bpy.data.objects.new("UserRig", arm)
    scene.collection.objects.link(ob)
    action = bpy.data.actions.new("UserAction")
    ob.animation_data_create().action = action
    ob.keyframe_insert("location", frame=1)
    mesh_ob = bpy.data.objects.new("UserMesh", bpy.data.meshes.new("UserMesh"))
    scene.collection.objects.link(mesh_ob)
    return {"objects": {"UserRig", "UserMesh"}, "action": "UserAction", "keys": _action_keys(action)}


def _action_keys(action):
    if hasattr(action, "layers") and len(action.layers):
        return sum(len(fc.keyframe_points) for st in action.layers[0].strips for bag in st.channelbags
                   for fc in bag.fcurves)
    return sum(len(fc.keyframe_points) for fc in action.fcurves)


def _counts():
    return tuple(len(getattr(bpy.data, a)) for a in ("objects", "actions", "armatures", "meshes", "collections"))


@pytest.mark.parametrize("motion", ['SHARED', 'HERO'])
def test_rebake_and_clear_with_user_data(blank, tile_library, motion):
    """Also for hero bakes: Clear after a re-bake used to leave the crowd's
    collection (reused by the re-bake but missing from its record)."""
    user = _user_data(blank.scene)
    setup(blank.scene, tile_library, 4, duration=1.0, motion=motion)  # the grid is the user's too
    before = _counts()
    first = bake_op()
    after_one = _counts()
    shared = 1 if motion == 'SHARED' else 0
    assert after_one[1] == before[1] + shared + len(first)  # the shared action + one own action each
    bake_op()
    assert _counts() == after_one  # re-bake replaces, never adds
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert _counts() == before
    assert SHARED not in bpy.data.actions and "Motion Patches Crowd" not in bpy.data.collections
    assert user["objects"] <= {o.name for o in bpy.data.objects}
    assert _action_keys(bpy.data.actions[user["action"]]) == user["keys"]
    assert bpy.data.objects["UserRig"].animation_data.action.name == user["action"]


def test_shared_crowd_survives_save_and_reopen(blank, tile_library, tmp_path):
    setup(blank.scene, tile_library, 3, duration=2.0)
    bake_op()
    result = runtime(blank.scene, tile_library)
    path = tmp_path / "crowd.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    errs = pose_errors(result, characters(), range(0, result.rotations.shape[1], 5))
    assert np.percentile(errs, 99) <= 0.03
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not characters() and SHARED not in bpy.data.actions


def test_cancelled_bake_leaves_the_old_crowd(blank, tile_library):
    """Closing the bake's generator half-way (Esc) removes what it made."""
    from motion_patches import bake, bake_shared
    from motionpatch.crowd_playback import simulate_played
    setup(blank.scene, tile_library, 3, duration=1.0)
    old = [o.name for o in bake_op()]
    before = _counts()
    lib = motionpatch.load_library(str(tile_library))
    result, played = simulate_played(
        motionpatch.Crowd(lib, motionpatch.Layout.grid(4, 4, "walkable"), characters=5, seed=1), 1.0)
    motion = bake.CrowdMotion(result.rotations, result.root_positions, result.fps, list(result.joint_names))
    rig = bake.rig_from_skeleton(blank, result.joint_names, result.parents, result.offsets)
    source = bake_shared.SharedSource(lib.motion.rotations, played, lib.motion.skeleton.pelvis)
    steps = bake_shared.bake_shared_steps(blank, motion, source, rig, bake.BakeOptions())
    assert next(steps) == (1, 5) and next(steps) == (2, 5)
    steps.close()
    bake.discard_fresh(rig)
    assert _counts() == before and [o.name for o in characters()] == old


def variations():
    from motion_patches import variation
    return [o[variation.PROPERTY] for o in characters()]


def test_variation_is_deterministic_per_seed(blank, tile_library):
    s = setup(blank.scene, tile_library, 12, duration=0.5, seed=5)
    bake_op()
    first = variations()
    for ob in characters():  # the meshes the shader renders carry it too
        assert all(m["mp_variation"] == ob["mp_variation"] for m in ob.children)
    bodies = [ob.children[0].data.name for ob in characters()]
    assert len(set(bodies)) >= 2  # both generated body variants are in the crowd
    bake_op()
    assert variations() == first
    assert [ob.children[0].data.name for ob in characters()] == bodies
    s.seed = 6
    bake_op()
    assert variations() != first
    assert all(0.0 <= v < 1.0 for v in first)
    from motion_patches import variation
    assert len({variation.palette_colour(v) for v in first}) >= 3
    mat = bpy.data.materials["MP Body"]
    attrs = [n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"]
    assert attrs and attrs[0].attribute_type == 'OBJECT' and attrs[0].attribute_name == "mp_variation"
    assert attrs[0].outputs["Fac"].is_linked


RENDER = r"""
import json, sys
if sys.argv[-1] == "bare":
    # A render node without the add-on or motionpatch: importing it fails.
    import importlib.abc
    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name.split(".")[0] in ("motionpatch", "motion_patches"):
                raise ImportError(f"{name} is not installed on this render node")
    sys.meta_path.insert(0, Block())
import bpy
blend, png, frame, mode = sys.argv[-4:]
if mode == "addon":
    sys.path.insert(0, ADDON_PARENT)
    import motion_patches
    motion_patches.register()
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
scene.frame_set(int(frame))
dg = bpy.context.evaluated_depsgraph_get()
verts = []
for ob in sorted(scene.objects, key=lambda o: o.name):
    if ob.type == 'MESH' and ob.name.startswith("MP_Character"):
        me = ob.evaluated_get(dg).to_mesh()
        verts.append([list(ob.matrix_world @ v.co) for v in me.vertices][:16])
scene.render.engine = 'CYCLES'
scene.cycles.samples = 2
scene.cycles.device = 'CPU'
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 64, 36, 100
scene.render.filepath = png
scene.render.image_settings.file_format = 'PNG'
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(png)
print("RESULT" + json.dumps({"verts": verts, "pixels": list(img.pixels[:])}))
if mode == "addon":
    motion_patches.unregister()
"""


def _render(tmp_path, blend, frame, mode, render=RENDER):
    """Render `blend` at `frame` in a new process (mode 'addon' or 'bare':
    neither the add-on nor motionpatch importable); `render` the script."""
    script = tmp_path / "render.py"
    link_parent = tmp_path / "addon_path"
    if not link_parent.exists():
        link_parent.mkdir()
        os.symlink(ADDON_DIR, link_parent / "motion_patches")
    script.write_text(render.replace("ADDON_PARENT", repr(str(link_parent))))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} if mode == "bare" else dict(os.environ)
    r = subprocess.run([sys.executable, str(script), str(blend), str(tmp_path / f"{mode}.png"), str(frame), mode],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    line = next(x for x in r.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[len("RESULT"):])


def test_baked_shot_renders_the_same_without_the_addon(blank, tile_library, tmp_path):
    """A render node with neither the add-on nor motionpatch sees the same
    deformed bodies and renders the same pixels."""
    setup(blank.scene, tile_library, 4, duration=2.0)
    bake_op()
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    blank.scene.collection.objects.link(cam)
    blank.scene.camera = cam
    cam.location, cam.rotation_euler = (3.2, -6.0, 4.0), (1.1, 0.0, 0.0)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    blank.scene.collection.objects.link(sun)
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    frame = 37
    with_addon = _render(tmp_path, blend, frame, "addon")
    bare = _render(tmp_path, blend, frame, "bare")
    assert len(with_addon["verts"]) == 4 and with_addon["verts"] == bare["verts"]
    assert np.array_equal(np.array(with_addon["pixels"]), np.array(bare["pixels"]))
    # And the bodies moved: the frame's deformed vertices are not the rest pose.
    bpy.context.scene.frame_set(1)
    assert np.ptp(np.array(with_addon["pixels"])) > 0


def _set_member(scene, result, name):
    """An armature with the library's bones and a mesh of its own parented to it."""
    from motion_patches import bake
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name=name)
    ob = bpy.data.objects.new(name, rig)
    scene.collection.objects.link(ob)
    mesh = bpy.data.meshes.new(name + "Mesh")
    mesh.from_pydata([(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0)], [], [(0, 1, 2)])
    mob = bpy.data.objects.new(name + "Mesh", mesh)
    scene.collection.objects.link(mob)
    mob.parent = ob
    return ob


@pytest.mark.parametrize("motion", ['SHARED', 'HERO'])
def test_character_set_assigns_armatures_by_weight(blank, tile_library, motion):
    """Two armatures with their own meshes, weights 1 : 3: every character
    plays the one variation.member picks (same per seed), in one crowd that
    Clear Crowd removes whole; poses are the runtime's on both."""
    from motion_patches import variation
    s = setup(blank.scene, tile_library, 12, motion=motion, seed=4, duration=2.0)
    result = runtime(blank.scene, tile_library)
    members = [_set_member(blank.scene, result, "RigA"), _set_member(blank.scene, result, "RigB")]
    for ob, w in zip(members, (1.0, 3.0)):
        row = s.character_set.add()
        row.armature, row.weight = ob, w
    before = _counts()

    def assignment():
        chars = characters()
        assert [o.name for o in chars] == [f"MP_Character_{c:03d}" for c in range(12)]
        meshes = [{m.data.name for m in o.children} for o in chars]
        assert all(len(m) == 1 for m in meshes), meshes
        return [["RigAMesh", "RigBMesh"].index(m.pop()) for m in meshes]

    bake_op()
    got = assignment()
    assert got == [variation.member(4, c, [1.0, 3.0]) for c in range(12)]
    assert 0 < sum(got) < 12
    if motion == 'SHARED':
        assert {"MP Library Motion", "MP Library Motion 2"} <= set(bpy.data.actions.keys())
    errs = pose_errors(result, characters(), range(0, result.rotations.shape[1], 4))
    assert np.percentile(errs, 99) <= 0.03, np.percentile(errs, 99)
    bake_op()
    assert assignment() == got  # re-bake: same seed, same armatures
    s.seed = 5
    bake_op()
    assert assignment() == [variation.member(5, c, [1.0, 3.0]) for c in range(12)] != got
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert _counts() == before and not characters()
    assert all(o.name in bpy.data.objects for o in members)


def test_character_set_without_weight_is_refused(blank, tile_library):
    s = setup(blank.scene, tile_library, 3, duration=1.0)
    row = s.character_set.add()
    result = runtime(blank.scene, tile_library)
    row.armature, row.weight = _set_member(blank.scene, result, "RigA"), 0.0
    before = _counts()
    with pytest.raises(RuntimeError, match="weights are all 0"):
        bpy.ops.motion_patches.bake_crowd()
    assert _counts() == before
