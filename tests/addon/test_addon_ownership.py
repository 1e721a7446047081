"""The add-on owns only its own data, per scene (issue #18): Bake / Clear
Crowd touch only the crowd of the scene they run in, nothing is removed
before the new bake has succeeded, characters the user duplicated or
renamed are the user's, and baking works in any scene state.

Through the operators on a real walking tile (addon_props_fixtures' Bandai
library, built once per process)."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bone_heads, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401


def bake_op():
    """Run Bake Crowd; returns the characters it made (armature objects that
    were not there before, by name): the oracle needs no add-on code."""
    before = {o.as_pointer() for o in bpy.data.objects}
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    return sorted((o for o in bpy.data.objects if o.as_pointer() not in before and o.type == 'ARMATURE'),
                  key=lambda o: o.name)


def alive(ob) -> bool:
    try:
        return bpy.data.objects.get(ob.name) == ob
    except ReferenceError:  # removed
        return False


def setup_scene(scene, library, characters):
    """Library, a 3 x 3 walkable grid and crowd settings on `scene`, shown in the window."""
    from motion_patches import layout_grid
    bpy.context.window.scene = scene
    s = scene.motion_patches
    s.library_path = str(library)
    s.grid_object = layout_grid.create_grid(bpy.context, 3, 3, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed, s.duration = characters, 3, 1.0
    return s


def snapshot_of(characters):
    """What a crowd is, to compare before/after: names, pointers, actions
    and their key counts, scene membership."""
    out = []
    for ob in characters:
        action = ob.animation_data.action
        keys = sum(len(fc.keyframe_points) for fc in _fcurves(ob))
        out.append((ob.name, ob.as_pointer(), action.name, action.as_pointer(), keys,
                    tuple(sorted(s.name for s in ob.users_scene))))
    return out


def _fcurves(ob):
    ad = ob.animation_data
    if hasattr(ad, "action_slot") and ad.action_slot is not None:
        from bpy_extras import anim_utils
        bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
        return list(bag.fcurves) if bag is not None else []
    return list(ad.action.fcurves)


def counts():
    return tuple(len(getattr(bpy.data, a)) for a in ("objects", "actions", "armatures", "meshes", "collections"))


@pytest.fixture
def scene_a(blank, tile_library):
    """The first scene with a baked crowd of two; returns (scene, characters)."""
    a = blank.scene
    setup_scene(a, tile_library, 2)
    chars = bake_op()
    assert len(chars) == 2
    return a, chars


def test_bake_and_clear_touch_only_their_own_scene(scene_a, tile_library):
    a, a_chars = scene_a
    a_before = snapshot_of(a_chars)
    b = bpy.data.scenes.new("Other")
    setup_scene(b, tile_library, 3)
    b_chars = bake_op()
    assert len(b_chars) == 3 and all(map(alive, a_chars)) and snapshot_of(a_chars) == a_before
    assert all(s[5] == ("Other",) for s in snapshot_of(b_chars))  # B's characters are in B only
    b_chars2 = bake_op()  # re-bake B: replaces B's crowd only
    assert len(b_chars2) == 3 and not any(map(alive, b_chars)) and snapshot_of(a_chars) == a_before
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}  # clear B
    assert not any(map(alive, b_chars2)) and snapshot_of(a_chars) == a_before
    bpy.context.window.scene = a
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not any(map(alive, a_chars))
    assert not [o for o in bpy.data.objects if o.get("motion_patches_generated")]


def _fail_on_second_character(monkeypatch):
    """Bakes of two characters that fail late, after the first character is
    complete (any failure: out of memory, a bad rig, a bug): every second
    curve write raises."""
    from motion_patches import bake
    real, calls = bake.write_curves, []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) % 2 == 0:
            raise RuntimeError("injected failure")
        return real(*args, **kwargs)
    monkeypatch.setattr(bake, "write_curves", failing)


def test_failed_bake_leaves_every_crowd_as_it_was(scene_a, tile_library, monkeypatch):
    a, a_chars = scene_a
    a_before, data_before = snapshot_of(a_chars), counts()
    _fail_on_second_character(monkeypatch)
    with pytest.raises(RuntimeError, match="injected failure"):
        bpy.ops.motion_patches.bake_crowd()
    assert all(map(alive, a_chars)) and snapshot_of(a_chars) == a_before and counts() == data_before
    # The same in another scene: A's crowd is not B's to delete.
    b = bpy.data.scenes.new("Other")
    setup_scene(b, tile_library, 2)
    data_before = counts()
    with pytest.raises(RuntimeError, match="injected failure"):
        bpy.ops.motion_patches.bake_crowd()
    assert all(map(alive, a_chars)) and snapshot_of(a_chars) == a_before and counts() == data_before
    monkeypatch.undo()
    bpy.context.window.scene = a
    chars = bake_op()  # a bake after a failed one is clean and takes the same names
    assert [o.name for o in chars] == [s[0] for s in a_before] and not any(map(alive, a_chars))


def test_users_duplicate_and_renamed_character_are_the_users(scene_a):
    a, (first, second) = scene_a
    for o in a.objects:
        o.select_set(o == first)
    bpy.context.view_layer.objects.active = first
    assert bpy.ops.object.duplicate() == {'FINISHED'}  # Shift+D: copies the custom properties too
    dup = bpy.context.view_layer.objects.active
    assert dup != first and dup.get("motion_patches_generated")
    second.name = "Hero"
    kept = {"duplicate": dup, "renamed": second}
    actions = {k: o.animation_data.action for k, o in kept.items()}
    keys = {k: sum(len(fc.keyframe_points) for fc in _fcurves(o)) for k, o in kept.items()}
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not alive(first)  # the crowd's own character is gone
    for k, o in kept.items():
        assert alive(o), k
        assert o.animation_data.action == actions[k], k
        assert sum(len(fc.keyframe_points) for fc in _fcurves(o)) == keys[k] > 0, k
        assert o.data is not None and len(o.data.bones) > 10, k
    # They still play: the evaluated pose changes over the frames.
    heads = []
    for f in (1, 20):
        a.frame_set(f)
        heads.append(np.array([tuple(v) for v in bone_heads(second).values()]))
    assert np.abs(heads[0] - heads[1]).max() > 0.05
    assert len(bake_op()) == 2 and all(map(alive, kept.values()))


def test_bake_for_a_scene_the_window_does_not_show(scene_a, tile_library):
    """A script baking scene B (context override, B has no active object)
    while the window shows A: old code failed in mode_set after clearing."""
    a, a_chars = scene_a
    a_before = snapshot_of(a_chars)
    b = bpy.data.scenes.new("Other")
    setup_scene(b, tile_library, 2)
    bpy.context.window.scene = a
    assert b.view_layers[0].objects.active is None
    with bpy.context.temp_override(scene=b):
        b_chars = bake_op()
    assert len(b_chars) == 2 and snapshot_of(a_chars) == a_before
    assert all(s[5] == ("Other",) for s in snapshot_of(b_chars))


@pytest.mark.parametrize("mode", ['EDIT', 'POSE'])
def test_bake_keeps_the_users_mode_and_active_object(scene_a, mode):
    """The user is editing their own mesh (or posing their rig): the bake
    neither needs nor changes the active object or its mode."""
    a, a_chars = scene_a
    if mode == 'EDIT':
        mesh = bpy.data.meshes.new("UserMesh")
        mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
        user = bpy.data.objects.new("UserMesh", mesh)
    else:
        user = a_chars[0].copy()  # a rig of the user's own
        user.name = "UserRig"
        user.data = user.data.copy()
    a.collection.objects.link(user)
    bpy.context.view_layer.objects.active = user
    user.select_set(True)
    assert bpy.ops.object.mode_set(mode=mode) == {'FINISHED'}
    assert len(bake_op()) == 2
    assert bpy.context.view_layer.objects.active == user and user.mode == mode and alive(user)
    bpy.ops.object.mode_set(mode='OBJECT')


def test_crowd_survives_save_and_reopen(scene_a, tmp_path):
    """The scene's record is saved with the .blend: Clear after reopening
    still finds the crowd."""
    names = [o.name for o in scene_a[1]]
    path = tmp_path / "crowd.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    assert all(bpy.data.objects.get(n) for n in names)
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not [n for n in names if bpy.data.objects.get(n)]


def test_undo_of_a_rebake_brings_back_the_old_crowd_and_its_record(scene_a):
    """Undo restores the old crowd and the record listing it: Clear after
    the undo removes exactly the old crowd. (Headless, the steps an UNDO
    operator gets in the UI are pushed by hand.)"""
    names = [o.name for o in scene_a[1]]
    bpy.ops.ed.undo_push(message="first bake")
    new = [o.name for o in bake_op()]
    assert new == names  # same names, new objects
    bpy.ops.ed.undo_push(message="Bake Crowd")
    bpy.ops.ed.undo()
    from motion_patches import crowd_record
    scene = bpy.context.scene
    owned = sorted(i.name for i in crowd_record.owned(scene)
                   if isinstance(i, bpy.types.Object) and i.type == 'ARMATURE')
    assert owned == names
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not [n for n in names if bpy.data.objects.get(n)]
    assert not [o for o in bpy.data.objects if o.get("motion_patches_generated")]


def test_full_copy_of_a_scene_holds_the_users_copy_of_the_crowd(scene_a):
    """Scene > New > Full Copy copies the crowd (and the record, pointing to
    the copies under other names): the copies are the user's; baking or
    clearing either scene leaves the other's characters alone."""
    a, a_chars = scene_a
    assert bpy.ops.scene.new(type='FULL_COPY') == {'FINISHED'}
    b = bpy.context.window.scene
    assert b != a
    copies = sorted((o for o in b.objects if o.type == 'ARMATURE' and o not in a_chars), key=lambda o: o.name)
    assert len(copies) == 2
    b_chars = bake_op()
    assert len(b_chars) == 2 and all(map(alive, copies)) and all(map(alive, a_chars))
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not any(map(alive, b_chars)) and all(map(alive, copies)) and all(map(alive, a_chars))
    bpy.context.window.scene = a
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not any(map(alive, a_chars)) and all(map(alive, copies))


def test_crowd_baked_before_records_is_adopted_but_not_the_users_copy(scene_a):
    """A .blend baked by the tag-only add-on has no record: Clear still
    removes that crowd (tagged, in this scene only, baked names) and keeps
    the user's Shift+D copy."""
    a, (first, second) = scene_a
    for o in a.objects:
        o.select_set(o == first)
    bpy.context.view_layer.objects.active = first
    assert bpy.ops.object.duplicate() == {'FINISHED'}
    dup = bpy.context.view_layer.objects.active
    record = a.motion_patches_crowd
    record.items.clear()
    record.bake_id = ""  # what a file from before the record looks like
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert not alive(first) and not alive(second) and alive(dup) and dup.animation_data.action
    assert not [o for o in bpy.data.objects if o.get("motion_patches_generated") and o != dup]
