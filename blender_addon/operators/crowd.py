"""Crowd panel: simulate with the native runtime and bake the characters."""
from __future__ import annotations

import bpy

from ..native import NeedsNative


def crowd_motion(result):
    from ..bake import CrowdMotion
    return CrowdMotion(result.rotations, result.root_positions, float(result.fps), list(result.joint_names))


def user_meshes(armature_ob):
    """Meshes the user parented to the character armature (deformed by it)."""
    if armature_ob is None:
        return []
    return [c for c in armature_ob.children if c.type == 'MESH']


def shared_motion(settings, characters: int) -> bool:
    """Whether a bake of `characters` stores the library's motion once."""
    if settings.bake_motion == 'AUTO':
        return characters > settings.hero_max
    return settings.bake_motion == 'SHARED'


class MP_OT_bake_crowd(NeedsNative, bpy.types.Operator):
    """Simulate the crowd on the tile grid and bake one animated armature per character
(Esc cancels a long bake; the old crowd then stays)"""
    bl_idname = "motion_patches.bake_crowd"
    bl_label = "Bake Crowd"
    bl_options = {'REGISTER', 'UNDO'}

    _timer = None
    _job = None

    def prepare(self, context):
        """Library, layout (with props) and the Crowd, not stepped yet."""
        from .. import engine, layout_grid
        s = context.scene.motion_patches
        path = engine.library_abspath(s)
        import os
        if not os.path.isfile(path):
            raise ValueError(f"no library at {path}: build it in the Patches panel first")
        if not layout_grid.is_grid(s.grid_object):
            raise ValueError("no tile grid: create one in the Layout panel")
        w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
        if "walkable" not in kinds:
            raise ValueError("the tile grid has no walkable cell")
        library = engine.api().load_library(path)
        layout = engine.layout_from_cells(w, h, kinds, origin)
        from .. import prop_instances  # placed props linked to library patches (Props panel)
        layout = prop_instances.with_props(layout, prop_instances.instances(context.scene, library))
        goal = None
        if s.behaviour == 'goal':
            if s.goal_object is None:
                raise ValueError("behaviour 'Go to goal' needs a goal object")
            goal = layout_grid.cell_of(s.grid_object, s.goal_object.matrix_world.translation)
        return library, engine.make_crowd(library, layout, s, goal)

    def steps(self, context, made):
        """The whole bake as a generator of progress fractions; returns the
        BakeStats and the fps. Closing it early (cancel) leaves the old crowd."""
        from motionpatch.crowd_playback import PlayedRun
        s = context.scene.motion_patches
        library, crowd = self.prepare(context)
        run = PlayedRun(crowd, s.duration)
        while not run.done:  # simulation: the first fifth of the bar
            run.advance(30)
            yield 0.2 * run.t / max(1, run.frames)
        result = run.result
        motion = crowd_motion(result)
        stats = yield from self.bake(context, s, result, motion, made, library, run.played)
        return stats, motion.fps

    def bake(self, context, s, result, motion, made, library, played):
        """Bake onto the scene's character (retargeted if its bones are not the
        library's) or onto a rig built from the library skeleton: shared
        motion (bake_shared) or hero keys (bake.bake_crowd) by
        `shared_motion`. The scene's old crowd is replaced only when the new
        one is complete."""
        from .. import bake, body_mesh, retarget_rig
        if s.character is not None and s.character.type != 'ARMATURE':
            raise ValueError(f"'{s.character.name}' is not an armature")
        channels = None  # retargeted pose channels when the rig's bones are not the library's
        if s.character is not None and retarget_rig.needs_retarget(s.character, motion.joint_names):
            channels = retarget_rig.channels_for_character(context, motion, result, s.character)
        if s.character is not None:
            rig = s.character.data
            meshes = user_meshes(s.character)
        else:
            rig = bake.rig_from_skeleton(context, result.joint_names, result.parents, result.offsets)
            made.append(rig)
            meshes = []
        body = body_mesh.body_variants(rig) if (s.body_mesh and not meshes) else None
        made.extend(mesh for mesh, _ in (body or ()))
        options = bake.BakeOptions(frame_step=s.frame_step, tolerance=s.tolerance, seed=s.seed,
                                   shared_tolerance=s.shared_tolerance)
        if channels is None and shared_motion(s, result.rotations.shape[0]):
            from .. import bake_shared
            source = bake_shared.SharedSource(library.motion.rotations, played, library.motion.skeleton.pelvis)
            steps = bake_shared.bake_shared_steps(context, motion, source, rig, options, body=body,
                                                  user_meshes=meshes)
            try:
                while True:
                    done, total = next(steps)
                    yield 0.2 + 0.8 * done / max(1, total)
            except StopIteration as finished:
                return finished.value
            finally:
                steps.close()  # a cancel (GeneratorExit here) discards the half-made crowd
        if channels is None:
            return bake.bake_crowd(context, motion, rig, options, body=body, user_meshes=meshes)
        c = channels
        return bake.bake_channels(context, rig, c.names, c.quats, c.locs, options, body=body,
                                  user_meshes=meshes, loc_mask=c.loc_mask, rot_mask=c.rot_mask,
                                  object_matrix=c.object_matrix)

    def finish(self, context, made, outcome) -> set:
        from .. import bake
        if isinstance(outcome, BaseException):
            bake.discard_fresh(*made)
            if isinstance(outcome, GeneratorExit):
                self.report({'WARNING'}, "Crowd bake cancelled: the scene's crowd is unchanged")
            else:
                self.report({'ERROR'}, f"Crowd bake failed: {outcome}")
            return {'CANCELLED'}
        stats, fps = outcome
        context.scene.render.fps = max(1, int(round(fps)))
        kind = "shared motion" if stats.motion == 'SHARED' else "hero keys"
        self.report({'INFO'}, f"Baked {stats.objects} characters ({kind}), {stats.keys} keys")
        return {'FINISHED'}

    def execute(self, context):
        made = []  # rig and body made for this bake: removed if it fails before using them
        steps = self.steps(context, made)
        if context.window is None or bpy.app.background:  # headless: run it through
            return self.finish(context, made, _run(steps))
        self._job = (steps, made)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        steps, made = self._job
        if event.type == 'ESC':
            steps.close()
            return self._end(context, made, GeneratorExit())
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            context.window_manager.progress_update(int(100 * next(steps)))
        except StopIteration as finished:
            return self._end(context, made, finished.value)
        except Exception as e:
            return self._end(context, made, e)
        return {'RUNNING_MODAL'}

    def _end(self, context, made, outcome):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        return self.finish(context, made, outcome)


def _run(steps):
    """Drive a bake generator to its end: its return value, or the exception."""
    try:
        while True:
            next(steps)
    except StopIteration as finished:
        return finished.value
    except Exception as e:
        return e


class MP_OT_clear_crowd(bpy.types.Operator):
    """Delete this scene's baked crowd (not other scenes', not copies or renamed characters you kept)"""
    bl_idname = "motion_patches.clear_crowd"
    bl_label = "Clear Crowd"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .. import bake
        n = bake.clear_crowd(context.scene)
        self.report({'INFO'}, f"Removed {n} baked objects")
        return {'FINISHED'}


classes = (MP_OT_bake_crowd, MP_OT_clear_crowd)
