"""Registering and unregistering the add-on, twice, leaves Blender clean."""
from __future__ import annotations

from addon_fixtures import addon, blank, bpy  # noqa: F401

OPERATORS = ["import_bvh", "source_remove", "mark_patch_box", "build", "build_cancel",
             "grid_create", "grid_paint", "bake_crowd", "clear_crowd"]
PANELS = ["MP_PT_mocap", "MP_PT_patches", "MP_PT_layout", "MP_PT_crowd"]


def registered():
    ops = [o for o in OPERATORS if hasattr(bpy.types, "MOTION_PATCHES_OT_" + o)]
    panels = [p for p in PANELS if hasattr(bpy.types, p)]
    return ops, panels, "motion_patches" in bpy.types.Scene.bl_rna.properties


def test_register_unregister_twice(addon):
    assert registered() == (OPERATORS, PANELS, True)
    for _ in range(2):
        addon.unregister()
        assert registered() == ([], [], False)
        addon.register()
        assert registered() == (OPERATORS, PANELS, True)


def test_operators_run_in_background(blank):
    """Every operator needs no area/region: background mode has none."""
    assert bpy.app.background
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    s = blank.scene.motion_patches
    assert s.grid_object is not None and len(s.grid_object.data.polygons) == s.grid_width * s.grid_height


def test_overlay_toggle_is_inert_in_background(blank):
    from motion_patches import overlay
    blank.scene.motion_patches.show_overlay = True
    assert overlay._handle["draw"] is None  # nothing drawn headless
    blank.scene.motion_patches.show_overlay = False


def test_module_layout():
    """__init__ holds registration only; bake.py is the only keyframe writer."""
    from pathlib import Path
    import addon_fixtures
    root = Path(addon_fixtures.ADDON_DIR)
    init = (root / "__init__.py").read_text()
    assert "bpy.ops" not in init and "keyframe" not in init
    writers = [p.name for p in root.rglob("*.py")
               if any(w in p.read_text() for w in ("keyframe_points.add", "keyframe_insert", "fcurves.new"))]
    assert writers == ["bake.py"]
