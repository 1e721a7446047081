"""What Bake Crowd's automatic level of detail picks (far_auto.py) and the
instanced far level of a hero bake.

Oracles: the pinhole formula from the camera's own lens and sensor (not
Blender's angle), the runtime's pelvis path and played library frames
(simulated again through the public API, test_addon_far_level's helpers),
the near characters' evaluated bones of the same bake without LOD."""
from __future__ import annotations

import numpy as np
import pytest

from addon_fixtures import addon, blank, bone_heads, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from test_addon_bake_shared import bake_op, setup
from test_addon_far_level import _atlas_pose, _evaluated, _pelvis_path, _placed, _runtime_played, _shape_coefficients


def _camera(scene, location):
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    cam.location = location
    return cam


def test_subpixel_distance_is_the_pinhole_rule_of_the_scene_camera(blank):
    """Where the instanced error spans one pixel: error x pixels x lens /
    sensor (the 50 mm lens on a 36 mm sensor at 1920 px: 56 m), over the
    larger side with sensor fit Auto; 0 without a perspective camera."""
    from motion_patches import far_auto
    scene = blank.scene
    assert far_auto.subpixel_distance(scene) == 0.0
    cam = _camera(scene, (0.0, 0.0, 2.0))
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1920, 1080, 100
    cam.data.lens, cam.data.sensor_width, cam.data.sensor_fit = 50.0, 36.0, 'AUTO'
    e = far_auto.INSTANCED_ERROR_P99
    assert far_auto.subpixel_distance(scene) == pytest.approx(e * 1920 * 50.0 / 36.0, rel=1e-6)
    scene.render.resolution_percentage = 50  # half the pixels: half the distance
    assert far_auto.subpixel_distance(scene) == pytest.approx(e * 960 * 50.0 / 36.0, rel=1e-6)
    scene.render.resolution_x, scene.render.resolution_y = 1080, 1920  # portrait: the larger side
    assert far_auto.subpixel_distance(scene) == pytest.approx(e * 960 * 50.0 / 36.0, rel=1e-6)
    cam.data.type = 'ORTHO'
    assert far_auto.subpixel_distance(scene) == 0.0


@pytest.mark.parametrize("count, distance, far", [(10, 0.0, None), (100, 0.0, None), (300, 56.0, 'INSTANCED'),
                                                   (1000, 56.0, 'INSTANCED'), (10000, 56.0, 'INSTANCED')])
def test_defaults_pick_by_the_count(blank, count, distance, far):
    """At default settings: no LOD up to 'Auto LOD above' (100) characters;
    above it the sub-pixel distance and instanced poses."""
    from motion_patches import far_auto
    scene = blank.scene
    _camera(scene, (0.0, 0.0, 2.0))
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1920, 1080, 100
    s = scene.motion_patches
    choice = far_auto.lod_distance(scene, s, count)
    assert choice.auto_distance and choice.distance == pytest.approx(distance, abs=0.1)
    if far is not None:
        assert far_auto.far_kind(scene, s, choice, count, True).far == far and choice.auto_far
        assert "(auto)" in choice.describe() and "instanced" in choice.describe()


def test_an_artists_choice_wins_and_a_retargeted_rig_gets_meshes(blank):
    """An explicit distance and far level are used as set; Auto picks
    instanced poses for a small crowd only beyond the sub-pixel distance,
    never for a retargeted rig; explicit instanced poses on a retargeted rig
    say why they became decimated meshes."""
    from motion_patches import far_auto
    scene = blank.scene
    _camera(scene, (0.0, 0.0, 2.0))
    s = scene.motion_patches
    s.lod_distance, s.lod_far = 30.0, 'MESH'
    choice = far_auto.far_kind(scene, s, far_auto.lod_distance(scene, s, 10000), 10000, True)
    assert (choice.distance, choice.far, choice.auto_distance, choice.auto_far) == (30.0, 'MESH', False, False)
    s.lod_far = 'AUTO'
    assert far_auto.far_kind(scene, s, far_auto.lod_distance(scene, s, 10), 10, True).far == 'MESH'
    s.lod_distance = 2.0 * far_auto.subpixel_distance(scene)
    assert far_auto.far_kind(scene, s, far_auto.lod_distance(scene, s, 10), 10, True).far == 'INSTANCED'
    assert far_auto.far_kind(scene, s, far_auto.lod_distance(scene, s, 10000), 10000, False).far == 'MESH'
    s.lod_far = 'INSTANCED'
    choice = far_auto.far_kind(scene, s, far_auto.lod_distance(scene, s, 10), 10, False)
    assert choice.far == 'MESH' and "retargeted" in choice.describe()
    s.lod_distance, s.lod_auto_above = 0.0, far_auto.AUTO_NEVER
    assert far_auto.lod_distance(scene, s, 10000).distance == 0.0
    s.lod_distance, scene.camera = 30.0, None  # nothing to measure from: off, and the report says why
    choice = far_auto.lod_distance(scene, s, 10)
    assert choice.distance == 0.0 and "no scene camera" in choice.describe()


def test_a_large_crowd_at_defaults_bakes_far_characters_as_instances(blank, tile_library):
    """120 characters (more than 'Auto LOD above') seen from 500 m, LOD
    settings untouched: every character is the far level's (no armature),
    and the panel's bake info says Auto chose it; 10 characters from there
    all keep their armature (LOD off)."""
    from motion_patches import far_instances, layout_grid
    blank.scene.motion_patches.grid_object = layout_grid.create_grid(bpy.context, 10, 10, 1.6, origin=(0.0, 0.0))
    s = setup(blank.scene, tile_library, 10, motion='AUTO', duration=0.5)
    _camera(blank.scene, (500.0, 0.0, 2.0))
    r = blank.scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = 1920, 1080, 100  # sub-pixel distance 56 m
    assert len(bake_op()) == 10
    assert "LOD off (auto)" in s.bake_info
    s.characters = 120
    assert bake_op() == []
    assert len(bpy.data.objects[far_instances.OBJECT].data.vertices) > 0
    assert "instanced poses (auto)" in s.bake_info and "120 far" in s.bake_info


@pytest.mark.parametrize("user_mesh", [False, True])
def test_hero_bake_far_characters_become_instances_near_ones_untouched(blank, tile_library, user_mesh):
    """Hero keys, explicit instanced poses, a camera in the crowd and the LOD
    distance at the median closest approach: the near characters have the
    same evaluated bones as in a bake without LOD (and hero keys, no
    strips); each far character has no armature and its copy is, at two
    frames, the atlas pose of the library frame the runtime played plus its
    row's share of the correction shapes, placed at the runtime's pelvis
    and heading (1 mm)."""
    from motion_patches import far_instances
    from motionpatch import variation
    s = setup(blank.scene, tile_library, 8, motion='HERO', duration=1.5)
    cam = _camera(blank.scene, (1.0, 1.0, 1.7))
    result, played, lib = _runtime_played(blank.scene, tile_library)
    if user_mesh:
        from test_addon_lod import _user_rig
        s.character = _user_rig(blank.scene, result, result.joint_names[3])
    d = np.asarray(result.root_positions, np.float64) - np.array(cam.location)
    closest = np.sqrt((d * d).sum(-1)).min(axis=1)
    far = closest > float(np.median(closest))
    assert 0 < far.sum() < len(far)
    frames = (3, 30)
    before = {}
    for ob in bake_op():  # LOD off: every character an armature
        for f in frames:
            blank.scene.frame_set(f + 1)
            before[ob.name, f] = np.array([tuple(v) for v in bone_heads(ob).values()])
    s.lod_distance, s.lod_far = float(np.median(closest)), 'INSTANCED'
    chars = bake_op()
    assert sorted(int(o.name.rsplit("_", 1)[1]) for o in chars) == np.flatnonzero(~far).tolist()
    assert all(not o.animation_data.nla_tracks for o in chars)  # hero keys
    for ob in chars:
        for f in frames:
            blank.scene.frame_set(f + 1)
            now = np.array([tuple(v) for v in bone_heads(ob).values()])
            assert np.abs(now - before[ob.name, f]).max() < 1e-6, (ob.name, f)
    pos, heading = _pelvis_path(result, lib)
    atlas_frames = list(bpy.data.objects[far_instances.POSES][far_instances.LIBRARY_FRAMES])
    assert atlas_frames == np.unique(played[far]).tolist()
    V = len(bpy.data.meshes["MP Far Body"].vertices)
    K, S = len(atlas_frames), bpy.data.objects[far_instances.POSES][far_instances.SHAPES]
    coefficients = _shape_coefficients().reshape(far.sum(), played.shape[1], S)
    for f in frames:
        blank.scene.frame_set(f + 1)
        got = _evaluated(bpy.data.objects[far_instances.OBJECT]).reshape(-1, V, 3)
        assert len(got) == far.sum()
        for row, c in enumerate(np.flatnonzero(far)):
            base = (0 if user_mesh else variation.variant(s.seed, c, len(variation.BODY_VARIANTS))) * (K + S) * V
            local = _atlas_pose(atlas_frames.index(int(played[c, f])), V, base)
            local = local + sum(coefficients[row, f, i] * _atlas_pose(K + i, V, base) for i in range(S))
            want = _placed(local, pos[c, f], heading[c, f])
            assert np.abs(got[row] - want).max() < 1e-3, (c, f)
    assert "instanced poses" in s.bake_info and "(auto)" not in s.bake_info


def test_retargeted_far_characters_keep_their_rig_with_the_far_mesh(blank, tile_library):
    """A retargeted (Mixamo-style) skinned rig, explicit instanced poses, a
    camera in the crowd: instanced poses need the library's bones, so every
    character keeps its armature; the far ones carry the decimated copy of
    the artist's mesh, the near ones the mesh itself; every character's
    evaluated bones equal a bake without LOD (the far level changes no
    motion), and the bake info says why."""
    from test_addon_retarget_pipeline import skinned_rig
    s = setup(blank.scene, tile_library, 6, motion='AUTO', duration=1.0)
    cam = _camera(blank.scene, (1.0, 1.0, 1.7))
    rig, body = skinned_rig(blank)
    s.character = rig
    assert bpy.ops.motion_patches.mapping_auto() == {'FINISHED'}
    result, _, _ = _runtime_played(blank.scene, tile_library)
    d = np.asarray(result.root_positions, np.float64) - np.array(cam.location)
    closest = np.sqrt((d * d).sum(-1)).min(axis=1)
    far = closest > float(np.median(closest))
    assert 0 < far.sum() < len(far)
    before = {}
    blank.scene.frame_set(12)
    for ob in bake_op():
        before[ob.name] = np.array([tuple(v) for v in bone_heads(ob).values()])
    s.lod_distance, s.lod_far, s.lod_ratio = float(np.median(closest)), 'INSTANCED', 1.0
    chars = bake_op()
    assert len(chars) == 6
    blank.scene.frame_set(12)
    for c, ob in enumerate(chars):
        assert np.abs(np.array([tuple(v) for v in bone_heads(ob).values()]) - before[ob.name]).max() < 1e-6
        (kid,) = ob.children
        assert (kid.data.name == body.data.name + " far") == bool(far[c]), (ob.name, kid.data.name)
    assert "retargeted" in s.bake_info and "decimated meshes" in s.bake_info
