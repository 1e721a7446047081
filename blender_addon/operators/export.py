"""Crowd panel exports: the crowd as a USD stage, the saved shot as a farm job.
Thin: both call the motionpatch API (usd_export, farm_job)."""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..native import NeedsNative


class MP_OT_export_usd(NeedsNative, bpy.types.Operator, ExportHelper):
    """Simulate the crowd of the Crowd panel (same seed and duration as Bake Crowd)
and write it as UsdSkel animation (per character a SkelRoot; with a character set, each
armature's skeleton and meshes, given to the characters Bake Crowd gives them)"""
    bl_idname = "motion_patches.export_usd"
    bl_label = "Export USD"
    filename_ext = ".usd"
    filter_glob: StringProperty(default="*.usd;*.usdc", options={'HIDDEN'})
    instance_bodies: BoolProperty(
        name="Instance Bodies", default=True,
        description="Bodies as instanceable references (Houdini, usdview); off: plain references, which "
                    "Blender's own USD importer skins per character")

    def execute(self, context):
        from .crowd import MP_OT_bake_crowd, character_members
        from .. import engine
        s = context.scene.motion_patches
        wm = context.window_manager
        try:
            members = character_members(s)  # checked before any work
            library, crowd = MP_OT_bake_crowd.prepare(self, context)
            engine.api()  # the native module (a missing build fails here, loudly)
            from motionpatch import usd_export
            usd_export.check_target(self.filepath)
            wm.progress_begin(0, 100)
            progress = lambda f: wm.progress_update(int(100 * f))  # noqa: E731
            try:
                if members is None:
                    info = usd_export.export_crowd(crowd, s.duration, self.filepath, seed=s.seed,
                                                   progress=progress, instance_bodies=self.instance_bodies)
                else:
                    info = self.export_set(context, s, library, crowd, members, progress)
            finally:
                wm.progress_end()
        except Exception as e:  # the API names the file and the problem
            self.report({'ERROR'}, f"Export USD failed: {e}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Wrote {info['characters']} characters x {info['frames']} frames to {info['path']}")
        return {'FINISHED'}

    def export_set(self, context, s, library, crowd, members, progress):
        """The character set's armatures and the artist's meshes as variants
        (usd_character), on the crowd Bake Crowd plays (same seed, duration)."""
        from motionpatch.crowd_playback import PlayedRun
        from .. import usd_character
        run = PlayedRun(crowd, s.duration)
        while not run.done:
            run.advance(30)
            progress(0.1 * run.t / max(1, run.frames))
        return usd_character.export_character_set(context, s, run.result, library, members, self.filepath,
                                                  progress=lambda f: progress(0.1 + 0.9 * f),
                                                  instance_bodies=self.instance_bodies)


class MP_OT_farm_job(bpy.types.Operator, ExportHelper):
    """Write an Open Job Description template rendering this saved .blend's frame range
in chunks on a render farm (save the baked shot first)"""
    bl_idname = "motion_patches.farm_job"
    bl_label = "Farm Job"
    filename_ext = ".yaml"
    filter_glob: StringProperty(default="*.yaml;*.yml", options={'HIDDEN'})
    chunk: IntProperty(name="Frames per Task", default=25, min=1)

    def execute(self, context):
        from motionpatch import farm_job
        blend = bpy.data.filepath
        if not blend:
            self.report({'ERROR'}, "Farm Job renders the saved .blend: save the shot first")
            return {'CANCELLED'}
        if bpy.data.is_dirty:
            self.report({'WARNING'}, "the farm renders the .blend as saved: unsaved changes are not in it")
        scene = context.scene
        checked = farm_job.can_validate()  # openjd-model is rarely in Blender's Python
        try:
            farm_job.write_job(self.filepath, blend, f"{scene.frame_start}-{scene.frame_end}", self.chunk,
                               validate=checked)
        except Exception as e:
            self.report({'ERROR'}, f"Farm Job failed: {e}")
            return {'CANCELLED'}
        self.report({'INFO'} if checked else {'WARNING'}, f"Wrote {self.filepath}" + (
            "" if checked else " (not validated: openjd-cli is not installed here; run  openjd check  on it)"))
        return {'FINISHED'}


classes = (MP_OT_export_usd, MP_OT_farm_job)
