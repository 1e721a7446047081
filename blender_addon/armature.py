"""Armatures from skeletons, with the rest pose Blender's BVH importer builds.

The rules are io_anim_bvh's (import_bvh.read_bvh / bvh_node_dict2armature),
so an armature we import lines up bone for bone with File > Import > BVH:
  * heads at the joints' accumulated OFFSETs (file axes, times the scale);
  * tails at the End Site, else the only child's head, else the mean of the
    children's heads; a childless joint without End Site gets head + 0.1 x
    scale along file +Y, as does any tail closer than 0.001 x scale;
  * a bone is connected when it has no position channels and its head is
    exactly its parent's tail;
  * the bones are made in file axes, then the armature is rotated Y-up ->
    Z-up (the importer's transform_apply), so the object matrix stays identity
    and rolls come out as the importer's.
"""
from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from motionpatch import pose_math

from . import tags


@dataclass
class RestBone:
    name: str
    parent: int
    head: Vector  # file axes
    tail: Vector  # file axes
    connect: bool


def rest_bones(names, parents, offsets, end_sites, has_loc, scale: float = 1.0) -> list[RestBone]:
    """io_anim_bvh's head/tail rules on an already scaled skeleton."""
    n = len(names)
    heads: list[Vector] = []
    local_heads: list[Vector] = []
    for j in range(n):
        local = Vector(tuple(float(v) for v in offsets[j]))
        local_heads.append(local)
        heads.append(Vector(local) if parents[j] < 0 else heads[parents[j]] + local)
    children: list[list[int]] = [[] for _ in range(n)]
    for j in range(n):
        if parents[j] >= 0:
            children[parents[j]].append(j)
    tails: list[Vector] = []
    tails_local: list[Vector] = []
    for j in range(n):
        end = end_sites[j] if end_sites is not None else None
        if end is not None and np.all(np.isfinite(end)):
            e = Vector(tuple(float(v) for v in end))
            tail, tail_local = heads[j] + e, local_heads[j] + e
        elif not children[j]:
            tail, tail_local = Vector(heads[j]), Vector(local_heads[j])
        elif len(children[j]) == 1:
            c = children[j][0]
            tail, tail_local = Vector(heads[c]), local_heads[j] + local_heads[c]
        else:
            tw, tl = Vector((0.0, 0.0, 0.0)), Vector((0.0, 0.0, 0.0))
            for c in children[j]:
                tw += heads[c]
                tl += local_heads[c]
            k = 1.0 / len(children[j])
            tail, tail_local = tw * k, local_heads[j] + tl * k
        if (tail_local - local_heads[j]).length <= 0.001 * scale:
            tail_local.y += scale / 10
            tail.y += scale / 10
        tails.append(tail)
        tails_local.append(tail_local)

    lengths = [(local_heads[j] - tails_local[j]).length for j in range(n)]
    nonzero = [v for v in lengths if v]
    average = sum(nonzero) / len(nonzero) if nonzero else 0.1
    zero_area = set()
    for j in range(n):
        if (heads[j] - tails[j]).length < 0.001:
            p = parents[j]
            ofs = (local_heads[p] - tails_local[p]) if p >= 0 else Vector((0.0, 0.0, 0.0))
            if p >= 0 and ofs.length:
                tails[j] = tails[j] - ofs
            else:
                tails[j].y += average
            zero_area.add(j)
    bones = []
    for j in range(n):
        p = parents[j]
        connect = bool(p >= 0 and not has_loc[j] and p not in zero_area and tails_local[p] == local_heads[j])
        bones.append(RestBone(names[j], int(p), heads[j], tails[j], connect))
    return bones


def build_armature(context, name: str, bones: list[RestBone], collection=None, generated: bool = False,
                   make_active: bool = True):
    """A new armature object named `name` (object and data) in `collection`
    (default: the context's). The bones are made in a private scene, so the
    user's scene, selection, active object and modes are never touched and
    no active object is needed; `make_active` then makes the new object the
    active one where the view layer shows it (the importer's habit), unless
    the active object is in another mode than Object."""
    data = bpy.data.armatures.new(name)
    ob = bpy.data.objects.new(name, data)
    if generated:
        tags.tag(data)
        tags.tag(ob)
    try:
        add_edit_bones(ob, bones)
        (collection or context.collection or context.scene.collection).objects.link(ob)
    except BaseException:
        bpy.data.objects.remove(ob)
        bpy.data.armatures.remove(data)
        raise
    view_layer = context.view_layer
    current = view_layer.objects.active if view_layer is not None else None
    # Never while the user edits or poses another object: that mode stays theirs.
    if make_active and view_layer is not None and ob.name in view_layer.objects and (
            current is None or current.mode == 'OBJECT'):
        view_layer.objects.active = ob
    return ob


def build_armature_data(name: str, bones: list[RestBone], generated: bool = False):
    """New armature data with `bones` (no object uses it)."""
    data = bpy.data.armatures.new(name)
    ob = bpy.data.objects.new(name, data)
    try:
        add_edit_bones(ob, bones)
    finally:
        bpy.data.objects.remove(ob)
    if generated:
        tags.tag(data)
    return data


def add_edit_bones(ob, bones: list[RestBone]) -> None:
    """Create `bones` (file axes) in armature object `ob` (not linked to any
    scene yet), then rotate the data Y-up -> Z-up. Edit bones need Edit
    Mode, which needs the object in a view layer: a temporary scene of our
    own, removed afterwards whatever happens. Leaving Edit Mode builds the
    object's pose."""
    scene = bpy.data.scenes.new("MP_edit_bones")
    try:
        scene.collection.objects.link(ob)
        view_layer = scene.view_layers[0]
        view_layer.objects.active = ob
        with bpy.context.temp_override(scene=scene, view_layer=view_layer, active_object=ob, object=ob,
                                       edit_object=None, selected_objects=[ob], selected_editable_objects=[ob]):
            bpy.ops.object.mode_set(mode='EDIT')
            try:
                _fill_edit_bones(ob.data, bones)
            finally:
                bpy.ops.object.mode_set(mode='OBJECT')
    finally:
        bpy.data.scenes.remove(scene)  # unlinks `ob`, which stays
    ob.data.transform(Matrix(pose_math.Y_UP_TO_Z_UP.tolist()).to_4x4())


def _fill_edit_bones(data, bones: list[RestBone]) -> None:
    edit = []
    for b in bones:
        eb = data.edit_bones.new(b.name)
        eb.head = b.head
        eb.tail = b.tail
        edit.append(eb)
    for b, eb in zip(bones, edit):
        if b.parent >= 0:
            eb.parent = edit[b.parent]
            eb.use_connect = b.connect


def rest_matrices_file_axes(data, names) -> np.ndarray:
    """(J, 3, 3) Bone.matrix_local rotations in BVH file axes (undoing the
    Y-up -> Z-up rotation the armature was built with)."""
    g_inv = pose_math.Y_UP_TO_Z_UP.T
    out = np.empty((len(names), 3, 3))
    for j, n in enumerate(names):
        out[j] = g_inv @ np.array(data.bones[n].matrix_local.to_3x3())
    return out


def rest_heads(data, names) -> np.ndarray:
    """(J, 3) bone heads in armature space (Blender axes)."""
    return np.array([tuple(data.bones[n].head_local) for n in names])
