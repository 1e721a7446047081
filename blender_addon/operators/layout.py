"""Layout panel: create the tile grid object, repaint cells."""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, StringProperty

from .. import layout_grid

KINDS = tuple((k, k.capitalize() if k != "forbidden" else "Forbidden (grass)", "") for k, _, _ in layout_grid.CELL_TYPES)


class MP_OT_grid_create(bpy.types.Operator):
    """Create a tile grid object: a plane of cells at the tile size, all walkable"""
    bl_idname = "motion_patches.grid_create"
    bl_label = "Create Tile Grid"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        s = context.scene.motion_patches
        origin = (-s.grid_width * s.tile_size / 2, -s.grid_height * s.tile_size / 2)
        ob = layout_grid.create_grid(context, s.grid_width, s.grid_height, s.tile_size, origin)
        s.grid_object = ob
        return {'FINISHED'}


class MP_OT_grid_paint(bpy.types.Operator):
    """Give the selected cells (faces, in Edit Mode) of the tile grid a cell type"""
    bl_idname = "motion_patches.grid_paint"
    bl_label = "Paint Cells"
    bl_options = {'REGISTER', 'UNDO'}

    kind: EnumProperty(name="Cell type", items=KINDS, default="forbidden")

    def execute(self, context):
        return paint_selected(self, context, lambda ob, faces: layout_grid.paint(ob, faces, self.kind))


def paint_selected(op, context, paint):
    """Run paint(grid, faces) on the grid's selected faces (read in Object
    Mode, Edit Mode restored); an error report when there is no grid or no
    selected face."""
    ob = context.active_object
    if not layout_grid.is_grid(ob):
        ob = context.scene.motion_patches.grid_object
    if not layout_grid.is_grid(ob):
        op.report({'ERROR'}, "No tile grid: create one in the Layout panel")
        return {'CANCELLED'}
    was_edit = ob.mode == 'EDIT'
    if was_edit:
        bpy.ops.object.mode_set(mode='OBJECT')
    faces = [p.index for p in ob.data.polygons if p.select]
    if faces:
        paint(ob, faces)
    if was_edit:
        bpy.ops.object.mode_set(mode='EDIT')
    if not faces:
        op.report({'ERROR'}, "Select the cells (faces) to paint in Edit Mode")
        return {'CANCELLED'}
    return {'FINISHED'}


class MP_OT_grid_paint_tile(bpy.types.Operator):
    """Give the selected cells (faces, in Edit Mode) of the tile grid a tile type: a library tile (e.g. run), a
    transition between two (walk>run: turned to fit its neighbours) or empty for the library's default tile"""
    bl_idname = "motion_patches.grid_paint_tile"
    bl_label = "Paint Tile Type"
    bl_options = {'REGISTER', 'UNDO'}

    tile: StringProperty(name="Tile", default="",
                         description="Library tile name or motion type, a transition pair (walk>run), 'transition', "
                                     "or empty for the library's default tile")

    def execute(self, context):
        tile = self.tile.strip() or None
        return paint_selected(self, context, lambda ob, faces: layout_grid.paint_tile(ob, faces, tile))


classes = (MP_OT_grid_create, MP_OT_grid_paint, MP_OT_grid_paint_tile)
