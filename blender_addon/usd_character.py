"""The Crowd panel's character set as USD variants (Export USD): per armature
of the set its skeleton, the artist's skinned meshes and the poses each of
its characters plays, the same characters and poses Bake Crowd gives it.

Only bpy reading lives here: the skeleton (Bone.matrix_local of the bones
the bake animates), the meshes (points, faces, UVs, vertex groups as joint
weights) and the bake's own pose channels (bake.crowd_pose_channels, or the
retargeted retarget_rig.channels_for_character). The rest is
motionpatch.usd_characters (shared with the CLI's character files).
"""
from __future__ import annotations

import numpy as np

def mesh_dict(mob, to_character: np.ndarray, joints: dict) -> dict:
    """Mesh object `mob` as usd_export writes it: points in the character's
    rest space (`to_character`: 4 x 4, the mesh's world rest placement
    relative to the character), faces, faceVarying UVs of the active layer,
    and per vertex its vertex groups that name a joint (`joints`: bone name
    -> joint index), weights normalised. A vertex no such group weights
    follows joint 0 (the root; Blender's Armature modifier would leave it at rest)."""
    me = mob.data
    V = len(me.vertices)
    co = np.empty(V * 3)
    me.vertices.foreach_get("co", co)
    m = np.asarray(to_character, np.float64)
    points = co.reshape(V, 3) @ m[:3, :3].T + m[:3, 3]
    counts = np.empty(len(me.polygons), np.int64)
    starts = np.empty(len(me.polygons), np.int64)
    me.polygons.foreach_get("loop_total", counts)
    me.polygons.foreach_get("loop_start", starts)
    loops = np.empty(len(me.loops), np.int64)
    me.loops.foreach_get("vertex_index", loops)
    order = np.concatenate([np.arange(s, s + n) for s, n in zip(starts, counts)]) if len(counts) else np.zeros(0, int)
    group_joint = {g.index: joints.get(g.name) for g in mob.vertex_groups}
    influences = [[(group_joint[g.group], g.weight) for g in v.groups
                   if group_joint.get(g.group) is not None and g.weight > 0] for v in me.vertices]
    size = max([1] + [len(i) for i in influences])
    index = np.zeros((V, size), np.int64)
    weight = np.zeros((V, size))
    for v, inf in enumerate(influences):
        if not inf:
            weight[v, 0] = 1.0
            continue
        total = sum(w for _, w in inf)
        for k, (j, w) in enumerate(inf):
            index[v, k], weight[v, k] = j, w / total
    out = {"points": points, "face_counts": counts, "face_indices": loops[order],
           "joint_indices": index.reshape(-1), "joint_weights": weight.reshape(-1), "element_size": size}
    uv = me.uv_layers.active
    if uv is not None and len(me.loops):
        st = np.empty(len(me.loops) * 2)
        uv.data.foreach_get("uv", st)
        out["uvs"] = st.reshape(-1, 2)[order]
    return out


def _generated_body(rig) -> list:
    """The generated body for `rig` (body_mesh), as a temporary object: [(object, mesh)]."""
    import bpy
    from . import body_mesh
    mesh, groups = body_mesh.body_variants(rig)[0]
    ob = bpy.data.objects.new("MP Body", mesh)
    body_mesh.add_vertex_groups(ob, groups)
    return [(ob, mesh)]


def member_rig(context, armature, motion, result, indices, library=None):
    """usd_characters.ChannelRig of set member `armature` for the crowd
    characters `indices` (`motion`: theirs): the bake's own channels, retargeted
    (twists measured in `library`, as the bake does) when the
    armature's bones are not the library's."""
    from motionpatch import crowd_retarget, usd_characters
    from . import bake, bake_shared, retarget_rig
    rig = armature.data
    if retarget_rig.needs_retarget(armature, motion.joint_names):
        ch = retarget_rig.channels_for_character(context, motion, result, armature, library)
        names, (quats, locs), matrix = list(ch.names), crowd_retarget.as_baked(ch), ch.object_matrix
    else:
        names = list(motion.joint_names)
        quats, root = bake.crowd_pose_channels(motion, rig, names)
        locs = np.zeros(quats.shape[:3] + (3,))
        locs[:, :, 0] = root
        matrix = np.eye(4)
    rest = np.array([np.array(rig.bones[n].matrix_local) for n in names])
    return usd_characters.ChannelRig(names, bake_shared.bone_parents(rig, names), rest, matrix, quats, locs, indices)


def member_meshes(settings, armature, rig, meshes) -> list:
    """[(prim name, mesh dict)] of the artist's `meshes` of `armature` (or
    the generated body when it has none and the panel's Body Mesh is on),
    in the space of `rig` (its characters' object matrix)."""
    import bpy
    from motionpatch import usd_rig
    joints = {n: j for j, n in enumerate(rig.names)}
    objects = [(m, None) for m in meshes]
    if not objects and settings.body_mesh:
        objects = _generated_body(armature.data)
    to_char = rig.object_matrix @ np.linalg.inv(np.array(armature.matrix_world))
    out, used = [], set()
    try:
        for mob, temp in objects:
            place = to_char @ np.array(mob.matrix_world) if temp is None else rig.object_matrix
            name = usd_rig.joint_tokens([mob.name], [-1])[0]
            while name in used:
                name += "_"
            used.add(name)
            out.append((name, mesh_dict(mob, place, joints)))
    finally:
        for mob, temp in objects:
            if temp is not None:
                bpy.data.objects.remove(mob)
                bpy.data.meshes.remove(temp)
    return out


def export_character_set(context, settings, result, library, members, path, progress=None,
                         instance_bodies: bool = True) -> dict:
    """Write `result` (the crowd Bake Crowd plays) to the USD stage `path`
    with one variant per armature of the character set `members` ([(armature,
    weight)]): each character gets the armature variation.member picks (the
    bake's rule, same seed), its skeleton, meshes and retargeted poses."""
    from motionpatch import usd_characters, usd_export
    from .bake import CrowdMotion
    from .operators.crowd import crowd_motion, user_meshes
    motion = crowd_motion(result)
    pick = usd_characters.assignment(settings.seed, motion.rotations.shape[0], [w for _, w in members])
    parts = []
    for k, (armature, _) in enumerate(members):
        idx = np.flatnonzero(np.asarray(pick) == k)
        some = idx if len(idx) else np.arange(1)  # nobody plays it: its skeleton still goes in
        part = CrowdMotion(np.asarray(motion.rotations)[some], np.asarray(motion.root_positions)[some],
                           motion.fps, motion.joint_names)
        rig = member_rig(context, armature, part, result, idx, library)
        parts.append((armature.name, rig, member_meshes(settings, armature, rig, user_meshes(armature))))
    return usd_characters.write_set(path, parts, pick, float(result.fps), int(result.start_frame),
                                    int(result.rotations.shape[1]), settings.seed,
                                    usd_export.library_style(library), progress, instance_bodies)
