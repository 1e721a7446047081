"""Mocap panel: import BVH files or folders, manage the motion-source list."""
from __future__ import annotations

import os

import bpy
from bpy.props import CollectionProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..native import NeedsNative


class MP_OT_import_bvh(NeedsNative, bpy.types.Operator, ImportHelper):
    """Import BVH files (or every BVH in a folder) through the native reader,
    as Blender's importer would, and add them to the motion sources"""
    bl_idname = "motion_patches.import_bvh"
    bl_label = "Import BVH"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh;*.bvh.gz", options={'HIDDEN'})  # gzip BVH too
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'})
    directory: StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})

    def paths(self):
        names = [f.name for f in self.files if f.name]
        if names and self.directory:
            return [os.path.join(self.directory, n) for n in names]
        if self.filepath and not (self.directory and os.path.isdir(self.filepath)):
            return [self.filepath]
        if self.directory:
            return [self.directory]
        return []

    def execute(self, context):
        from .. import engine, mocap_import
        settings = context.scene.motion_patches
        paths = self.paths()
        if not paths:
            self.report({'ERROR'}, "No BVH file or folder given")
            return {'CANCELLED'}
        try:
            engine.api()  # a missing native build fails here, loudly
            scale = None if settings.import_guess_units else settings.import_scale
            imported = mocap_import.import_files(context, paths, scale=scale,
                                                 position_mode=settings.position_mode,
                                                 rotate_mode=settings.rotate_mode)
        except Exception as e:  # MotionPatchError (file, line, expectation) or I/O errors
            self.report({'ERROR'}, f"BVH import failed: {e}")
            return {'CANCELLED'}
        for path, ob, db, guess in imported:
            src = settings.sources.add()
            src.import_scale = guess["scale"] if scale is None else scale
            src.guessed_scale = guess.get("scale") or 0.0
            src.units = guess.get("description", guess.get("error", ""))
            src.name = ob.name
            src.filepath = path
            src.motion_type = mocap_import.guess_motion_type(path)
            src.style = mocap_import.guess_style(path)
            src.frame_count = db.frame_count
            src.fps = db.fps
            src.armature = ob
        settings.active_source = len(settings.sources) - 1
        self.report({'INFO'}, _import_summary(settings.sources[len(settings.sources) - len(imported):],
                                              guessed=scale is None))
        return {'FINISHED'}


def _import_summary(sources, guessed: bool) -> str:
    """"Imported 3 BVH file(s) at scale 0.0254 (guessed); units of X: ..."."""
    scales = sorted({round(src.import_scale, 12) for src in sources})
    how = "guessed" if guessed else "given"
    text = f"Imported {len(sources)} BVH file(s) at scale {', '.join(f'{x:.4g}' for x in scales)} ({how})"
    last = sources[-1] if len(sources) else None
    return text + (f"; units of {last.name}: {last.units}" if last is not None and last.units else "")


class MP_OT_source_remove(bpy.types.Operator):
    """Remove the active motion source from the list (its armature stays)"""
    bl_idname = "motion_patches.source_remove"
    bl_label = "Remove Source"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        s = context.scene.motion_patches
        if not (0 <= s.active_source < len(s.sources)):
            self.report({'ERROR'}, "No motion source selected")
            return {'CANCELLED'}
        s.sources.remove(s.active_source)
        s.active_source = max(0, min(s.active_source, len(s.sources) - 1))
        return {'FINISHED'}


classes = (MP_OT_import_bvh, MP_OT_source_remove)
