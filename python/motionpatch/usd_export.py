"""Crowds as USD skeletal animation (UsdSkel), through `usd-core` (pxr).

    motionpatch.usd_export.export_crowd(crowd, 60.0, "crowd.usd", seed=1)  # streamed
    result.save_usd("crowd.usd", seed=1)                                  # a result in memory

What is written (docs/export.md): stage metadata (upAxis Z, metersPerUnit 1,
timeCodesPerSecond = framesPerSecond = the crowd's rate, start/end time codes
= the crowd frames written); under the class prim /MP_Prototypes the
variants (Variant: a Skeleton, joints with bind and rest transforms, and
`Body<K>`, the Meshes skinned to it): by default the library skeleton with
the generated body's variants (usd_rig.body_mesh), or one skeleton and the
artist's meshes per member of a character set (usd_characters, write_stage);
under /Crowd per character a SkelRoot `c000000` with
  Skeleton   referencing the prototype skeleton, skel:animationSource -> Animation
  Animation  SkelAnimation: rotations (joint 0 world, others local, skeleton
             frames) and translations (joint 0 = the root's world position,
             the others their rest offsets) sampled at every crowd frame
  Body       an instanceable reference to its body variant (the mesh is stored once)
and on the SkelRoot the variation of the Blender bake (motionpatch.variation:
primvars:mp_variation, primvars:displayColor = its palette colour,
motionpatch:variant / variantName = its variant) and motionpatch:style.

Streaming: the crowd is stepped in pieces of frames into reused buffers and
parked in a scratch file, then written a group of characters at a time, each
group appended to the crate file by an incremental Sdf save (which frees its
samples), so memory stays bounded and every attribute is written once. The stage is written under a
temporary name beside the target and renamed into place at the end; any
failure removes it and names the prim being written.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import files, usd_rig, variation
from ._core import Cancelled, MotionPatchError
from .extras import require

SUFFIXES = (".usd", ".usdc")
ROOT = "/Crowd"
PROTOTYPES = "/MP_Prototypes"
#: Pose buffers of one streamed piece stay below this many bytes.
PIECE_BYTES = 128 << 20

Progress = Optional[Callable[[float], Optional[bool]]]


def check_target(path) -> None:
    """Refuse a target USD cannot stream into before any work starts."""
    require("pxr", "USD export")
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in SUFFIXES:
        raise MotionPatchError(f"{path}: USD export writes binary crate files: name the output *.usd or *.usdc, "
                               f"not {suffix or 'no extension'} (convert to text afterwards with usdcat)")
    files.check_target(path)


def _pelvis_of(parents) -> int:
    """The body_mesh rule when no skeleton is given: the first joint with three or more children."""
    counts = np.bincount([p for p in parents if p >= 0], minlength=len(parents))
    hits = np.flatnonzero(counts >= 3)
    return int(hits[0]) if len(hits) else 0


@dataclass
class Variant:
    """One kind of character in the stage: a skeleton (`rig`: names, tokens,
    bind and rest transforms, as `library_rig` makes) and the skinned meshes
    bound to it (`meshes`: [(prim name, mesh dict)], mesh dicts as
    usd_rig.body_mesh returns, optionally with joint_weights and element_size
    for several influences per vertex). Variants sharing `skeleton` (the
    prototype prim's name) share one skeleton definition."""
    name: str
    rig: dict
    meshes: list
    skeleton: str = "Skeleton"


class _Writer:
    """One stage being written: the prims first, then characters appended a group at a time."""

    def __init__(self, temp: str, target: str, variants: list, assignment, fps: float, start: int, frames: int,
                 seed: int, style: str, instance_bodies: bool):
        from pxr import Sdf, Usd
        self.target, self.variants = target, list(variants)
        self.assignment = [int(k) for k in assignment]
        self.n = len(self.assignment)
        self.instance_bodies = bool(instance_bodies)
        self.layer = Sdf.Layer.CreateNew(temp)
        if self.layer is None:
            raise MotionPatchError(f"{target}: USD cannot create a stage here")
        self.stage = Usd.Stage.Open(self.layer)
        self._metadata(fps, start, frames)
        self._prototypes()
        self.attrs = [self._character(c, seed, style) for c in range(self.n)]
        self.layer.Save()

    def _metadata(self, fps: float, start: int, frames: int) -> None:
        from pxr import UsdGeom
        st = self.stage
        UsdGeom.SetStageUpAxis(st, UsdGeom.Tokens.z)
        UsdGeom.SetStageMetersPerUnit(st, 1.0)
        st.SetTimeCodesPerSecond(fps)
        st.SetFramesPerSecond(fps)
        st.SetStartTimeCode(start)
        st.SetEndTimeCode(start + max(frames - 1, 0))
        root = UsdGeom.Xform.Define(st, ROOT).GetPrim()
        st.SetDefaultPrim(root)
        root.SetMetadata("kind", "assembly")
        st.SetMetadata("comment", "MotionPatch crowd (UsdSkel); docs/export.md")

    def _prototypes(self) -> None:
        from pxr import UsdGeom
        st = self.stage
        st.CreateClassPrim(PROTOTYPES)
        done = set()
        for k, variant in enumerate(self.variants):
            if variant.skeleton not in done:
                self._skeleton(f"{PROTOTYPES}/{variant.skeleton}", variant.rig)
                done.add(variant.skeleton)
            holder = UsdGeom.Xform.Define(st, f"{PROTOTYPES}/Body{k}")
            holder.GetPrim().SetMetadata("kind", "component")
            holder.GetPrim().SetCustomDataByKey("motionpatch:name", variant.name)
            for name, body in variant.meshes:
                self._mesh(f"{PROTOTYPES}/Body{k}/{name}", body)

    def _skeleton(self, path: str, rig: dict) -> None:
        from pxr import Gf, UsdSkel, Vt
        skel = UsdSkel.Skeleton.Define(self.stage, path)
        skel.CreateJointsAttr(rig["tokens"])
        skel.CreateJointNamesAttr([str(n) for n in rig["names"]])
        skel.CreateBindTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(m.tolist()) for m in rig["bind"]]))
        skel.CreateRestTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(m.tolist()) for m in rig["rest"]]))

    def _mesh(self, path: str, body: dict) -> None:
        """A Mesh skinned to the skeleton its SkelRoot binds (skel:skeleton inherited)."""
        from pxr import Gf, Sdf, UsdGeom, UsdSkel, Vt
        mesh = UsdGeom.Mesh.Define(self.stage, path)
        pts = np.asarray(body["points"], np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray(np.asarray(body["face_counts"]).tolist()))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(np.asarray(body["face_indices"]).tolist()))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        if len(pts):
            mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*pts.min(0).tolist()), Gf.Vec3f(*pts.max(0).tolist())]))
        size = int(body.get("element_size", 1))
        weights = body.get("joint_weights")
        weights = np.ones(len(pts) * size) if weights is None else np.asarray(weights)
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateJointIndicesPrimvar(False, size).Set(Vt.IntArray(np.asarray(body["joint_indices"]).tolist()))
        binding.CreateJointWeightsPrimvar(False, size).Set(Vt.FloatArray(weights.astype(float).tolist()))
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))  # points are in the skeleton's (bind) space
        if body.get("uvs") is not None:  # faceVarying, in face_indices order
            st = UsdGeom.PrimvarsAPI(mesh.GetPrim()).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                                    UsdGeom.Tokens.faceVarying)
            st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(body["uvs"], np.float32)))

    def _character(self, c: int, seed: int, style: str):
        from pxr import Gf, Sdf, UsdGeom, UsdSkel, Vt
        st = self.stage
        k = self.assignment[c]
        variant = self.variants[k]
        path = f"{ROOT}/c{c:06d}"
        root = UsdSkel.Root.Define(st, path)
        prim = root.GetPrim()
        prim.SetMetadata("kind", "component")
        v = variation.value(seed, c)
        primvars = UsdGeom.PrimvarsAPI(prim)
        primvars.CreatePrimvar(variation.PROPERTY, Sdf.ValueTypeNames.Float, UsdGeom.Tokens.constant).Set(v)
        primvars.CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.constant).Set(
            Vt.Vec3fArray([Gf.Vec3f(*variation.palette_colour(v))]))
        prim.CreateAttribute("motionpatch:character", Sdf.ValueTypeNames.Int, custom=True).Set(c)
        prim.CreateAttribute("motionpatch:variant", Sdf.ValueTypeNames.Int, custom=True).Set(k)
        prim.CreateAttribute("motionpatch:variantName", Sdf.ValueTypeNames.String, custom=True).Set(variant.name)
        prim.CreateAttribute("motionpatch:style", Sdf.ValueTypeNames.Token, custom=True).Set(
            style if isinstance(style, str) else style[c])  # a list: each character's walking style
        skel = UsdSkel.Skeleton.Define(st, f"{path}/Skeleton")
        skel.GetPrim().GetReferences().AddInternalReference(f"{PROTOTYPES}/{variant.skeleton}")
        UsdSkel.BindingAPI.Apply(prim).CreateSkeletonRel().SetTargets([skel.GetPath()])
        anim = UsdSkel.Animation.Define(st, f"{path}/Animation")
        tokens = variant.rig["tokens"]
        anim.CreateJointsAttr(tokens)
        anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1.0, 1.0, 1.0)] * len(tokens)))
        UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
        body = UsdGeom.Xform.Define(st, f"{path}/Body").GetPrim()
        body.GetReferences().AddInternalReference(f"{PROTOTYPES}/Body{k}")
        body.SetInstanceable(self.instance_bodies)
        return anim.CreateRotationsAttr().GetPath(), anim.CreateTranslationsAttr().GetPath()

    def joints(self, c: int) -> int:
        return len(self.variants[self.assignment[c]].rig["tokens"])

    def write_character(self, c: int, first_code: int, rotations: np.ndarray, translations: np.ndarray) -> None:
        """Every frame of character c: joint-local rotations (F, J, 4) wxyz and translations (F, J, 3)."""
        from pxr import Sdf, Tf, Vt
        rot_path, trans_path = self.attrs[c]
        J = self.joints(c)
        if rotations.shape[1:] != (J, 4) or translations.shape != rotations.shape[:2] + (3,):
            raise MotionPatchError(f"{self.target}: {rot_path.GetPrimPath()}: poses for {J} joints expected, "
                                   f"got rotations {rotations.shape} and translations {translations.shape}")
        xyzw = np.ascontiguousarray(rotations[..., [1, 2, 3, 0]], np.float32)  # Gf stores the imaginary part first
        trans = np.ascontiguousarray(translations, np.float32)
        try:
            with Sdf.ChangeBlock():
                for f in range(rotations.shape[0]):
                    self.layer.SetTimeSample(rot_path, first_code + f, Vt.QuatfArray.FromNumpy(xyzw[f]))
                    self.layer.SetTimeSample(trans_path, first_code + f, Vt.Vec3fArray.FromNumpy(trans[f]))
        except Tf.ErrorException as e:
            raise MotionPatchError(f"{self.target}: writing {rot_path.GetPrimPath()}: "
                                   f"{' '.join(str(e).split())}") from None  # (USD's messages start with a newline)

    def save(self) -> None:
        """Append the samples written since the last save to the crate file (and free them)."""
        if not self.layer.Save():
            raise MotionPatchError(f"{self.target}: USD could not save the stage")


class _PoseScratch:
    """The crowd's poses on disk, character by character (an anonymous file in the
    target's folder, gone when closed): the crowd steps all characters at once,
    the stage is written a group of characters at a time."""

    def __init__(self, folder: str, characters: int, frames: int, joints: int):
        import shutil
        import tempfile
        self.frames, self.joints, self.width = frames, joints, joints * 4 + 3
        need = characters * frames * self.width * 4
        free = shutil.disk_usage(folder).free
        if 2 * need > free:  # the scratch, and about as much again for the stage
            raise MotionPatchError(f"{folder}: the USD export needs about {2 * need / 2**30:.1f} GiB of disk here "
                                   f"(the poses once as scratch, once in the stage) but {free / 2**30:.1f} GiB "
                                   "are free: free some space, or export fewer characters or seconds")
        self.file = tempfile.TemporaryFile(dir=folder, prefix=".mp-usd-poses-")

    def write(self, f0: int, rotations: np.ndarray, roots: np.ndarray) -> None:
        n, k = rotations.shape[:2]
        rec = np.concatenate([rotations.reshape(n, k, -1), roots], axis=2)
        for c in range(n):
            self.file.seek(((c * self.frames) + f0) * self.width * 4)
            self.file.write(np.ascontiguousarray(rec[c]).tobytes())

    def read_rows(self, characters):
        """The poses of the (any order) crowd characters `characters`, as read()."""
        rec = np.empty((len(characters), self.frames, self.width), np.float32)
        for i, c in enumerate(characters):
            self.file.seek(int(c) * self.frames * self.width * 4)
            rec[i] = np.fromfile(self.file, np.float32, self.frames * self.width).reshape(self.frames, self.width)
        return rec[..., :-3].reshape(len(characters), self.frames, self.joints, 4), rec[..., -3:]

    def read(self, c0: int, c1: int):
        self.file.seek(c0 * self.frames * self.width * 4)
        rec = np.fromfile(self.file, np.float32, (c1 - c0) * self.frames * self.width)
        rec = rec.reshape(c1 - c0, self.frames, self.width)
        return rec[..., :-3].reshape(c1 - c0, self.frames, self.joints, 4), rec[..., -3:]


def library_rig(names, parents, offsets) -> dict:
    """The library skeleton as a Variant's rig (joint 0 turned Y-up -> Z-up, usd_rig)."""
    parents = [int(p) for p in parents]
    return {"names": list(names), "tokens": usd_rig.joint_tokens(names, parents),
            "offsets": np.asarray(offsets, np.float64), "bind": usd_rig.bind_transforms(offsets, parents),
            "rest": usd_rig.rest_transforms(offsets, parents)}


def library_variants(names, parents, offsets, pelvis: int, end_sites) -> list:
    """The default characters: the library skeleton with the generated body's variants."""
    rig = library_rig(names, parents, offsets)
    return [Variant(name, rig, [("Mesh", usd_rig.body_mesh(offsets, parents, pelvis, end_sites, girth))])
            for name, girth in variation.BODY_VARIANTS]


def library_assignment(seed: int, characters: int) -> list:
    """Each character's body variant: the bake's rule (variation.variant)."""
    return [variation.variant(seed, c, len(variation.BODY_VARIANTS)) for c in range(int(characters))]


def _library_groups(groups, offsets):
    """(first character, rotations, roots, fraction) groups of the library
    skeleton's poses -> groups of per-character (c, rotations, translations):
    joint 0 at the root position, the others at their rest offsets."""
    rest = np.asarray(offsets, np.float32)
    for c0, rotations, roots, fraction in groups:
        if rotations is None:
            yield (), fraction
            continue
        trans = np.repeat(rest[None], rotations.shape[1], axis=0)

        def poses(rotations=rotations, roots=roots, trans=trans):
            for i in range(rotations.shape[0]):
                trans[:, 0] = roots[i]
                yield c0 + i, rotations[i], trans
        yield poses(), fraction


def write_stage(path, variants: list, assignment, fps: float, start: int, frames: int, seed: int, style: str,
                groups, progress: Progress = None, instance_bodies: bool = True) -> dict:
    """Write a stage whole: `variants` (Variant), each character's variant
    index (`assignment`), and its poses from `groups`, an iterator of
    (iterable of (character, joint-local rotations (F, J, 4) wxyz,
    translations (F, J, 3)), fraction done); the stage is saved (its samples
    appended and freed) after each group."""
    check_target(path)
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    for k in set(int(a) for a in assignment):
        if not 0 <= k < len(variants):
            raise MotionPatchError(f"{path}: a character is assigned variant {k} of {len(variants)}")
    with files.temp_file(path, suffix) as temp:
        writer = _Writer(temp, os.fspath(path), variants, assignment, fps, start, frames, seed, style,
                         instance_bodies)
        for poses, fraction in groups:
            for c, rotations, translations in poses:
                writer.write_character(c, start, rotations, translations)
            writer.save()
            if progress is not None and progress(fraction):
                raise Cancelled("USD export cancelled")
        del writer  # the layer closes its file before the rename
    from pxr import Sdf
    stale = Sdf.Layer.Find(os.fspath(path))  # this process had the old file open: show it the new one
    if stale is not None:
        stale.Reload(force=True)
    n = len(assignment)
    return {"path": os.fspath(path), "characters": n, "frames": frames, "fps": fps,
            "start_time_code": start, "end_time_code": start + max(frames - 1, 0), "bytes": os.path.getsize(path),
            "variants": [sum(1 for a in assignment if int(a) == k) for k in range(len(variants))]}


def _write(path, names, parents, offsets, pelvis: int, end_sites, characters: int, fps: float, start: int,
           frames: int, seed: int, style: str, groups, progress: Progress, instance_bodies: bool) -> dict:
    """The library skeleton's stage from groups of (first character, rotations, roots, fraction)."""
    return write_stage(path, library_variants(names, parents, offsets, pelvis, end_sites),
                       library_assignment(seed, characters), fps, start, frames, seed, style,
                       _library_groups(groups, offsets), progress, instance_bodies)


def _per_frame_bytes(joints: int) -> int:
    return (int(joints) * 4 + 3) * 4 * 3  # float32 poses + the xyzw and translation copies made to write them


def piece_frames(characters: int, joints: int, frames: int, budget: Optional[int] = None) -> int:
    """Frames per simulated piece so its pose buffers stay within `budget` bytes (default PIECE_BYTES)."""
    budget = PIECE_BYTES if budget is None else budget
    return max(1, min(int(frames), budget // max(int(characters) * _per_frame_bytes(joints), 1)))


def group_characters(characters: int, joints: int, frames: int, budget: Optional[int] = None) -> int:
    """Characters per written group so their whole poses stay within `budget` bytes (default PIECE_BYTES)."""
    budget = PIECE_BYTES if budget is None else budget
    return max(1, min(int(characters), budget // max(int(frames) * _per_frame_bytes(joints), 1)))


def save_result(result, path, *, seed: int = 0, pelvis: Optional[int] = None, end_sites=None, style: str = "",
                progress: Progress = None, instance_bodies: bool = True) -> dict:
    """CrowdResult.save_usd: the result's poses, written a group of characters at a time.
    instance_bodies=False makes each character's body reference non-instanceable
    (still stored once; Blender's importer skins only those)."""
    if result.rotations is None or result.root_positions is None:
        raise MotionPatchError("save_usd: the result has no poses (stepped with poses=False)")
    n, frames, joints, _ = result.rotations.shape
    parents = [int(p) for p in result.parents]
    style = result.row_style_names() or style  # a crowd with style weights: each character's own
    g = group_characters(n, joints, frames)
    groups = ((c, result.rotations[c:c + g], result.root_positions[c:c + g], min(c + g, n) / n)
              for c in range(0, n, g))
    return _write(path, result.joint_names, parents, result.offsets, _pelvis_of(parents) if pelvis is None else pelvis,
                  end_sites, n, float(result.fps), int(result.start_frame), frames, seed, style, groups, progress,
                  instance_bodies)


#: Share of the progress bar the simulation takes (writing the stage is most of the time).
SIMULATION_SHARE = 0.1


def step_into(crowd, frames: int, scratch: _PoseScratch, budget: Optional[int] = None):
    """Step the crowd `frames` frames in pieces (of `budget` bytes, piece_frames) into
    the scratch file, yielding the fraction of the frames stepped after each piece."""
    n, J = crowd.characters, crowd.joints
    k = piece_frames(n, J, frames, budget)
    rot, pos = np.empty((n, k, J, 4), np.float32), np.empty((n, k, 3), np.float32)
    for f in range(0, frames, k):
        m = min(k, frames - f)
        if m != k:  # the last, shorter piece
            rot, pos = np.empty((n, m, J, 4), np.float32), np.empty((n, m, 3), np.float32)
        crowd.step(m, rotations=rot, root_positions=pos)
        scratch.write(f, rot, pos)
        yield (f + m) / frames


def _streamed(crowd, frames: int, scratch: _PoseScratch):
    """Step the crowd in pieces into the scratch file, then yield it a group of characters at a time."""
    n, J = crowd.characters, crowd.joints
    for fraction in step_into(crowd, frames, scratch):
        yield 0, None, None, SIMULATION_SHARE * fraction
    g = group_characters(n, J, frames)
    for c in range(0, n, g):
        rotations, roots = scratch.read(c, min(c + g, n))
        yield c, rotations, roots, SIMULATION_SHARE + (1 - SIMULATION_SHARE) * min(c + g, n) / n


def export_frames(crowd, seconds: float) -> int:
    """The frames `seconds` more of `crowd` make (refusing a bad or empty duration)."""
    from .crowd import finite_number, MAX_SECONDS
    seconds = finite_number(seconds, "seconds")
    if seconds > MAX_SECONDS:
        raise MotionPatchError(f"seconds must be at most {MAX_SECONDS:g}, not {seconds:g}")
    frames = int(round(seconds * crowd.fps))
    if frames == 0:
        raise MotionPatchError("export_usd: no frames to write (seconds x fps rounds to 0)")
    return frames


def pose_scratch(path, crowd, frames: int) -> _PoseScratch:
    """The scratch file for `frames` of the crowd's poses, beside the target `path`."""
    folder = os.path.dirname(os.path.abspath(os.fspath(path)))
    return _PoseScratch(folder, crowd.characters, frames, crowd.joints)


def export_crowd(crowd, seconds: float, path, *, seed: int = 0, progress: Progress = None,
                 instance_bodies: bool = True) -> dict:
    """Simulate `crowd` for `seconds` more and stream it into a USD stage at `path` (bounded
    memory: pieces of PIECE_BYTES; the poses pass through a scratch file beside `path`).
    `seed` picks the variation (the crowd's seed)."""
    frames = export_frames(crowd, seconds)
    check_target(path)
    sk = crowd.library.motion.skeleton
    scratch = pose_scratch(path, crowd, frames)
    with scratch.file:
        return _write(path, crowd.joint_names, crowd.parents, crowd.offsets, int(sk.pelvis), sk.end_sites,
                      crowd.characters, crowd.fps, crowd.frame, frames, seed, crowd_styles(crowd),
                      _streamed(crowd, frames, scratch), progress, instance_bodies)


def crowd_styles(crowd):
    """Each character's walking style name with style weights, else the library's style."""
    if crowd.style_names:
        return [crowd.style_names[int(i)] for i in crowd.character_styles()]
    return library_style(crowd.library)


def library_style(library) -> str:
    """The motion style the library's floor tiles play (their motion types, joined by '+')."""
    types = sorted({library.patch(p).motion_type for p in range(library.patch_count)
                    if library.patch(p).kind == "tile" and library.patch(p).motion_type})
    return "+".join(types)
