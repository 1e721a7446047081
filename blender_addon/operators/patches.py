"""Patches panel: mark prop boxes, build the patch library.

Build runs motionpatch.build_tile on a worker thread watched by a modal
operator with a timer (FLIP Fluids' pattern), so the UI stays alive; the
progress callback carries the cancel request to the core. In background
mode (blender -b, the bpy wheel) it runs synchronously.
"""
from __future__ import annotations

import os
import threading

import bpy
from mathutils import Vector

from .. import tags
from ..native import NeedsNative


class MP_OT_mark_patch_box(bpy.types.Operator):
    """Put a wire box (tagged as a patch region) around the selected meshes"""
    bl_idname = "motion_patches.mark_patch_box"
    bl_label = "Mark Patch Box"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        meshes = [o for o in context.selected_objects if o.type == 'MESH' and tags.PATCH_BOX not in o]
        if not meshes:
            self.report({'ERROR'}, "Select the prop meshes to put a patch box around")
            return {'CANCELLED'}
        lo = Vector((float("inf"),) * 3)
        hi = Vector((float("-inf"),) * 3)
        for o in meshes:
            for c in o.bound_box:
                w = o.matrix_world @ Vector(c)
                lo = Vector(map(min, lo, w))
                hi = Vector(map(max, hi, w))
        box = bpy.data.objects.new("MP Patch Box", None)
        box.empty_display_type = 'CUBE'
        box.empty_display_size = 1.0
        box.location = (lo + hi) / 2
        box.scale = [max((h - l) / 2, 1e-3) for l, h in zip(lo, hi)]
        box[tags.PATCH_BOX] = "prop"
        box["motion_patches_props"] = ",".join(o.name for o in meshes)
        # The take it is lined up with: the active motion source when it is a prop take.
        settings = context.scene.motion_patches
        if 0 <= settings.active_source < len(settings.sources):
            src = settings.sources[settings.active_source]
            if src.motion_type == 'PROP' and src.armature is not None:
                box.motion_patches_box.take = src.armature
        context.collection.objects.link(box)
        for o in context.selected_objects:
            o.select_set(False)
        box.select_set(True)
        context.view_layer.objects.active = box
        return {'FINISHED'}


#: The build the modal operator is watching (one at a time), for the Cancel button.
_RUNNING = {"job": None}


class _BuildJob:
    """State shared between the worker thread and the modal operator."""

    def __init__(self):
        self.stage = "starting"
        self.fraction = 0.0
        self.cancel = False
        self.library = None
        self.error = None
        self.done = False
        self.prop_summaries = []  # one dict per prop patch built (prop_build.build)
        self.tile_lines = []  # one line per floor tile or transition pair built (engine.build_tiles)

    def progress(self, stage, fraction):  # called from the core, worker thread
        self.stage, self.fraction = stage, float(fraction)
        return self.cancel


def run_build(paths, settings_values, path, job: _BuildJob):
    from .. import engine
    try:
        if paths:  # the walk tile, a tile per style, run lanes and walk<->run transitions
            lib, job.tile_lines = engine.build_tiles(settings_values["tile_groups"], settings_values["tile_size"],
                                                     settings_values["unit_scale"], progress=job.progress)
        else:  # prop patches only: into the library that is there
            lib = engine.api().load_library(path) if os.path.isfile(path) else None
        groups = settings_values.get("prop_groups") or []
        if groups:  # the scene's patch boxes, into the same library (blender_addon/prop_build.py)
            from .. import prop_build
            lib, job.prop_summaries = prop_build.build(groups, lib, progress=job.progress)
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        lib.save(path)
        job.library = lib
    except Exception as e:  # Cancelled, MotionPatchError
        job.error = e
    finally:
        job.done = True


class MP_OT_build(NeedsNative, bpy.types.Operator):
    """Build the tile library from the tagged Walk/Turn sources, and a prop patch from every group of patch
    boxes, into the library file next to the .blend"""
    bl_idname = "motion_patches.build"
    bl_label = "Build Library"
    bl_options = {'REGISTER'}

    _timer = None
    _thread = None
    _job = None

    def prepare(self, context):
        from .. import engine
        settings = context.scene.motion_patches
        from .. import prop_build
        engine.api()  # a missing native module fails here, before the job starts
        groups = prop_build.gather(context)
        try:
            paths = engine.source_paths(settings)
        except ValueError:
            if not groups:
                raise
            paths = []
        values = {"tile_size": settings.tile_size, "prop_groups": groups,
                  "tile_groups": engine.tile_groups(settings) if paths else [],
                  "unit_scale": None if settings.guess_units else settings.unit_scale}
        return paths, values, engine.library_abspath(settings)

    def finish(self, context, job):
        from .. import engine
        settings = context.scene.motion_patches
        settings.building = False
        _RUNNING["job"] = None
        if job.error is not None:
            name = type(job.error).__name__
            settings.build_stage = "cancelled" if name == "Cancelled" else "failed"
            self.report({'WARNING'} if name == "Cancelled" else {'ERROR'}, f"Build {settings.build_stage}: {job.error}")
            return {'CANCELLED'}
        try:
            settings.summary = engine.library_summary(job.library)
        except Exception:  # no floor tile in the library (prop patches only)
            settings.summary = f"{job.library.patch_count} patches"
        settings.build_progress = 1.0
        settings.build_stage = "done"
        props_text = ""
        if job.prop_summaries:
            from .. import prop_build
            context.scene.motion_patches_props.summary = prop_build.summary_text(job.prop_summaries)
            from .. import prop_instances
            prop_instances.remember_patches(context.scene, job.library)
            props_text = "; props: " + context.scene.motion_patches_props.summary.replace(";", "; ")
        tiles_text = f"; tiles: {', '.join(job.tile_lines)}" if len(job.tile_lines) > 1 else ""
        self.report({'INFO'}, f"Library written: {settings.summary}{tiles_text}{props_text}")
        return {'FINISHED'}

    def execute(self, context):
        if _RUNNING["job"] is not None:
            self.report({'ERROR'}, "A build is already running")
            return {'CANCELLED'}
        try:
            paths, values, path = self.prepare(context)
        except Exception as e:
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        job = _BuildJob()
        if bpy.app.background:
            run_build(paths, values, path, job)
            return self.finish(context, job)
        settings = context.scene.motion_patches
        settings.building = True
        settings.build_progress = 0.0
        self._job = job
        _RUNNING["job"] = job
        self._thread = threading.Thread(target=run_build, args=(paths, values, path, job), daemon=True)
        self._thread.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        job = self._job
        settings = context.scene.motion_patches
        if event.type == 'ESC':
            job.cancel = True
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        settings.build_progress = job.fraction
        settings.build_stage = job.stage
        context.window_manager.progress_update(int(job.fraction * 100))
        for area in context.screen.areas if context.screen else ():
            area.tag_redraw()
        if not job.done:
            return {'PASS_THROUGH'}
        self._thread.join()
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        return self.finish(context, job)


class MP_OT_build_cancel(bpy.types.Operator):
    """Ask the running build to stop"""
    bl_idname = "motion_patches.build_cancel"
    bl_label = "Cancel Build"

    def execute(self, context):
        job = _RUNNING["job"]
        if job is None:
            return {'CANCELLED'}
        job.cancel = True
        return {'FINISHED'}


classes = (MP_OT_mark_patch_box, MP_OT_build, MP_OT_build_cancel)
