"""The Props panel of the Motion Patches tab: patch boxes on prop takes,
building prop patches into the library, placed props linked to patches."""
from __future__ import annotations

import bpy

from . import native, prop_boxes, prop_instances


class MP_PT_props(bpy.types.Panel):
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Motion Patches"
    bl_label = "Props"
    bl_idname = "MP_PT_props"

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        ps = context.scene.motion_patches_props
        ob = context.active_object
        col = self.layout.column()
        box = col.box()
        box.label(text="Patch boxes (on prop takes)", icon='MESH_CUBE')
        row = box.row(align=True)
        row.operator("motion_patches.box_suggest", icon='LIGHT')
        row.operator("motion_patches.mark_patch_box", text="Mark")
        if prop_boxes.is_box(ob):
            b = ob.motion_patches_box
            box.prop(b, "take")
            box.prop(b, "kind")
            box.prop(b, "patch_name")
            box.prop(b, "margin")
            if b.kind == 'extensible':
                row = box.row(align=True)
                row.prop(b, "spacing")
                row.prop(b, "width")
        box.operator("motion_patches.take_path", icon='CURVE_PATH')
        box.operator("motion_patches.build_props", icon='PLAY')
        for line in filter(None, ps.summary.split(";")):
            box.label(text=line)
        box = col.box()
        box.label(text="Placed props", icon='LINKED')
        if len(ps.patches):
            box.prop_search(ps, "link_patch", ps, "patches", icon='MESH_CUBE')
        else:
            box.prop(ps, "link_patch")
        row = box.row(align=True)
        row.operator("motion_patches.link_prop", icon='LINKED')
        row.operator("motion_patches.unlink_prop", icon='UNLINKED')
        if ob is not None and prop_instances.is_linked(ob):
            link = ob.motion_patches_prop
            box.label(text=f"{ob.name} -> {link.patch}")
            box.prop(link, "periods")
            box.prop(link, "capacity")
            box.prop(link, "use_probability")
        box.prop(ps, "connect_threshold")
        box.prop(ps, "stay_seconds")
        box.prop(ps, "show_paths", text="Overlay: take paths and placed props")


classes = (MP_PT_props,)


register, unregister = bpy.utils.register_classes_factory(classes)
