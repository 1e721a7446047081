"""The instanced far level: far characters as Geometry Nodes instances of
pre-posed meshes, no armature and no action (far_poses.py has the math).

One object per crowd ("MP Far Level"; more only when the table would pass
float precision) carries them. Its mesh is the table: one vertex per far
character and frame (row = character * frames + frame), at the runtime's
joint 0 position, with point attributes `mp_pose` (which pose mesh) and
`mp_heading` (turn about Z). Its node group (built-in nodes only, so a
render node without the add-on plays it: no drivers, handlers or Python)
reads the scene frame (Scene Time), makes one point per far character,
samples its row of the table (Sample Index) and instances on it the pose
mesh `mp_pose` of the pose collection (Collection Info, separate children,
Pick Instance), turned by `mp_heading`.

Pose meshes: the far body (the generated body, or the decimated far copies
of the artist's meshes joined into one) posed at each library frame a far
character plays, once each; objects named in pose order ("MP Far Pose
00000", ...), which is also the order Collection Info gives separate
children (by name).
"""
from __future__ import annotations

import bmesh
import bpy
import numpy as np

from . import far_poses, tags

OBJECT = "MP Far Level"
POSES = "MP Far Poses"
POSE_ATTRIBUTE = "mp_pose"
HEADING_ATTRIBUTE = "mp_heading"
#: Custom property of a pose object: the library frame it shows.
LIBRARY_FRAME = "mp_library_frame"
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


def pose_meshes(new, body, posed: np.ndarray, library_frames: np.ndarray):
    """One object per pose (K, V, 3) of `body` in a new pose collection
    (linked to no scene: only the instancer shows them); each records the
    library frame it shows (LIBRARY_FRAME)."""
    coll = new.add(bpy.data.collections.new(POSES), POSES)
    for k, co in enumerate(posed):
        name = f"MP Far Pose {k:05d}"
        mesh = new.add(body.copy(), name)
        mesh.vertices.foreach_set("co", np.ascontiguousarray(co, dtype=np.float32).ravel())
        mesh.update()
        ob = new.add(bpy.data.objects.new(name, mesh), name)
        ob[LIBRARY_FRAME] = int(library_frames[k])
        coll.objects.link(ob)
    return coll


def table_mesh(name: str, pose: np.ndarray, position: np.ndarray, heading: np.ndarray):
    """The table of (C, F) far characters as a mesh of C * F vertices."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(pose.size)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(position, dtype=np.float32).ravel())
    a = mesh.attributes.new(POSE_ATTRIBUTE, 'INT', 'POINT')
    a.data.foreach_set("value", np.ascontiguousarray(pose, dtype=np.int32).ravel())
    a = mesh.attributes.new(HEADING_ATTRIBUTE, 'FLOAT', 'POINT')
    a.data.foreach_set("value", np.ascontiguousarray(heading, dtype=np.float32).ravel())
    mesh.update()
    return mesh


def build(new, coll, rig, names, parents, anchor: int, library_rotations, played, anchor_rotations,
          anchor_positions, parts, frame_start: int, pose_step: int = 1) -> dict:
    """The far level of characters that play library frames `played` (C, F)
    with the runtime's anchor joint (far_poses.anchor_path) at world
    rotations (C, F, 4) and positions (C, F, 3); parts [(mesh, placement,
    groups)] of the far body (see far_body, weights); pose_step: see
    far_poses.pose_table. Everything made goes to `new`; returns counts for
    the report."""
    from . import armature as armature_mod
    heads = armature_mod.rest_heads(rig, names)
    pose, position, heading, used = far_poses.pose_table(played, anchor_rotations, anchor_positions, pose_step)
    rot, pos = far_poses.library_joints(np.asarray(library_rotations)[used], parents, heads, anchor)
    body = new.add(far_body([(m, p) for m, p, _ in parts]), "MP Far Body")
    w = weights([(m, g) for m, _, g in parts], names)
    rest = np.array([tuple(v.co) for v in body.vertices]).reshape(-1, 3)
    posed = far_poses.skin(rest, w, far_poses.deform_matrices(rot, pos, heads))
    poses = pose_meshes(new, body, posed, used)
    C, F = pose.shape
    per_table = max(1, MAX_ROWS // max(1, F))
    objects = []
    for k, a in enumerate(range(0, C, per_table)):
        b = min(C, a + per_table)
        name = OBJECT if k == 0 else f"{OBJECT} {k + 1}"
        mesh = new.add(table_mesh(name, pose[a:b], position[a:b], heading[a:b]), name)
        group = new.add(node_group(name, b - a, F, frame_start, poses), name)
        ob = new.add(bpy.data.objects.new(name, mesh), name)
        coll.objects.link(ob)
        ob.modifiers.new("Far level", 'NODES').node_group = group
        objects.append(ob)
    return {"characters": C, "poses": len(used), "pose_vertices": len(body.vertices), "objects": objects}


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


def node_group(name: str, characters: int, frames: int, frame_start: int, poses):
    """The far level's node tree for a table of `characters` x `frames`."""
    ng = bpy.data.node_groups.new(name, 'GeometryNodeTree')
    ng.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    ng.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    nodes, links = ng.nodes, ng.links
    table = _node(nodes, "NodeGroupInput", (-1000, 0)).outputs[0]
    time = _node(nodes, "GeometryNodeInputSceneTime", (-1000, -300))
    # Frame row: clamp(floor(frame - start + 0.5), 0, frames - 1); row = index * frames + it.
    f = _math(nodes, links, 'FLOOR', _math(nodes, links, 'SUBTRACT', _socket(time.outputs, "Frame"),
                                           frame_start - 0.5, (-800, -300)), None, (-650, -300))
    f = _math(nodes, links, 'MAXIMUM', _math(nodes, links, 'MINIMUM', f, frames - 1, (-500, -300)), 0.0,
              (-350, -300))
    index = _node(nodes, "GeometryNodeInputIndex", (-800, -500)).outputs[0]
    row = _math(nodes, links, 'MULTIPLY_ADD', index, float(frames), (-200, -400), c=f)
    position = _node(nodes, "GeometryNodeInputPosition", (-400, 200)).outputs[0]
    at = _sample(nodes, links, table, 'FLOAT_VECTOR', position, row, (0, 200))
    pose = _sample(nodes, links, table, 'INT', _attribute(nodes, POSE_ATTRIBUTE, 'INT', (-400, 0)), row, (0, 0))
    turn = _sample(nodes, links, table, 'FLOAT', _attribute(nodes, HEADING_ATTRIBUTE, 'FLOAT', (-400, -150)),
                   row, (0, -200))
    points = _node(nodes, "GeometryNodePoints", (200, 200))
    _socket(points.inputs, "Count").default_value = int(characters)
    links.new(at, _socket(points.inputs, "Position"))
    euler = _node(nodes, "ShaderNodeCombineXYZ", (200, -200))
    links.new(turn, euler.inputs[2])
    rotation = _node(nodes, "FunctionNodeEulerToRotation", (350, -200))
    links.new(euler.outputs[0], rotation.inputs[0])
    info = _node(nodes, "GeometryNodeCollectionInfo", (200, -450), transform_space='ORIGINAL')
    _socket(info.inputs, "Collection").default_value = poses
    _socket(info.inputs, "Separate Children").default_value = True
    _socket(info.inputs, "Reset Children").default_value = True
    inst = _node(nodes, "GeometryNodeInstanceOnPoints", (550, 0))
    links.new(points.outputs[0], _socket(inst.inputs, "Points"))
    links.new(info.outputs[0], _socket(inst.inputs, "Instance"))
    _socket(inst.inputs, "Pick Instance").default_value = True
    links.new(pose, _socket(inst.inputs, "Instance Index"))
    links.new(rotation.outputs[0], _socket(inst.inputs, "Rotation"))
    out = _node(nodes, "NodeGroupOutput", (800, 0))
    links.new(inst.outputs[0], out.inputs[0])
    return ng
