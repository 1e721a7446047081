"""Retargeting motion onto one character skeleton (see docs/retargeting.md).

    target = target_from_bvh("character.bvh")          # or target_from_armature(...)
    db = retarget(load_bvh("walk.bvh"), target)         # Database on the target skeleton
    mixed, records = load_retargeted([...], target)     # many skeletons -> one database

Humanoid roles (pelvis, spine chain, chest, neck chain, head, and per side
clavicle, upper_arm, forearm, hand, thigh, shin, foot, toe) are found from
joint names and the hierarchy in the C++ core; a :class:`Mapping` holds the
roles of a source and a target skeleton and is saved/loaded as JSON, so the
user can correct it.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional, Sequence, Union

import numpy as np

from . import _core, files, pose_math
from .mocap import read_takes

PathLike = Union[str, os.PathLike]

MAPPING_FORMAT = "motionpatch-retarget-mapping"
MAPPING_VERSION = 1

#: Y-up (BVH) -> Z-up (Blender): (x, y, z) -> (x, -z, y), as a 3x3 matrix.
Y_UP_TO_Z_UP = pose_math.Y_UP_TO_Z_UP

ROLE_KEYS = ["pelvis", "spine", "chest", "neck", "head"] + [
    f"{side}_{role}"
    for side in ("left", "right")
    for role in ("clavicle", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
]


# --------------------------------------------------------------------------- roles and mappings

def find_roles(skeleton: _core.Skeleton) -> tuple[dict, list[str]]:
    """Humanoid roles of a skeleton from its joint names: (roles, doubtful notes).
    Raises MotionPatchError listing what is missing when it is not humanoid."""
    roles, doubtful = _core.find_humanoid(skeleton)
    return dict(roles), list(doubtful)


def leg_length(skeleton: _core.Skeleton, roles: dict) -> float:
    """Hip-to-ankle length of a skeleton with these roles (thigh + shin
    bones, the mean of both sides) in its own units: the retargeting scale."""
    return float(_core.leg_length(skeleton, roles))


def _skeleton_id(skeleton: _core.Skeleton) -> str:
    names = skeleton.joint_names
    return f"{names[0]} ({len(names)} joints)"


def _merge_roles(skeleton: _core.Skeleton, given: Optional[dict], which: str) -> tuple[dict, list[str]]:
    """Automatic roles overridden by `given` (a partial role dict is fine)."""
    if given is not None and any(k not in ROLE_KEYS for k in given):
        bad = ", ".join(repr(k) for k in given if k not in ROLE_KEYS)
        raise _core.MotionPatchError(f"{which} mapping has unknown roles: {bad}; known roles: {', '.join(ROLE_KEYS)}")
    if given is not None and all(k in given for k in ("pelvis", "head", "left_thigh", "right_thigh")):
        roles = {k: None for k in ROLE_KEYS}
        roles.update({"spine": [], "neck": []})
        notes: list[str] = []
    else:
        try:
            roles, notes = find_roles(skeleton)
        except _core.MotionPatchError:
            if not given:
                raise
            roles, notes = {k: None for k in ROLE_KEYS}, []
            roles.update({"spine": [], "neck": []})
    if given:
        missing = sorted({n for v in given.values() for n in ([v] if isinstance(v, str) else (v or []))}
                         - set(skeleton.joint_names))
        if missing:
            raise _core.MotionPatchError(
                f"{which} mapping names joints that skeleton {_skeleton_id(skeleton)} does not have: "
                f"{', '.join(repr(m) for m in missing)}. Its joints: {', '.join(skeleton.joint_names)}")
        roles.update(given)
        # Moving pelvis, chest or head re-derives the chains between them
        # unless the mapping lists them too.
        names, parents = skeleton.joint_names, list(skeleton.parents)

        def path(a, b):
            if a is None or b is None or a not in names or b not in names:
                return []
            out, k = [], parents[names.index(b)]
            while k >= 0 and names[k] != a:
                out.append(names[k])
                k = parents[k]
            return list(reversed(out)) if k >= 0 else []

        if any(k in given for k in ("pelvis", "chest", "head")):
            upper = roles["chest"] if roles.get("chest") else roles["pelvis"]
            if "spine" not in given:
                roles["spine"] = path(roles["pelvis"], roles["chest"]) if roles.get("chest") else []
            if "neck" not in given:
                roles["neck"] = path(upper, roles["head"])
    _core.validate_roles(skeleton, roles)
    return roles, notes


@dataclass
class Mapping:
    """Roles of one source skeleton and one target skeleton.

    ``source_roles`` / ``target_roles``: {role: joint name, or list of names for
    "spine" and "neck", or None}. ``notes``: doubtful findings (by joint name)."""

    source_roles: dict
    target_roles: dict
    notes: list = field(default_factory=list)
    source_skeleton: str = ""
    target_skeleton: str = ""

    def to_json(self) -> str:
        return json.dumps({
            "format": MAPPING_FORMAT,
            "version": MAPPING_VERSION,
            "source": {"skeleton": self.source_skeleton, "roles": self.source_roles},
            "target": {"skeleton": self.target_skeleton, "roles": self.target_roles},
            "notes": self.notes,
        }, indent=2)

    @classmethod
    def from_json(cls, text: str, where: str = "<mapping>") -> "Mapping":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise _core.MotionPatchError(f"{where}:{e.lineno}: not valid JSON: {e.msg}") from None
        if not isinstance(data, dict) or data.get("format", MAPPING_FORMAT) != MAPPING_FORMAT:
            raise _core.MotionPatchError(f"{where}: not a {MAPPING_FORMAT} file")
        if int(data.get("version", MAPPING_VERSION)) > MAPPING_VERSION:
            raise _core.MotionPatchError(f"{where}: mapping version {data['version']} is newer than {MAPPING_VERSION}")
        src = (data.get("source") or {}).get("roles") or {}
        tgt = (data.get("target") or {}).get("roles") or {}
        for which, roles in (("source", src), ("target", tgt)):
            if not isinstance(roles, dict):
                raise _core.MotionPatchError(f"{where}: {which}.roles must be an object of role: joint name")
        return cls(dict(src), dict(tgt), list(data.get("notes", [])),
                   (data.get("source") or {}).get("skeleton", ""), (data.get("target") or {}).get("skeleton", ""))

    def save(self, path: PathLike) -> None:
        files.write_text(path, self.to_json() + "\n")

    @classmethod
    def load(cls, path: PathLike) -> "Mapping":
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as e:
            raise _core.MotionPatchError(f"{p}: cannot read mapping: {e.strerror}") from None
        return cls.from_json(text, str(p))

    def pairs(self) -> list[tuple[str, str, str]]:
        """(role, target joint, source joint) for single-joint roles both sides have."""
        out = []
        for k in ROLE_KEYS:
            s, t = self.source_roles.get(k), self.target_roles.get(k)
            if isinstance(s, str) and isinstance(t, str):
                out.append((k, t, s))
        return out


# --------------------------------------------------------------------------- targets

@dataclass
class Target:
    """The character skeleton everything is retargeted onto.

    skeleton: rest offsets in metres, BVH axes (Y up), world-aligned rest.
    roles: its humanoid roles. position_mode: how written BVH treats position
    channels. motion: its own Database when it came from a BVH file (used only to
    measure its knee/elbow twist convention). unit_scale: metres per file unit of
    the original. rest_matrices: J x 4 x 4 armature-space bone rest matrices
    (Blender's bone.matrix_local) when it came from an armature, in skeleton order.
    bone_names: the armature's bone names in skeleton order."""

    skeleton: _core.Skeleton
    roles: dict
    notes: list
    position_mode: str = "replace"
    motion: Optional[_core.Database] = None
    unit_scale: float = 1.0
    rest_matrices: Optional[np.ndarray] = None
    name: str = ""

    @property
    def joint_names(self) -> list[str]:
        return self.skeleton.joint_names

    def rest_database(self, fps: float = 30.0) -> _core.Database:
        return _core.rest_database(self.skeleton, fps)

    def pose_bone_basis(self, database: _core.Database) -> tuple[np.ndarray, np.ndarray]:
        """rotation_quaternion and location of every pose bone (see :func:`pose_bone_basis`)."""
        if self.rest_matrices is None:
            raise _core.MotionPatchError("target has no armature rest matrices (it was not made from an armature)")
        return pose_bone_basis(database, self.rest_matrices)


def target_from_bvh(path: PathLike, scale: Optional[float] = None, position_mode: Optional[str] = None,
                    roles: Optional[dict] = None) -> Target:
    """Target from a BVH file. scale: metres per file unit; None guesses it
    (with the up axis and, unless `position_mode` is given, the position rule)
    from human proportions (mocap.read_takes)."""
    db, guess = read_takes(path, scale=scale, position_mode=position_mode)[0]
    roles_, notes = _merge_roles(db.skeleton, roles, "target")
    return Target(db.skeleton, roles_, notes, db.position_mode, db, float(guess["scale"]), None, str(path))


def target_from_database(db: _core.Database, roles: Optional[dict] = None, name: str = "") -> Target:
    """Target from a loaded Database (its lengths are used as they are)."""
    roles_, notes = _merge_roles(db.skeleton, roles, "target")
    return Target(db.skeleton, roles_, notes, db.position_mode, db, 1.0, None, name)


def bone_matrix_from_roll(head, tail, roll) -> np.ndarray:
    """Blender's armature-space rest matrix (``bone.matrix_local``) of an edit
    bone from head, tail and roll [radians], as Blender's vec_roll_to_mat3
    computes it (the bone's Y axis runs head -> tail)."""
    head, tail = np.asarray(head, float), np.asarray(tail, float)
    nor = tail - head
    length = np.linalg.norm(nor)
    if length == 0.0:
        raise _core.MotionPatchError("bone of zero length: cannot build its matrix from a roll")
    x, y, z = nor / length
    theta, theta_alt = 1.0 + y, x * x + z * z
    safe, critical = 6.1e-3, 2.5e-4
    if theta > safe or theta_alt > critical * critical:
        if theta <= safe:
            theta = theta_alt * 0.5 + theta_alt * theta_alt * 0.125
        b = np.array([[1 - x * x / theta, x, -x * z / theta],
                      [-x, y, -z],
                      [-x * z / theta, z, 1 - z * z / theta]])
    else:
        b = np.diag([-1.0, -1.0, 1.0])
    axis = np.array([x, y, z])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + np.sin(roll) * k + (1 - np.cos(roll)) * (k @ k)
    m = np.eye(4)
    m[:3, :3] = r @ b
    m[:3, 3] = head
    return m


def target_from_armature(names: Sequence[str], parents: Sequence[int], heads, tails,
                         matrices=None, roles: Optional[dict] = None, name: str = "armature",
                         rolls=None) -> Target:
    """Target from a Blender armature's edit bones, all in armature space (Z up,
    armature units, normally metres):

    names: bone names; parents: index of each bone's parent in `names` (-1 for
    the one root bone); heads, tails: N x 3 bone head/tail positions
    (``bone.head_local``, ``bone.tail_local``); matrices: N x 4 x 4 (or 3 x 3)
    ``bone.matrix_local`` (needed to turn retargeted rotations into pose-bone
    rotations); or rolls: N edit-bone rolls [radians], from which the matrices
    are built as Blender does (bone_matrix_from_roll).

    Rest pose = the edit bones. Joints sit at bone heads; a bone with no
    children gets an End Site at its tail. Bones may come in any order (they are
    sorted parents first; Target.joint_names gives the order used)."""
    names = list(names)
    parents = [int(p) for p in parents]
    heads = np.asarray(heads, dtype=float).reshape(-1, 3)
    tails = np.asarray(tails, dtype=float).reshape(-1, 3)
    n = len(names)
    if not (len(parents) == n == len(heads) == len(tails)):
        raise _core.MotionPatchError("target_from_armature: names, parents, heads and tails need one entry per bone")
    roots = [names[i] for i in range(n) if parents[i] < 0]
    if len(roots) != 1:
        raise _core.MotionPatchError(
            f"target_from_armature: the armature needs exactly one root bone, found {len(roots)}: {', '.join(roots)}")
    # Parents-first order.
    order, placed = [], set()
    children = {i: [] for i in range(-1, n)}
    for i, p in enumerate(parents):
        if p >= n or p < -1:
            raise _core.MotionPatchError(f"target_from_armature: bone '{names[i]}' has parent index {p} out of range")
        children[p].append(i)
    stack = list(reversed(children[-1]))
    while stack:
        i = stack.pop()
        order.append(i)
        placed.add(i)
        stack.extend(reversed(children[i]))
    if len(order) != n:
        raise _core.MotionPatchError("target_from_armature: the bone parents form a cycle")
    index = {old: new for new, old in enumerate(order)}
    inv = Y_UP_TO_Z_UP.T  # Z-up -> Y-up
    offsets = np.zeros((n, 3))
    end_sites = np.full((n, 3), np.nan)
    for new, old in enumerate(order):
        p = parents[old]
        offsets[new] = inv @ (heads[old] - (heads[p] if p >= 0 else 0.0))
        if not children[old]:
            end_sites[new] = inv @ (tails[old] - heads[old])
    sk = _core.make_skeleton([names[i] for i in order], [index[parents[i]] if parents[i] >= 0 else -1 for i in order],
                             offsets, end_sites)
    roles_, notes = _merge_roles(sk, roles, "target")
    rest = None
    if matrices is None and rolls is not None:
        matrices = np.stack([bone_matrix_from_roll(h, t, r) for h, t, r in zip(heads, tails, rolls)])
    if matrices is not None:
        m = np.asarray(matrices, dtype=float)
        if m.shape == (n, 3, 3):
            full = np.tile(np.eye(4), (n, 1, 1))
            full[:, :3, :3] = m
            full[:, :3, 3] = heads
            m = full
        if m.shape != (n, 4, 4):
            raise _core.MotionPatchError(f"target_from_armature: matrices must be N x 4 x 4 or N x 3 x 3, got {m.shape}")
        rest = m[order]
    return Target(sk, roles_, notes, "replace", None, 1.0, rest, name)


def as_target(target) -> Target:
    if isinstance(target, Target):
        return target
    if isinstance(target, (str, os.PathLike)):
        return target_from_bvh(target)
    if isinstance(target, _core.Database):
        return target_from_database(target)
    raise _core.MotionPatchError(f"retarget target must be a Target, a BVH path or a Database, not {type(target).__name__}")


def auto_mapping(source_skeleton: _core.Skeleton, target, mapping: Optional[Mapping] = None) -> Mapping:
    """Mapping from names (overridden by any roles `mapping` gives)."""
    t = as_target(target)
    src_roles, src_notes = _merge_roles(source_skeleton, mapping.source_roles if mapping else None, "source")
    tgt_roles = t.roles
    notes = [f"source: {n}" for n in src_notes] + [f"target: {n}" for n in t.notes]
    if mapping and mapping.target_roles:
        tgt_roles, tnotes = _merge_roles(t.skeleton, mapping.target_roles, "target")
    return Mapping(src_roles, tgt_roles, notes, _skeleton_id(source_skeleton), _skeleton_id(t.skeleton))


# --------------------------------------------------------------------------- retargeting

@dataclass
class ContactParams:
    """Foot contacts (used by foot IK): an ankle is planted while it is at most
    height_tolerance leg lengths above its standing height and moves slower than
    speed_threshold leg lengths per second, for at least min_duration seconds;
    the IK fades in/out over blend_time seconds."""

    height_tolerance: float = 0.06
    speed_threshold: float = 0.5
    min_duration: float = 0.05
    blend_time: float = 0.1


@dataclass
class RetargetReport:
    source: str
    mapping: Mapping
    leg_ratio: float
    source_floor: list
    floor_shift: list
    pairs: list
    unmapped_target: list
    unmapped_source: list
    doubtful: list
    ik_frames: int

    def to_json(self) -> str:
        """Small JSON record for a library's build_info."""
        return json.dumps({
            "source": self.source,
            "leg_ratio": self.leg_ratio,
            "mapping": json.loads(self.mapping.to_json()),
            "unmapped_target": self.unmapped_target,
            "doubtful": self.doubtful,
        })


def calibrate(reference: _core.Database, target, mapping: Optional[Mapping] = None, *,
              hinge_twist: bool = True) -> _core.RetargetCalibration:
    """What retargeting onto `target` measures in motion (knee/elbow flexion
    axes, body-forward twists, which unmapped joints move), measured once in
    `reference`, a Database on the source skeleton (a library's motion).
    Pass it to retarget(calibration=...) so that each take's result depends
    only on that take, not on which others are retargeted with it."""
    t = as_target(target)
    if isinstance(mapping, (str, os.PathLike)):
        mapping = Mapping.load(mapping)
    m = auto_mapping(reference.skeleton, t, mapping)
    return _core.calibrate_retarget(reference, m.source_roles, t.skeleton, m.target_roles, t.motion, hinge_twist)


def retarget(database: _core.Database, target, mapping: Optional[Mapping] = None, *,
             foot_ik: bool = False, place_on_floor: bool = True, hinge_twist: bool = True,
             contacts: ContactParams = ContactParams(), return_report: bool = False,
             calibration: Optional[_core.RetargetCalibration] = None):
    """Retarget every take of `database` onto `target` (a Target, a BVH path or
    a Database). mapping: a Mapping (or a path to its JSON) overriding the
    automatic roles. Returns the Database on the target skeleton, or
    (Database, RetargetReport) with return_report=True. Lengths come out in the
    target's units (metres for targets made here); frame rate and takes are the
    source's. calibration: calibrate()'s twists (for the same skeletons,
    mapping and hinge_twist) instead of twists measured over `database`'s
    frames, which make a take's result depend on the other takes."""
    t = as_target(target)
    if isinstance(mapping, (str, os.PathLike)):
        mapping = Mapping.load(mapping)
    m = auto_mapping(database.skeleton, t, mapping)
    out, info = _core.retarget_core(
        database, m.source_roles, t.skeleton, m.target_roles, t.position_mode, t.motion, hinge_twist,
        place_on_floor, foot_ik, contacts.height_tolerance, contacts.speed_threshold, contacts.min_duration,
        contacts.blend_time, calibration)
    if not return_report:
        return out
    src = database.takes[0][0] if database.takes else "<database>"
    report = RetargetReport(src, m, info["leg_ratio"], info["source_floor"], info["floor_shift"], info["pairs"],
                            info["unmapped_target"], info["unmapped_source"], m.notes + info["doubtful"],
                            info["ik_frames"])
    return out, report


def load_retargeted(paths: Union[PathLike, Iterable[PathLike]], target, mapping: Optional[Mapping] = None, *,
                    fps: Optional[float] = None, position_mode: str = "auto", foot_ik: bool = False,
                    place_on_floor: bool = True, contacts: ContactParams = ContactParams()):
    """Load BVH files of any skeletons (files, lists, folders), retarget each onto
    `target` and join them in one Database (resampled to `fps`, default the first
    file's rate). Files sharing a skeleton are loaded and retargeted together.
    Returns (Database, [RetargetReport per skeleton group]); each report's
    to_json() is the per-source record for a library's build_info.
    position_mode: "replace", "add" or "auto" (guessed per file with the units,
    mocap.read_takes)."""
    reads = read_takes(paths, position_mode=None if position_mode == "auto" else position_mode)
    return retarget_groups(skeleton_groups(reads), target, mapping, fps=fps, foot_ik=foot_ik,
                           place_on_floor=place_on_floor, contacts=contacts)


def skeleton_groups(reads) -> list:
    """[(Database, [files])]: takes of one skeleton layout, rate and position
    rule joined in order of first appearance (each group's rate is its own)."""
    groups: dict = {}
    for db, guess in reads:
        key = (tuple(db.joint_names), tuple(int(p) for p in db.parents), tuple(map(tuple, db.skeleton.channels)),
               round(db.fps, 6), db.position_mode)
        if key in groups:
            groups[key][0].append(db)
            groups[key][1].append(guess["source"])
        else:
            groups[key] = (db, [guess["source"]])
    return list(groups.values())


def retarget_groups(groups, target, mapping: Optional[Mapping] = None, *, fps: Optional[float] = None,
                    foot_ik: bool = False, place_on_floor: bool = True, contacts: ContactParams = ContactParams()):
    """Retarget each (Database, files) group onto `target`, resample to `fps`
    (default the first group's rate) and join: (Database, [RetargetReport])."""
    t = as_target(target)
    out = None
    reports = []
    for src, group in groups:
        db, rep = retarget(src, t, mapping, foot_ik=foot_ik, place_on_floor=place_on_floor, contacts=contacts,
                           return_report=True)
        rep.source = ", ".join(group) if len(group) <= 3 else f"{group[0]} and {len(group) - 1} more"
        reports.append(rep)
        rate = fps or (out.fps if out is not None else db.fps)
        if not _core.same_frame_rate(db.fps, rate):  # the rate as given: 0.033333 s stays 30.00003 fps
            db = db.resample(rate)
        if out is None:
            out = db
        else:
            out.append(db)
    return out, reports


# --------------------------------------------------------------------------- Blender pose bones

def pose_bone_basis(database: _core.Database, rest_matrices) -> tuple[np.ndarray, np.ndarray]:
    """Blender pose-bone rotation_quaternion (F x J x 4, wxyz) and location
    (F x J x 3) that make an armature whose bones have the armature-space rest
    matrices `rest_matrices` (J x 4 x 4 ``bone.matrix_local``, in the database's
    joint order) take the database's poses (the database's skeleton must be that
    armature's, e.g. a Target from target_from_armature, or the BVH the armature
    was imported from, unscaled and with the importer's default axes).

    Per bone b with parent p: pose matrix (armature space) P_b = [C W_b C^-1 R_b | C x_b],
    W_b the world rotation relative to the world-aligned rest, x_b the world head
    (Y-up), C = Y_UP_TO_Z_UP, R_b the rest rotation; basis_b = (M_p^-1 M_b)^-1 P_p^-1 P_b."""
    rest = np.asarray(rest_matrices, dtype=float)
    J = database.joint_count
    if rest.shape != (J, 4, 4):
        raise _core.MotionPatchError(f"rest_matrices must be {J} x 4 x 4 (one per joint), got {rest.shape}")
    parents = np.asarray(database.parents)
    wr = database.world_rotations(z_up=True)          # C * W_b
    wp = database.world_positions(z_up=True)          # C * x_b
    F = wr.shape[0]
    rot = pose_math.matrix_from_quat(wr) @ Y_UP_TO_Z_UP.T @ rest[None, :, :3, :3]
    pose = np.zeros((F, J, 4, 4))
    pose[..., :3, :3] = rot
    pose[..., :3, 3] = wp
    pose[..., 3, 3] = 1.0
    rel_rest = np.empty_like(rest)
    parent_pose = np.empty_like(pose)
    for j in range(J):
        p = parents[j]
        rel_rest[j] = np.linalg.inv(rest[p]) @ rest[j] if p >= 0 else rest[j]
        parent_pose[:, j] = pose[:, p] if p >= 0 else np.eye(4)
    basis = np.linalg.inv(rel_rest)[None] @ np.linalg.inv(parent_pose) @ pose
    return pose_math.quat_from_matrix(basis[..., :3, :3]), basis[..., :3, 3]


def pose_channels(database: _core.Database, target: Target) -> tuple[np.ndarray, np.ndarray]:
    """rotation_quaternion (F x J x 4) and location (F x J x 3) of every pose
    bone of the armature `target` was made from (target_from_armature),
    playing `database` (on target's skeleton).

    Equals pose_bone_basis (tests check it) but with quaternions: target's
    skeleton has its joints at the bone heads and a world-aligned rest, so
    Blender's basis is io_anim_bvh's rest^-1 L rest with rest = matrix_local in
    file axes, and location rest^-1 (t - OFFSET); no 4 x 4 inverses per bone
    and frame (15x faster, measured)."""
    if target.rest_matrices is None:
        raise _core.MotionPatchError("target has no armature rest matrices (it was not made from an armature)")
    rest_file = Y_UP_TO_Z_UP.T @ np.asarray(target.rest_matrices, dtype=np.float64)[:, :3, :3]
    quats = pose_math.pose_rotations(np.asarray(database.local_rotations), rest_file)
    offsets = np.asarray(target.skeleton.offsets, dtype=np.float64)
    locs = pose_math.pose_locations(np.asarray(database.local_translations) - offsets, rest_file)
    return quats, locs
