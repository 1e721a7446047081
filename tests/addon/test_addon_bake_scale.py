"""The shared bake at production size (issue #13): what it stores per
character and what its cost grows with.

Oracles: the runtime's output simulated again through the public API, with
and without foot locking, and its joint positions by NumPy forward
kinematics (CrowdResult.joint_positions); Blender's own evaluated bones."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bone_heads, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401


def setup(scene, library, characters, seed=3, duration=3.0):
    from motion_patches import layout_grid
    s = scene.motion_patches
    s.library_path = str(library)
    s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed, s.duration = characters, seed, duration
    s.bake_motion = 'SHARED'
    return s


def bake_op():
    before = {o.as_pointer() for o in bpy.data.objects}
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    return sorted((o for o in bpy.data.objects if o.as_pointer() not in before and o.type == 'ARMATURE'),
                  key=lambda o: o.name)


def simulate(scene, library, foot_lock: bool):
    """The crowd of the Crowd panel's settings, simulated through the public API."""
    from motion_patches import layout_grid
    s = scene.motion_patches
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    rows = [list(kinds[j * w:(j + 1) * w]) for j in range(h)]
    crowd = motionpatch.Crowd(motionpatch.load_library(str(library)),
                              motionpatch.Layout.grid(w, h, rows, origin=tuple(origin)),
                              characters=s.characters, seed=s.seed, avoidance_radius=s.avoidance_radius,
                              behaviour=s.behaviour, foot_lock=foot_lock)
    return crowd.simulate(s.duration)


def joint_positions(result):
    return np.stack([result.joint_positions(j) for j in range(len(result.joint_names))], axis=2)


def blender_positions(chars, names, frames):
    """(C, len(frames), J, 3) Blender's evaluated bone heads."""
    out = np.empty((len(chars), len(frames), len(names), 3))
    for i, f in enumerate(frames):
        bpy.context.scene.frame_set(f + 1)
        for c, ob in enumerate(chars):
            heads = bone_heads(ob)
            out[c, i] = [tuple(heads[n]) for n in names]
    return out


def own_curves(ob):
    ad = ob.animation_data
    if getattr(ad, "action_slot", None) is not None:
        return list(ad.action.layers[0].strips[0].channelbag(ad.action_slot).fcurves)
    return list(ad.action.fcurves)


def test_shared_bake_shows_the_locked_feet(blank, tile_library):
    """Foot locking (on by default) rewrites the legs; the shared bake keys
    that as corrections: where locking moves a joint by more than 2 cm,
    Blender's bone is within 3 cm (p99) of the locked pose, and nearer to it
    than to the unlocked one (a bake that played the library's legs would
    sit on the unlocked pose)."""
    setup(blank.scene, tile_library, 4, duration=4.0)
    chars = bake_op()
    locked = simulate(blank.scene, tile_library, True)
    free = simulate(blank.scene, tile_library, False)
    frames = list(range(0, locked.rotations.shape[1], 2))
    want, other = joint_positions(locked)[:, frames], joint_positions(free)[:, frames]
    moved = np.linalg.norm(want - other, axis=-1) > 0.02
    assert moved.sum() > 20, "foot locking changed no joint: the test shows nothing"
    got = blender_positions(chars, list(locked.joint_names), frames)
    to_locked = np.linalg.norm(got - want, axis=-1)[moved]
    to_free = np.linalg.norm(got - other, axis=-1)[moved]
    assert np.percentile(to_locked, 99) <= 0.03, np.percentile(to_locked, 99)
    assert np.mean(to_locked < to_free) > 0.95, np.mean(to_locked < to_free)


def test_corrections_have_no_w_curve(blank, tile_library):
    """The junction corrections are keyed as (1, x/w, y/w, z/w) and the
    constant w gets no curve (it used to carry about a fifth of the own
    keys); the root chain keeps all four. Keys are Bezier with FREE handles
    even when the user's preferences make new keys LINEAR. (The pose this
    evaluates to: test_addon_bake_shared's oracles.)"""
    prefs = bpy.context.preferences.edit
    old = prefs.keyframe_new_interpolation_type, prefs.keyframe_new_handle_type
    prefs.keyframe_new_interpolation_type, prefs.keyframe_new_handle_type = 'LINEAR', 'VECTOR'
    try:
        setup(blank.scene, tile_library, 3)
        chars = bake_op()
    finally:
        prefs.keyframe_new_interpolation_type, prefs.keyframe_new_handle_type = old
    skeleton = motionpatch.load_library(str(tile_library)).motion.skeleton
    chain, j = [0], int(skeleton.pelvis)  # joint 0 and the joints down to the pelvis
    while j > 0:
        chain.append(j)
        j = int(skeleton.parents[j])
    root_chain = {skeleton.joint_names[j] for j in chain}
    for ob in chars:
        by_bone = {}
        for fc in own_curves(ob):
            if fc.data_path.endswith("rotation_quaternion"):
                by_bone.setdefault(fc.data_path.split('"')[1], set()).add(fc.array_index)
        assert all(by_bone[b] == {0, 1, 2, 3} for b in root_chain), by_bone
        corrected = set(by_bone) - root_chain
        assert corrected and all(by_bone[b] == {1, 2, 3} for b in corrected), by_bone
    moving = [fc for ob in chars for fc in own_curves(ob) if len(fc.keyframe_points) > 2]
    assert moving
    for fc in moving:
        kp = fc.keyframe_points
        assert {k.interpolation for k in kp} == {'BEZIER'} and {k.handle_left_type for k in kp} == {'FREE'}


def test_first_bake_adopts_without_scanning_every_scene(blank, tile_library, monkeypatch):
    """The first bake of a scene looks for a crowd baked before records
    (crowd_record.legacy_crowd) in its own new collection: per object,
    Object.users_scene lists every object of every scene, which made the
    first bake of 10,000 characters quadratic. It must not be used, and an
    adopted crowd's object that another scene also holds stays the user's."""
    def scan(self):
        raise AssertionError("Object.users_scene walks every object of every scene")
    monkeypatch.setattr(bpy.types.Object, "users_scene", property(scan))
    setup(blank.scene, tile_library, 3, duration=1.0)
    first, second, third = bake_op()
    other = bpy.data.scenes.new("Other")
    other.collection.objects.link(second)
    record = blank.scene.motion_patches_crowd
    record.items.clear()
    record.bake_id = ""  # a file from before records
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    names = {o.name for o in bpy.data.objects}
    assert "MP_Character_000" not in names and "MP_Character_002" not in names
    assert second.name in names and second.name in other.objects
