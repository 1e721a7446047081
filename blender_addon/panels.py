"""The "Motion Patches" sidebar tab of the 3D viewport."""
from __future__ import annotations

import bpy

from . import native


class MP_UL_sources(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.prop(item, "use", text="")
        row.label(text=item.name, icon='ARMATURE_DATA')
        row.prop(item, "motion_type", text="")
        row.prop(item, "style", text="")
        row.label(text=f"{item.frame_count} f")


class _Panel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Motion Patches"


class MP_PT_mocap(_Panel, bpy.types.Panel):
    bl_label = "Mocap"
    bl_idname = "MP_PT_mocap"

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        s = context.scene.motion_patches
        col = self.layout.column()
        row = col.row(align=True)
        row.prop(s, "import_guess_units")
        row.prop(s, "rotate_mode", text="")
        sub = col.column(align=True)
        sub.enabled = not s.import_guess_units
        sub.prop(s, "import_scale")
        sub.prop(s, "position_mode")
        col.operator("motion_patches.import_bvh", icon='IMPORT')
        row = col.row()
        row.template_list("MP_UL_sources", "", s, "sources", s, "active_source", rows=4)
        row.operator("motion_patches.source_remove", text="", icon='X')
        if 0 <= s.active_source < len(s.sources):
            src = s.sources[s.active_source]
            guessed = f"{src.guessed_scale:.4g} m per unit" if src.guessed_scale > 0 else "not guessed"
            col.label(text=f"Units: {guessed}; imported at scale {src.import_scale:.4g}")


class MP_PT_patches(_Panel, bpy.types.Panel):
    bl_label = "Patches"
    bl_idname = "MP_PT_patches"

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        s = context.scene.motion_patches
        col = self.layout.column()
        col.operator("motion_patches.mark_patch_box", icon='MESH_CUBE')
        col.prop(s, "guess_units")
        sub = col.row()
        sub.enabled = not s.guess_units
        sub.prop(s, "unit_scale")
        col.prop(s, "tile_size")
        col.prop(s, "library_path")
        if s.building:
            if hasattr(col, "progress"):
                col.progress(factor=s.build_progress, type='BAR', text=s.build_stage)
            else:
                col.label(text=f"{s.build_stage}: {s.build_progress * 100:.0f}%")
            col.operator("motion_patches.build_cancel", icon='CANCEL')
        else:
            col.operator("motion_patches.build", icon='PLAY')
        if s.summary:
            for part in s.summary.split(", "):
                col.label(text=part)


class MP_PT_layout(_Panel, bpy.types.Panel):
    bl_label = "Layout"
    bl_idname = "MP_PT_layout"

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        s = context.scene.motion_patches
        col = self.layout.column()
        row = col.row(align=True)
        row.prop(s, "grid_width")
        row.prop(s, "grid_height")
        col.operator("motion_patches.grid_create", icon='MESH_GRID')
        col.prop(s, "grid_object")
        row = col.row(align=True)
        for kind in ("walkable", "forbidden", "empty"):
            row.operator("motion_patches.grid_paint", text=kind.capitalize()).kind = kind
        row = col.row(align=True)
        row.prop(s, "paint_tile", text="")
        row.operator("motion_patches.grid_paint_tile", text="Paint Tile Type").tile = s.paint_tile
        col.prop(s, "show_overlay")


class MP_PT_crowd(_Panel, bpy.types.Panel):
    bl_label = "Crowd"
    bl_idname = "MP_PT_crowd"

    def draw(self, context):
        if native.draw_failure(self.layout):  # the native module did not load: say why, nothing else
            return
        s = context.scene.motion_patches
        col = self.layout.column()
        for name in ("characters", "seed", "duration", "behaviour"):
            col.prop(s, name)
        if s.behaviour == 'goal':
            col.prop(s, "goal_object")
        col.prop(s, "avoidance_radius")
        col.prop(s, "segment_turns")
        row = col.row(align=True)  # a share of the crowd starts on one tile type (e.g. the running lane)
        row.prop(s, "start_tile_type")
        row.prop(s, "start_share")
        col.prop(s, "character")
        box = col.box()
        box.label(text="Character set (by weight; empty = Character)")
        for k, member in enumerate(s.character_set):
            row = box.row(align=True)
            row.prop(member, "armature", text="")
            row.prop(member, "weight")
            row.operator("motion_patches.character_set_remove", text="", icon='X').index = k
        box.operator("motion_patches.character_set_add", icon='ADD')
        row = box.row(align=True)
        row.operator("motion_patches.library_rig", icon='ARMATURE_DATA')
        row.operator("motion_patches.add_body", icon='OUTLINER_OB_MESH')
        box = col.box()
        box.label(text="Walking styles (by weight; empty = the layout's tiles)")
        for k, member in enumerate(s.style_weights):
            row = box.row(align=True)
            row.prop(member, "style", text="")
            row.prop(member, "weight")
            row.operator("motion_patches.style_weight_remove", text="", icon='X').index = k
        box.operator("motion_patches.style_weight_add", icon='ADD')
        col.prop(s, "body_mesh")
        col.prop(s, "bake_motion")
        row = col.row(align=True)
        row.prop(s, "hero_max")
        row.prop(s, "shared_tolerance")
        row = col.row(align=True)
        row.prop(s, "lod_distance")
        row.prop(s, "lod_ratio")
        row = col.row(align=True)
        row.prop(s, "lod_far")
        row.prop(s, "lod_pose_step")
        col.prop(s, "lod_auto_above")
        row = col.row(align=True)
        row.prop(s, "frame_step")
        row.prop(s, "tolerance")
        row = col.row(align=True)
        row.operator("motion_patches.bake_crowd", icon='RENDER_ANIMATION')
        row.operator("motion_patches.clear_crowd", text="", icon='TRASH')
        row = col.row(align=True)
        row.operator("motion_patches.export_usd", icon='EXPORT')
        row.operator("motion_patches.farm_job", icon='NETWORK_DRIVE')
        if s.bake_info:  # what the last bake made and what Auto picked
            col.label(text=s.bake_info, icon='INFO')


classes = (MP_UL_sources, MP_PT_mocap, MP_PT_patches, MP_PT_layout, MP_PT_crowd)


register, unregister = bpy.utils.register_classes_factory(classes)
