"""The instanced far level: far characters posed by Geometry Nodes from a
pose atlas, no armature and no action (far_poses.py has the math,
far_copies.py the drawn mesh).

One object per crowd ("MP Far Level"; more only when the table would pass
float precision) draws them. Three meshes hold the shot:

* the pose atlas ("MP Far Poses", points only, linked to no scene): the far
  body posed at each library frame a far character plays, once each, one
  block of K poses per body variant (pose p, vertex v of variant b at
  base_b + p * V_b + v);
* the table ("MP Far Level Table", points only, linked to no scene): one
  point per far character and frame (row = character * frames + frame) at
  the runtime's pelvis, with `mp_pose` (which pose) and `mp_heading` (turn
  about Z);
* the drawn mesh (far_copies.py): one copy of each far character's body.

What library frames lack (junction blends, foot locks) is far_correction's
shapes: a few extra atlas entries per body variant after its poses, and
per table row a coefficient of each (`mp_shape_0`, ...): the vertex goes to
atlas[pose] + sum_i c_i atlas[shape i].

The node group (built-in nodes only, so a render node without the add-on
plays it: no drivers, handlers or Python) reads the scene frame (Scene
Time) and moves every drawn vertex to its atlas point at its character's
row (Sample Index from both through Object Info), turned and placed as the
row says. A frame costs a few lookups per drawn vertex, whatever the
number of poses.
"""
from __future__ import annotations

import bmesh
import bpy
import numpy as np

from . import far_copies, far_correction, far_poses, tags

OBJECT = "MP Far Level"
POSES = "MP Far Poses"
POSE_ATTRIBUTE = "mp_pose"
HEADING_ATTRIBUTE = "mp_heading"
#: Table attribute of shape i's coefficient: SHAPE_ATTRIBUTE + str(i).
SHAPE_ATTRIBUTE = "mp_shape_"
#: Custom property of the pose atlas: how many correction shapes follow each variant's poses.
SHAPES = "mp_shapes"
#: Custom property of the pose atlas: the library frame of each pose, in pose order.
LIBRARY_FRAMES = "mp_library_frames"
#: Rows per table: the node group's row arithmetic is float32, exact below 2**24.
MAX_ROWS = 2 ** 24


def far_body(parts):
    """One mesh joined from `parts` [(mesh, 4 x 4 placement in armature
    space or None)] with their materials (tagged; the caller owns it)."""
    bm = bmesh.new()
    materials = []
    for mesh, placement in parts:
        first = len(bm.faces)
        start = len(bm.verts)
        bm.from_mesh(mesh)
        bm.faces.ensure_lookup_table()
        for f in bm.faces[first:]:
            f.material_index += len(materials)
        if placement is not None:
            from mathutils import Matrix
            bm.verts.ensure_lookup_table()
            bmesh.ops.transform(bm, matrix=Matrix(np.asarray(placement).tolist()), verts=bm.verts[start:])
        materials += list(mesh.materials)
    out = bpy.data.meshes.new("MP Far Body")
    bm.to_mesh(out)
    bm.free()
    for m in materials:
        out.materials.append(m)
    tags.tag(out)
    return out


def weights(parts, names) -> np.ndarray:
    """(V, J) vertex-group weights of the joined parts [(mesh, groups)]:
    groups are [(bone name, vertex indices)] (weight 1: the generated body)
    or a mesh object whose vertex groups name the bones."""
    index = {n: j for j, n in enumerate(names)}
    blocks = []
    for mesh, groups in parts:
        w = np.zeros((len(mesh.vertices), len(names)))
        if isinstance(groups, bpy.types.Object):
            bone_of = {g.index: index.get(g.name) for g in groups.vertex_groups}
            for v in mesh.vertices:
                for ge in v.groups:
                    j = bone_of.get(ge.group)
                    if j is not None:
                        w[v.index, j] = ge.weight
        else:
            for bone, verts in groups:
                if bone in index:
                    w[np.asarray(verts, dtype=np.int64), index[bone]] = 1.0
        blocks.append(w)
    return np.concatenate(blocks) if blocks else np.zeros((0, len(names)))


def atlas_size_error(shapes):
    """Why atlas blocks of shapes [(K poses, V vertices)] cannot be
    addressed (None: they can)."""
    total = sum(int(k) * int(v) for k, v in shapes)
    if total < MAX_ROWS:
        return None
    return (f"the far level's poses hold {total:,} vertices, more than the {MAX_ROWS:,} its float row "
            f"arithmetic addresses exactly: raise the far pose step, lower the LOD ratio (fewer vertices per "
            f"body) or use the decimated far level")


def atlas_object(new, blocks, library_frames: np.ndarray, shapes: int = 0):
    """The pose atlas: one point per pose and body vertex, blocks [(K, V, 3)]
    per body variant one after the other (pose p, vertex v of a variant at
    its base + p * V + v), as an object linked to no scene (only the node
    group reads it); it records the library frame of each pose
    (LIBRARY_FRAMES) and how many of each block's last entries are
    correction shapes (SHAPES). Returns (object, bases)."""
    error = atlas_size_error([b.shape[:2] for b in blocks])
    if error:
        raise ValueError(error)
    sizes = [b.shape[0] * b.shape[1] for b in blocks]
    mesh = bpy.data.meshes.new(POSES)
    mesh.vertices.add(sum(sizes))
    if sizes:
        mesh.vertices.foreach_set("co", np.concatenate([b.reshape(-1, 3) for b in blocks]).astype(np.float32).ravel())
    mesh.update()
    new.add(mesh, POSES)
    ob = new.add(bpy.data.objects.new(POSES, mesh), POSES)
    ob[LIBRARY_FRAMES] = [int(f) for f in library_frames]
    ob[SHAPES] = int(shapes)
    return ob, [int(x) for x in np.concatenate(([0], np.cumsum(sizes)[:-1]))]


def table_object(new, name: str, pose: np.ndarray, position: np.ndarray, heading: np.ndarray,
                 coefficients: np.ndarray | None = None):
    """The table of (C, F) far characters as an object (linked to no scene)
    whose mesh has C * F vertices; coefficients (C, F, k): the correction
    shapes' (SHAPE_ATTRIBUTE i)."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(pose.size)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(position, dtype=np.float32).ravel())
    a = mesh.attributes.new(POSE_ATTRIBUTE, 'INT', 'POINT')
    a.data.foreach_set("value", np.ascontiguousarray(pose, dtype=np.int32).ravel())
    a = mesh.attributes.new(HEADING_ATTRIBUTE, 'FLOAT', 'POINT')
    a.data.foreach_set("value", np.ascontiguousarray(heading, dtype=np.float32).ravel())
    for i in range(0 if coefficients is None else coefficients.shape[-1]):
        a = mesh.attributes.new(f"{SHAPE_ATTRIBUTE}{i}", 'FLOAT', 'POINT')
        a.data.foreach_set("value", np.ascontiguousarray(coefficients[..., i], dtype=np.float32).ravel())
    mesh.update()
    new.add(mesh, name)
    return new.add(bpy.data.objects.new(name, mesh), name)


def rest_tails(rig, names) -> np.ndarray:
    """(J, 3) bone tails in armature space (Blender axes)."""
    return np.array([tuple(rig.bones[n].tail_local) for n in names]).reshape(-1, 3)


def posed_bodies(new, bodies, rig, names, rot, pos, heads, correction=None):
    """Per body variant (parts [(mesh, placement, groups)], see far_body and
    weights) its joined rest mesh (owned by `new`) and its (K + k, V, 3)
    poses followed by the k shapes of `correction` (far_correction)."""
    matrices = far_poses.deform_matrices(rot, pos, heads)
    meshes, blocks = [], []
    for parts in bodies:
        body = new.add(far_body([(m, p) for m, p, _ in parts]), "MP Far Body")
        w = weights([(m, g) for m, _, g in parts], names)
        rest = np.array([tuple(v.co) for v in body.vertices]).reshape(-1, 3)
        meshes.append(body)
        block = far_poses.skin(rest, w, matrices)
        if correction is not None and len(correction.shapes):
            vmap = far_correction.vertex_map(rest, w, heads, rest_tails(rig, names))
            shapes = far_correction.vertex_shapes(correction, vmap)
            block = np.concatenate((block, shapes))
        blocks.append(block)
    return meshes, blocks


def build(new, coll, rig, names, parents, anchor: int, library_rotations, played, anchor_rotations,
          anchor_positions, bodies, frame_start: int, pose_step: int = 1, variant=None, variation=None,
          runtime_rotations=None, characters=None) -> dict:
    """The far level of characters that play library frames `played` (C, F)
    with the runtime's anchor joint (far_poses.anchor_path) at world
    rotations (C, F, 4) and positions (C, F, 3). bodies: per body variant
    its parts [(mesh, placement, groups)] (see far_body, weights); variant
    (C,) each character's (default the first); variation (C,) each
    character's variation value (default 0); pose_step: see
    far_poses.pose_table; runtime_rotations (C_all, F, J, 4), the runtime's
    rotations, and characters (C,) the far characters' rows in it: the
    correction shapes are fitted to them (far_correction; None: none).
    Everything made goes to `new`; returns counts for the report."""
    from . import armature as armature_mod
    from . import variation as variation_mod
    heads = armature_mod.rest_heads(rig, names)
    pose, position, heading, used = far_poses.pose_table(played, anchor_rotations, anchor_positions, pose_step)
    C, F = pose.shape
    variant = np.zeros(C, np.int64) if variant is None else np.asarray(variant, np.int64)
    variation = np.zeros(C) if variation is None else np.asarray(variation, np.float64)
    most = len(used) + (far_correction.MAX_SHAPES if runtime_rotations is not None else 0)
    error = atlas_size_error([(most, sum(len(m.vertices) for m, _, _ in parts)) for parts in bodies])
    if error:  # before any posing or mesh
        raise ValueError(error)
    rot, pos = far_poses.library_joints(np.asarray(library_rotations)[used], parents, heads, anchor)
    fix = None if runtime_rotations is None else far_correction.fit(
        runtime_rotations, np.arange(C) if characters is None else characters, pose, rot, pos, parents, heads,
        rest_tails(rig, names), anchor)
    meshes, blocks = posed_bodies(new, bodies, rig, names, rot, pos, heads, fix)
    atlas, bases = atlas_object(new, blocks, used, 0 if fix is None else len(fix.shapes))
    shapes = 0 if fix is None else len(fix.shapes)
    arrays = [far_copies.BodyArrays(m) for m in meshes]
    colours = np.array([variation_mod.palette_colour(v) for v in variation]).reshape(-1, 3)
    per_table = max(1, MAX_ROWS // max(1, F))
    objects = []
    for k, a in enumerate(range(0, C, per_table)):
        b = min(C, a + per_table)
        name = OBJECT if k == 0 else f"{OBJECT} {k + 1}"
        table = table_object(new, f"{name} Table", pose[a:b], position[a:b], heading[a:b],
                             None if fix is None else fix.coefficients[a:b])
        mesh = new.add(far_copies.copies_mesh(name, arrays, variant[a:b], position[a:b, 0], bases,
                                              variation[a:b], colours[a:b]), name)
        group = new.add(node_group(name, F, frame_start, table, atlas, len(used), shapes), name)
        ob = new.add(bpy.data.objects.new(name, mesh), name)
        coll.objects.link(ob)
        ob.modifiers.new("Far level", 'NODES').node_group = group
        objects.append(ob)
    return {"characters": C, "poses": len(used), "pose_vertices": sum(len(m.vertices) for m in meshes),
            "objects": objects, "shapes": shapes,
            "error_p99_cm": None if fix is None else 100.0 * fix.p99_m,
            "uncorrected_p99_cm": None if fix is None else 100.0 * fix.p99_uncorrected_m}


# --------------------------------------------------------------------------
# The node group (checked on Blender 4.2, 4.5 and 5.0)


def _node(nodes, kind: str, location, **props):
    n = nodes.new(kind)
    n.location = location
    for k, v in props.items():
        setattr(n, k, v)
    return n


def _socket(sockets, name: str):
    """The enabled socket called `name` (typed nodes keep hidden ones)."""
    return next(s for s in sockets if s.name == name and s.enabled)


def _math(nodes, links, op: str, a, b, location, c=None):
    n = _node(nodes, "ShaderNodeMath", location, operation=op)
    for k, v in enumerate((a, b, c)):
        if v is None:
            continue
        if isinstance(v, bpy.types.NodeSocket):
            links.new(v, n.inputs[k])
        else:
            n.inputs[k].default_value = float(v)
    return n.outputs[0]


def _sample(nodes, links, table, data_type: str, value, index, location):
    n = _node(nodes, "GeometryNodeSampleIndex", location, data_type=data_type, domain='POINT')
    links.new(table, _socket(n.inputs, "Geometry"))
    links.new(value, _socket(n.inputs, "Value"))
    links.new(index, _socket(n.inputs, "Index"))
    return _socket(n.outputs, "Value")


def _attribute(nodes, name: str, data_type: str, location):
    n = _node(nodes, "GeometryNodeInputNamedAttribute", location, data_type=data_type)
    _socket(n.inputs, "Name").default_value = name
    return _socket(n.outputs, "Attribute")


def _object_geometry(nodes, ob, location):
    n = _node(nodes, "GeometryNodeObjectInfo", location, transform_space='ORIGINAL')
    _socket(n.inputs, "Object").default_value = ob
    return _socket(n.outputs, "Geometry")


def _add_shape(nodes, links, local, table_geometry, atlas_geometry, position, row, stride, i: int, poses: int):
    """local + the row's coefficient of shape i times the vertex's entry of it
    (atlas index (poses + i) * the variant's vertex count + mp_vertex)."""
    x, y = 600 + 200 * i, -800
    weight = _sample(nodes, links, table_geometry, 'FLOAT',
                     _attribute(nodes, f"{SHAPE_ATTRIBUTE}{i}", 'FLOAT', (x, y - 150)), row, (x, y))
    index = _math(nodes, links, 'MULTIPLY_ADD', float(poses + i), stride, (x, y - 300),
                  c=_attribute(nodes, far_copies.VERTEX, 'FLOAT', (x, y - 450)))
    shape = _sample(nodes, links, atlas_geometry, 'FLOAT_VECTOR', position, index, (x, y - 600))
    scaled = _node(nodes, "ShaderNodeVectorMath", (x, y - 750), operation='SCALE')
    links.new(shape, scaled.inputs[0])
    links.new(weight, _socket(scaled.inputs, "Scale"))
    added = _node(nodes, "ShaderNodeVectorMath", (x, y - 900), operation='ADD')
    links.new(local, added.inputs[0])
    links.new(scaled.outputs[0], added.inputs[1])
    return added.outputs[0]


def node_group(name: str, frames: int, frame_start: int, table, atlas, poses: int = 0, shapes: int = 0):
    """The far level's node tree: every vertex of the copies mesh moved to
    its pose in the atlas at the scene frame's row of `table` (frames rows
    per character) plus its row's share of each of the `shapes` correction
    shapes (atlas entries `poses` + i), turned and placed as that row says."""
    ng = bpy.data.node_groups.new(name, 'GeometryNodeTree')
    ng.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    ng.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    nodes, links = ng.nodes, ng.links
    copies = _node(nodes, "NodeGroupInput", (-1000, 300)).outputs[0]
    time = _node(nodes, "GeometryNodeInputSceneTime", (-1000, -300))
    # Frame row: clamp(floor(frame - start + 0.5), 0, frames - 1); row = character * frames + it.
    f = _math(nodes, links, 'FLOOR', _math(nodes, links, 'SUBTRACT', _socket(time.outputs, "Frame"),
                                           frame_start - 0.5, (-800, -300)), None, (-650, -300))
    f = _math(nodes, links, 'MAXIMUM', _math(nodes, links, 'MINIMUM', f, frames - 1, (-500, -300)), 0.0,
              (-350, -300))
    character = _attribute(nodes, far_copies.CHARACTER, 'FLOAT', (-400, -500))
    row = _math(nodes, links, 'MULTIPLY_ADD', character, float(frames), (-200, -400), c=f)
    table_geometry = _object_geometry(nodes, table, (-400, 400))
    position = _node(nodes, "GeometryNodeInputPosition", (-400, 200)).outputs[0]
    at = _sample(nodes, links, table_geometry, 'FLOAT_VECTOR', position, row, (0, 200))
    pose = _sample(nodes, links, table_geometry, 'FLOAT', _attribute(nodes, POSE_ATTRIBUTE, 'FLOAT', (-400, 0)),
                   row, (0, 0))
    turn = _sample(nodes, links, table_geometry, 'FLOAT',
                   _attribute(nodes, HEADING_ATTRIBUTE, 'FLOAT', (-400, -150)), row, (0, -200))
    # Atlas index: pose * the variant's vertex count + its base + the vertex (mp_vertex).
    stride = _attribute(nodes, far_copies.VERTEX_COUNT, 'FLOAT', (0, -400))
    index = _math(nodes, links, 'MULTIPLY_ADD', pose, stride, (200, -300),
                  c=_attribute(nodes, far_copies.VERTEX, 'FLOAT', (0, -550)))
    atlas_geometry = _object_geometry(nodes, atlas, (0, 500))
    local = _sample(nodes, links, atlas_geometry, 'FLOAT_VECTOR', position, index, (400, 200))
    for i in range(shapes):
        local = _add_shape(nodes, links, local, table_geometry, atlas_geometry, position, row, stride, i, poses)
    turned = _node(nodes, "ShaderNodeVectorRotate", (600, 100), rotation_type='Z_AXIS')
    links.new(local, _socket(turned.inputs, "Vector"))
    links.new(turn, _socket(turned.inputs, "Angle"))
    placed = _node(nodes, "ShaderNodeVectorMath", (800, 100), operation='ADD')
    links.new(turned.outputs[0], placed.inputs[0])
    links.new(at, placed.inputs[1])
    move = _node(nodes, "GeometryNodeSetPosition", (1000, 300))
    links.new(copies, _socket(move.inputs, "Geometry"))
    links.new(placed.outputs[0], _socket(move.inputs, "Position"))
    out = _node(nodes, "NodeGroupOutput", (1200, 300))
    links.new(move.outputs[0], out.inputs[0])
    return ng
