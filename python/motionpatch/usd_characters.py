"""A character set in USD: several rigs, each with its own skeleton and the
artist's skinned meshes, each crowd character playing the one
variation.member picks (the Blender bake's rule, same seed).

    export_character_set(crowd, 10.0, "crowd.usd", [("rigA.usd", 1.0), ("rigB.usd", 3.0)], seed=1)
    motionpatch export-usd ... --character rigA.usd --character rigB.usd:3

A character file is any USD stage holding one UsdSkel Skeleton and the
meshes skinned to it (what Blender's File > Export > USD writes for an
armature with its skinned meshes, or Houdini/Maya's UsdSkel export): its
bind transforms are the rig's rest bones (their frames need not be
Blender's), its meshes are read at their bind pose. Each character is
retargeted onto it (crowd_retarget, automatic humanoid mapping) and written
as channel_pose makes its joints (docs/export.md, "Character sets").
export_character_set streams like the default export (bounded memory: the
crowd stepped into a scratch file, each group of a member's characters
retargeted and written); save_character_set writes a CrowdResult in memory.
"""
from __future__ import annotations

import os

import numpy as np

from . import usd_rig, variation
from ._core import MotionPatchError
from .extras import require

#: Characters whose channels are turned into USD poses at a time (bounds the float64 matrices).
POSE_BATCH = 16
#: A streamed group's retargeting holds about this many times its float32 poses (float64
#: copies on both skeletons, world transforms, channels): groups are sized for it.
RETARGET_COPIES = 8


class ChannelRig:
    """One set member: its bones (names, parents, rest: (J, 4, 4) armature
    space matrix_local, column vectors), the object matrix its characters
    stand under, and their pose-bone channels (quats (C, F, J, 4), locs
    (C, F, J, 3)) for the crowd characters `indices`."""

    def __init__(self, names, parents, rest, object_matrix, quats, locs, indices):
        self.names, self.parents = list(names), [int(p) for p in parents]
        self.rest = np.asarray(rest, np.float64)
        self.object_matrix = np.asarray(object_matrix, np.float64)
        self.quats, self.locs, self.indices = quats, locs, np.asarray(indices, np.int64)

    def rig(self) -> dict:
        """The Variant rig (usd_export.Variant): tokens, bind and rest transforms."""
        bind = usd_rig.channel_bind(self.rest, self.object_matrix)
        return {"names": self.names, "tokens": usd_rig.joint_tokens(self.names, self.parents), "bind": bind,
                "rest": usd_rig.rest_from_bind(bind, self.parents)}

    def poses(self, first: int, end: int):
        """(crowd index, rotations, translations), USD joint-local, of this member's characters first..end-1."""
        for i in range(first, min(end, len(self.indices))):
            rot, trans = usd_rig.channel_pose(self.rest, self.parents, self.quats[i], self.locs[i],
                                              self.object_matrix)
            yield int(self.indices[i]), rot, trans


def assignment(seed: int, characters: int, weights) -> list:
    """Each character's member of the set (variation.member, the bake's rule)."""
    return [variation.member(seed, c, [float(w) for w in weights]) for c in range(int(characters))]


def write_set(path, members, pick, fps: float, start: int, frames: int, seed: int, style: str,
              progress=None, instance_bodies: bool = True) -> dict:
    """The stage: members [(name, ChannelRig, meshes [(prim name, mesh dict)])], pick: each character's member."""
    from . import usd_export
    variants = [usd_export.Variant(name, rig.rig(), meshes, skeleton=f"Skeleton{k}")
                for k, (name, rig, meshes) in enumerate(members)]
    total = max(len(pick), 1)

    def groups():
        done = 0
        for _, rig, _ in members:
            for b in range(0, len(rig.indices), POSE_BATCH):
                batch = list(rig.poses(b, b + POSE_BATCH))
                done += len(batch)
                yield batch, done / total

    return usd_export.write_stage(path, variants, pick, fps, start, frames, seed, style, groups(), progress,
                                  instance_bodies)


# --------------------------------------------------------------------------- character files

class CharacterFile:
    """A rig read from a USD file: bones in world axes (Z up) and metres, meshes at rest."""

    def __init__(self, path, names, parents, matrices, meshes):
        self.path, self.names, self.parents = os.fspath(path), list(names), [int(p) for p in parents]
        self.matrices = np.asarray(matrices, np.float64)  # (J, 4, 4) column vectors, rigid
        self.meshes = meshes  # [(prim name, mesh dict)] in the same space

    @property
    def name(self) -> str:
        return os.path.splitext(os.path.basename(self.path))[0]

    def target(self):
        """A retargeting Target of the rig. USD has no bone tails: a bone with
        children ends at their heads; a leaf continues half its parent's
        length along its own Y axis when the file's joint frames are
        Blender's (Y along every bone: Blender's USD export), else along its
        parent's direction. (The tails matter to the floor the feet are put on.)"""
        import motionpatch
        heads = self.matrices[:, :3, 3]
        kids = [[c for c, p in enumerate(self.parents) if p == j] for j in range(len(heads))]
        blender_frames = self._y_along_bones(heads, kids)
        tails = heads.copy()
        for j in range(len(heads)):
            p = self.parents[j]
            if kids[j]:
                tails[j] = heads[kids[j]].mean(axis=0)
            if np.linalg.norm(tails[j] - heads[j]) > 1e-6:
                continue
            step = heads[j] - heads[p] if p >= 0 else np.array([0.0, 0.0, 0.1])
            length = 0.5 * np.linalg.norm(step) if np.linalg.norm(step) > 1e-6 else 0.05
            axis = self.matrices[j, :3, 1] if blender_frames else step / max(np.linalg.norm(step), 1e-12)
            tails[j] = heads[j] + length * axis / np.linalg.norm(axis)
        return motionpatch.target_from_armature(self.names, self.parents, heads, tails, self.matrices,
                                                name=self.name)

    def _y_along_bones(self, heads, kids) -> bool:
        """Whether the joint frames look like Blender's bones: at least 3/4 of
        the joints with one child have their Y axis within 10 deg of it
        (tails that are not the child's head, as at a hand, stay possible)."""
        single = [j for j in range(len(heads)) if len(kids[j]) == 1]
        along = 0
        for j in single:
            d = heads[kids[j][0]] - heads[j]
            y = self.matrices[j, :3, 1]
            along += bool(np.linalg.norm(d) > 1e-9 and np.dot(d, y) > np.cos(np.radians(10.0)) *
                          np.linalg.norm(d) * np.linalg.norm(y))
        return bool(single) and along >= 0.75 * len(single)


def _stage_fix(stage) -> np.ndarray:
    """4 x 4 (row vectors) from the stage's units and up axis to metres, Z up."""
    from pxr import UsdGeom
    fix = np.eye(4) * UsdGeom.GetStageMetersPerUnit(stage)
    fix[3, 3] = 1.0
    if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y:
        turn = np.eye(4)
        turn[:3, :3] = usd_rig.Y_UP_TO_Z_UP.T  # row vectors: p' = p G^T
        fix = fix @ turn
    return fix


def read_character(path) -> CharacterFile:
    """The one Skeleton of a USD stage and the meshes skinned to it."""
    require("pxr", "USD character files")
    from pxr import Usd, UsdGeom, UsdSkel
    stage = Usd.Stage.Open(os.fspath(path)) if os.path.isfile(path) else None
    if stage is None:
        raise MotionPatchError(f"{path}: no USD stage here (a character file is a USD stage with one skeleton "
                               "and its skinned meshes, e.g. Blender's File > Export > USD of the armature)")
    prims = list(stage.Traverse(Usd.TraverseInstanceProxies()))
    skels = [p for p in prims if p.IsA(UsdSkel.Skeleton)]
    if len(skels) != 1:
        raise MotionPatchError(f"{path}: a character file needs exactly one UsdSkel Skeleton, found {len(skels)} "
                               f"({', '.join(str(p.GetPath()) for p in skels[:4])}): export one armature per file")
    skel = UsdSkel.Skeleton(skels[0])
    tokens = [str(t) for t in skel.GetJointsAttr().Get() or []]
    bind = skel.GetBindTransformsAttr().Get()
    if not tokens or bind is None or len(bind) != len(tokens):
        raise MotionPatchError(f"{path}: {skel.GetPath()}: the skeleton needs joints and one bind transform each "
                               f"(found {len(tokens)} joints, {0 if bind is None else len(bind)} bind transforms)")
    topology = UsdSkel.Topology(tokens)
    parents = list(topology.GetParentIndices())
    if sum(1 for p in parents if p < 0) != 1:
        raise MotionPatchError(f"{path}: {skel.GetPath()}: the skeleton needs exactly one root joint")
    xf = UsdGeom.XformCache(Usd.TimeCode.Default())
    to_world = np.array(xf.GetLocalToWorldTransform(skel.GetPrim())) @ _stage_fix(stage)
    world = np.array([np.array(m) for m in bind]) @ to_world  # row vectors
    names = skel.GetJointNamesAttr().Get() if skel.GetJointNamesAttr().HasAuthoredValue() else None
    names = [str(n) for n in names] if names is not None and len(names) == len(tokens) else \
        [t.split("/")[-1] for t in tokens]
    matrices = np.zeros((len(tokens), 4, 4))
    r, t = usd_rig._normalised(np.swapaxes(world, -1, -2))
    matrices[:, :3, :3], matrices[:, :3, 3], matrices[:, 3, 3] = r, t, 1.0
    meshes = [_skinned_mesh(path, p, skel, tokens, to_world) for p in prims
              if p.IsA(UsdGeom.Mesh) and _bound_to(p, skel)]
    if not meshes:
        raise MotionPatchError(f"{path}: no mesh is skinned to {skel.GetPath()} (primvars:skel:jointIndices and "
                               "jointWeights under the skeleton's SkelRoot): export the armature with its meshes")
    return CharacterFile(path, names, parents, matrices, meshes)


def _bound_to(prim, skel) -> bool:
    """Whether mesh `prim` has joint influences and binds `skel` (its own or an ancestor's skel:skeleton)."""
    from pxr import UsdSkel
    if not UsdSkel.BindingAPI(prim).GetJointIndicesPrimvar().HasAuthoredValue():
        return False
    p = prim
    while p and not p.IsPseudoRoot():
        rel = UsdSkel.BindingAPI(p).GetSkeletonRel()
        if rel and rel.GetTargets():
            return rel.GetTargets()[0] == skel.GetPath()
        p = p.GetParent()
    return True  # one skeleton in the file: an unbound skinned mesh can only mean it


def _skinned_mesh(path, prim, skel, tokens, to_world):
    from pxr import UsdGeom, UsdSkel
    mesh, binding = UsdGeom.Mesh(prim), UsdSkel.BindingAPI(prim)
    where = f"{path}: {prim.GetPath()}"
    pts = np.array(mesh.GetPointsAttr().Get() or [], np.float64).reshape(-1, 3)
    geom = binding.GetGeomBindTransformAttr().Get()
    m = (np.array(geom) if geom is not None else np.eye(4)) @ to_world
    pts = pts @ m[:3, :3] + m[3, :3]
    idx_pv, w_pv = binding.GetJointIndicesPrimvar(), binding.GetJointWeightsPrimvar()
    size = idx_pv.GetElementSize()
    index = np.array(idx_pv.Get(), np.int64)
    weight = np.array(w_pv.Get(), np.float64) if w_pv.HasAuthoredValue() else np.ones(len(index))
    if idx_pv.GetInterpolation() == UsdGeom.Tokens.constant:  # rigid: the same influences on every vertex
        index, weight = np.tile(index, len(pts)), np.tile(weight, len(pts))
    if len(index) != len(pts) * size or len(weight) != len(index):
        raise MotionPatchError(f"{where}: {len(index)} joint indices and {len(weight)} weights for {len(pts)} "
                               f"points x {size} influences")
    own = binding.GetJointsAttr().Get()  # a mesh may index its own joint order
    if own:
        order = {t: j for j, t in enumerate(tokens)}
        missing = [str(t) for t in own if str(t) not in order]
        if missing:
            raise MotionPatchError(f"{where}: skel:joints names joints the skeleton lacks: {missing[:4]}")
        index = np.array([order[str(t)] for t in own])[index]
    if len(index) and (index.min() < 0 or index.max() >= len(tokens)):
        raise MotionPatchError(f"{where}: joint indices outside 0..{len(tokens) - 1}")
    w = weight.reshape(-1, size)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), np.eye(1, size))  # unweighted: the first joint
    index = np.where(total > 0, index.reshape(-1, size), 0).reshape(-1)
    out = {"points": pts, "face_counts": np.array(mesh.GetFaceVertexCountsAttr().Get() or [], np.int64),
           "face_indices": np.array(mesh.GetFaceVertexIndicesAttr().Get() or [], np.int64),
           "joint_indices": index, "joint_weights": w.reshape(-1), "element_size": size}
    st = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
    if st and st.HasAuthoredValue() and st.GetInterpolation() in (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.vertex):
        uv = np.array(st.ComputeFlattened(), np.float64).reshape(-1, 2)
        out["uvs"] = uv if st.GetInterpolation() == UsdGeom.Tokens.faceVarying else uv[out["face_indices"]]
    return usd_rig.joint_tokens([prim.GetName()], [-1])[0], out


# --------------------------------------------------------------------------- the export

class FileMember:
    """A character file as a member of the set: its retargeting target, its
    bones in the target's order (parents first), onto which groups of crowd
    characters are retargeted, and the retargeting's calibration, measured
    once in the motion of `library` (so every group, whatever its size,
    retargets a character the same way, as Bake Crowd does)."""

    def __init__(self, character: CharacterFile, library, root_path: str = 'PATH'):
        from . import crowd_retarget
        import motionpatch
        self.character, self.skeleton, self.root_path = character, library.motion.skeleton, root_path
        self.target = character.target()
        self.mapping = motionpatch.auto_mapping(self.skeleton, self.target)
        self.calibration = crowd_retarget.calibration(library, self.target, self.mapping)
        names = list(self.target.joint_names)
        order = [character.names.index(n) for n in names]
        self.parents = [names.index(character.names[character.parents[j]]) if character.parents[j] >= 0 else -1
                        for j in order]
        self.rest = character.matrices[order]

    @property
    def joints(self) -> int:
        return len(self.parents)

    def channels(self, rotations, root_positions, fps: float, indices) -> ChannelRig:
        """The crowd characters `indices`, whose library poses are `rotations`
        (C, F, J, 4) and `root_positions` (C, F, 3), retargeted onto the rig."""
        from . import crowd_retarget
        if len(indices):
            ch = crowd_retarget.retarget_crowd(rotations, root_positions, float(fps), self.skeleton, self.target,
                                               self.mapping, root_path=self.root_path, reference=self.calibration)
            quats, locs = crowd_retarget.as_baked(ch)
        else:
            quats, locs = np.zeros((0, 0, self.joints, 4)), np.zeros((0, 0, self.joints, 3))
        return ChannelRig(self.target.joint_names, self.parents, self.rest, np.eye(4), quats, locs, indices)


def meshes_in_order(character: CharacterFile, names) -> list:
    """The character's meshes with their joint indices into `names` (the
    retargeting target's order, parents first) instead of the file's."""
    to_new = np.array([list(names).index(n) for n in character.names])
    return [(name, dict(mesh, joint_indices=to_new[np.asarray(mesh["joint_indices"])]))
            for name, mesh in character.meshes]


def parse_character(text: str):
    """'rig.usd' or 'rig.usd:WEIGHT' -> (path, weight)."""
    path, sep, tail = text.rpartition(":")
    if sep:
        try:
            weight = float(tail)
        except ValueError:
            return text, 1.0
        if not (weight >= 0 and np.isfinite(weight)):
            raise MotionPatchError(f"--character {text}: the weight must be a number >= 0")
        return path, weight
    return text, 1.0


def character_files(characters) -> list:
    """[(CharacterFile, weight)] of [(character file path or CharacterFile, weight)], refusing an empty set."""
    files_ = [(c if isinstance(c, CharacterFile) else read_character(c), float(w)) for c, w in characters]
    if not files_ or not sum(w for _, w in files_) > 0:
        raise MotionPatchError("the character set's weights are all 0 (or it is empty): give one a weight above 0")
    return files_


def save_character_set(result, path, characters, library, *, seed: int = 0, style: str = "", progress=None,
                       instance_bodies: bool = True, budget=None) -> dict:
    """Write the CrowdResult `result` (poses in memory, played from
    `library`) with the character set `characters`, in the groups
    export_character_set streams."""
    from . import usd_export
    usd_export.check_target(path)
    files_ = character_files(characters)
    pick = np.asarray(assignment(seed, result.characters, [w for _, w in files_]), np.int64)
    members, variants = set_members(files_, library, result.fps)
    J = np.asarray(result.rotations).shape[2]
    groups = _retargeted_groups(lambda rows: (np.asarray(result.rotations)[rows],
                                              np.asarray(result.root_positions)[rows]),
                                members, pick, J, float(result.fps), int(result.frames), budget, 0.0)
    return usd_export.write_stage(path, variants, pick.tolist(), float(result.fps), int(result.start_frame),
                                  int(result.frames), seed, result.row_style_names() or style, groups, progress,
                                  instance_bodies)


def set_members(files_, library, fps: float):
    """([FileMember], [usd_export.Variant]) of the set [(CharacterFile, weight)]."""
    from . import usd_export
    members = [FileMember(character, library) for character, _ in files_]
    variants = [usd_export.Variant(character.name, member.channels((), (), fps, ()).rig(),
                                   meshes_in_order(character, member.target.joint_names), skeleton=f"Skeleton{k}")
                for k, (member, (character, _)) in enumerate(zip(members, files_))]
    return members, variants


def export_character_set(crowd, seconds: float, path, characters, *, seed: int = 0, progress=None,
                         instance_bodies: bool = True, budget=None) -> dict:
    """Simulate `crowd` for `seconds` more and stream it into a USD stage at
    `path` with the character set `characters` ([(character file path or
    CharacterFile, weight)]), in bounded memory as usd_export.export_crowd:
    the crowd is stepped into a scratch file beside `path`, then each group
    of a member's characters is read back, retargeted onto it and written.
    budget: bytes of poses per piece and group (default usd_export.PIECE_BYTES)."""
    from . import usd_export
    usd_export.check_target(path)
    files_ = character_files(characters)
    frames = usd_export.export_frames(crowd, seconds)
    pick = np.asarray(assignment(seed, crowd.characters, [w for _, w in files_]), np.int64)
    members, variants = set_members(files_, crowd.library, crowd.fps)
    fps, start, style = float(crowd.fps), int(crowd.frame), usd_export.crowd_styles(crowd)
    share = usd_export.SIMULATION_SHARE
    scratch = usd_export.pose_scratch(path, crowd, frames)

    def groups():
        for fraction in usd_export.step_into(crowd, frames, scratch, budget):
            yield (), share * fraction
        yield from _retargeted_groups(scratch.read_rows, members, pick, crowd.joints, fps, frames, budget, share)

    with scratch.file:
        return usd_export.write_stage(path, variants, pick.tolist(), fps, start, frames, seed, style, groups(),
                                      progress, instance_bodies)


def _retargeted_groups(read, members, pick, joints: int, fps: float, frames: int, budget, share: float):
    """write_stage's groups: per member its characters a group at a time,
    their library poses read(rows) -> (rotations, roots) retargeted onto it
    with its calibration (so the group sizes change nothing in the result)."""
    from . import usd_export
    n, done = len(pick), 0
    for k, member in enumerate(members):
        idx = np.flatnonzero(pick == k)
        # Retargeting works in float64 on both skeletons: RETARGET_COPIES x a group's float32 poses.
        g = usd_export.group_characters(n, max(joints, member.joints) * RETARGET_COPIES, frames, budget)
        for b in range(0, len(idx), g):
            rows = idx[b:b + g]
            rotations, roots = read(rows)
            rig = member.channels(rotations, roots, fps, rows)
            done += len(rows)
            yield rig.poses(0, len(rows)), share + (1 - share) * done / n
