"""The Crowd panel's Start on tile type / Share (docs/addon.md "Crowd"): the
bake's crowd starts that share on the painted cells of the type, the same
per seed as the Python API's start cells; a tile type no cell has fails the
bake naming it and leaves the scene unchanged."""
from __future__ import annotations

import pytest

import motionpatch
from motionpatch.spawn_share import start_cells
from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401

LANE = [(i, 1) for i in range(1, 5)]


def lane_grid(s, tile):
    """A 6 x 4 grid with row 1, cells 1-4, painted with the library's tile by name."""
    from motion_patches import layout_grid
    s.grid_object = layout_grid.create_grid(bpy.context, 6, 4, 1.6, origin=(0.0, 0.0))
    faces = layout_grid.face_indices(s.grid_object)
    layout_grid.paint_tile(s.grid_object, [faces[c] for c in LANE], tile)
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    from motion_patches import engine
    return engine.layout_from_cells(w, h, kinds, origin, layout_grid.read_tiles(s.grid_object))


def test_the_share_starts_on_the_painted_tile_type(blank, tile_library):
    from motion_patches import engine
    lib = motionpatch.load_library(str(tile_library))
    tile = lib.patch(0).name
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    layout = lane_grid(s, tile)
    s.characters, s.seed = 20, 6
    assert engine.start_cells(layout, s) is None  # nothing asked: everybody anywhere
    s.start_tile_type, s.start_share = tile, 0.25
    cells = engine.start_cells(layout, s)
    assert cells == start_cells(layout, tile, 0.25, 20, 6)
    placed = [k for k, c in enumerate(cells) if c is not None]
    assert len(placed) == 5 and all(cells[k] in LANE for k in placed)
    crowd = engine.make_crowd(lib, layout, s)
    crowd.step(1, poses=False)
    now = [tuple(int(v) for v in c) for c in crowd.character_cells()]
    assert all(now[k] == cells[k] for k in placed)
    s.seed = 7  # another seed, other characters
    assert [k for k, c in enumerate(engine.start_cells(layout, s)) if c is not None] != placed


def test_an_unknown_start_tile_type_fails_the_bake_changing_nothing(blank, tile_library):
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    lib = motionpatch.load_library(str(tile_library))
    lane_grid(s, lib.patch(0).name)
    s.characters, s.duration = 3, 0.5
    s.start_tile_type, s.start_share = "run", 0.5
    before = sorted(o.name for o in bpy.data.objects)
    with pytest.raises(RuntimeError, match="start on tile type 'run'"):
        bpy.ops.motion_patches.bake_crowd()
    assert sorted(o.name for o in bpy.data.objects) == before
    s.start_share = 1.5  # the panel's range: Blender keeps the share in 0..1
    assert s.start_share == 1.0
