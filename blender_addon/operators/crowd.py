"""Crowd panel: simulate with the native runtime and bake the characters."""
from __future__ import annotations

import bpy
import numpy as np

from ..native import NeedsNative


def crowd_motion(result):
    from ..bake import CrowdMotion
    return CrowdMotion(result.rotations, result.root_positions, float(result.fps), list(result.joint_names))


def user_meshes(armature_ob):
    """Meshes the user parented to the character armature (deformed by it)."""
    if armature_ob is None:
        return []
    return [c for c in armature_ob.children if c.type == 'MESH']


def character_members(settings):
    """[(armature object, weight)] of the character set, or None when it is
    empty (the Character alone). Checked before anything is made."""
    rows = list(settings.character_set)
    if not rows:
        return None
    for k, row in enumerate(rows):
        if row.armature is None or row.armature.type != 'ARMATURE':
            raise ValueError(f"character set row {k + 1} has no armature: pick one or remove the row")
    if not sum(row.weight for row in rows) > 0:
        raise ValueError("the character set's weights are all 0: give at least one armature a weight above 0")
    return [(row.armature, float(row.weight)) for row in rows]


def far_level(context, settings, motion, meshes, frame_start: int, made: list, characters: int,
              can_instance: bool = False):
    """(lod.FarLevel of a bake onto the artist's `meshes`, far_auto.LodChoice):
    the FarLevel is None with LOD off (far_auto's distance 0), no camera, no
    mesh of theirs for the decimated level, or nobody far. Far copies go into
    `made`. characters: the whole crowd's count (far_auto's rules);
    can_instance: the bake knows each character's library frames (not a
    retargeted rig), so it can draw far characters as instances."""
    from .. import far_auto, lod
    choice = far_auto.lod_distance(context.scene, settings, characters)
    if choice.distance <= 0:
        return None, choice
    choice = far_auto.far_kind(context.scene, settings, choice, characters, can_instance)
    instanced = choice.far == far_auto.INSTANCED
    if not meshes and not instanced:
        return None, choice
    mask = lod.far_characters(context.scene, motion.root_positions, choice.distance, frame_start)
    if not mask.any():
        return None, choice
    far = {}
    for m in meshes:
        far[m.name] = lod.far_mesh(context, m.data, settings.lod_ratio)
        made.append(far[m.name])
    return lod.FarLevel(mask, far, instanced, settings.lod_pose_step), choice


def _add_stats(total, stats) -> None:
    for field in ("objects", "keys", "curves", "strips", "shared_keys", "far", "far_poses"):
        setattr(total, field, getattr(total, field) + getattr(stats, field))
    if stats.motion == 'SHARED':
        total.motion = 'SHARED'
    if stats.lod and stats.lod not in total.lod.split(" | "):
        total.lod = f"{total.lod} | {stats.lod}" if total.lod else stats.lod


def shared_motion(settings, characters: int) -> bool:
    """Whether a bake of `characters` stores the library's motion once."""
    if settings.bake_motion == 'AUTO':
        return characters > settings.hero_max
    return settings.bake_motion == 'SHARED'


def _with_lod(stats, choice):
    """`stats` (bake.BakeStats) with the report's words for the LOD choice."""
    stats.lod = choice.describe()
    return stats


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
        layout = engine.layout_from_cells(w, h, kinds, origin, layout_grid.read_tiles(s.grid_object))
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
        """Bake onto the scene's character, or onto each armature of the
        character set for the characters `variation.member` gives it (all
        into one new crowd); see bake_member. The scene's old crowd is
        replaced only when the new one is complete."""
        from .. import bake, variation
        members = character_members(s)
        if members is None:
            return (yield from self.bake_member(context, s, result, motion, made, library, played, s.character))
        pick = np.array([variation.member(s.seed, c, [w for _, w in members])
                         for c in range(motion.rotations.shape[0])])
        total = bake.BakeStats()
        with bake.NewCrowd(context.scene) as new:
            for k, (armature, _) in enumerate(members):
                idx = np.flatnonzero(pick == k)
                if not len(idx):
                    continue
                part = bake.CrowdMotion(np.asarray(motion.rotations)[idx], np.asarray(motion.root_positions)[idx],
                                        motion.fps, motion.joint_names)
                stats = yield from self.bake_member(context, s, result, part, made, library,
                                                    np.asarray(played)[idx], armature, new, idx)
                _add_stats(total, stats)
        return total

    def bake_member(self, context, s, result, motion, made, library, played, character, new=None, indices=None):
        """Bake `motion` onto `character` (retargeted if its bones are not the
        library's) or onto a rig built from the library skeleton (None):
        shared motion (bake_shared) or hero keys (bake.bake_crowd) by
        `shared_motion`. new, indices: bake.bake_channels's."""
        from .. import bake, body_mesh, retarget_rig
        if character is not None and character.type != 'ARMATURE':
            raise ValueError(f"'{character.name}' is not an armature")
        channels = None  # retargeted pose channels when the rig's bones are not the library's
        if character is not None and retarget_rig.needs_retarget(character, motion.joint_names):
            channels = retarget_rig.channels_for_character(context, motion, result, character, library)
        if character is not None:
            rig = character.data
            meshes = user_meshes(character)
        else:
            rig = bake.rig_from_skeleton(context, result.joint_names, result.parents, result.offsets)
            made.append(rig)
            meshes = []
        body = body_mesh.body_variants(rig) if (s.body_mesh and not meshes) else None
        made.extend(mesh for mesh, _ in (body or ()))
        options = bake.BakeOptions(frame_step=s.frame_step, tolerance=s.tolerance, seed=s.seed,
                                   shared_tolerance=s.shared_tolerance, styles=tuple(result.row_style_names() or ()))
        count = result.rotations.shape[0]  # the whole crowd's, for every member
        shared = channels is None and shared_motion(s, count)
        lod, choice = far_level(context, s, motion, meshes, options.frame_start, made, count, channels is None)
        from .. import bake_shared
        source = bake_shared.SharedSource(library.motion.rotations, played, library.motion.skeleton.pelvis)
        if shared:
            steps = bake_shared.bake_shared_steps(context, motion, source, rig, options, body=body,
                                                  user_meshes=meshes, new=new, indices=indices, lod=lod)
            try:
                while True:
                    done, total = next(steps)
                    yield 0.2 + 0.8 * done / max(1, total)
            except StopIteration as finished:
                return _with_lod(finished.value, choice)
            finally:
                steps.close()  # a cancel (GeneratorExit here) discards the half-made crowd
        if channels is None:
            return _with_lod(bake.bake_crowd(context, motion, rig, options, body=body, user_meshes=meshes, new=new,
                                             indices=indices, lod=lod, far_source=source), choice)
        c = channels
        return _with_lod(bake.bake_channels(context, rig, c.names, c.quats, c.locs, options, body=body,
                                            user_meshes=meshes, loc_mask=c.loc_mask, rot_mask=c.rot_mask,
                                            object_matrix=c.object_matrix, new=new, indices=indices, lod=lod),
                         choice)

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
        far = f", {stats.far} far as instances of {stats.far_poses} poses" if stats.far else ""
        lod = f"; {stats.lod}" if stats.lod else ""
        s = context.scene.motion_patches
        s.bake_info = f"Baked {stats.objects} characters ({kind}), {stats.keys} keys{far}{lod}"
        self.report({'INFO'}, s.bake_info)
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


class MP_OT_character_set_add(bpy.types.Operator):
    """Add the Character (or the active armature) to the character set"""
    bl_idname = "motion_patches.character_set_add"
    bl_label = "Add to Character Set"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        s = context.scene.motion_patches
        row = s.character_set.add()
        ob = context.active_object
        row.armature = ob if ob is not None and ob.type == 'ARMATURE' else s.character
        return {'FINISHED'}


class MP_OT_character_set_remove(bpy.types.Operator):
    """Remove a row of the character set"""
    bl_idname = "motion_patches.character_set_remove"
    bl_label = "Remove from Character Set"
    bl_options = {'REGISTER', 'UNDO'}

    index: bpy.props.IntProperty(min=0)

    def execute(self, context):
        rows = context.scene.motion_patches.character_set
        if self.index >= len(rows):
            self.report({'ERROR'}, f"the character set has no row {self.index + 1}")
            return {'CANCELLED'}
        rows.remove(self.index)
        return {'FINISHED'}


class MP_OT_style_weight_add(bpy.types.Operator):
    """Add a walking style row: the library's next style not listed yet"""
    bl_idname = "motion_patches.style_weight_add"
    bl_label = "Add Walking Style"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        s = context.scene.motion_patches
        listed = {r.style for r in s.style_weights}
        styles = []
        try:
            from .. import engine
            styles = engine.api().library_styles(engine.api().load_library(engine.library_abspath(s)))
        except Exception:  # no library yet: the row is typed in by hand
            pass
        row = s.style_weights.add()
        row.style = next((st for st in styles if st not in listed), "default")
        return {'FINISHED'}


class MP_OT_style_weight_remove(bpy.types.Operator):
    """Remove a walking style row"""
    bl_idname = "motion_patches.style_weight_remove"
    bl_label = "Remove Walking Style"
    bl_options = {'REGISTER', 'UNDO'}

    index: bpy.props.IntProperty(min=0)

    def execute(self, context):
        rows = context.scene.motion_patches.style_weights
        if self.index >= len(rows):
            self.report({'ERROR'}, f"the walking styles have no row {self.index + 1}")
            return {'CANCELLED'}
        rows.remove(self.index)
        return {'FINISHED'}


classes = (MP_OT_bake_crowd, MP_OT_clear_crowd, MP_OT_character_set_add, MP_OT_character_set_remove,
           MP_OT_style_weight_add, MP_OT_style_weight_remove)
