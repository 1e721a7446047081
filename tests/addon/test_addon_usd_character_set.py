"""Export USD with a character set (blender_addon/usd_character.py): each
armature of the set is a variant with its own skeleton and the artist's
skinned meshes; every character gets the armature Bake Crowd gives it (same
seed) and the same variation. Oracles: the runtime's poses (NumPy forward
kinematics) for the rig with the library's bones, the bake's evaluated bones
and deformed meshes for a user's rig with another skeleton (retargeted), both
read back through Blender's own USD importer in a fresh process."""
from __future__ import annotations

import numpy as np
import pytest

import usd_oracles
from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from addon_retarget_fixtures import characters, evaluated_heads, mixamo_rig

pxr = pytest.importorskip("pxr", reason="usd-core (motionpatch[usd]) is not installed")
N = 6
MIXAMO_WEIGHTED = ("mixamorig:LeftLeg", "mixamorig:RightLeg", "mixamorig:Head", "mixamorig:LeftForeArm")


def _skinned(ob, points, groups):
    """A mesh of `points` (armature space) parented to `ob`, vertex k weighted by groups[k] ({bone: w})."""
    mesh = bpy.data.meshes.new(ob.name + "Mesh")
    mesh.from_pydata(points, [], [(0, 1, 2), (1, 2, 3)])
    mesh.uv_layers.new(name="UVMap")
    body = bpy.data.objects.new(ob.name + "Mesh", mesh)
    bpy.context.scene.collection.objects.link(body)
    body.parent = ob
    for k, weights in enumerate(groups):
        for bone, w in weights.items():
            g = body.vertex_groups.get(bone) or body.vertex_groups.new(name=bone)
            g.add([k], w, 'REPLACE')
    body.modifiers.new("Armature", 'ARMATURE').object = ob
    return body


def _library_rig(result):
    """An armature with the library's bones and a mesh skinned to two of them (one vertex shared)."""
    from motion_patches import bake
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name="RigA")
    ob = bpy.data.objects.new("RigA", rig)
    bpy.context.scene.collection.objects.link(ob)
    a, b = result.joint_names[2], result.joint_names[-1]
    pts = [tuple(rig.bones[a].head_local), tuple(rig.bones[a].tail_local), tuple(rig.bones[b].head_local),
           tuple(rig.bones[b].tail_local + rig.bones[a].head_local) ]
    _skinned(ob, pts, [{a: 1.0}, {a: 0.5, b: 0.5}, {b: 1.0}, {b: 0.25, a: 0.75}])
    return ob


def _mixamo():
    ob = mixamo_rig(bpy.context)
    pts = [tuple(ob.data.bones[n].head_local) for n in MIXAMO_WEIGHTED]
    _skinned(ob, pts, [{n: 1.0} for n in MIXAMO_WEIGHTED[:3]] + [{MIXAMO_WEIGHTED[3]: 0.6, "mixamorig:LeftArm": 0.4}])
    return ob


def _scene(library):
    from motion_patches import layout_grid, variation
    s = bpy.context.scene.motion_patches
    s.library_path = str(library)
    s.grid_object = layout_grid.create_grid(bpy.context, 4, 4, 1.6, origin=(0.0, 0.0))
    s.seed = next(k for k in range(50) if 0 < sum(variation.member(k, c, [1.0, 1.0]) for c in range(N)) < N)
    s.characters, s.duration, s.bake_motion = N, 1.0, 'HERO'
    return s


def _runtime(s, library):
    import motionpatch
    from motion_patches import engine, layout_grid
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    return engine.simulate(motionpatch.load_library(str(library)), engine.layout_from_cells(w, h, kinds, origin), s)


def _bake_truth(frames):
    """{character: ({bone: heads (frames, 3)}, {mesh name: verts (frames, V, 3)})} of the baked crowd."""
    ctx = bpy.context
    truth = {int(o.name.rsplit("_", 1)[1]): ({}, {}) for o in characters()}
    for i, f in enumerate(frames):
        ctx.scene.frame_set(f + 1)  # the bake starts at frame 1, time code 0
        dg = ctx.evaluated_depsgraph_get()
        for o in characters():
            bones, meshes = truth[int(o.name.rsplit("_", 1)[1])]
            for n, h in evaluated_heads(ctx, o).items():
                bones.setdefault(n, np.zeros((len(frames), 3)))[i] = h
            for kid in o.children:
                ev = kid.evaluated_get(dg)
                v = np.array([tuple(ev.matrix_world @ x.co) for x in ev.to_mesh().vertices])
                ev.to_mesh_clear()
                meshes.setdefault(kid.data.name, np.zeros((len(frames),) + v.shape))[i] = v
    return truth


@pytest.mark.blender
def test_character_set_exports_each_armature_with_the_artists_mesh(blank, tile_library, tmp_path):
    from pxr import Usd, UsdGeom, UsdSkel
    from motion_patches import retarget_rig, variation
    from motionpatch import usd_rig
    s = _scene(tile_library)
    result = _runtime(s, tile_library)
    members = [_library_rig(result), _mixamo()]
    for ob in members:
        row = s.character_set.add()
        row.armature, row.weight = ob, 1.0
    out = tmp_path / "set.usd"
    assert bpy.ops.motion_patches.export_usd(filepath=str(out), instance_bodies=False) == {'FINISHED'}
    pick = [variation.member(s.seed, c, [1.0, 1.0]) for c in range(N)]

    stage = Usd.Stage.Open(str(out))
    for c in range(N):
        prim = stage.GetPrimAtPath(f"/Crowd/c{c:06d}")
        assert prim.GetAttribute("motionpatch:variant").Get() == pick[c]
        assert prim.GetAttribute("motionpatch:variantName").Get() == members[pick[c]].name
        v = UsdGeom.PrimvarsAPI(prim).GetPrimvar(variation.PROPERTY).Get()
        assert v == pytest.approx(variation.value(s.seed, c), abs=1e-7)
        skel = UsdSkel.Skeleton(stage.GetPrimAtPath(f"/Crowd/c{c:06d}/Skeleton"))
        bones = result.joint_names if pick[c] == 0 else retarget_rig.main_hierarchy(members[1].data)
        assert len(skel.GetJointsAttr().Get()) == len(bones)
    for k, ob in enumerate(members):  # the artist's mesh, stored once per variant, with its weights
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(f"/MP_Prototypes/Body{k}/{ob.name}Mesh"))
        assert len(mesh.GetPointsAttr().Get()) == 4
        binding = UsdSkel.BindingAPI(mesh.GetPrim())
        assert binding.GetJointWeightsPrimvar().GetElementSize() == 2
        assert UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("st").GetInterpolation() == "faceVarying"

    # Blender reads every character back: bones and the artist's deformed mesh.
    F = result.rotations.shape[1]
    frames = [0, F // 2, F - 1]
    assert usd_oracles.validation_errors(out) == []
    bpy.ops.motion_patches.bake_crowd()
    truth = _bake_truth(frames)
    for python in usd_oracles.blender_pythons():  # bpy 4.5, and 5.0 where its venv exists
        back = usd_oracles.blender_read_back(out, frames, tmp_path, python)
        _check_read_back(back, truth, result, pick, members, frames)


def _check_read_back(back, truth, result, pick, members, frames):
    """Every character's bones and the artist's deformed mesh as Blender imported them vs the bake's
    (and, on the library's bones, vs the runtime's forward kinematics), within 1 mm."""
    from motionpatch import usd_rig
    assert list(back["characters"]) == list(range(N))
    assert int(back["skinned"]) == N
    lib_tokens = [t.split("/")[-1] for t in usd_rig.joint_tokens(result.joint_names, result.parents)]
    for c in range(N):
        names = [str(n) for n in back[f"names_{c}"]]
        heads = back[f"heads_{c}"]
        bones, meshes = truth[c]
        if pick[c] == 0:  # the library's bones: the runtime's own forward kinematics
            for b, name in enumerate(names):
                fk = result.joint_positions(lib_tokens.index(name))[c, frames]
                assert np.abs(heads[:, b] - fk).max() < 1e-3, (c, name)
        baked = {usd_rig.joint_tokens([n], [-1])[0]: h for n, h in bones.items()}
        for b, name in enumerate(names):  # the bake's evaluated bones (retargeted on the Mixamo rig)
            assert np.abs(heads[:, b] - baked[name]).max() < 1e-3, (c, name)
        mesh_name = f"{members[pick[c]].name}Mesh"
        got = back[f"verts_{c}_{mesh_name}"]
        np.testing.assert_allclose(got, meshes[mesh_name], atol=1e-3, err_msg=f"character {c} {mesh_name}")


@pytest.mark.blender
def test_a_rig_blenders_usd_exporter_wrote_plays_as_the_panels_export(blank, tile_library, tmp_path):
    """The CLI's character file path (`export-usd --character rig.usd`): the
    same armature exported with Blender's own File > Export > USD plays the
    crowd as Export USD of the panel's character set does: every joint and
    skinned vertex, computed by USD's own UsdSkel, within 1 mm (but for a
    shift of the whole character up or down, below 3 mm: see below)."""
    from motion_patches.operators.crowd import MP_OT_bake_crowd
    from motionpatch import usd_characters
    s = _scene(tile_library)
    rig = _mixamo()
    row = s.character_set.add()
    row.armature, row.weight = rig, 1.0
    panel = tmp_path / "panel.usd"
    assert bpy.ops.motion_patches.export_usd(filepath=str(panel)) == {'FINISHED'}
    for ob in bpy.data.objects:
        ob.select_set(ob in (rig, bpy.data.objects["MixamoRigMesh"]))
    rig_file = tmp_path / "rig.usda"
    assert bpy.ops.wm.usd_export(filepath=str(rig_file), selected_objects_only=True,
                                 export_armatures=True) == {'FINISHED'}
    _library, crowd = MP_OT_bake_crowd.prepare(None, bpy.context)
    cli = tmp_path / "cli.usd"
    usd_characters.export_character_set(crowd, s.duration, cli, [(rig_file, 1.0)], seed=s.seed)
    F = int(round(s.duration * crowd.fps))
    times = [0, F // 2, F - 1]
    for c in range(N):
        joints_a, points_a = usd_oracles.joints_and_points(panel, c, times)
        joints_b, points_b = usd_oracles.joints_and_points(cli, c, times)
        # USD stores no bone tails: the file's toe ends are estimated, and the
        # feet-on-floor shift (found from them) may move a character a few mm up or down.
        for a, b in ((joints_a, joints_b), (points_a, points_b)):
            assert a.shape == b.shape and np.abs(a - b)[..., :2].max() < 1e-3, c
            d = a[..., 2] - b[..., 2]
            assert np.abs(d - d.mean()).max() < 1e-3 and abs(d.mean()) < 3e-3, c
        assert np.abs(joints_a[-1, 0, :2] - joints_a[0, 0, :2]).max() > 0.1  # it walks
