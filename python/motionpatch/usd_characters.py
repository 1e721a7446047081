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
Unlike the default export, the crowd's poses are held in memory (as
CrowdResult).
"""
from __future__ import annotations

import os

import numpy as np

from . import usd_rig, variation
from ._core import MotionPatchError
from .extras import require

#: Characters whose channels are turned into USD poses at a time (bounds the float64 matrices).
POSE_BATCH = 16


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

def file_member(character: CharacterFile, result, skeleton, indices, root_path: str = 'PATH') -> ChannelRig:
    """The crowd characters `indices` of `result` retargeted onto `character`."""
    from . import crowd_retarget
    target = character.target()
    order = [character.names.index(n) for n in target.joint_names]
    parents = [target.joint_names.index(character.names[character.parents[j]]) if character.parents[j] >= 0
               else -1 for j in order]
    rest = character.matrices[order]
    J = len(order)
    if len(indices):
        ch = crowd_retarget.retarget_crowd(np.asarray(result.rotations)[indices],
                                           np.asarray(result.root_positions)[indices], float(result.fps), skeleton,
                                           target, root_path=root_path)
        quats, locs = crowd_retarget.as_baked(ch)
    else:
        quats, locs = np.zeros((0, 0, J, 4)), np.zeros((0, 0, J, 3))
    return ChannelRig(target.joint_names, parents, rest, np.eye(4), quats, locs, indices)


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


def export_character_set(crowd, seconds: float, path, characters, *, seed: int = 0, progress=None,
                         instance_bodies: bool = True) -> dict:
    """Simulate `crowd` for `seconds` and write it with the character set
    `characters` ([(character file path or CharacterFile, weight)])."""
    from . import usd_export
    usd_export.check_target(path)
    files_ = [(c if isinstance(c, CharacterFile) else read_character(c), float(w)) for c, w in characters]
    if not files_ or not sum(w for _, w in files_) > 0:
        raise MotionPatchError("the character set's weights are all 0 (or it is empty): give one a weight above 0")
    result = crowd.simulate(seconds)
    pick = assignment(seed, result.characters, [w for _, w in files_])
    skeleton = crowd.library.motion.skeleton
    members = []
    for k, (character, _) in enumerate(files_):
        idx = np.flatnonzero(np.asarray(pick) == k)
        rig = file_member(character, result, skeleton, idx)
        members.append((character.name, rig, meshes_in_order(character, rig.names)))
        if progress is not None:
            progress(0.2 * (k + 1) / len(files_))
    return write_set(path, members, pick, float(result.fps), int(result.start_frame), int(result.frames), seed,
                     usd_export.library_style(crowd.library),
                     progress=None if progress is None else (lambda f: progress(0.2 + 0.8 * f)),
                     instance_bodies=instance_bodies)
