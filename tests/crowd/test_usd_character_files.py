"""Character sets from USD character files (motionpatch.usd_characters,
`export-usd --character RIG.usd[:WEIGHT]`): a user's rig in another DCC's
conventions (centimetres, Y up, joint frames of its own, other joint names)
is read, the crowd retargeted onto it, and the stage's joints and skinned
points, computed by USD's own UsdSkel (SkeletonQuery, SkinningQuery), land
on the retargeted skeleton's forward kinematics; Blender's importer reads
the same bones back."""
from __future__ import annotations

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import crowd_retarget, pose_math, usd_characters, variation
from motionpatch.cli import main as cli_main
from crowd_fixtures import walk_tile_library  # noqa: F401  (fixtures)

pxr = pytest.importorskip("pxr", reason="usd-core (motionpatch[usd]) is not installed")
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt  # noqa: E402

import usd_oracles  # noqa: E402
from retarget_fixtures import MIXAMO  # noqa: E402  (a Mixamo-style rig: cm, Y up)

#: Joints a vertex of the test mesh sits on (weight 1), and one vertex shared by two.
ON_JOINTS = ("LeftLeg", "RightLeg", "Head", "LeftHand")


def _frame(k: int) -> np.ndarray:
    """An arbitrary rotation per joint: the rig's joint frames are its own."""
    a, b = 0.7 * k + 0.3, 1.3 * k - 0.5
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    return np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, cb, -sb], [0, sb, cb]])


def write_rig(path, prefix="mixamorig:") -> list:
    """A UsdSkel character file of the MIXAMO rig: centimetres, Y up, its own joint frames, a skinned mesh;
    joint names with a namespace USD tokens cannot hold (jointNames keeps them)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    names = [prefix + n for n, *_ in MIXAMO]
    index = {n: j for j, (n, *_) in enumerate(MIXAMO)}
    parents = [index[p] if p else -1 for _, p, *_ in MIXAMO]
    tokens = []
    for j, p in enumerate(parents):
        e = names[j].replace(":", "_")
        tokens.append(e if p < 0 else f"{tokens[p]}/{e}")
    heads = np.array([h for _, _, h, _ in MIXAMO], np.float64)
    bind = []
    for j in range(len(names)):
        m = np.eye(4)
        m[:3, :3] = _frame(j).T  # row vectors
        m[3, :3] = heads[j]
        bind.append(Gf.Matrix4d(m.tolist()))
    root = UsdSkel.Root.Define(stage, "/Rig")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skeleton")
    skel.CreateJointsAttr(tokens)
    skel.CreateJointNamesAttr(names)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets([skel.GetPath()])
    mesh = UsdGeom.Mesh.Define(stage, "/Rig/Body")
    on = [index[n] for n in ON_JOINTS]
    pts = [heads[j] for j in on] + [(heads[on[0]] + heads[on[1]]) / 2]
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in pts]))
    mesh.CreateFaceVertexCountsAttr([3, 3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 1, 3, 4])
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateJointIndicesPrimvar(False, 2).Set(sum(([j, 0] for j in on), []) + [on[0], on[1]])
    binding.CreateJointWeightsPrimvar(False, 2).Set([1.0, 0.0] * len(on) + [0.5, 0.5])
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    stage.Save()
    return names


def test_a_character_file_in_other_conventions_plays_the_retargeted_crowd(walk_tile_library, tmp_path):
    rig_path = tmp_path / "rig.usda"
    names = write_rig(rig_path)
    character = usd_characters.read_character(rig_path)
    assert character.names == names
    heads = character.matrices[:, :3, 3]  # metres, Z up: the hips 1 m up
    np.testing.assert_allclose(heads[0], (0.0, 0.0, 1.0), atol=1e-9)
    crowd = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=3, seed=2)
    out = tmp_path / "crowd.usd"
    info = usd_characters.export_character_set(crowd, 1.0, out, [(character, 1.0)], seed=2)
    assert info["variants"] == [3]
    assert usd_oracles.validation_errors(out) == []
    # The oracle: the same crowd retargeted by the core, its skeleton's forward kinematics.
    result = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=3, seed=2).simulate(1.0)
    ch = crowd_retarget.retarget_crowd(result.rotations, result.root_positions, result.fps,
                                       walk_tile_library.motion.skeleton, character.target(),
                                       reference=walk_tile_library)
    F = result.frames
    fk = np.asarray(ch.database.world_positions(True)).reshape(3, F, len(names), 3)
    rot = pose_math.matrix_from_quat(np.asarray(ch.database.world_rotations(True))).reshape(3, F, len(names), 3, 3)
    G_T = pose_math.Y_UP_TO_Z_UP.T  # the core's rotations act on its Y-up rest offsets
    on = [ch.names.index("mixamorig:" + n) for n in ON_JOINTS]  # the stage's joints: the target's order
    times = [0, F // 2, F - 1]
    for c in range(3):
        joints, points = usd_oracles.joints_and_points(out, c, times)
        assert np.abs(joints - fk[c][times]).max() < 1e-3  # within 1 mm
        expect = fk[c][times][:, on]
        assert np.abs(points[:, :len(on)] - expect).max() < 1e-3
        # The shared vertex: half each leg's rigid motion from rest (the core's world rotations).
        rest = character.matrices[:, :3, 3][[names.index(n) for n in ch.names]]
        mid = (rest[on[0]] + rest[on[1]]) / 2
        blend = sum(0.5 * (fk[c][times][:, j] + np.einsum("tab,b->ta", rot[c][times][:, j] @ G_T, mid - rest[j]))
                    for j in on[:2])
        assert np.abs(points[:, len(on)] - blend).max() < 1e-3
    assert np.abs(fk[:, -1, 0, :2] - fk[:, 0, 0, :2]).max() > 0.3  # they walk


def test_export_usd_command_with_a_character_set(walk_tile_library, tmp_path, capsys):
    rig_a, rig_b = tmp_path / "a.usda", tmp_path / "b.usda"
    write_rig(rig_a, "charA:")
    write_rig(rig_b, "charB:")
    lib = tmp_path / "walk.mpl"
    walk_tile_library.save(str(lib))
    layout = tmp_path / "layout.json"
    layout.write_text(__import__("json").dumps(mp.Layout.grid(5, 5, "walkable").to_json()))
    out = tmp_path / "set.usd"
    assert cli_main(["export-usd", "--library", str(lib), "--layout", str(layout), "--characters", "8",
                     "--seconds", "0.5", "--seed", "6", "--out", str(out), "--character", str(rig_a),
                     "--character", f"{rig_b}:3", "--quiet"]) == 0
    stage = Usd.Stage.Open(str(out))
    pick = [variation.member(6, c, [1.0, 3.0]) for c in range(8)]
    assert 0 < sum(pick) < 8
    for c in range(8):
        prim = stage.GetPrimAtPath(f"/Crowd/c{c:06d}")
        assert prim.GetAttribute("motionpatch:variant").Get() == pick[c]
        assert prim.GetAttribute("motionpatch:variantName").Get() == ("a", "b")[pick[c]]
        joints = UsdSkel.Skeleton(stage.GetPrimAtPath(f"/Crowd/c{c:06d}/Skeleton")).GetJointsAttr().Get()
        assert joints[0] == ("charA_Hips", "charB_Hips")[pick[c]]
    # A member nobody plays (weight 0) still has its skeleton and body in the stage.
    crowd = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=3, seed=6)
    info = usd_characters.export_character_set(crowd, 0.2, tmp_path / "zero.usd", [(rig_a, 1.0), (rig_b, 0.0)])
    assert info["variants"] == [3, 0]
    zero = Usd.Stage.Open(str(tmp_path / "zero.usd"))
    assert UsdSkel.Skeleton(zero.GetPrimAtPath("/MP_Prototypes/Skeleton1")).GetJointsAttr().Get()[0] == "charB_Hips"
    assert zero.GetPrimAtPath("/MP_Prototypes/Body1/Body").IsA(UsdGeom.Mesh)
    # Bad character files fail before the crowd runs, naming the file.
    empty = tmp_path / "empty.usda"
    Usd.Stage.CreateNew(str(empty)).Save()
    for bad, message in ((empty, "exactly one UsdSkel Skeleton"), (tmp_path / "none.usd", "no USD stage")):
        capsys.readouterr()
        assert cli_main(["export-usd", "--library", str(lib), "--layout", str(layout), "--out",
                         str(tmp_path / "x.usd"), "--character", str(bad), "--quiet"]) != 0
        err = capsys.readouterr().err
        assert message in err and str(bad) in err, err
    assert not (tmp_path / "x.usd").exists()


@pytest.mark.blender
def test_blender_reads_back_a_character_file_rig(walk_tile_library, tmp_path):
    pytest.importorskip("bpy")
    rig_path = tmp_path / "rig.usda"
    names = write_rig(rig_path)
    character = usd_characters.read_character(rig_path)
    result = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=2, seed=9).simulate(1.0)
    crowd = mp.Crowd(walk_tile_library, mp.Layout.grid(5, 5, "walkable"), characters=2, seed=9)
    out = tmp_path / "crowd.usd"
    usd_characters.export_character_set(crowd, 1.0, out, [(character, 1.0)], seed=9, instance_bodies=False)
    ch = crowd_retarget.retarget_crowd(result.rotations, result.root_positions, result.fps,
                                       walk_tile_library.motion.skeleton, character.target(),
                                       reference=walk_tile_library)
    F = result.frames
    fk = np.asarray(ch.database.world_positions(True)).reshape(2, F, len(names), 3)
    frames = [0, F // 2, F - 1]
    got = usd_oracles.blender_read_back(out, frames, tmp_path)
    assert int(got["skinned"]) == 2
    for c in range(2):
        bones = [str(n) for n in got[f"names_{c}"]]
        for b, name in enumerate(bones):
            expect = fk[c, frames, [n.replace(":", "_") for n in ch.names].index(name)]
            assert np.abs(got[f"heads_{c}"][:, b] - expect).max() < 1e-3, (c, name)
