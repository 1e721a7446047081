"""The instanced far level (far_instances.py, far_copies.py, far_poses.py):
characters that never come within LOD distance get no armature and no
action; one Geometry Nodes object moves a copy of the far body per far
character to its pose of the pose atlas every frame.
Oracles: the runtime's pelvis positions and headings (simulated again
through the public API), its played library frames (crowd_playback),
Blender's evaluated mesh of the far level, NumPy forward kinematics of the
runtime's joints (CrowdResult.joint_positions), Blender's own Armature
modifier for the poses and the variation rule (motionpatch.variation)."""
from __future__ import annotations

import numpy as np

from addon_fixtures import addon, blank, bpy  # noqa: F401
from addon_props_fixtures import tile_library  # noqa: F401
from test_addon_bake_shared import RENDER, _counts, _render, bake_op, joint_positions, setup

import motionpatch


def _far_shot(scene, library, characters=6, duration=2.0):
    """Every character far: a camera 500 m away, LOD distance 10 m."""
    s = setup(scene, library, characters, duration=duration)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    cam.location = (500.0, 0.0, 2.0)
    s.lod_distance, s.lod_far = 10.0, 'INSTANCED'
    return s


def _runtime_played(scene, library):
    """The runtime's result and played library frames for the panel's settings."""
    from motion_patches import engine, layout_grid
    from motionpatch.crowd_playback import simulate_played
    s = scene.motion_patches
    w, h, size, origin, kinds = layout_grid.read_grid(s.grid_object)
    lib = motionpatch.load_library(str(library))
    return (*simulate_played(engine.make_crowd(lib, engine.layout_from_cells(w, h, kinds, origin), s), s.duration),
            lib)


def _evaluated(ob):
    """The far level's evaluated vertex positions (N, 3) in world space."""
    dg = bpy.context.evaluated_depsgraph_get()
    me = ob.evaluated_get(dg).data
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    m = np.array(ob.matrix_world)
    return co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def _atlas_pose(k, V, base=0):
    """Pose k (V, 3) of the atlas block starting at `base` (far_instances layout)."""
    from motion_patches import far_instances
    me = bpy.data.objects[far_instances.POSES].data
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)[base + k * V:base + (k + 1) * V].astype(np.float64)


def _pelvis_path(result, lib):
    """The runtime's pelvis positions (C, F, 3) and headings (C, F)."""
    from motion_patches import far_poses, root_motion
    from motionpatch import pose_math
    pelvis = lib.motion.skeleton.pelvis
    rot = np.asarray(result.rotations, np.float64)
    q = rot[:, :, 0]
    for j in far_poses.chain(result.parents, pelvis):
        q = pose_math.qmul(q, rot[:, :, j])
    return result.joint_positions(pelvis), root_motion.heading(q)


def _shape_coefficients(name="MP Far Level Table"):
    """(rows, k) the table's correction-shape coefficients (far_instances layout)."""
    from motion_patches import far_instances
    me = bpy.data.objects[name].data
    k = bpy.data.objects[far_instances.POSES][far_instances.SHAPES]
    out = np.empty((len(me.vertices), k), np.float32)
    for i in range(k):
        me.attributes[f"{far_instances.SHAPE_ATTRIBUTE}{i}"].data.foreach_get("value", out[:, i])
    return out.astype(np.float64)


def _placed(pose, position, heading):
    """`pose` (V, 3) turned by `heading` about Z and moved to `position`."""
    c, s = np.cos(heading), np.sin(heading)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pose @ r.T + position


def test_far_copies_follow_the_runtime(blank, tile_library):
    """Every far character's copy is, at every checked frame, the atlas pose
    of the library frame the runtime played there, of its own body variant
    (the near characters' rule), plus its row's share of each correction
    shape (the entries after the poses), turned by the runtime's pelvis
    heading about Z and put at its pelvis (1 mm); no other pose or variant
    fits."""
    from motion_patches import far_instances
    from motionpatch import variation
    s = _far_shot(blank.scene, tile_library)
    assert bake_op() == []  # no armature at all
    assert not any(a.name.startswith("MP Library Motion") for a in bpy.data.actions)  # no strip plays it
    far = bpy.data.objects[far_instances.OBJECT]
    result, played, lib = _runtime_played(blank.scene, tile_library)
    pos, heading = _pelvis_path(result, lib)
    frames = list(bpy.data.objects[far_instances.POSES][far_instances.LIBRARY_FRAMES])
    assert frames == np.unique(played).tolist()
    V, K = len(bpy.data.meshes["MP Far Body"].vertices), len(frames)
    C, F = played.shape
    body = [variation.variant(s.seed, c, len(variation.BODY_VARIANTS)) for c in range(C)]
    assert len(set(body)) > 1  # both variants in the crowd (else pick another seed)
    S = bpy.data.objects[far_instances.POSES][far_instances.SHAPES]
    assert S > 0  # the crowd adds blends and locks: something to correct
    assert len(bpy.data.objects[far_instances.POSES].data.vertices) == len(variation.BODY_VARIANTS) * (K + S) * V
    coefficients = _shape_coefficients().reshape(C, F, S)
    for f in (0, 1, F // 3, F - 1):
        blank.scene.frame_set(f + 1)
        got = _evaluated(far).reshape(C, V, 3)  # the generated variants share a topology
        for c in range(C):
            k, base = frames.index(int(played[c, f])), body[c] * (K + S) * V

            def shown(k, base):
                return _placed(_atlas_pose(k, V, base) + sum(coefficients[c, f, i] * _atlas_pose(K + i, V, base)
                                                             for i in range(S)), pos[c, f], heading[c, f])
            assert np.abs(got[c] - shown(k, base)).max() < 1e-3, (c, f)
            for wrong in ((k + 5) % K, base), (k, (1 - body[c]) * (K + S) * V):  # another pose, the other variant
                assert np.abs(got[c] - shown(*wrong)).max() > 1e-3, (c, f, wrong)


def test_far_characters_carry_their_variation(blank, tile_library):
    """Each far character's vertices hold its own `mp_variation` (the near
    rule: variation.value of seed and index) and palette colour, the same
    after a re-bake and different for another seed; the generated body's
    material reads it (an Attribute node of type Geometry)."""
    from motion_patches import body_mesh, far_instances
    from motionpatch import variation
    s = _far_shot(blank.scene, tile_library)
    C = s.characters

    def per_character(name, width=1):
        me = bpy.data.objects[far_instances.OBJECT].data
        a = me.attributes[name]
        out = np.empty(len(me.vertices) * width, np.float32)
        a.data.foreach_get("color" if width == 4 else "value", out)
        return out.reshape(C, -1, width)

    bake_op()
    got = per_character(variation.PROPERTY)
    assert np.allclose(got, got[:, :1])  # one value per character
    want = [variation.value(s.seed, c) for c in range(C)]
    assert np.allclose(got[:, 0, 0], want, atol=1e-7) and np.ptp(want) > 0.1
    colour = per_character("mp_colour", 4)[:, 0]
    assert np.allclose(colour[:, :3], [variation.palette_colour(v) for v in want], atol=1e-6)
    bake_op()
    assert np.array_equal(per_character(variation.PROPERTY), got)
    s.seed += 1
    bake_op()
    assert not np.allclose(per_character(variation.PROPERTY)[:, 0, 0], want)
    nodes = bpy.data.materials[body_mesh.MATERIAL].node_tree.nodes
    assert any(n.type == 'ATTRIBUTE' and n.attribute_type == 'GEOMETRY' and n.attribute_name == variation.PROPERTY
               for n in nodes)


def test_pose_meshes_match_the_armature_and_the_error_is_measured(blank, tile_library):
    """A pose mesh is the body the rig's Armature modifier deforms at its
    library frame (Blender's own posing, shared-bake channels); the far
    level's joints differ from the runtime's only by what library frames
    lack (junction blends, foot locks): bounded, and not zero."""
    from motion_patches import bake, far_instances, far_poses
    _far_shot(blank.scene, tile_library, characters=4)
    bake_op()
    result, played, lib = _runtime_played(blank.scene, tile_library)
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name="Oracle")
    heads = np.array([tuple(rig.bones[n].head_local) for n in result.joint_names])
    pelvis = lib.motion.skeleton.pelvis
    pose, position, heading, used = far_poses.pose_table(
        played, *far_poses.anchor_path(result.rotations, result.root_positions, result.parents, heads, pelvis))
    assert np.abs(position - result.joint_positions(pelvis)).max() < 1e-5  # the runtime's own FK
    _, lib_pos = far_poses.library_joints(np.asarray(lib.motion.rotations)[used], result.parents, heads, pelvis)
    shown = far_poses.instanced_joints(lib_pos, pose, position, heading)
    err = far_poses.pose_error(joint_positions(result), shown)
    assert 0.01 < err["p99_cm"] <= err["max_cm"] < 30.0, err
    k = len(used) // 2
    rest = bpy.data.meshes["MP Far Body"]
    from motion_patches import body_mesh
    _, groups = body_mesh.build_body_mesh(rig)
    got, want = _pose_mesh_and_oracle(blank.scene, rig, result, lib, used, k, rest, groups)
    assert want.shape == got.shape and np.abs(got - want).max() < 1e-4
    assert np.ptp(got - np.array([tuple(v.co) for v in rest.vertices])) > 0.01  # posed, not the rest
    assert bpy.data.objects[far_instances.POSES][far_instances.LIBRARY_FRAMES][k] == used[k]


def test_far_vertices_follow_the_runtimes_pose_at_junctions(blank, tile_library):
    """Blender's evaluated far mesh against the runtime's own pose: each
    character's rest body skinned (linear blend skinning, checked against
    Blender's Armature modifier above) by the runtime's joints, anchored at
    its pelvis and heading. Within 3 cm p99 over every frame and 5 cm over
    the frames at and just after junctions (where the blends act), while the
    library frames alone (the atlas pose without the correction shapes) are
    off by more there; and no pops: the drawn vertices' acceleration tail
    stays within 1.5x the runtime pose's."""
    from motion_patches import bake, body_mesh, far_instances, far_poses
    _far_shot(blank.scene, tile_library, characters=6, duration=3.0)
    bake_op()
    result, played, lib = _runtime_played(blank.scene, tile_library)
    C, F = played.shape
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name="Oracle")
    names, parents, pelvis = list(result.joint_names), result.parents, lib.motion.skeleton.pelvis
    heads = np.array([tuple(rig.bones[n].head_local) for n in names])
    _, groups = body_mesh.build_body_mesh(rig)
    far = bpy.data.objects[far_instances.OBJECT]
    V = len(far.data.vertices) // C
    weights = np.zeros((V, len(names)))
    for bone, verts in groups:
        weights[np.asarray(verts, np.int64), names.index(bone)] = 1.0
    pos, heading = _pelvis_path(result, lib)
    rest = np.array([tuple(v.co) for v in far.data.vertices]).reshape(C, V, 3) - pos[:, :1]
    rot, jpos = far_poses.library_joints(np.asarray(result.rotations, np.float64).reshape(C * F, -1, 4), parents,
                                         heads, pelvis)
    matrices = far_poses.deform_matrices(rot, jpos, heads).reshape(C, F, len(names), 3, 4)
    got, want = np.empty((C, F, V, 3)), np.empty((C, F, V, 3))
    for f in range(F):
        blank.scene.frame_set(f + 1)
        got[:, f] = _evaluated(far).reshape(C, V, 3)
    for c in range(C):
        anchored = far_poses.skin(rest[c], weights, matrices[c])
        want[c] = [_placed(anchored[f], pos[c, f], heading[c, f]) for f in range(F)]
    # The library frames alone: the evaluated mesh less the shapes' share.
    frames = list(bpy.data.objects[far_instances.POSES][far_instances.LIBRARY_FRAMES])
    K, S = len(frames), bpy.data.objects[far_instances.POSES][far_instances.SHAPES]
    assert S > 0
    err = np.linalg.norm(got - want, axis=-1)
    junction = np.zeros((C, F), bool)
    for d in range(4):  # a junction's frame and the three after it
        junction[:, 1 + d:] |= played[:, 1:F - d] != played[:, :F - 1 - d] + 1
    assert junction.sum() >= C  # the shot crosses junctions
    plain = np.empty((C, F, V, 3))
    body = [variation_variant(blank.scene, c) for c in range(C)]
    for c in range(C):
        for f in range(F):
            k = frames.index(int(played[c, f]))
            plain[c, f] = _placed(_atlas_pose(k, V, body[c] * (K + S) * V), pos[c, f], heading[c, f])
    err_plain = np.linalg.norm(plain - want, axis=-1)
    p99 = np.percentile(err, 99), np.percentile(err[junction], 99)
    p99_plain = np.percentile(err_plain[junction], 99)
    # The goal (issue #13) is the whole shot's p99; frames at a junction are
    # the hardest (3.5-4.5 cm p99 measured on the sample and the full tile:
    # docs/addon.md), bounded here at 5 cm and well under the frames alone.
    assert p99[0] <= 0.03 and p99[1] <= 0.05, (p99, p99_plain, S)
    assert p99_plain > 0.03 and p99_plain > 2 * p99[1], (p99, p99_plain)

    def accel_tail(x):
        return np.percentile(np.linalg.norm(np.diff(x, 2, axis=1), axis=-1), 99.9)
    assert accel_tail(got) <= 1.5 * accel_tail(want), (accel_tail(got), accel_tail(want), accel_tail(plain))


def variation_variant(scene, c):
    from motionpatch import variation
    return variation.variant(scene.motion_patches.seed, c, len(variation.BODY_VARIANTS))


def _pose_mesh_and_oracle(scene, rig, result, lib, used, k, rest, groups=None):
    """(pose mesh k's vertices, the oracle's): `rest` skinned by Blender's
    Armature modifier on `rig` posed at library frame used[k] (shared-bake
    pose channels), then anchored (pelvis at the origin, its heading turned
    out). groups: vertex groups to add [(bone, indices)] (None: the mesh's own)."""
    from motion_patches import bake, body_mesh, far_poses, root_motion
    from motionpatch import pose_math
    names = list(result.joint_names)
    ob = bpy.data.objects.new("Oracle", rig)
    scene.collection.objects.link(ob)
    bpy.context.view_layer.update()  # makes its pose
    local = np.asarray(lib.motion.rotations, np.float64)[used[k]][None, None]
    quats, locs = bake.crowd_pose_channels(bake.CrowdMotion(local, np.zeros((1, 1, 3)), 30.0, names), rig, names)
    for j, name in enumerate(names):
        ob.pose.bones[name].rotation_quaternion = quats[0, 0, j]
    ob.pose.bones[names[0]].location = locs[0, 0]
    mob = bpy.data.objects.new("OracleBody", rest)
    scene.collection.objects.link(mob)
    if groups is not None:
        body_mesh.add_vertex_groups(mob, groups)
    mob.modifiers.new("Armature", 'ARMATURE').object = ob
    mob.parent = ob
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    posed = np.array([tuple(v.co) for v in mob.evaluated_get(dg).data.vertices])
    heads = np.array([tuple(rig.bones[n].head_local) for n in names])
    q, p = far_poses.anchor_path(local[0, 0], np.zeros(3), result.parents, heads, lib.motion.skeleton.pelvis)
    turn = far_poses.z_turn(-root_motion.heading(q[None])[0])
    want = pose_math.qrotate(np.broadcast_to(turn, (len(posed), 4)), posed - p)
    return _atlas_pose(k, len(rest.vertices)), want


def test_far_level_poses_the_artists_far_mesh(blank, tile_library):
    """With the artist's mesh on the character (a grid on one bone, moved
    on its parent, with a UV map and two materials), the atlas poses are
    its decimated far copy, placed as on the character and posed by its own
    vertex groups; every far character's drawn copy keeps the copy's faces,
    UVs and materials."""
    from motion_patches import bake
    from test_addon_lod import _user_rig
    s = _far_shot(blank.scene, tile_library, characters=3, duration=1.0)
    result, played, lib = _runtime_played(blank.scene, tile_library)
    bone = result.joint_names[3]
    s.character = _user_rig(blank.scene, result, bone)
    mob = s.character.children[0]
    mob.location = (0.0, 0.1, 0.05)  # a placement of its own relative to the armature
    user = mob.data
    uv = user.uv_layers.new(name="ArtistUV")
    for loop in user.loops:
        co = user.vertices[loop.vertex_index].co
        uv.data[loop.index].uv = (co.x, co.z)
    user.materials.append(bpy.data.materials.new("Cloth"))
    user.materials.append(bpy.data.materials.new("Skin"))
    for f in user.polygons:
        f.material_index = int(f.center.z > 1.0)
    s.lod_ratio = 0.2
    assert bake_op() == []
    drawn = bpy.data.objects["MP Far Level"].data
    far_mesh = bpy.data.meshes["UserBody far"]
    P, L = len(far_mesh.polygons), len(far_mesh.loops)
    assert [m.name for m in drawn.materials] == ["Cloth", "Skin"] and len(drawn.polygons) == 3 * P
    want_mat = [f.material_index for f in far_mesh.polygons]
    assert 0 < sum(want_mat) < P  # both materials survive the decimation
    assert [f.material_index for f in drawn.polygons] == want_mat * 3
    want_uv = np.array([tuple(d.uv) for d in far_mesh.uv_layers["ArtistUV"].data])
    got_uv = np.array([tuple(d.uv) for d in drawn.uv_layers["ArtistUV"].data])
    assert np.allclose(got_uv, np.tile(want_uv, (3, 1)), atol=1e-6) and len(got_uv) == 3 * L
    V = len(far_mesh.vertices)
    want_faces = [tuple(f.vertices) for f in far_mesh.polygons]
    assert [tuple(v - c * V for v in f.vertices) for c in range(3) for f in drawn.polygons[c * P:(c + 1) * P]] \
        == want_faces * 3
    far_copy = bpy.data.meshes["UserBody far"]
    rest = bpy.data.meshes["MP Far Body"]
    assert len(rest.vertices) == len(far_copy.vertices) < 0.5 * 400
    assert np.allclose([tuple(v.co) for v in rest.vertices],
                       [tuple(mob.matrix_basis @ v.co) for v in far_copy.vertices], atol=1e-6)
    used = np.unique(played)
    k = len(used) // 3
    rig = bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets, name="Oracle")
    got, want = _pose_mesh_and_oracle(blank.scene, rig, result, lib, used, k, rest,
                                      [(bone, list(range(len(rest.vertices))))])
    assert want.shape == got.shape and np.abs(got - want).max() < 1e-4


def test_clear_crowd_removes_the_far_level(blank, tile_library):
    from motion_patches import far_instances
    before_groups = len(bpy.data.node_groups)
    _far_shot(blank.scene, tile_library, characters=3, duration=1.0)
    before = _counts()
    bake_op()
    assert far_instances.OBJECT in bpy.data.objects and far_instances.OBJECT in bpy.data.node_groups
    assert far_instances.POSES in bpy.data.objects and f"{far_instances.OBJECT} Table" in bpy.data.objects
    bake_op()  # a re-bake replaces the far level, never adds one
    assert len([o for o in bpy.data.objects if o.name.startswith(far_instances.OBJECT)]) == 2  # and its table
    assert len([o for o in bpy.data.objects if o.name.startswith(far_instances.POSES)]) == 1
    assert bpy.ops.motion_patches.clear_crowd() == {'FINISHED'}
    assert _counts() == before and len(bpy.data.node_groups) == before_groups


#: The render script, recording the far level's evaluated mesh (every 7th vertex) instead of the characters'.
RENDER_FAR = RENDER.replace("""for ob in sorted(scene.objects, key=lambda o: o.name):
    if ob.type == 'MESH' and ob.name.startswith("MP_Character"):""", """for ob in [scene.objects["MP Far Level"]]:
    if True:""").replace("for v in me.vertices][:16]", "for v in me.vertices][::7]") + """
# The bpy 4.2 wheel can segfault in its exit handlers (docs/addon.md): leave at once.
import os
sys.stdout.flush()
os._exit(0)
"""


def test_far_level_renders_the_same_without_the_addon(blank, tile_library, tmp_path):
    """A render node with neither the add-on nor motionpatch evaluates the
    same instances (pose and placement) and renders the same pixels."""
    assert RENDER_FAR != RENDER
    _far_shot(blank.scene, tile_library, characters=4)
    bake_op()
    cam = blank.scene.camera
    cam.location, cam.rotation_euler = (3.2, -26.0, 14.0), (1.08, 0.0, 0.0)
    cam.data.lens = 90.0
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    blank.scene.collection.objects.link(sun)
    blend = tmp_path / "far.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    frame = 37
    with_addon = _render(tmp_path, blend, frame, "addon", RENDER_FAR)
    bare = _render(tmp_path, blend, frame, "bare", RENDER_FAR)
    assert len(with_addon["verts"][0]) > 4 * 20 and with_addon["verts"] == bare["verts"]
    assert np.array_equal(np.array(with_addon["pixels"]), np.array(bare["pixels"]))
    # The instances are seen: hiding the far level changes the picture.
    bpy.data.objects["MP Far Level"].hide_render = True
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    hidden = _render(tmp_path, blend, frame, "bare", RENDER_FAR)
    assert not np.array_equal(np.array(hidden["pixels"]), np.array(bare["pixels"]))


def test_quantised_poses_stay_in_their_take_and_lag_under_a_step(addon):
    """Pose step 3: every library frame shows a kept frame at or before it,
    of its own run of consecutive frames, at most 2 frames early; step 1 is
    every frame exactly. Brute force over the runs."""
    from motion_patches import far_poses
    played = np.array([[5, 6, 7, 8, 9, 10, 40, 41, 42, 43], [100, 101, 102, 103, 104, 11, 12, 13, 41, 42]])
    zeros = np.zeros(played.shape + (4,))
    zeros[..., 0] = 1.0
    pose, _, _, kept = far_poses.pose_table(played, zeros, np.zeros(played.shape + (3,)), step=3)
    shown = kept[pose]
    runs = [range(5, 14), range(40, 44), range(100, 105)]  # the consecutive runs of the used frames
    for f, g in zip(played.ravel(), shown.ravel()):
        run = next(r for r in runs if f in r)
        assert g in run and 0 <= f - g <= 2 and (g - run.start) % 3 == 0, (f, g)
    assert len(kept) < len(np.unique(played))
    pose1, _, _, kept1 = far_poses.pose_table(played, zeros, np.zeros(played.shape + (3,)))
    assert np.array_equal(kept1[pose1], played)


def test_near_characters_keep_their_armature_far_ones_are_instanced(blank, tile_library):
    """A camera in the crowd, LOD distance at the median closest approach:
    the characters that come closer are baked (armature, strips), the others
    are the far level's instances, each character exactly once."""
    from motion_patches import far_instances
    s = _far_shot(blank.scene, tile_library, characters=8, duration=2.0)
    cam = blank.scene.camera
    cam.location = (1.0, 1.0, 1.7)
    result, played, _ = _runtime_played(blank.scene, tile_library)
    d = np.asarray(result.root_positions, np.float64) - np.array(cam.location)
    closest = np.sqrt((d * d).sum(-1)).min(axis=1)
    s.lod_distance = float(np.median(closest))
    far = closest > s.lod_distance
    assert 0 < far.sum() < len(far)
    chars = bake_op()
    assert sorted(int(o.name.rsplit("_", 1)[1]) for o in chars) == np.flatnonzero(~far).tolist()
    from motionpatch import variation
    blank.scene.frame_set(20)
    ob = bpy.data.objects[far_instances.OBJECT]
    pos, heading = _pelvis_path(result, _runtime_played(blank.scene, tile_library)[2])
    frames = list(bpy.data.objects[far_instances.POSES][far_instances.LIBRARY_FRAMES])
    assert frames == np.unique(played[far]).tolist()  # only the far characters' frames
    V, K = len(bpy.data.meshes["MP Far Body"].vertices), len(frames)
    S = bpy.data.objects[far_instances.POSES][far_instances.SHAPES]
    coefficients = _shape_coefficients().reshape(far.sum(), played.shape[1], S)
    got = _evaluated(ob).reshape(-1, V, 3)
    assert len(got) == far.sum()  # one copy per far character
    for row, c in enumerate(np.flatnonzero(far)):  # its pose (and shapes), variant (by its own index) and place
        base = variation.variant(s.seed, c, len(variation.BODY_VARIANTS)) * (K + S) * V
        local = _atlas_pose(frames.index(int(played[c, 19])), V, base)
        local = local + sum(coefficients[row, 19, i] * _atlas_pose(K + i, V, base) for i in range(S))
        want = _placed(local, pos[c, 19], heading[c, 19])
        assert np.abs(got[row] - want).max() < 1e-3, c
    assert all(o.animation_data.nla_tracks for o in chars)


def test_character_set_far_characters_get_their_members_body(blank, tile_library):
    """A character set of two armatures whose meshes differ (the second
    scaled 1.5x): each member's far level draws exactly the far characters
    variation.member gives it (told by their mp_variation), each copy the
    shape of that member's decimated mesh as placed on it."""
    from motion_patches import far_copies
    from motionpatch import variation
    from test_addon_lod import _user_rig
    s = _far_shot(blank.scene, tile_library, characters=8, duration=1.0)
    result, _, _ = _runtime_played(blank.scene, tile_library)
    members = [_user_rig(blank.scene, result, result.joint_names[3]) for _ in range(2)]
    members[1].children[0].scale = (1.5, 1.5, 1.5)
    for ob in members:
        row = s.character_set.add()
        row.armature, row.weight = ob, 1.0
    s.lod_ratio = 0.2
    assert bake_op() == []
    pick = [variation.member(s.seed, c, [1.0, 1.0]) for c in range(8)]
    assert 0 < sum(pick) < 8
    value_of = {round(variation.value(s.seed, c), 6): c for c in range(8)}
    drawn = [o for o in bpy.data.objects if o.get("motion_patches_generated") and o.type == 'MESH'
             and far_copies.VERTEX_COUNT in o.data.attributes]
    assert len(drawn) == 2
    seen = []
    for ob in drawn:
        me = ob.data
        n = len(me.vertices)
        values = np.empty(n, np.float32)
        me.attributes[variation.PROPERTY].data.foreach_get("value", values)
        rows = np.empty(n, np.int32)
        me.attributes[far_copies.CHARACTER].data.foreach_get("value", rows)
        co = np.array([tuple(v.co) for v in me.vertices])
        chars = [value_of[round(float(values[rows == r][0]), 6)] for r in range(rows.max() + 1)]
        k = pick[chars[0]]
        assert all(pick[c] == k for c in chars), (chars, pick)
        mob = members[k].children[0]
        shape = np.array([tuple(mob.matrix_basis @ v.co) for v in bpy.data.meshes[mob.data.name + " far"].vertices])
        for r in range(len(chars)):
            copy = co[rows == r]
            assert copy.shape == shape.shape and np.allclose(copy - copy[0], shape - shape[0], atol=1e-5)
        seen += chars
    assert sorted(seen) == list(range(8))


def test_an_artists_shader_reads_each_far_characters_variation(blank, tile_library, tmp_path):
    """A material of the artist's (an Attribute node of type Geometry,
    `mp_variation`, as emission, nothing else lit) renders each far
    character at its own value: the pixel over its pelvis (an orthographic
    camera from above) is variation.value of the seed and its index."""
    from motionpatch import variation
    s = _far_shot(blank.scene, tile_library, characters=6)
    bake_op()
    scene = blank.scene
    far = bpy.data.objects["MP Far Level"]
    mat = bpy.data.materials.new("ArtistEmission")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    attr = nt.nodes.new("ShaderNodeAttribute")
    attr.attribute_type, attr.attribute_name = 'GEOMETRY', variation.PROPERTY
    emit = nt.nodes.new("ShaderNodeEmission")
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(attr.outputs["Fac"], emit.inputs["Strength"])
    nt.links.new(emit.outputs[0], out.inputs["Surface"])
    far.data.materials.clear()
    far.data.materials.append(mat)
    frame = 10
    scene.frame_set(frame)
    result, _, lib = _runtime_played(scene, tile_library)
    pelvis, _ = _pelvis_path(result, lib)
    at = pelvis[:, frame - 1]
    lo, hi = at.min(axis=0) - 1.0, at.max(axis=0) + 1.0
    size = float(max(hi[:2] - lo[:2]))
    cam = scene.camera
    cam.location, cam.rotation_euler = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 50.0), (0.0, 0.0, 0.0)
    cam.data.type, cam.data.ortho_scale, cam.data.clip_end = 'ORTHO', size, 100.0
    r = scene.render
    n = 200
    r.engine, r.resolution_x, r.resolution_y, r.resolution_percentage = 'CYCLES', n, n, 100
    scene.cycles.samples, scene.cycles.device, scene.cycles.use_denoising = 4, 'CPU', False
    scene.view_settings.view_transform = 'Standard'
    r.image_settings.file_format, r.image_settings.color_depth = 'OPEN_EXR', '32'
    r.filepath = str(tmp_path / "far.exr")
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(r.filepath)
    px = np.array(img.pixels[:], np.float32).reshape(n, n, 4)[..., 0]  # emission (v, v, v)
    for c in range(len(at)):
        x = int((at[c, 0] - cam.location[0]) / size * n + n / 2)
        y = int((at[c, 1] - cam.location[1]) / size * n + n / 2)
        window = px[y - 1:y + 2, x - 1:x + 2]
        assert abs(np.median(window) - variation.value(s.seed, c)) < 0.01, (c, window)


def test_an_atlas_past_float_precision_is_refused_before_anything_is_made(addon):
    """More atlas points than the float index addresses exactly (2^24) is a
    clear error naming what to change, raised before any mesh exists."""
    import pytest
    from motion_patches import far_instances
    meshes = len(bpy.data.meshes)
    blocks = [np.broadcast_to(np.zeros(3), (12000, 800, 3)), np.broadcast_to(np.zeros(3), (12000, 700, 3))]
    with pytest.raises(ValueError, match="far pose step.*LOD ratio"):
        far_instances.atlas_object(None, blocks, np.arange(12000))
    assert len(bpy.data.meshes) == meshes
    assert far_instances.atlas_size_error([(12000, 1398)]) is None  # 16,776,000 points, just under 2^24
    assert far_instances.atlas_size_error([(4096, 4096)]) is not None  # exactly 2^24


def test_a_skinned_vertex_is_its_bones_points_mix(addon):
    """far_correction.vertex_map: a vertex skinned to two bones (random
    weights) by random bone transforms (rotation and translation, far from
    small) is exactly vertex_map x the bones' four points (brute force:
    far_poses.skin of the same transforms)."""
    from motion_patches import far_correction, far_poses
    rng = np.random.default_rng(3)
    J, V = 3, 40
    heads = rng.normal(size=(J, 3))
    tails = heads + rng.normal(size=(J, 3)) * 0.3
    rest = rng.normal(size=(V, 3))
    weights = np.zeros((V, J))
    weights[:, 0], weights[:, 1] = rng.random(V), rng.random(V)  # bone 2 weighs nothing
    q = rng.normal(size=(1, J, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    pos = rng.normal(size=(1, J, 3))
    want = far_poses.skin(rest, weights, far_poses.deform_matrices(q, pos, heads))[0]
    points = far_correction.bone_points(q, pos, far_correction.bone_frames(heads, tails))[0]
    got = far_correction.vertex_map(rest, weights, heads, tails) @ points
    assert np.abs(got - want).max() < 1e-9
    assert np.abs(want - rest).max() > 0.1  # really moved


def test_correction_shapes_fit_what_library_frames_lack(addon):
    """far_correction.fit on a synthetic crowd whose runtime is the library
    frame plus two joints turned by amounts that vary per character and
    frame (rank 1 in bone-point space only to first order): a few shapes
    leave the joints under the target where the library frames alone miss
    by more (brute force per row); a looser target takes fewer shapes; a
    crowd that adds nothing gets none."""
    from motion_patches import far_correction, far_poses
    rng = np.random.default_rng(5)
    parents = [-1, 0, 1, 2, 1]
    J, K, C, F = 5, 8, 6, 30
    heads = np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 1.5], [0, 0, 2.0], [0.3, 0, 0.5]])
    tails = heads + np.array([0, 0, 0.2])
    lib = np.zeros((K, J, 4))
    lib[..., 0] = 1.0
    lib[:, 2] = far_poses.z_turn(np.linspace(0, 0.5, K))  # the library frames turn joint 2
    played = rng.integers(0, K, size=(C, F))
    runtime = lib[played].copy()
    turn = 0.3 * np.sin(np.arange(F) / 5.0)[None] * rng.random((C, 1))
    x_turn = np.stack((np.cos(turn / 2), np.sin(turn / 2), 0 * turn, 0 * turn), -1)
    from motionpatch import pose_math
    runtime[:, :, 3] = pose_math.qmul(x_turn, runtime[:, :, 3])
    runtime[:, :, 4] = pose_math.qmul(x_turn, runtime[:, :, 4])
    rot, pos = far_poses.library_joints(lib, parents, heads, 1)
    none = far_correction.fit(lib[played], np.arange(C), played, rot, pos, parents, heads, tails, 1)
    assert len(none.shapes) == 0 and none.p99_uncorrected_m <= 1e-4  # (its histogram's first bin)
    fix = far_correction.fit(runtime, np.arange(C), played, rot, pos, parents, heads, tails, 1, target=0.002)
    assert fix.p99_uncorrected_m > 0.02 and 0 < len(fix.shapes) <= far_correction.MAX_SHAPES
    assert fix.p99_m <= 0.0021
    # The shown joints against the runtime's (brute force per row).
    _, got = far_poses.library_joints(runtime.reshape(C * F, J, 4), parents, heads, 1)
    shown = far_correction.corrected_joints(pos, played, fix).reshape(C * F, J, 3)
    assert np.percentile(np.linalg.norm(shown - got, axis=-1), 99) <= 0.0021
    loose = far_correction.fit(runtime, np.arange(C), played, rot, pos, parents, heads, tails, 1, target=0.05)
    assert len(loose.shapes) < len(fix.shapes)
