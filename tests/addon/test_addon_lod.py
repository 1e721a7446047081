"""Level of detail (lod.py): characters that never come within LOD distance
of the scene camera get a decimated copy of the artist's mesh for the whole
shot, deformed by the same rig and motion. Oracles: the closest approach by
NumPy over the runtime's joint 0 paths, and linear blend skinning of a
single-bone mesh from Blender's evaluated pose bone."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from test_addon_bake_shared import _counts, bake_op, runtime, setup


def _user_rig(scene, result, bone):
    """A library-bone armature with a 20 x 20 vertex grid all weighted to `bone`."""
    from motion_patches import bake
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name="UserRig")
    ob = bpy.data.objects.new("UserRig", rig)
    scene.collection.objects.link(ob)
    n = 20
    verts = [(x / n * 0.4 - 0.2, 0.05, 0.6 + y / n * 0.8) for y in range(n) for x in range(n)]
    faces = [(y * n + x, y * n + x + 1, (y + 1) * n + x + 1, (y + 1) * n + x)
             for y in range(n - 1) for x in range(n - 1)]
    mesh = bpy.data.meshes.new("UserBody")
    mesh.from_pydata(verts, [], faces)
    mob = bpy.data.objects.new("UserBody", mesh)
    scene.collection.objects.link(mob)
    mob.parent = ob
    mob.vertex_groups.new(name=bone).add(list(range(len(verts))), 1.0, 'REPLACE')
    return ob


def _skinned(ob, mob, bone):
    """Blender's evaluated vertices of `mob` and a rigid one-bone skinning of
    its own rest vertices (the oracle), world space."""
    ev = mob.evaluated_get(bpy.context.evaluated_depsgraph_get())
    got = np.array([tuple(ev.matrix_world @ v.co) for v in ev.data.vertices])
    pb = ob.pose.bones[bone]
    m = ob.matrix_world @ pb.matrix @ pb.bone.matrix_local.inverted()
    want = np.array([tuple(m @ v.co) for v in mob.data.vertices])
    return got, want


@pytest.mark.parametrize("motion", ['SHARED', 'HERO'])
def test_far_characters_get_the_decimated_mesh(blank, tile_library, motion):
    s = setup(blank.scene, tile_library, 8, motion=motion, seed=2, duration=2.0)
    result = runtime(blank.scene, tile_library)
    bone = result.joint_names[3]
    s.character = _user_rig(blank.scene, result, bone)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    blank.scene.collection.objects.link(cam)
    blank.scene.camera = cam
    cam.location = (0.0, 0.0, 1.7)
    cam.keyframe_insert("location", frame=1)
    cam.location = (2.0, 1.0, 1.7)  # a moving camera: its path counts, not where it stands now
    cam.keyframe_insert("location", frame=60)
    frames = 1 + np.arange(result.rotations.shape[1])
    loc = sorted((fc for fc in _fcurves(cam) if fc.data_path == "location"), key=lambda fc: fc.array_index)
    path = np.array([[fc.evaluate(float(f)) for fc in loc] for f in frames])
    d = np.asarray(result.root_positions, np.float64) - path[None]
    closest = np.sqrt((d * d).sum(-1)).min(axis=1)
    s.lod_distance = float(np.median(closest))
    s.lod_ratio = 0.2
    before = _counts()
    chars = bake_op()
    far = closest > s.lod_distance
    assert 0 < far.sum() < len(far)
    blank.scene.frame_set(30)
    for c, ob in enumerate(chars):
        (mob,) = ob.children
        full = mob.data.name == "UserBody"
        assert full != far[c], (c, mob.data.name, closest[c], s.lod_distance)
        if far[c]:
            assert len(mob.data.vertices) < 0.5 * 400 and bone in mob.vertex_groups
        got, want = _skinned(ob, mob, bone)
        assert np.abs(got - want).max() < 1e-4
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert _counts() == before


def _fcurves(ob):
    ad = ob.animation_data
    if getattr(ad, "action_slot", None) is None:
        return list(ad.action.fcurves)
    return list(ad.action.layers[0].strips[0].channelbag(ad.action_slot).fcurves)
