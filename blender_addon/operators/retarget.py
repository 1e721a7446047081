"""Crowd > Retarget panel: fill, save and load the library -> rig mapping of
the crowd character. Every operator checks its input before changing
anything and is undoable."""
from __future__ import annotations

import os

import bpy
from bpy.props import StringProperty

from ..native import NeedsNative


def character(context):
    ob = context.scene.motion_patches.character
    if ob is None or ob.type != 'ARMATURE':
        raise ValueError("pick the character armature in the Crowd panel first")
    return ob


def library_skeleton(context):
    from .. import retarget_rig
    return retarget_rig.library_skeleton(context)


class _MappingOperator:
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        try:
            message = self.run(context)
        except Exception as e:  # core errors are MotionPatchError; ours ValueError
            self.report({'ERROR'}, f"{self.bl_label} failed: {e}")
            return {'CANCELLED'}
        self.report({'INFO'}, message)
        return {'FINISHED'}


class MP_OT_mapping_auto(NeedsNative, _MappingOperator, bpy.types.Operator):
    """Map the library skeleton onto the character armature from joint names and the hierarchy"""
    bl_idname = "motion_patches.mapping_auto"
    bl_label = "Auto Map"

    def run(self, context):
        from .. import retarget_mapping, retarget_rig
        ob = character(context)
        skeleton = library_skeleton(context)
        mapping = retarget_rig.auto_mapping(skeleton, ob)
        retarget_mapping.write_rows(ob, mapping)
        rows = ob.motion_patches_mapping.rows
        flagged = sum(r.status != 'OK' for r in rows)
        return f"Mapped {len(rows) - flagged} of {len(rows)} roles onto '{ob.name}' ({flagged} to check)"


def _resolve(path: str, name: str) -> str:
    from .. import retarget_mapping
    if path:
        return bpy.path.abspath(path)
    return retarget_mapping.preset_path(name)


class MP_OT_mapping_save(NeedsNative, _MappingOperator, bpy.types.Operator):
    """Save the character's mapping as JSON (a preset in the user presets folder, or the chosen file)"""
    bl_idname = "motion_patches.mapping_save"
    bl_label = "Save Mapping"

    filepath: StringProperty(name="File", subtype='FILE_PATH', default="",
                             description="Mapping file; empty = the preset named in the panel")
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})

    def invoke(self, context, event):
        if not self.filepath:
            from .. import retarget_mapping
            self.filepath = retarget_mapping.preset_path(context.scene.motion_patches_retarget.preset_name)
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context):
        from .. import retarget_mapping
        ob = character(context)
        mapping = retarget_mapping.read_rows(ob)
        if mapping is None:
            raise ValueError(f"'{ob.name}' has no mapping yet: press Auto Map first")
        retarget_mapping.check_rows(ob)
        path = _resolve(self.filepath, context.scene.motion_patches_retarget.preset_name)
        mapping.save(path)
        return f"Saved mapping of '{ob.name}' to {path}"


class MP_OT_mapping_load(NeedsNative, _MappingOperator, bpy.types.Operator):
    """Load a mapping JSON onto the character (checked against the library skeleton and the armature first)"""
    bl_idname = "motion_patches.mapping_load"
    bl_label = "Load Mapping"

    filepath: StringProperty(name="File", subtype='FILE_PATH', default="",
                             description="Mapping file; empty = the preset picked in the panel")
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})

    def invoke(self, context, event):
        from .. import retarget_mapping
        self.filepath = self.filepath or retarget_mapping.preset_folder(create=True) + os.sep
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def run(self, context):
        from .. import retarget_mapping, retarget_rig
        ob = character(context)
        path = _resolve(self.filepath, context.scene.motion_patches_retarget.preset)
        loaded = retarget_rig.load_mapping(path)
        # Validate against both skeletons before touching the rows.
        mapping = retarget_rig.auto_mapping(library_skeleton(context), ob, loaded)
        retarget_mapping.write_rows(ob, mapping)
        return f"Loaded mapping {os.path.basename(path)} onto '{ob.name}'"


class MP_OT_mapping_clear(_MappingOperator, bpy.types.Operator):
    """Forget the character's mapping (the bake then maps automatically)"""
    bl_idname = "motion_patches.mapping_clear"
    bl_label = "Clear Mapping"

    def run(self, context):
        ob = character(context)
        ob.motion_patches_mapping.rows.clear()
        if "motion_patches_mapping_notes" in ob:
            del ob["motion_patches_mapping_notes"]
        return f"Cleared the mapping of '{ob.name}'"


classes = (MP_OT_mapping_auto, MP_OT_mapping_save, MP_OT_mapping_load, MP_OT_mapping_clear)
