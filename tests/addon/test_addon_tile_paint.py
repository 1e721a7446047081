"""Layout panel: tile-type painting on the tile grid (issue 15). Cells
painted 'lane' and 'walk>lane' (a transition pair, turned by its neighbours)
make the layout the crowd crosses walk -> lane -> walk on; the grid's cells
read back as painted, and the Bake operator's layout equals the JSON one."""
from __future__ import annotations

import numpy as np

import motionpatch as mp
from addon_fixtures import addon, blank, bpy  # noqa: F401
from transition_fixtures import crossing_layout, walk_lane_library


def select_cells(ob, cells, width):
    for p in ob.data.polygons:
        p.select = False
    for i, j in cells:
        ob.data.polygons[j * width + i].select = True


def paint(context, ob, cells, op, **kw):
    select_cells(ob, cells, ob["motion_patches_grid"]["width"])
    context.view_layer.objects.active = ob
    return op(**kw)


def test_painted_tile_types_make_the_crossing_layout(blank):
    from motion_patches import engine, layout_grid
    s = blank.scene.motion_patches
    s.grid_width, s.grid_height, s.tile_size = 9, 2, 1.6
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    ob = s.grid_object
    assert layout_grid.read_tiles(ob) == [None] * 18  # unpainted: the library's default tile
    empty = [(i, 1) for i in range(2, 7)]
    assert paint(blank, ob, empty, bpy.ops.motion_patches.grid_paint, kind="empty") == {'FINISHED'}
    assert paint(blank, ob, [(3, 0), (4, 0), (5, 0)], bpy.ops.motion_patches.grid_paint_tile,
                 tile="lane") == {'FINISHED'}
    assert paint(blank, ob, [(2, 0), (6, 0)], bpy.ops.motion_patches.grid_paint_tile,
                 tile="walk>lane") == {'FINISHED'}
    # Painted back to the default and again: the attribute follows the last paint.
    assert paint(blank, ob, [(0, 0)], bpy.ops.motion_patches.grid_paint_tile, tile="lane") == {'FINISHED'}
    assert paint(blank, ob, [(0, 0)], bpy.ops.motion_patches.grid_paint_tile, tile="") == {'FINISHED'}
    tiles = layout_grid.read_tiles(ob)
    assert tiles[3:6] == ["lane"] * 3 and tiles[2] == tiles[6] == "walk>lane"
    assert tiles[0] is None and tiles[9:] == [None] * 9
    w, h, size, origin, kinds = layout_grid.read_grid(ob)
    layout = engine.layout_from_cells(w, h, kinds, (0.0, 0.0), tiles)
    lib = walk_lane_library()[0]
    assert np.array_equal(layout.resolve_tiles(lib), crossing_layout().resolve_tiles(lib))
    crowd = mp.Crowd(lib, layout, characters=2, seed=1, behaviour="goal", goal=(8, 1),
                     spawn_cells=[(0, 0), (1, 1)])
    crowd.simulate(30.0, poses=False)
    assert crowd.stats["goal_reached"] == 2 and crowd.stats["dead_ends"] == 0


def test_painting_a_tile_type_needs_selected_cells(blank):
    s = blank.scene.motion_patches
    s.grid_width, s.grid_height = 2, 2
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    ob = s.grid_object
    for p in ob.data.polygons:
        p.select = False
    blank.view_layer.objects.active = ob
    import pytest
    with pytest.raises(RuntimeError, match="Select the cells"):
        bpy.ops.motion_patches.grid_paint_tile(tile="lane")
