"""The add-on keeps a suggested step's solids (bpy wheel): Suggest Box on a
generated two-level take stores them on the box, the overlay draws their
edges where the proposal puts them, and gathering the boxes for a build
passes them on (props_step_take: the truth is known)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from motionpatch import props
from addon_fixtures import addon, blank, bpy, registered_addon  # noqa: F401
import props_step_take as step


def test_suggested_step_solids_are_stored_drawn_and_built(blank, tmp_path):
    from motion_patches import prop_boxes, prop_build

    path = step.write_step_take(tmp_path / "step.bvh", 0.6, 1.0, -2.0)
    s = blank.scene.motion_patches
    s.import_scale, s.position_mode, s.rotate_mode = 0.01, 'replace', 'QUATERNION'
    assert bpy.ops.motion_patches.import_bvh(filepath=path) == {'FINISHED'}
    src = s.sources[len(s.sources) - 1]
    src.motion_type = 'PROP'
    arm = src.armature
    for o in blank.selected_objects:
        o.select_set(False)
    arm.select_set(True)
    blank.view_layer.objects.active = arm
    assert bpy.ops.motion_patches.box_suggest(kind='box') == {'FINISHED'}
    box = blank.active_object
    proposal = props.suggest_box(props.load_prop_takes(path), 0, "box")
    assert len(proposal.solids) == 2
    size = (proposal.box.sx, proposal.box.sy, proposal.box.sz)
    np.testing.assert_allclose(prop_boxes.solids_of(box, size), proposal.solids, atol=1e-4)
    # The overlay's edges, back in the proposal's box frame, span each solid.
    edges = prop_boxes.solid_edges_local(box)
    assert len(edges) == 2 * 24
    world = np.array([tuple(box.matrix_world @ bpy_vector(p)) for p in edges])
    b = proposal.box
    c, sn = math.cos(b.yaw), math.sin(b.yaw)
    dx, dy = world[:, 0] - b.cx, world[:, 1] - b.cy
    q = np.stack([c * dx + sn * dy + b.sx / 2, -sn * dx + c * dy + b.sy / 2, world[:, 2] - (b.cz - b.sz / 2)], 1)
    for k, solid in enumerate(proposal.solids):
        part = q[24 * k:24 * (k + 1)]
        assert (*part.min(axis=0), *part.max(axis=0)) == pytest.approx(solid, abs=0.01)
    # Gathered for a build with the box (the builder gets both).
    (group,) = prop_build.gather(blank)
    values, solids = group.boxes[0]
    np.testing.assert_allclose(solids, proposal.solids, atol=0.01)


def bpy_vector(p):
    from mathutils import Vector
    return Vector(p)
