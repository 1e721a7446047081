"""Which data-blocks are a scene's crowd: the scene's own record, not tags.

Every bake writes, on the scene it ran in (`Scene.motion_patches_crowd`), a
bake id and the exact data-blocks it made (objects, actions, armatures,
meshes, its collection), each by an ID pointer plus the name it had when the
bake ended. Clear Crowd and the next bake of THAT scene remove only those;
other scenes' crowds are other records.

Custom properties cannot tell ownership: a user's duplicate (Shift+D) of a
baked character copies them. A pointer can: the duplicate is a new ID the
record does not point to. Rule: a data-block is the crowd's while the record
points to it AND it still has the recorded name; renaming one (or
duplicating it, which renames the copy) makes it the user's, and no bake or
clear will touch it again. Data (actions, armatures, meshes) is removed only
when nothing else uses it, so a kept character keeps its action and rig.
A Full Copy of a scene copies the record with pointers remapped to the
copies, whose names differ: the copy's crowd is the user's.
"""
from __future__ import annotations

import re
import uuid

import bpy

from . import tags

#: Name of the collection every crowd bake goes into (one per scene).
CROWD_COLLECTION = "Motion Patches Crowd"
#: Names the bake gives characters and their meshes (legacy adoption only).
_BAKED_NAME = re.compile(r"^MP_Character_\d{3}(_.+)?$")

#: The crowd's non-object IDs by type, and where they live (removed in this order).
_DATA = ((bpy.types.Action, "actions"), (bpy.types.Armature, "armatures"), (bpy.types.NodeTree, "node_groups"),
         (bpy.types.Mesh, "meshes"))


class MP_CrowdItem(bpy.types.PropertyGroup):
    # The pointer counts as a user of the ID: `forget` drops it before
    # removal is decided on user counts.
    idblock: bpy.props.PointerProperty(type=bpy.types.ID)
    baked_name: bpy.props.StringProperty(description="The data-block's name when the bake ended")


class MP_CrowdRecord(bpy.types.PropertyGroup):
    bake_id: bpy.props.StringProperty(
        description="Id of the last bake in this scene ('' = never baked with a record: see legacy_crowd)")
    items: bpy.props.CollectionProperty(type=MP_CrowdItem)


def record_of(scene) -> MP_CrowdRecord:
    return scene.motion_patches_crowd


def owned(scene) -> list:
    """The data-blocks that are this scene's crowd (see the module rule)."""
    out = []
    for item in record_of(scene).items:
        idb = item.idblock
        if idb is not None and idb.name == item.baked_name:
            out.append(idb)
    return out


def owned_collection(scene):
    """The crowd's collection of this scene, if it still has one."""
    return next((i for i in owned(scene) if isinstance(i, bpy.types.Collection)), None)


def exists(idblock) -> bool:
    """False for None and for an ID already removed (its Python object stays)."""
    if idblock is None:
        return False
    try:
        idblock.name
    except ReferenceError:
        return False
    return True


def forget(scene) -> list:
    """Empty the record; returns what it owned (the pointers no longer count
    as users, so `remove` can judge user counts)."""
    ids = owned(scene) if record_of(scene).bake_id else legacy_crowd(scene)
    record_of(scene).items.clear()  # bake_id stays: this scene is managed by its record from now on
    return ids


def legacy_crowd(scene) -> list:
    """The crowd of a scene baked before records existed (only tags): the
    tagged collection linked to this scene, its tagged objects that are in
    no other scene and still have a baked name (a Shift+D copy is `.001`, a
    renamed one has the user's name), and their tagged data."""
    out = []
    elsewhere = None  # pointers of the objects other scenes hold, once (Object.users_scene is O(objects) a call)
    for coll in scene.collection.children:
        if not (tags.is_generated(coll, "bake") and coll.name.startswith(CROWD_COLLECTION)):
            continue
        out.append(coll)
        if elsewhere is None:
            elsewhere = {o.as_pointer() for s in bpy.data.scenes if s != scene for o in s.objects}
        for ob in coll.objects:
            if tags.is_generated(ob, "bake") and ob.as_pointer() not in elsewhere and _BAKED_NAME.match(ob.name):
                out.append(ob)
                action = ob.animation_data.action if ob.animation_data else None
                out += [d for d in (ob.data, action) if d is not None and tags.is_generated(d, "bake")]
    unique = {i.as_pointer(): i for i in out}
    return list(unique.values())


def remove(ids, keep=()) -> int:
    """Remove the objects in `ids`, then its actions, armatures and meshes
    nothing else uses, then its collections left empty. `keep`: IDs never
    removed (the new crowd, during a swap). Returns the objects removed."""
    keep_ptrs = {k.as_pointer() for k in keep if exists(k)}
    ids = [i for i in ids if exists(i) and i.as_pointer() not in keep_ptrs]
    objects = [i for i in ids if isinstance(i, bpy.types.Object)]
    for ob in objects:
        bpy.data.objects.remove(ob)
    for id_type, attr in _DATA:
        for idb in [i for i in ids if isinstance(i, id_type)]:
            if idb.users == 0:
                getattr(bpy.data, attr).remove(idb)
    for c in [i for i in ids if isinstance(i, bpy.types.Collection)]:
        if len(c.objects) == 0 and len(c.children) == 0:
            bpy.data.collections.remove(c)
    return len(objects)


def write(scene, ids) -> str:
    """Make `ids` this scene's crowd record (names as they are now)."""
    record = record_of(scene)
    record.items.clear()
    record.bake_id = uuid.uuid4().hex
    for idb in ids:
        item = record.items.add()
        item.idblock = idb
        item.baked_name = idb.name
    return record.bake_id


classes = (MP_CrowdItem, MP_CrowdRecord)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.motion_patches_crowd = bpy.props.PointerProperty(type=MP_CrowdRecord)


def unregister():
    del bpy.types.Scene.motion_patches_crowd
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
