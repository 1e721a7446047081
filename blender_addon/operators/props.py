"""Props panel: suggest and line up patch boxes on prop takes, build prop
patches into the library, link placed objects to patches."""
from __future__ import annotations

import os

import bpy
import numpy as np
from bpy.props import EnumProperty, StringProperty

from .. import prop_boxes, prop_instances, tags
from ..native import NeedsNative


def _active_take(context):
    """The armature of the active object: itself, or the take of the active box."""
    ob = context.active_object
    if prop_boxes.is_box(ob):
        return ob.motion_patches_box.take
    if ob is not None and ob.type == 'ARMATURE':
        return ob
    return None


def _take_path(context, armature_ob):
    src = prop_boxes.source_of(context.scene.motion_patches, armature_ob)
    if src is None or not src.filepath:
        raise ValueError(f"'{armature_ob.name}' is not an imported motion source (import it in the Mocap panel)")
    return bpy.path.abspath(src.filepath)


class MP_OT_box_suggest(NeedsNative, bpy.types.Operator):
    """Propose a patch box from the active prop take's motion (where the feet rise onto a box, the pelvis drops
    to sit, the feet lift over an obstacle): an editable box, never used until you build"""
    bl_idname = "motion_patches.box_suggest"
    bl_label = "Suggest Box"
    bl_options = {'REGISTER', 'UNDO'}

    kind: EnumProperty(name="Kind", items=prop_instances.PATCH_KINDS, default='box')

    def execute(self, context):
        from .. import engine
        take = _active_take(context)
        if take is None:
            self.report({'ERROR'}, "Select the imported prop take (armature) to suggest a box for")
            return {'CANCELLED'}
        try:
            path = _take_path(context, take)
            engine.api()
            from motionpatch import props
            frame = prop_boxes.take_frame(context, take, path)
            db = props.load_prop_takes(path)
            s = props.suggest_box(db, 0, self.kind)
        except Exception as e:
            self.report({'ERROR'}, f"Suggest box failed: {e}")
            return {'CANCELLED'}
        b = s.box
        box = prop_boxes.new_box_object(context, f"MP Box {take.name}")
        prop_boxes.set_box_from_take(box, take, frame, (b.cx, b.cy, b.cz, b.sx, b.sy, b.sz, b.yaw))
        settings = box.motion_patches_box
        settings.take = take
        settings.kind = self.kind
        box["motion_patches_suggestion"] = s.notes
        prop_boxes.set_solids(box, s.solids, (b.sx, b.sy, b.sz))  # a step's levels, drawn by the overlay
        for o in context.selected_objects:
            o.select_set(False)
        box.select_set(True)
        context.view_layer.objects.active = box
        self.report({'INFO'}, f"Suggested {self.kind} box {b.format()} (check it against the path and feet): {s.notes}")
        return {'FINISHED'}


class MP_OT_take_path(NeedsNative, bpy.types.Operator):
    """Show the take's pelvis ground path and foot lows as a mesh (vertices, edges) to line the box up by eye"""
    bl_idname = "motion_patches.take_path"
    bl_label = "Show Take Path"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .. import engine
        take = _active_take(context)
        if take is None:
            self.report({'ERROR'}, "Select a prop take (armature) or a patch box with a take")
            return {'CANCELLED'}
        try:
            path = _take_path(context, take)
            engine.api()
            from motionpatch import props
            frame = prop_boxes.take_frame(context, take, path)
            tracks = props.body_tracks(props.load_prop_takes(path))
        except Exception as e:
            self.report({'ERROR'}, f"Show take path failed: {e}")
            return {'CANCELLED'}
        pelvis = np.asarray(tracks["pelvis_pos"], float).copy()
        pelvis[:, 2] = 0.0
        feet = np.asarray(tracks["foot_low"], float).reshape(-1, 3)
        still = np.asarray(tracks["still"], bool).reshape(-1)
        pts = np.concatenate([pelvis, feet[still]])
        # Pelvis path on the take's floor level (its lowest still foot).
        floor = float(np.percentile(feet[still][:, 2], 5)) if still.any() else 0.0
        pts[:len(pelvis), 2] = floor
        verts = [tuple(frame.to_armature(p)) for p in pts]
        edges = [(i, i + 1) for i in range(len(pelvis) - 1)]
        name = f"MP Path {take.name}"
        old = bpy.data.objects.get(name)
        if old is not None and tags.is_generated(old, "take_path"):
            bpy.data.objects.remove(old)
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata(verts, edges, [])
        ob = bpy.data.objects.new(name, mesh)
        tags.tag(ob, "take_path")
        tags.tag(mesh, "take_path")
        context.collection.objects.link(ob)
        ob.parent = take
        ob.matrix_parent_inverse = take.matrix_world.inverted() @ take.matrix_world
        ob.matrix_world = take.matrix_world.copy()
        self.report({'INFO'}, f"Path of {take.name}: {len(pelvis)} pelvis points, {int(still.sum())} still-foot points")
        return {'FINISHED'}


class MP_OT_build_props(NeedsNative, bpy.types.Operator):
    """Build a prop patch from every group of patch boxes (one patch per name) into the library file, next to
    the tiles (takes retargeted onto the library's skeleton when they play another)"""
    bl_idname = "motion_patches.build_props"
    bl_label = "Build Prop Patches"
    bl_options = {'REGISTER'}

    def execute(self, context):
        from .. import engine, prop_build
        settings = context.scene.motion_patches
        try:
            engine.api()
            groups = prop_build.gather(context)
            if not groups:
                raise ValueError("no patch boxes: mark or suggest a box on a prop take first")
            path = engine.library_abspath(settings)
            library = engine.api().load_library(path) if os.path.isfile(path) else None
            lib, summaries = prop_build.build(groups, library)
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            lib.save(path)  # atomic; any error above leaves the file as it was
        except Exception as e:
            self.report({'ERROR'}, f"Prop build failed: {e}")
            return {'CANCELLED'}
        context.scene.motion_patches_props.summary = prop_build.summary_text(summaries)
        prop_instances.remember_patches(context.scene, lib)
        self.report({'INFO'}, "Prop patches written: " + "; ".join(
            f"{s['name']} {s['entries']} entries, {s['connections']} connections, {s['removed']} removed"
            for s in summaries))
        return {'FINISHED'}


class MP_OT_link_prop(NeedsNative, bpy.types.Operator):
    """Link the selected objects to a library prop patch: each becomes a prop instance at its location and
    Z rotation (the patch box centre at the object's origin)"""
    bl_idname = "motion_patches.link_prop"
    bl_label = "Link to Patch"
    bl_options = {'REGISTER', 'UNDO'}

    patch: StringProperty(name="Patch", default="", description="Patch name (empty = the panel's choice)")

    def execute(self, context):
        from .. import engine
        name = self.patch or context.scene.motion_patches_props.link_patch
        obs = [o for o in context.selected_objects if not prop_boxes.is_box(o) and o.type != 'ARMATURE']
        if not obs:
            self.report({'ERROR'}, "Select the prop objects to link (not patch boxes or armatures)")
            return {'CANCELLED'}
        if not name:
            self.report({'ERROR'}, "Choose the patch to link to")
            return {'CANCELLED'}
        path = engine.library_abspath(context.scene.motion_patches)
        try:
            if not os.path.isfile(path):
                raise ValueError(f"no library at {path}: build the prop patches first")
            lib = engine.api().load_library(path)
            row = lib.patch(prop_instances.patch_index(lib, name, "Link to Patch")).kind != "prop"
        except Exception as e:
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        for o in obs:
            link = o.motion_patches_prop
            if link.patch != name:  # newly linked: the patch kind's capacity (a row holds anyone, a seat one)
                link.capacity = 0 if row else 1
            link.patch = name
        self.report({'INFO'}, f"Linked {len(obs)} object(s) to patch '{name}'")
        return {'FINISHED'}


class MP_OT_unlink_prop(bpy.types.Operator):
    """Unlink the selected objects from their prop patches"""
    bl_idname = "motion_patches.unlink_prop"
    bl_label = "Unlink"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        n = 0
        for o in context.selected_objects:
            if prop_instances.is_linked(o):
                o.motion_patches_prop.patch = ""
                n += 1
        self.report({'INFO'}, f"Unlinked {n} object(s)")
        return {'FINISHED'}


classes = (MP_OT_box_suggest, MP_OT_take_path, MP_OT_build_props, MP_OT_link_prop, MP_OT_unlink_prop)
