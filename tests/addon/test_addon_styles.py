"""The Crowd panel's Walking styles rows (issue 15, docs/addon.md "Walking
styles"): Add Walking Style fills in the library's styles in turn, the rows
become the crowd's style weights (the same assignment as the Python API with
those weights), and bad rows fail the bake naming the style."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401


def styled(path):
    """The tile library with a copy of its tile as style 'brisk' (tile 'walk-brisk')."""
    lib = motionpatch.load_library(str(path))
    brisk = lib.patch(0)
    brisk.name = "walk-brisk"
    lib.add_patch(brisk)
    lib.save(str(path))
    return lib


def test_style_rows_make_the_crowds_style_weights(blank, tile_library):
    from motion_patches import engine, layout_grid
    lib = styled(tile_library)
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed = 200, 7
    assert engine.style_weights(s) is None
    for _ in range(2):
        assert bpy.ops.motion_patches.style_weight_add() == {'FINISHED'}
    assert [r.style for r in s.style_weights] == ["default", "brisk"]
    s.style_weights[0].weight, s.style_weights[1].weight = 1.0, 3.0
    assert engine.style_weights(s) == {"default": 1.0, "brisk": 3.0}
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    layout = engine.layout_from_cells(w, h, kinds, origin)
    crowd = engine.make_crowd(lib, layout, s)
    direct = motionpatch.Crowd(lib, engine.layout_from_cells(w, h, kinds, origin), characters=200, seed=7,
                               avoidance_radius=s.avoidance_radius, style_weights={"default": 1, "brisk": 3})
    assert crowd.style_names == ["default", "brisk"]
    assert np.array_equal(crowd.character_styles(), direct.character_styles())
    assert 100 < int(np.sum(crowd.character_styles() == 1)) < 200
    assert bpy.ops.motion_patches.style_weight_remove(index=1) == {'FINISHED'}
    assert [r.style for r in s.style_weights] == ["default"]


def test_an_unknown_style_row_fails_the_bake_naming_it(blank, tile_library):
    from motion_patches import layout_grid
    styled(tile_library)
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.characters, s.duration = 3, 1.0
    row = s.style_weights.add()
    row.style, row.weight = "feminine", 1.0
    with pytest.raises(RuntimeError, match="unknown style 'feminine'"):
        bpy.ops.motion_patches.bake_crowd()


def baked_characters():
    return sorted((o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")),
                  key=lambda o: o.name)


@pytest.mark.parametrize("motion", ["HERO", "SHARED"])
def test_bake_tags_each_character_with_its_style(blank, tile_library, motion):
    """Every baked character (armature object and its meshes) carries its
    walking style's name as `mp_style`, the style the Python API gives that
    character for the same weights and seed; a crowd without style rows
    carries none."""
    from motion_patches import engine, layout_grid, variation
    lib = styled(tile_library)
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.characters, s.seed, s.duration, s.bake_motion = 10, 4, 0.5, motion
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert all(variation.STYLE_PROPERTY not in o for o in baked_characters())
    for style, weight in (("default", 1.0), ("brisk", 1.0)):
        row = s.style_weights.add()
        row.style, row.weight = style, weight
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    direct = motionpatch.Crowd(lib, engine.layout_from_cells(w, h, kinds, origin), characters=10, seed=4,
                               style_weights={"default": 1, "brisk": 1})
    want = [direct.style_names[i] for i in direct.character_styles()]
    assert len(set(want)) == 2  # both styles in the crowd, so a constant tag would fail
    obs = baked_characters()
    assert [o[variation.STYLE_PROPERTY] for o in obs] == want
    for o in obs:
        assert o.children and all(m[variation.STYLE_PROPERTY] == o[variation.STYLE_PROPERTY] for m in o.children)
