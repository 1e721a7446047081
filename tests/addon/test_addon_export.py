"""Crowd panel buttons Export USD and Farm Job (thin wrappers of
motionpatch.usd_export and motionpatch.farm_job): what they write equals
what the API writes for the panel's settings."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bpy  # noqa: F401
from crowd_fixtures import synthetic_library

pxr = pytest.importorskip("pxr", reason="usd-core (motionpatch[usd]) is not installed")
pytest.importorskip("openjd.model", reason="openjd-cli (motionpatch[farm]) is not installed")


def _scene(tmp_path):
    s = bpy.context.scene.motion_patches
    lib = synthetic_library()
    s.library_path = str(tmp_path / "synthetic.mpl")
    lib.save(s.library_path)
    s.grid_width = s.grid_height = 4
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    s.characters, s.seed, s.duration = 3, 4, 0.5
    return s, lib


def test_export_usd_button_writes_the_panels_crowd(blank, tmp_path):
    from pxr import Usd, UsdSkel
    from motion_patches import engine, layout_grid
    s, lib = _scene(tmp_path)
    out = tmp_path / "crowd.usd"
    assert bpy.ops.motion_patches.export_usd(filepath=str(out)) == {'FINISHED'}
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    result = engine.simulate(lib, engine.layout_from_cells(w, h, kinds, origin), s)
    stage = Usd.Stage.Open(str(out))
    assert len([p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]) == 3
    for c in range(3):
        rot = UsdSkel.Animation(stage.GetPrimAtPath(f"/Crowd/c{c:06d}/Animation")).GetRotationsAttr()
        assert len(rot.GetTimeSamples()) == result.rotations.shape[1]
        got = np.array([[v.GetReal(), *v.GetImaginary()] for v in rot.Get(7)])
        np.testing.assert_array_equal(got, result.rotations[c, 7])
    with pytest.raises(RuntimeError, match=r"\*\.usd or \*\.usdc"):
        bpy.ops.motion_patches.export_usd(filepath=str(tmp_path / "crowd.abc"), check_existing=False)


def test_farm_job_button_needs_the_saved_shot_and_writes_its_range(blank, tmp_path):
    import yaml
    _scene(tmp_path)
    job = tmp_path / "job.yaml"
    with pytest.raises(RuntimeError, match="save the shot first"):
        bpy.ops.motion_patches.farm_job(filepath=str(job))
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 3, 9
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert bpy.ops.motion_patches.farm_job(filepath=str(job), chunk=4) == {'FINISHED'}
    t = yaml.safe_load(job.read_text())
    assert t["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"] == ["3..6", "7..9"]
    assert t["parameterDefinitions"][0]["default"] == "shot.blend"


def test_bake_and_usd_share_one_variation_rule(addon):
    """The bake's colours and body variants come from motionpatch.variation, which the USD export writes."""
    import motionpatch.variation as shared
    from motion_patches import body_mesh, variation
    assert (variation.value, variation.variant, variation.palette_colour) == (
        shared.value, shared.variant, shared.palette_colour)
    assert body_mesh.VARIANTS is shared.BODY_VARIANTS
    # The rule itself, pinned to the values the add-on's own copy gave before it moved (SplitMix64).
    assert (shared.value(1, 0), shared.value(1, 1)) == (0.36818951565166946, 0.9140224628703029)
