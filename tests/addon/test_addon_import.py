"""The add-on's BVH import matches Blender's own importer (io_anim_bvh)."""
from __future__ import annotations

from pathlib import Path

import motionpatch

import numpy as np
import pytest

from addon_fixtures import addon, blank, bone_heads, bpy  # noqa: F401
from bvh_reference import plain_copy, plain_name

# io_anim_bvh never closes the file it reads (a ResourceWarning at collection).
pytestmark = [pytest.mark.filterwarnings("ignore::ResourceWarning"),
              pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")]

FILES = [
    "bandai_namco/dataset-2/walk/dataset-2_walk_normal_001.bvh",  # 6 channels on every joint, ZXY
    "cmu_3dsmax_bvh11/131_01.bvh",                               # mixed ZYX / ZXY orders
    "sfu_motionviewer/HopOverObstacle001.bvh",                   # XYZ, CRLF, inches
    "cmu_daz_creativeinquiry/05_20-daz.bvh",                     # 43 joints, 14 End Sites
]


def _reference(path, scale, folder):
    bpy.ops.import_anim.bvh(filepath=str(plain_copy(path, folder)), global_scale=scale)
    ref = bpy.context.view_layer.objects.active
    for idb in (ref, ref.data, ref.animation_data.action):
        idb.name = idb.name + "_blender"
    return ref


@pytest.mark.parametrize("rel", FILES)
@pytest.mark.parametrize("rotate_mode", ["NATIVE", "QUATERNION"])
def test_import_matches_blender_importer(blank, mocap_dir, rel, rotate_mode, tmp_path):
    path = mocap_dir / rel
    scale = 0.01 if "bandai" in rel else 1.0
    ref = _reference(path, scale, tmp_path)
    stem = Path(plain_name(path)).stem  # the take's name, also for x.bvh.gz
    s = blank.scene.motion_patches
    s.import_guess_units = False  # the given Scale wins
    s.import_scale = scale
    s.rotate_mode = rotate_mode
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    src = s.sources[-1]
    ob = src.armature
    assert ob.name == stem and ob.data.name == stem
    assert ob.animation_data.action.name == stem
    assert [b.name for b in ob.data.bones] == [b.name for b in ref.data.bones]
    assert np.allclose(np.array(ob.matrix_world), np.array(ref.matrix_world))
    size = max(b.head_local.length for b in ref.data.bones)
    tol = 1e-5 * size + 1e-6
    for b in ob.data.bones:
        r = ref.data.bones[b.name]
        assert (b.head_local - r.head_local).length < tol, b.name
        assert (b.tail_local - r.tail_local).length < tol, b.name
        assert np.allclose(np.array(b.matrix_local), np.array(r.matrix_local), atol=1e-4), b.name
        assert b.parent is None if r.parent is None else b.parent.name == r.parent.name
        assert b.use_connect == r.use_connect
    frames = src.frame_count
    assert frames > 100
    for f in (1, 2, 17, frames // 2, frames):
        blank.scene.frame_set(f)
        ours, theirs = bone_heads(ob), bone_heads(ref)
        worst = max((ours[n] - theirs[n]).length for n in ours)
        assert worst < 2e-5 * size + 1e-5, (f, worst)
    fc = ob.animation_data.action.fcurves if not hasattr(ob.animation_data, "action_slot") else \
        ob.animation_data.action.layers[0].strips[0].channelbag(ob.animation_data.action_slot).fcurves
    assert all(k.interpolation == 'LINEAR' for k in fc[0].keyframe_points)
    assert fc[0].keyframe_points[0].co.x == 1.0
    assert len(fc[0].keyframe_points) == frames


def test_import_folder_fills_source_list(blank, mocap_dir):
    folder = mocap_dir / "cmu_3dsmax_bvh11"
    assert bpy.ops.motion_patches.import_bvh(directory=str(folder)) == {'FINISHED'}
    s = blank.scene.motion_patches
    assert [x.name for x in s.sources] == ["131_01", "131_02", "131_03"]
    assert [x.frame_count for x in s.sources] == [994, 1247, 1102]
    assert all(x.armature and x.armature.type == 'ARMATURE' for x in s.sources)


def test_import_while_the_user_edits_a_mesh(blank, mocap_dir):
    """Import needs no active object and leaves the user's Edit Mode alone
    (old code switched the user's mesh to Object Mode to build the bones)."""
    mesh = bpy.data.meshes.new("UserMesh")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    user = bpy.data.objects.new("UserMesh", mesh)
    blank.scene.collection.objects.link(user)
    blank.view_layer.objects.active = user
    assert bpy.ops.object.mode_set(mode='EDIT') == {'FINISHED'}
    assert bpy.ops.motion_patches.import_bvh(filepath=str(mocap_dir / FILES[2])) == {'FINISHED'}
    ob = blank.scene.motion_patches.sources[0].armature
    assert ob is not None and len(ob.data.bones) > 10 and ob.pose is not None and ob.animation_data.action
    assert user.mode == 'EDIT' and blank.view_layer.objects.active == user
    bpy.ops.object.mode_set(mode='OBJECT')


def test_motion_type_guess(blank, mocap_dir):
    folder = mocap_dir / "bandai_namco/dataset-1"
    files = motionpatch.take_files(folder, "dataset-1_*_normal_001.bvh")[:3]
    for f in files:
        bpy.ops.motion_patches.import_bvh(filepath=str(f))
    got = {x.name: x.motion_type for x in blank.scene.motion_patches.sources}
    for name, kind in got.items():
        if "run" in name or "dash" in name:
            assert kind == 'RUN'
        elif "walk" in name:
            assert kind == 'WALK'


def test_unreadable_bvh_reports_error_and_changes_nothing(blank, tmp_path, mocap_dir):
    import shutil
    bad = tmp_path / "b_broken.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    shutil.copy(mocap_dir / FILES[1], tmp_path / "a_good.bvh")  # read first, imported never
    before = (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures))
    with pytest.raises(RuntimeError, match="b_broken.bvh"):
        bpy.ops.motion_patches.import_bvh(directory=str(tmp_path))
    with pytest.raises(RuntimeError, match="b_broken.bvh"):
        bpy.ops.motion_patches.import_bvh(directory=str(tmp_path),
                                          files=[{"name": "a_good.bvh"}, {"name": "b_broken.bvh"}])
    with pytest.raises(RuntimeError, match="no such file"):
        bpy.ops.motion_patches.import_bvh(filepath=str(tmp_path / "missing.bvh"))
    assert (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures)) == before
    assert len(blank.scene.motion_patches.sources) == 0


def test_import_shows_the_guessed_scale(blank, mocap_dir):
    """Without Guess units the take is imported at the given scale and the
    Mocap panel still shows the core's guess (SFU: inches)."""
    s = blank.scene.motion_patches
    s.import_guess_units = False
    s.import_scale = 1.0
    path = mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh"
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    src = s.sources[-1]
    assert src.guessed_scale == pytest.approx(0.0254)
    assert src.import_scale == pytest.approx(1.0)
    assert "(inch)" in src.units and "leg length" in src.units
    assert s.guess_units  # building guesses too unless switched off


CMU_UNIT = 0.0254 / 0.45  # the CMU ASF length unit the cgspeed conversions keep
GUESSED = [("sfu_motionviewer/HopOverObstacle001.bvh", 0.0254),  # inches
           ("cmu_3dsmax_bvh11/131_01.bvh", CMU_UNIT)]           # CMU units: the pelvis ~17 units up


def _pelvis_height(context, ob, frames) -> float:
    """Median world height of the evaluated Hips head over frames [m]."""
    heights = []
    for f in frames:
        context.scene.frame_set(f)
        heights.append(bone_heads(ob)["Hips"].z)
    return float(np.median(heights))


@pytest.mark.parametrize("rel,unit", GUESSED)
def test_default_import_applies_the_guessed_units(blank, mocap_dir, rel, unit, capfd, tmp_path):
    """Default settings: the core's guess is applied, so a take in inches or
    CMU units stands a human height in metres (pelvis 0.8-1.1 m) and matches
    Blender's importer at the unit its source documents; the report says
    the scale. (The old import used Scale 1.0: pelvis at 17-35 m.)"""
    path = mocap_dir / rel
    ref = _reference(path, unit, tmp_path)
    s = blank.scene.motion_patches
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}  # default settings
    src = s.sources[-1]
    frames = range(1, src.frame_count + 1, max(1, src.frame_count // 20))
    assert 0.8 < _pelvis_height(blank, src.armature, frames) < 1.1
    assert src.import_scale == pytest.approx(unit) and src.guessed_scale == pytest.approx(unit)
    assert s.import_guess_units and s.import_scale == 1.0  # the defaults did it
    assert f"at scale {unit:.4g} (guessed)" in capfd.readouterr().out  # the INFO report
    for f in (1, src.frame_count // 2):
        blank.scene.frame_set(f)
        ours, theirs = bone_heads(src.armature), bone_heads(ref)
        assert max((ours[n] - theirs[n]).length for n in ours) < 1e-4, f


def test_default_import_turns_a_z_up_file_up(blank, mocap_dir, tmp_path):
    """The guessed up axis is applied: the SFU take rewritten Z up (inches)
    stands exactly where the original Y-up take does."""
    import motionpatch
    from io_fixtures import write_z_up
    path = mocap_dir / GUESSED[0][0]
    z_path = tmp_path / "z_up.bvh"
    write_z_up(motionpatch.read_takes(path)[0][0], z_path, 0.0254)
    s = blank.scene.motion_patches
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    assert bpy.ops.motion_patches.import_bvh(filepath=str(z_path)) == {'FINISHED'}
    y_src, z_src = s.sources[0], s.sources[1]
    assert "+Z up" in z_src.units and z_src.import_scale == pytest.approx(0.0254)
    for f in (1, 300, y_src.frame_count):
        blank.scene.frame_set(f)
        ours, theirs = bone_heads(z_src.armature), bone_heads(y_src.armature)
        assert max((ours[n] - theirs[n]).length for n in ours) < 1e-4, f
    assert 0.8 < _pelvis_height(blank, z_src.armature, range(1, z_src.frame_count, 50)) < 1.1


def test_manual_scale_wins_when_guessing_is_off(blank, mocap_dir):
    path = mocap_dir / GUESSED[1][0]
    s = blank.scene.motion_patches
    s.import_guess_units = False
    s.import_scale = 0.5
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    src = s.sources[-1]
    assert src.import_scale == 0.5 and src.guessed_scale == pytest.approx(CMU_UNIT)
    frames = range(1, src.frame_count + 1, max(1, src.frame_count // 20))
    ratio = _pelvis_height(blank, src.armature, frames) / 0.5
    s.import_guess_units = True
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    assert ratio * CMU_UNIT == pytest.approx(_pelvis_height(blank, s.sources[-1].armature, frames), rel=1e-4)


def test_failed_guess_refuses_naming_the_file(blank, tmp_path):
    """Implausible proportions and no manual scale: an error naming the file
    and saying what to switch; the scene is unchanged. A manual scale imports it."""
    from io_fixtures import stick_figure
    bad = stick_figure(tmp_path, hip=100.0)  # the pelvis 2.2 leg lengths over the feet
    s = blank.scene.motion_patches
    before = (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures))
    with pytest.raises(RuntimeError, match=r"figure\.bvh.*implausible.*Guess units"):
        bpy.ops.motion_patches.import_bvh(filepath=str(bad))
    assert (len(bpy.data.objects), len(bpy.data.actions), len(bpy.data.armatures)) == before
    assert len(s.sources) == 0
    s.import_guess_units = False
    s.import_scale = 0.01
    assert bpy.ops.motion_patches.import_bvh(filepath=str(bad)) == {'FINISHED'}
    assert s.sources[-1].import_scale == pytest.approx(0.01) and s.sources[-1].guessed_scale == 0.0


def test_import_gzip_bvh_plays_as_the_plain_file(blank, mocap_dir, tmp_path):
    """A .bvh.gz take (read by motionpatch.bvh_gzip) imports as the same take
    plain: named without '.bvh.gz', the same bones and poses; a truncated one
    is an error naming it that changes nothing."""
    import gzip
    plain = plain_copy(mocap_dir / FILES[2], tmp_path)  # the sample stores it compressed already
    packed = tmp_path / "gz" / (plain.name + ".gz")
    packed.parent.mkdir()
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    for path in (plain, packed):
        assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    a, b = (x.armature for x in blank.scene.motion_patches.sources)
    assert b.name == plain.stem + ".001" and blank.scene.motion_patches.sources[1].name.startswith(plain.stem)
    assert [x.name for x in a.data.bones] == [x.name for x in b.data.bones]
    for f in (1, 40, blank.scene.motion_patches.sources[0].frame_count):
        blank.scene.frame_set(f)
        ours, theirs = bone_heads(b), bone_heads(a)
        assert max((ours[n] - theirs[n]).length for n in ours) < 1e-9, f
    bad = tmp_path / "bad" / "cut.bvh.gz"
    bad.parent.mkdir()
    bad.write_bytes(packed.read_bytes()[:2000])
    before = (len(bpy.data.objects), len(bpy.data.actions), len(blank.scene.motion_patches.sources))
    with pytest.raises(RuntimeError, match="cut.bvh.gz"):
        bpy.ops.motion_patches.import_bvh(directory=str(bad.parent))
    assert (len(bpy.data.objects), len(bpy.data.actions), len(blank.scene.motion_patches.sources)) == before
