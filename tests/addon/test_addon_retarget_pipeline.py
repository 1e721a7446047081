"""Bake Crowd onto the user's skinned rig through the operators, on a real
walking tile: the crowd runtime's own output (simulated again with the same
seed) is the oracle for limb directions and the pelvis path; the user's mesh
deforms with the baked bones; re-bake, undo and a bad mapping."""
from __future__ import annotations

import math

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, bandai_walk_files, blank, bpy, registered_addon  # noqa: F401
from addon_retarget_fixtures import LIMBS, SPINE, angle, characters, crowd_fk, evaluated_heads, mixamo_rig, snapshot


@pytest.fixture(scope="module")
def library_path(mocap_dir, tmp_path_factory):
    files = bandai_walk_files(mocap_dir)
    lib = motionpatch.build_tile([str(f) for f in files], size=1.6, scale=0.01, name="walk", motion_type="walk")
    path = tmp_path_factory.mktemp("rtlib") / "walk.mpl"
    lib.save(str(path))
    return path


def skinned_rig(context):
    """The Mixamo-style rig with a mesh skinned to it: one vertex at each
    knee (weight 1 on the shin bone) and one at the head (head bone)."""
    rig = mixamo_rig(context)
    mesh = bpy.data.meshes.new("UserBody")
    data = rig.data
    pts = [tuple(data.bones[n].head_local) for n in ("mixamorig:LeftLeg", "mixamorig:RightLeg", "mixamorig:Head")]
    mesh.from_pydata(pts, [], [(0, 1, 2)])
    body = bpy.data.objects.new("UserBody", mesh)
    context.scene.collection.objects.link(body)
    body.parent = rig  # mesh local = armature space (parent inverse identity)
    for k, n in enumerate(("mixamorig:LeftLeg", "mixamorig:RightLeg", "mixamorig:Head")):
        body.vertex_groups.new(name=n).add([k], 1.0, 'REPLACE')
    body.modifiers.new("Armature", 'ARMATURE').object = rig
    return rig, body


def _scene(context, library_path):
    s = context.scene.motion_patches
    s.library_path = str(library_path)
    s.grid_width = s.grid_height = 4
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}
    s.characters, s.seed, s.duration = 4, 3, 3.0
    return s


def test_bake_crowd_onto_skinned_user_rig(blank, library_path):
    s = _scene(blank, library_path)
    rig, body = skinned_rig(blank)
    s.character = rig
    assert bpy.ops.motion_patches.mapping_auto() == {'FINISHED'}
    bpy.ops.ed.undo_push(message="before bake")
    before = snapshot()
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    bpy.ops.ed.undo_push(message="Bake Crowd")
    chars = characters()
    assert len(chars) == 4
    from motion_patches import engine, layout_grid, retarget_mapping
    mapping = retarget_mapping.read_rows(rig)
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    result = engine.simulate(motionpatch.load_library(str(library_path)),
                             engine.layout_from_cells(w, h, kinds, origin), s)
    names = list(result.joint_names)
    pos = crowd_fk(np.asarray(result.rotations), np.asarray(result.root_positions, np.float64),
                   np.asarray(result.offsets, np.float64), list(result.parents))
    src = {r: names.index(v) for r, v in mapping.source_roles.items() if isinstance(v, str)}
    F = result.rotations.shape[1]
    kids = [c for ob in chars for c in ob.children]
    assert len(kids) == 4 and all(k.data == body.data for k in kids)
    worst = {a: 0.0 for a, _ in LIMBS + [SPINE]}
    for f in (0, F // 2, F - 1):
        blank.scene.frame_set(f + 1)
        dg = blank.evaluated_depsgraph_get()
        for c, ob in enumerate(chars):
            heads = evaluated_heads(blank, ob)
            for a, b in LIMBS + [SPINE]:
                worst[a] = max(worst[a], angle(heads[mapping.target_roles[b]] - heads[mapping.target_roles[a]],
                                               pos[c, f, src[b]] - pos[c, f, src[a]]))
            pelvis = heads[mapping.target_roles["pelvis"]]
            assert np.abs(pelvis[:2] - pos[c, f, src["pelvis"], :2]).max() < 1e-3, (ob.name, f)
            # The user's skinned mesh plays the crowd: its knee and head vertices
            # sit on the evaluated knee and head bones.
            kid = next(k for k in kids if k.parent == ob).evaluated_get(dg)
            verts = np.array([tuple(kid.matrix_world @ v.co) for v in kid.to_mesh().vertices])
            kid.to_mesh_clear()
            for v, bone in zip(verts, ("mixamorig:LeftLeg", "mixamorig:RightLeg", "mixamorig:Head")):
                assert np.linalg.norm(v - heads[bone]) < 1e-3, (ob.name, f, bone)
    for limb, e in worst.items():
        assert e < (4.0 if limb == "pelvis" else 1.0), (limb, e)
    # Re-bake replaces; undo returns to the scene before the bake.
    after = snapshot()
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert snapshot() == after
    bpy.ops.ed.undo_push(message="Bake Crowd again")
    bpy.ops.ed.undo()
    bpy.ops.ed.undo()
    assert snapshot() == before and not characters()
    assert bpy.data.objects["UserBody"].parent == bpy.data.objects["MixamoRig"]


def test_bad_mapping_fails_the_bake_and_keeps_the_old_one(blank, library_path):
    s = _scene(blank, library_path)
    rig = mixamo_rig(blank)
    s.character = rig
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}  # no rows: automatic mapping
    assert len(characters()) == 4
    assert bpy.ops.motion_patches.mapping_auto() == {'FINISHED'}
    row = next(x for x in rig.motion_patches_mapping.rows if x.role == "left_upper_arm")
    row.bone = "mixamorig:LeftBiceps"
    before = snapshot()
    with pytest.raises(RuntimeError, match="left_upper_arm: 'mixamorig:LeftBiceps'"):
        bpy.ops.motion_patches.bake_crowd()
    assert snapshot() == before and len(characters()) == 4
    # The library's own armature still bakes as before (no retargeting).
    s.character = None
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    assert all(set(b.name for b in o.data.bones) >= {"Hips", "UpperLeg_L"} for o in characters())
    assert math.isclose(characters()[0].matrix_world.to_scale()[0], 1.0)
