"""USD export (motionpatch.usd_export): the stage USD's own validators accept,
read back through pxr and through Blender's USD importer, against the crowd's
poses (CrowdResult.joint_positions, NumPy forward kinematics)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import usd_export, usd_rig, variation
import usd_oracles
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401  (fixtures)

pxr = pytest.importorskip("pxr", reason="usd-core (motionpatch[usd]) is not installed")
from pxr import Sdf, Usd, UsdGeom, UsdSkel  # noqa: E402

TESTS_DIR = Path(__file__).resolve().parents[1]


def _crowd(lib, n=3, seed=5, warmup=0):
    crowd = mp.Crowd(lib, mp.Layout.grid(4, 4, "walkable"), characters=n, seed=seed)
    if warmup:
        crowd.step(warmup, poses=False)
    return crowd


_validation_errors = usd_oracles.validation_errors


_open_stages: dict = {}


def _samples(path, c):
    """Character c's rotation and translation attributes (the stage kept open: attributes need it)."""
    stage = _open_stages.setdefault(str(path), Usd.Stage.Open(str(path)))
    anim = UsdSkel.Animation(stage.GetPrimAtPath(f"/Crowd/c{c:06d}/Animation"))
    return anim.GetRotationsAttr(), anim.GetTranslationsAttr()


def test_validators_accept_the_stage_and_catch_a_broken_one(synthetic_lib, tmp_path):
    out = tmp_path / "crowd.usd"
    _crowd(synthetic_lib).simulate(1.0).save_usd(out, seed=5)
    assert _validation_errors(out) == []
    # The same validators fail a stage that lost its up axis and a binding schema.
    layer = Sdf.Layer.FindOrOpen(str(out))
    broken = tmp_path / "broken.usda"
    layer.Export(str(broken))
    stage = Usd.Stage.Open(str(broken))
    stage.ClearMetadata("upAxis")
    stage.GetPrimAtPath("/Crowd/c000000").RemoveAPI(UsdSkel.BindingAPI)
    stage.GetRootLayer().Save()
    names = {n for n, _ in _validation_errors(broken)}
    assert names, "the validators accept anything: they are no oracle"


def test_metadata_and_samples_round_trip(synthetic_lib, tmp_path):
    result = _crowd(synthetic_lib, warmup=7).simulate(1.0)
    out = tmp_path / "crowd.usdc"
    info = result.save_usd(out, seed=5)
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == result.fps == stage.GetFramesPerSecond()
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (7, 7 + result.frames - 1)
    assert (info["start_time_code"], info["end_time_code"]) == (7, 36)
    for c in range(result.characters):
        rot, trans = _samples(out, c)
        assert rot.GetTimeSamples() == list(range(7, 7 + result.frames))
        for f in (0, 13, result.frames - 1):
            q = np.array([[v.GetReal(), *v.GetImaginary()] for v in rot.Get(7 + f)])
            np.testing.assert_array_equal(q, result.rotations[c, f])
            t = np.array(trans.Get(7 + f))
            np.testing.assert_array_equal(t[0], result.root_positions[c, f])
            np.testing.assert_allclose(t[1:], result.offsets[1:], atol=0)


def test_rewriting_an_open_stage_shows_the_new_one(synthetic_lib, tmp_path):
    out = tmp_path / "crowd.usd"
    _crowd(synthetic_lib, n=2).simulate(0.2).save_usd(out)
    stage = Usd.Stage.Open(str(out))  # kept open (USD caches the layer) while the file is replaced
    _crowd(synthetic_lib, n=5).simulate(0.2).save_usd(out)
    assert Usd.Stage.Open(str(out)).GetPrimAtPath("/Crowd/c000004").IsValid()
    assert stage.GetPrimAtPath("/Crowd/c000004").IsValid()


def test_variation_and_instanced_bodies(synthetic_lib, tmp_path):
    out = tmp_path / "crowd.usd"
    _crowd(synthetic_lib, n=12, seed=99).simulate(0.2).save_usd(out, seed=99)
    stage = Usd.Stage.Open(str(out))
    seen = set()
    for c in range(12):
        prim = stage.GetPrimAtPath(f"/Crowd/c{c:06d}")
        assert prim.IsA(UsdSkel.Root)
        pv = UsdGeom.PrimvarsAPI(prim)
        v = pv.GetPrimvar(variation.PROPERTY).Get()
        assert v == pytest.approx(variation.value(99, c), abs=1e-7)  # stored as float
        assert tuple(pv.GetPrimvar("displayColor").Get()[0]) == pytest.approx(variation.palette_colour(v))
        k = prim.GetAttribute("motionpatch:variant").Get()
        assert k == variation.variant(99, c, len(variation.BODY_VARIANTS))
        seen.add(k)
        body = stage.GetPrimAtPath(f"/Crowd/c{c:06d}/Body")
        assert body.IsInstance()
        assert body.GetPrototype() is not None
        mesh = [p for p in Usd.PrimRange(body, Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Mesh)]
        assert len(mesh) == 1
        assert UsdSkel.BindingAPI(mesh[0]).GetInheritedSkeleton().GetPath() == f"/Crowd/c{c:06d}/Skeleton"
    assert seen == {0, 1}  # 12 characters draw both body variants (seed 99)
    assert len(stage.GetPrototypes()) == 2  # each body stored and instanced once


def test_streamed_export_equals_the_result_and_pieces_join(synthetic_lib, tmp_path, monkeypatch):
    expected = _crowd(synthetic_lib, n=5).simulate(3.0)
    per_frame = (10 * 4 + 3) * 4 * 3
    monkeypatch.setattr(usd_export, "PIECE_BYTES", 5 * per_frame * 7)  # 7 frames per piece, 1 character per group
    assert usd_export.piece_frames(5, 10, 90) == 7 and usd_export.group_characters(5, 10, 90) == 1
    fractions = []
    out = tmp_path / "streamed.usd"
    usd_export.export_crowd(_crowd(synthetic_lib, n=5), 3.0, out, seed=5, progress=fractions.append)
    share = usd_export.SIMULATION_SHARE
    assert fractions == pytest.approx([share * min(f + 7, 90) / 90 for f in range(0, 90, 7)] +
                                      [share + (1 - share) * c / 5 for c in range(1, 6)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["streamed.usd"]  # no scratch left
    # Each sample is written once: as large as one whole write (appending the same samples
    # piece by piece rewrote every earlier sample list at each save: ~30 % more here).
    monkeypatch.setattr(usd_export, "PIECE_BYTES", 128 << 20)
    whole = tmp_path / "whole" / "crowd.usd"
    whole.parent.mkdir()
    expected.save_usd(whole, seed=5)
    assert out.stat().st_size < 1.05 * whole.stat().st_size
    for c in range(5):
        rot, trans = _samples(out, c)
        got = np.array([[[v.GetReal(), *v.GetImaginary()] for v in rot.Get(f)] for f in range(90)])
        np.testing.assert_array_equal(got, expected.rotations[c])
        np.testing.assert_array_equal(np.array([trans.Get(f)[0] for f in range(90)]), expected.root_positions[c])


def test_a_failed_write_leaves_no_stage(synthetic_lib, tmp_path):
    out = tmp_path / "crowd.usd"
    out.write_bytes(b"old")
    with pytest.raises(mp.Cancelled):
        usd_export.export_crowd(_crowd(synthetic_lib), 1.0, out, progress=lambda f: True)
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crowd.usd"]
    with pytest.raises(mp.MotionPatchError, match=r"\*\.usd or \*\.usdc"):
        _crowd(synthetic_lib).simulate(0.1).save_usd(tmp_path / "crowd.usda")
    with pytest.raises(mp.MotionPatchError, match="no poses"):
        _crowd(synthetic_lib).simulate(0.1, poses=False).save_usd(tmp_path / "x.usd")


def test_a_usd_error_names_the_prim_and_leaves_no_stage(synthetic_lib, tmp_path, monkeypatch):
    from pxr import Tf, Vt
    calls = []

    def failing(values):  # USD refuses the 3rd character's samples
        calls.append(1)
        if len(calls) > 2 * 15:
            raise Tf.ErrorException("coding error: bad value")
        return real(values)

    real = Vt.QuatfArray.FromNumpy
    monkeypatch.setattr(Vt.QuatfArray, "FromNumpy", staticmethod(failing))
    monkeypatch.setattr(usd_export, "PIECE_BYTES", 1)  # one character per group: two are saved first
    out = tmp_path / "crowd.usd"
    with pytest.raises(mp.MotionPatchError, match=r"crowd\.usd: writing /Crowd/c000002/Animation: .*bad value"):
        usd_export.export_crowd(_crowd(synthetic_lib), 0.5, out)
    assert list(tmp_path.iterdir()) == []


def test_a_layout_whose_props_all_fail_writes_nothing(tmp_path, capsys):
    from motionpatch.commands import export_usd

    class Unjoined:  # a crowd whose only prop got no bridge (Crowd.prop_stats() entries)
        def prop_stats(self):
            return [{"name": "box A", "bridges_in": 0, "bridges_out": 2, "x": 1.0, "y": 2.0}]

    layout = mp.Layout.grid(4, 4, "walkable")
    layout.props = ["box A"]
    with pytest.raises(mp.MotionPatchError, match="none of the layout's 1 props can be used.*nothing was written"):
        export_usd._check_props(Unjoined(), layout, tmp_path / "c.usd")
    assert "warning: prop 'box A' cannot be used: 0 bridges in, 2 out" in capsys.readouterr().err
    layout.props = ["box A", "bench"]  # one of two still usable: a warning only
    export_usd._check_props(Unjoined(), layout, tmp_path / "c.usd")


def test_missing_usd_core_is_said_before_any_work(monkeypatch, tmp_path, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pxr" else real(name, *a))
    from motionpatch.cli import main
    # The library does not exist: the missing package must be reported first.
    rc = main(["export-usd", "--library", str(tmp_path / "none.mpl"), "--layout", "x.json", "--out",
               str(tmp_path / "c.usd")])
    err = capsys.readouterr().err
    assert rc == 1 and "usd-core" in err and "motionpatch[usd]" in err and "none.mpl" not in err


def test_export_usd_command(synthetic_lib, tmp_path, capsys):
    from motionpatch.cli import main
    lib_path, layout_path = tmp_path / "lib.mpl", tmp_path / "layout.json"
    synthetic_lib.save(str(lib_path))
    layout_path.write_text(__import__("json").dumps(mp.Layout.grid(4, 4, "walkable").to_json()))
    out = tmp_path / "crowd.usd"
    assert main(["export-usd", "--library", str(lib_path), "--layout", str(layout_path), "--characters", "3",
                 "--seconds", "0.5", "--seed", "5", "--out", str(out), "--quiet"]) == 0
    assert "3 characters x 15 frames" in capsys.readouterr().out
    expected = _crowd(synthetic_lib).simulate(0.5)
    rot, _ = _samples(out, 2)
    np.testing.assert_array_equal([[v.GetReal(), *v.GetImaginary()] for v in rot.Get(14)], expected.rotations[2, 14])


def _blender_heads(stage, frames, tmp_path, python=sys.executable):
    return usd_oracles.blender_read_back(stage, frames, tmp_path, python)


_blender_pythons = usd_oracles.blender_pythons


def _check_blender_reads_back(result, stage, tmp_path, python=sys.executable, skinned=None):
    """Blender's evaluated bone heads = the runtime's FK within 1 mm; frame range = time codes."""
    start, end = result.start_frame, result.start_frame + result.frames - 1
    frames = [start, start + 1, (start + end) // 2, end]
    got = _blender_heads(stage, frames, tmp_path, python)
    assert list(got["frame_range"]) == [start, end]
    assert list(got["characters"]) == list(range(result.characters))
    if skinned is not None:
        assert int(got["skinned"]) == skinned
    tokens = [t.split("/")[-1] for t in usd_rig.joint_tokens(result.joint_names, result.parents)]
    assert sorted(str(n) for n in got["names"]) == sorted(tokens)
    for b, name in enumerate(got["names"]):
        fk = result.joint_positions(tokens.index(str(name)))  # (characters, frames, 3)
        for i, f in enumerate(frames):
            err = np.abs(got["heads"][i, :, b] - fk[:, f - start]).max()
            assert err < 1e-3, f"bone {name} frame {f}: Blender is {err * 1000:.2f} mm off the runtime's FK"


@pytest.mark.blender
@pytest.mark.parametrize("instance_bodies", [True, False])
def test_blender_reads_back_the_runtime_poses(walk_tile_library, tmp_path, instance_bodies):
    pytest.importorskip("bpy")
    crowd = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=4, seed=3)
    crowd.step(11, poses=False)  # time codes start at the crowd frame 11
    result = crowd.simulate(2.0)
    stage = tmp_path / "crowd.usd"
    result.save_usd(stage, seed=3, instance_bodies=instance_bodies)
    # Blender skins a body per character only where the references are not instanced.
    _check_blender_reads_back(result, stage, tmp_path, skinned=0 if instance_bodies else 4)


@pytest.mark.blender
def test_blender_reads_back_a_rig_with_names_usd_cannot_hold(monkeypatch, tmp_path):
    """A user's rig named like exporters name them (namespaces, spaces, dots, leading digits,
    duplicates after cleaning): the joints are renamed for USD and still land on the runtime's FK."""
    pytest.importorskip("bpy")
    import crowd_fixtures
    names = ["mixamorig:Root", "mixamorig:Hips", "Left Hip", "Left.Knee", "Left-Toe", "Right Hip", "Right.Knee",
             "Right-Toe", "2nd spine", "mixamorig:Head"]
    monkeypatch.setattr(crowd_fixtures, "JOINTS",
                        [(n, p, o) for n, (_, p, o) in zip(names, crowd_fixtures.JOINTS)])
    lib = crowd_fixtures.synthetic_library()
    assert list(lib.motion.joint_names) == names
    result = _crowd(lib, n=3, seed=8, warmup=5).simulate(1.5)
    stage = tmp_path / "rig.usd"
    result.save_usd(stage, seed=8, instance_bodies=False)
    tokens = usd_rig.joint_tokens(names, result.parents)
    assert tokens[2] == "mixamorig_Root/mixamorig_Hips/Left_Hip" and tokens[8].endswith("/_2nd_spine")
    _check_blender_reads_back(result, stage, tmp_path, skinned=3)


@pytest.mark.blender
def test_other_blenders_read_back_the_runtime_poses(walk_tile_library, tmp_path):
    others = _blender_pythons()[1:]
    if not others:
        pytest.skip("no other Blender: scripts/bpy-venv 5.0 makes one")
    result = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=3, seed=4).simulate(1.0)
    stage = tmp_path / "crowd.usd"
    result.save_usd(stage, seed=4, instance_bodies=False)
    for python in others:
        _check_blender_reads_back(result, stage, tmp_path, python, skinned=3)


@pytest.mark.blender
def test_export_runs_on_blenders_own_usd(synthetic_lib, tmp_path):
    """Inside Blender the add-on has no usd-core: Blender's bundled pxr writes the same samples."""
    import glob
    import importlib.util
    spec = importlib.util.find_spec("bpy")
    if spec is None:
        pytest.skip("the bpy wheel is not installed")
    bundled = glob.glob(str(Path(spec.origin).parent / "*" / "python" / "lib" / "python3*" / "site-packages"))
    bundled = [p for p in bundled if (Path(p) / "pxr").is_dir()]
    if not bundled:
        pytest.skip("this bpy bundles no pxr")
    out = tmp_path / "crowd.usd"
    script = (f"import sys; sys.path.insert(0, {str(TESTS_DIR)!r}); import bpy, pxr; "
              f"assert pxr.__file__.startswith({bundled[0]!r}), pxr.__file__; "
              "import motionpatch as mp; from crowd_fixtures import synthetic_library; "
              "r = mp.Crowd(synthetic_library(), mp.Layout.grid(4, 4, 'walkable'), characters=3, seed=5).simulate(1.0); "
              f"r.save_usd({str(out)!r}, seed=5)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([bundled[0], os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    expected = _crowd(synthetic_lib).simulate(1.0)
    rot, trans = _samples(out, 1)
    np.testing.assert_array_equal([[v.GetReal(), *v.GetImaginary()] for v in rot.Get(9)], expected.rotations[1, 9])
    assert _validation_errors(out) == []
