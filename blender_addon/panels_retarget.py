"""Crowd > Retarget sub-panel: the library -> rig mapping of the crowd
character (retarget_mapping.py) and how the crowd plays on it."""
from __future__ import annotations

import bpy

from . import native, retarget_mapping


class MP_UL_mapping(bpy.types.UIList):
    """library joint -> rig bone, one row per humanoid role, flagged."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        rig = data.id_data
        row = layout.row(align=True)
        row.label(text=item.role.replace("_", " "), icon=retarget_mapping.STATUS_ICON.get(item.status, 'NONE'))
        row.label(text=item.library or "-")
        if item.role in retarget_mapping.CHAIN_ROLES or rig is None or rig.type != 'ARMATURE':
            row.prop(item, "bone", text="")
        else:
            row.prop_search(item, "bone", rig.data, "bones", text="")


class MP_PT_crowd_retarget(bpy.types.Panel):
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Motion Patches"
    bl_label = "Retarget"
    bl_idname = "MP_PT_crowd_retarget"
    bl_parent_id = "MP_PT_crowd"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        layout = self.layout
        ob = context.scene.motion_patches.character
        rt = context.scene.motion_patches_retarget
        if ob is None or ob.type != 'ARMATURE':
            layout.label(text="Pick a character armature above", icon='INFO')
            return
        col = layout.column()
        col.prop(rt, "root_path")
        row = col.row(align=True)
        row.prop(rt, "foot_ik")
        row.prop(rt, "place_on_floor")
        row = col.row(align=True)
        row.operator("motion_patches.mapping_auto", icon='AUTO')
        row.operator("motion_patches.mapping_clear", text="", icon='X')
        m = ob.motion_patches_mapping
        if not len(m.rows):
            col.label(text="No mapping: the bake maps automatically", icon='INFO')
        else:
            flagged = [r for r in m.rows if r.status != 'OK']
            col.label(text=f"{len(m.rows) - len(flagged)} mapped, {len(flagged)} to check")
            col.template_list("MP_UL_mapping", "", m, "rows", m, "active", rows=8)
            if 0 <= m.active < len(m.rows) and m.rows[m.active].note:
                col.label(text=m.rows[m.active].note, icon='QUESTION')
        box = col.box()
        box.label(text="Presets (user presets folder)")
        row = box.row(align=True)
        row.operator_context = 'EXEC_DEFAULT'  # straight to the named preset, no file browser
        row.prop(rt, "preset_name", text="")
        row.operator("motion_patches.mapping_save", text="Save", icon='FILE_TICK').filepath = ""
        row = box.row(align=True)
        row.operator_context = 'EXEC_DEFAULT'
        row.prop(rt, "preset", text="")
        row.operator("motion_patches.mapping_load", text="Load", icon='IMPORT').filepath = ""
        row = box.row(align=True)
        row.operator_context = 'INVOKE_DEFAULT'  # file browser: any path, e.g. next to the .blend
        row.operator("motion_patches.mapping_save", text="Save As...", icon='FILEBROWSER').filepath = ""
        row.operator("motion_patches.mapping_load", text="Open...", icon='FILEBROWSER').filepath = ""


classes = (MP_UL_mapping, MP_PT_crowd_retarget)


register, unregister = bpy.utils.register_classes_factory(classes)
