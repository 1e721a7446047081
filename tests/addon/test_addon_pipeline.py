"""Patches, Layout and Crowd panels through their operators on real data:
the build equals the CLI's, the crowd bake plays the native runtime's output,
bad inputs report errors and change nothing."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, bandai_walk_files, blank, bone_heads, bpy, registered_addon  # noqa: F401


@pytest.fixture(scope="module")
def built(mocap_dir, tmp_path_factory):
    registered_addon()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    files = bandai_walk_files(mocap_dir)
    s = bpy.context.scene.motion_patches
    s.import_scale = 0.01
    s.rotate_mode = 'QUATERNION'
    root = files[0].parent.parent
    assert bpy.ops.motion_patches.import_bvh(
        directory=str(root), files=[{"name": str(f.relative_to(root))} for f in files]) == {'FINISHED'}
    assert {x.motion_type for x in s.sources} == {'WALK', 'TURN'}
    path = tmp_path_factory.mktemp("lib") / "addon.mpl"
    s.library_path = str(path)
    assert bpy.ops.motion_patches.build() == {'FINISHED'}
    blend = path.parent / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    return {"files": files, "library": path, "blend": blend, "summary": s.summary}


def _reopen(built):
    bpy.ops.wm.open_mainfile(filepath=str(built["blend"]))
    return bpy.context.scene.motion_patches


def test_build_equals_cli(built, tmp_path):
    cli = tmp_path / "cli.mpl"
    r = subprocess.run([sys.executable, "-m", "motionpatch", "build-tile", *map(str, built["files"]),
                        "--scale", "0.01", "--size", "1.6", "--out", str(cli), "--quiet"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    ours, theirs = motionpatch.load_library(str(built["library"])), motionpatch.load_library(str(cli))
    assert motionpatch.tile_summary(ours) == motionpatch.tile_summary(theirs)
    a, b = ours.patch(0), theirs.patch(0)
    # Integer fields (sides, frames, entry/exit indices, sample ranges) must be
    # identical; float fields agree to float32 rounding (the builder run inside
    # Blender's process differs from the CLI's in the last bit here and there).
    for field in ("entries", "exits", "connections", "samples"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and x.shape == y.shape, field
        for name in x.dtype.names:
            if np.issubdtype(x.dtype[name], np.floating):
                assert np.allclose(x[name], y[name], atol=1e-5), (field, name)
            else:
                assert np.array_equal(x[name], y[name]), (field, name)
    assert a.complete_masks == b.complete_masks
    assert np.allclose(np.asarray(ours.motion.rotations), np.asarray(theirs.motion.rotations), atol=1e-6)
    summary = motionpatch.tile_summary(ours)
    assert summary["connections"] > 0
    assert f"{summary['entries']} entries" in built["summary"]
    assert f"{summary['connections']} connections" in built["summary"]


def expected_heads(result, c, f):
    """Joint world positions from the crowd output by FK in NumPy (the oracle)."""
    from bvh_reference import quat_to_matrix
    rot = quat_to_matrix(np.asarray(result.rotations[c, f], np.float64))
    offsets = np.asarray(result.offsets, np.float64)
    parents = np.asarray(result.parents)
    world_r = np.empty_like(rot)
    pos = np.empty((len(parents), 3))
    for j, p in enumerate(parents):
        if p < 0:
            world_r[j], pos[j] = rot[j], result.root_positions[c, f]
        else:
            world_r[j] = world_r[p] @ rot[j]
            pos[j] = pos[p] + world_r[p] @ offsets[j]
    return pos


def _grid_with_grass(s):
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    from motion_patches import layout_grid
    n = len(s.grid_object.data.polygons)
    layout_grid.paint(s.grid_object, sorted({1, n // 2 + 1, n - 2}), "forbidden")
    return s.grid_object


def test_crowd_bake_plays_the_runtime(built):
    s = _reopen(built)
    s.grid_width = s.grid_height = 5
    grid = _grid_with_grass(s)
    s.characters, s.seed, s.duration = 5, 7, 3.0
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    chars = sorted((o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")),
                   key=lambda o: o.name)
    assert len(chars) == 5
    # The same simulation straight through the API (same seed: same output).
    from motion_patches import engine, layout_grid
    w, h, size, origin, kinds = layout_grid.read_grid(grid)
    assert kinds.count("forbidden") == 3
    lib = motionpatch.load_library(str(built["library"]))
    result = engine.simulate(lib, engine.layout_from_cells(w, h, kinds, origin), s)
    names = list(result.joint_names)
    for f in (0, 45, result.rotations.shape[1] - 1):
        bpy.context.scene.frame_set(f + 1)
        for c, ob in enumerate(chars):
            heads = bone_heads(ob)
            got = np.array([tuple(heads[n]) for n in names])
            assert np.abs(got - expected_heads(result, c, f)).max() < 1e-3, (ob.name, f)
    # Re-bake: replaced, not duplicated.
    n = len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures), len(bpy.data.meshes)
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures), len(bpy.data.meshes)) == n


def _snapshot():
    return (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures), len(bpy.data.meshes),
            len(bpy.data.collections))


def test_build_without_sources_reports_error(blank, tmp_path):
    s = blank.scene.motion_patches
    s.library_path = str(tmp_path / "none.mpl")
    before = _snapshot()
    with pytest.raises(RuntimeError, match="no motion sources"):
        bpy.ops.motion_patches.build()
    assert _snapshot() == before and not (tmp_path / "none.mpl").exists() and s.summary == ""


def test_bake_with_empty_layout_reports_error_and_keeps_old_bake(built):
    s = _reopen(built)
    s.grid_width = s.grid_height = 3
    grid = _grid_with_grass(s)
    s.characters, s.duration = 2, 1.0
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    from motion_patches import layout_grid
    layout_grid.paint(grid, range(9), "empty")
    before = _snapshot()
    with pytest.raises(RuntimeError, match="no walkable cell"):
        bpy.ops.motion_patches.bake_crowd()
    assert _snapshot() == before
    s.grid_object = None
    with pytest.raises(RuntimeError, match="no tile grid"):
        bpy.ops.motion_patches.bake_crowd()
    s.library_path = "//missing.mpl"
    with pytest.raises(RuntimeError, match="no library"):
        bpy.ops.motion_patches.bake_crowd()
    assert _snapshot() == before


def test_mark_patch_box(blank):
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(1, 2, 0.25))
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(2, 2, 0.25))
    for o in bpy.data.objects:
        o.select_set(True)
    assert bpy.ops.motion_patches.mark_patch_box() == {'FINISHED'}
    box = bpy.context.view_layer.objects.active
    assert box.get("motion_patches_box") == "prop"
    assert np.allclose(tuple(box.location), (1.5, 2, 0.25)) and np.allclose(tuple(box.scale), (0.75, 0.25, 0.25))
    for o in bpy.data.objects:
        o.select_set(False)
    with pytest.raises(RuntimeError, match="Select the prop meshes"):
        bpy.ops.motion_patches.mark_patch_box()
