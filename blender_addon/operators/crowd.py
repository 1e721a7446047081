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


class MP_OT_bake_crowd(NeedsNative, bpy.types.Operator):
    """Simulate the crowd on the tile grid and bake one animated armature per character"""
    bl_idname = "motion_patches.bake_crowd"
    bl_label = "Bake Crowd"
    bl_options = {'REGISTER', 'UNDO'}

    def simulate(self, context):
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
        return engine.simulate(library, layout, s, goal)

    def execute(self, context):
        from .. import bake
        s = context.scene.motion_patches
        made = []  # rig and body made for this bake: removed if it fails before using them
        try:
            result = self.simulate(context)
            motion = crowd_motion(result)
            stats = self.bake(context, s, result, motion, made)
        except Exception as e:
            bake.discard_fresh(*made)
            self.report({'ERROR'}, f"Crowd bake failed: {e}")
            return {'CANCELLED'}
        context.scene.render.fps = max(1, int(round(motion.fps)))
        self.report({'INFO'}, f"Baked {stats.objects} characters, {stats.keys} keys")
        return {'FINISHED'}

    def bake(self, context, s, result, motion, made):
        """Bake onto the scene's character (retargeted if its bones are not the
        library's) or onto a rig built from the library skeleton. The scene's
        old crowd is replaced only when the new one is complete."""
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
        body = body_mesh.build_body_mesh(rig) if (s.body_mesh and not meshes) else None
        made.append(body[0] if body is not None else None)
        options = bake.BakeOptions(frame_step=s.frame_step, tolerance=s.tolerance)
        if channels is None:
            return bake.bake_crowd(context, motion, rig, options, body=body, user_meshes=meshes)
        c = channels
        return bake.bake_channels(context, rig, c.names, c.quats, c.locs, options, body=body,
                                  user_meshes=meshes, loc_mask=c.loc_mask, rot_mask=c.rot_mask,
                                  object_matrix=c.object_matrix)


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
