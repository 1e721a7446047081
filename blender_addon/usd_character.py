"""The Crowd panel's character set as USD variants (Export USD): per armature
of the set its skeleton, the artist's skinned meshes and the poses each of
its characters plays, the same characters and poses Bake Crowd gives it.

Only bpy reading lives here: the skeleton (Bone.matrix_local of the bones
the bake animates), the meshes (points, faces, UVs, vertex groups as joint
weights) and the bake's own pose channels (bake.crowd_pose_channels, or the
retargeted retarget_rig.channels_for_character). The pose arithmetic is
motionpatch.usd_rig.channel_pose, the stage motionpatch.usd_export.
"""
from __future__ import annotations

import numpy as np

#: Characters whose channels are turned into USD poses at a time (bounds the float64 matrices).
POSE_BATCH = 16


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


class MemberPoses:
    """One set member's bake channels for its characters (`indices` in the crowd)."""

    def __init__(self, context, settings, armature, motion, result, indices):
        from . import bake, bake_shared, retarget_rig
        rig = armature.data
        self.indices = np.asarray(indices)
        if retarget_rig.needs_retarget(armature, motion.joint_names):
            ch = retarget_rig.channels_for_character(context, motion, result, armature)
            self.names, quats, locs = list(ch.names), np.array(ch.quats), np.array(ch.locs)
            quats[:, :, ~np.asarray(ch.rot_mask, bool)] = (1.0, 0.0, 0.0, 0.0)  # bones the bake leaves at rest
            locs[:, :, ~np.asarray(ch.loc_mask, bool)] = 0.0
            self.object_matrix = np.asarray(ch.object_matrix, np.float64)
        else:
            self.names = list(motion.joint_names)
            quats, root = bake.crowd_pose_channels(motion, rig, self.names)
            locs = np.zeros(quats.shape[:3] + (3,))
            locs[:, :, 0] = root
            self.object_matrix = np.eye(4)
        self.quats, self.locs = quats, locs
        self.parents = bake_shared.bone_parents(rig, self.names)
        self.rest = np.array([np.array(rig.bones[n].matrix_local) for n in self.names])
        self.armature = armature

    def rig(self) -> dict:
        from motionpatch import usd_rig
        bind = usd_rig.channel_bind(self.rest, self.object_matrix)
        return {"names": self.names, "tokens": usd_rig.joint_tokens(self.names, self.parents), "bind": bind,
                "rest": usd_rig.rest_from_bind(bind, self.parents)}

    def meshes(self, settings, user_meshes) -> list:
        """[(prim name, mesh dict)] of the artist's meshes (or the generated body)."""
        import bpy
        from motionpatch import usd_rig
        joints = {n: j for j, n in enumerate(self.names)}
        objects = [(m, None) for m in user_meshes]
        if not objects and settings.body_mesh:
            objects = _generated_body(self.armature.data)
        to_char = self.object_matrix @ np.linalg.inv(np.array(self.armature.matrix_world))
        out, used = [], set()
        try:
            for mob, temp in objects:
                place = to_char @ np.array(mob.matrix_world) if temp is None else self.object_matrix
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

    def poses(self, first: int, end: int):
        """(crowd index, rotations, translations), USD joint-local, of this member's characters first..end-1."""
        from motionpatch import usd_rig
        for i in range(first, min(end, len(self.indices))):
            c = self.indices[i]
            rot, trans = usd_rig.channel_pose(self.rest, self.parents, self.quats[i], self.locs[i],
                                              self.object_matrix)
            yield int(c), rot, trans


def export_character_set(context, settings, result, library, members, path, progress=None,
                         instance_bodies: bool = True) -> dict:
    """Write `result` (the crowd Bake Crowd plays) to the USD stage `path`
    with one variant per armature of the character set `members` ([(armature,
    weight)]): each character gets the armature variation.member picks (the
    bake's rule, same seed), its skeleton, meshes and retargeted poses."""
    from motionpatch import usd_export
    from . import variation
    from .operators.crowd import crowd_motion, user_meshes
    from .bake import CrowdMotion
    motion = crowd_motion(result)
    C = motion.rotations.shape[0]
    pick = [variation.member(settings.seed, c, [w for _, w in members]) for c in range(C)]
    variants, parts = [], []
    for k, (armature, _) in enumerate(members):
        idx = np.flatnonzero(np.asarray(pick) == k)
        part = CrowdMotion(np.asarray(motion.rotations)[idx], np.asarray(motion.root_positions)[idx],
                           motion.fps, motion.joint_names)
        poses = MemberPoses(context, settings, armature, part, result, idx) if len(idx) else None
        if poses is None:  # nobody plays it: its skeleton still goes in (from an empty pose set)
            poses = MemberPoses(context, settings, armature, CrowdMotion(
                np.asarray(motion.rotations)[:1], np.asarray(motion.root_positions)[:1], motion.fps,
                motion.joint_names), result, [])
        variants.append(usd_export.Variant(armature.name, poses.rig(), poses.meshes(settings, user_meshes(armature)),
                                           skeleton=f"Skeleton{k}"))
        parts.append(poses)

    def groups():
        done = 0
        for poses in parts:
            for b in range(0, len(poses.indices), POSE_BATCH):
                batch = list(poses.poses(b, b + POSE_BATCH))
                done += len(batch)
                yield batch, done / max(C, 1)

    return usd_export.write_stage(path, variants, pick, float(result.fps), int(result.start_frame),
                                  int(result.rotations.shape[1]), settings.seed, usd_export.library_style(library),
                                  groups(), progress, instance_bodies)
