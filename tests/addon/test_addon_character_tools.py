"""Crowd panel helpers for a character set of several skeletons (issue 13,
docs/addon.md "Character set"): Add Library Rig makes the artist's armature
of the library skeleton (bones at the library's joints, not tagged as
baked), Add Generated Body skins the generated body to the active armature
(a mesh child deformed by it, its material reading mp_variation); Build
Library's tile groups (a walk tile per style, run lanes, the walk<->run
pairs to join) from the Mocap list, and the style a file name gives."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import motionpatch
from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401


def _world_heads(skeleton):
    """World joint positions of the library skeleton's rest pose, Blender axes
    (file Y up -> Z up), by summing offsets along the parents (NumPy)."""
    offsets = np.asarray(skeleton.offsets, float)
    heads = np.zeros_like(offsets)
    for j, p in enumerate(skeleton.parents):
        heads[j] = offsets[j] + (heads[p] if p >= 0 else 0.0)
    return np.stack([heads[:, 0], -heads[:, 2], heads[:, 1]], axis=1)


def test_library_rig_has_the_library_skeleton_and_is_the_artists(blank, tile_library):
    from motion_patches import tags
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    assert bpy.ops.motion_patches.library_rig() == {'FINISHED'}
    rig = bpy.context.view_layer.objects.active
    sk = motionpatch.load_library(str(tile_library)).motion.skeleton
    assert rig.type == 'ARMATURE' and [b.name for b in rig.data.bones] == list(sk.joint_names)
    heads = np.array([rig.matrix_world @ b.head_local for b in rig.data.bones])
    np.testing.assert_allclose(heads, _world_heads(sk), atol=1e-5)
    assert tags.GENERATED not in rig and tags.GENERATED not in rig.data


def test_library_rig_without_a_library_is_refused(blank, tmp_path):
    blank.scene.motion_patches.library_path = str(tmp_path / "none.mpl")
    with pytest.raises(RuntimeError, match="no library at"):
        bpy.ops.motion_patches.library_rig()
    assert not bpy.data.objects and not bpy.data.armatures


def test_generated_body_is_skinned_to_the_active_armature(blank, tile_library):
    from motion_patches import tags
    blank.scene.motion_patches.library_path = str(tile_library)
    bpy.ops.motion_patches.library_rig()
    rig = bpy.context.view_layer.objects.active
    assert bpy.ops.motion_patches.add_body(girth=1.3) == {'FINISHED'}
    (body,) = rig.children
    assert body.type == 'MESH' and tags.GENERATED not in body.data
    assert [m.object for m in body.modifiers if m.type == 'ARMATURE'] == [rig]
    assert {g.name for g in body.vertex_groups} <= {b.name for b in rig.data.bones}
    assert len(body.vertex_groups) >= len(rig.data.bones) - 2  # every bone but the ones above the pelvis
    nodes = body.active_material.node_tree.nodes
    assert any(n.type == 'ATTRIBUTE' and n.attribute_type == 'OBJECT' and n.attribute_name == "mp_variation"
               for n in nodes)
    # Posing the rig moves the body (skinned, not merely parented at rest).
    def verts():
        ev = body.evaluated_get(bpy.context.evaluated_depsgraph_get())
        return np.array([v.co[:] for v in ev.to_mesh().vertices])
    rest = verts()
    rig.pose.bones[-1].rotation_mode = 'XYZ'
    rig.pose.bones[-1].rotation_euler = (0.0, 0.0, 1.0)
    bpy.context.view_layer.update()
    assert np.abs(verts() - rest).max() > 1e-3
    with pytest.raises(RuntimeError, match="already has a mesh child"):
        bpy.ops.motion_patches.add_body()
    assert len(rig.children) == 1


def test_generated_body_needs_an_armature(blank):
    ob = bpy.data.objects.new("empty", None)
    blank.scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    with pytest.raises(RuntimeError, match="Select an armature"):
        bpy.ops.motion_patches.add_body()
    assert not bpy.data.meshes


def _settings(*rows):
    return SimpleNamespace(sources=[SimpleNamespace(use=use, motion_type=t, style=st, filepath=f"/m/{f}")
                                    for f, t, st, use in rows])


def test_tile_groups_one_tile_per_kind_and_style_and_the_pairs_to_join(addon):
    from motion_patches import engine
    s = _settings(("r1", 'RUN', "", True), ("wf", 'WALK', "feminine", True), ("w", 'WALK', "", True),
                  ("t", 'TURN', "", True), ("x", 'PROP', "", True), ("off", 'WALK', "", False),
                  ("tm", 'TURN', "masculine", True), ("rm", 'RUN', "masculine", True))
    groups = engine.tile_groups(s)
    assert [(n, k, [p.rsplit("/", 1)[-1] for p in ps]) for n, k, ps in groups] == [
        ("walk", "walk", ["w", "t"]), ("walk-feminine", "walk", ["wf"]), ("walk-masculine", "walk", ["tm"]),
        ("run", "run", ["r1"]), ("run-masculine", "run", ["rm"])]
    assert engine.transition_pairs(groups) == [("walk", "run"), ("walk-feminine", "run"),
                                               ("walk-masculine", "run-masculine")]
    assert engine.transition_pairs(engine.tile_groups(_settings(("w", 'WALK', "", True)))) == []


def test_run_takes_alone_are_refused_before_building(addon):
    from motion_patches import engine
    with pytest.raises(ValueError, match="need a walk tile"):
        engine.build_tiles(engine.tile_groups(_settings(("r", 'RUN', "", True))), 1.6, 0.01)


@pytest.mark.parametrize("name, style", [("dataset-2_walk_feminine_001.bvh", "feminine"),
                                         ("dataset-2_walk-turn-left_masculine_012.bvh", "masculine"),
                                         ("dataset-2_walk_normal_001.bvh", ""), ("Feminine-Walk.BVH", "feminine"),
                                         ("femininewalk.bvh", ""), ("01_01.bvh", "")])
def test_style_from_the_file_name(addon, name, style):
    from motion_patches import mocap_import
    assert mocap_import.guess_style("/some/dir/" + name) == style
