"""The crowd onto another rig as pose-bone channels: the arithmetic the
add-on's bake (blender_addon/retarget_rig.py) and the USD export of a
character set (usd_variants) share, with no bpy in it.

The target is a Target made from a rig's rest bones in world axes and rig
units (target_from_armature); the rig's object is a rotation times the
uniform `scale` (world = scale x rig). Root path rule (docs/addon.md,
"Retargeting onto your rig"):
  'PATH'   the pelvis ground track is the crowd's (characters stay on the
           layout cells); pelvis height is scaled by the leg ratio.
  'STRIDE' every character's pelvis displacement from its first frame is
           scaled by the leg ratio (no extra sliding; characters drift).
The leg ratio k = rig (thigh + shin) / library (thigh + shin), world lengths.

Twists (knee/elbow flexion axes, body-forward twists) and which unmapped
bones move are measured in `reference`, the library (its motion; or a
calibration made from it once): then a character's channels depend only on
that character, whatever else is retargeted with it, so a crowd retargeted
in groups (the streamed USD export) equals Bake Crowd's all at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import pose_math
from ._core import MotionPatchError

#: Bones whose retargeted location never leaves this distance from rest
#: [rig units x leg length] get no location curves.
STILL_LOCATION = 1e-6


@dataclass
class CrowdChannels:
    """Pose-bone channels of a rig playing a crowd, on the rig's bone names."""
    names: list          # bone names (the target's joint order)
    quats: np.ndarray    # (C, F, J, 4) rotation_quaternion (relative to the bone's rest)
    locs: np.ndarray     # (C, F, J, 3) location
    rot_mask: np.ndarray  # (J,) bool: bones that move (get rotation curves)
    loc_mask: np.ndarray  # (J,) bool: bones whose location moves
    leg_ratio: float     # world rig leg / library leg
    report: object       # RetargetReport
    database: object = None  # the retargeted Database (one take per character, the rig's skeleton)


#: Library frames a calibration is measured in, evenly spaced over all of
#: them [>= 1]: the twists sample at most 1,500 anyway; this bounds the
#: float64 copy for large libraries (6,000 frames x 60 joints: 20 MB).
REFERENCE_FRAMES = 6000


def library_reference(library):
    """The library's motion as the Database a calibration is measured in:
    every frame (at most REFERENCE_FRAMES, evenly spaced) on its skeleton."""
    import motionpatch
    n = library.motion.frame_count
    if n == 0:
        raise MotionPatchError("the library has no motion to measure the retargeting's twists in")
    frames = np.linspace(0, n - 1, min(n, REFERENCE_FRAMES)).round().astype(np.int64)
    return motionpatch._core.library_database(library, "library", [int(f) for f in frames])


def calibration(reference, target, mapping):
    """The retargeting calibration onto `target` with the Mapping `mapping`
    of `reference`: a Library (its motion, library_reference), a Database
    on the library skeleton, or a RetargetCalibration made from one
    (returned as it is); None for None."""
    import motionpatch
    if reference is None or isinstance(reference, motionpatch._core.RetargetCalibration):
        return reference
    if isinstance(reference, motionpatch._core.Library):
        reference = library_reference(reference)
    return motionpatch.retargeting.calibrate(reference, target, mapping)


def retarget_crowd(rotations, root_positions, fps: float, skeleton, target, mapping=None, *, scale: float = 1.0,
                   root_path: str = 'PATH', foot_ik: bool = False, place_on_floor: bool = True,
                   reference=None) -> CrowdChannels:
    """Channels that make the rig `target` was made from play the crowd
    (rotations (C, F, J, 4) and root_positions (C, F, 3) as CrowdResult, on
    the library skeleton `skeleton`). mapping: Mapping or None (automatic).
    reference: the Library (or its motion as a Database, or calibration(...)
    of it), where the twists are measured; None measures them in these characters
    (then each character's channels depend on the others given with it)."""
    import motionpatch
    from .crowd import crowd_database
    if root_path not in ('PATH', 'STRIDE'):
        raise MotionPatchError(f"root path must be 'PATH' or 'STRIDE', not {root_path!r}")
    m = motionpatch.auto_mapping(skeleton, target, mapping)
    cal = calibration(reference, target, m)
    leg = motionpatch.retargeting.leg_length
    ratio = leg(target.skeleton, m.target_roles) / leg(skeleton, m.source_roles)  # rig units per metre
    k = scale * ratio  # world leg ratio
    # The core moves the rig's pelvis to ratio x the library pelvis (rig
    # units): move the library root first so that this lands the pelvis
    # ground track where the root-path rule wants it.
    first = crowd_database(rotations, root_positions, fps, skeleton)
    C, F = np.asarray(rotations).shape[:2]
    pelvis = skeleton.joint_names.index(m.source_roles["pelvis"])
    src_pelvis = np.asarray(first.world_positions(True))[:, pelvis].reshape(C, F, 3)
    want = src_pelvis.copy()
    if root_path == 'STRIDE':
        want[..., :2] = src_pelvis[:, :1, :2] + k * (src_pelvis[..., :2] - src_pelvis[:, :1, :2])
    roots = np.array(root_positions, dtype=np.float64)
    roots[..., :2] += want[..., :2] / k - src_pelvis[..., :2]  # world = scale x rig
    db = crowd_database(rotations, roots, fps, skeleton)
    out, report = motionpatch.retarget(db, target, m, foot_ik=foot_ik, place_on_floor=place_on_floor,
                                       return_report=True, calibration=cal)
    quats, locs = motionpatch.retargeting.pose_channels(out, target)
    J = len(target.joint_names)
    quats = pose_math.make_continuous(quats.reshape(C, F, J, 4), axis=1)
    locs = locs.reshape(C, F, J, 3)
    names = list(target.joint_names)
    mapped = set()
    for v in m.target_roles.values():
        mapped.update([v] if isinstance(v, str) else (v or []))
    rot_mask, loc_mask = _curve_masks(quats, locs, names, mapped, target, m, cal)
    return CrowdChannels(names, quats, locs, rot_mask, loc_mask, k, report, out)


def _curve_masks(quats, locs, names, mapped, target, m, cal) -> tuple:
    """(rot_mask, loc_mask): bones that get rotation / location curves. With
    a calibration both are the library's: the role bones and the bones the
    library moves; the pelvis and any bone whose location moves (only the
    pelvis's does: the core keeps every other bone at its rest offset)."""
    import motionpatch
    if cal is not None:
        moving = np.asarray(cal.target_moving, bool)
    else:
        ident = np.array([1.0, 0.0, 0.0, 0.0])
        moving = np.abs(np.abs(np.einsum("cfjk,k->cfj", quats, ident)) - 1.0).max(axis=(0, 1)) > 1e-9
    rot_mask = np.array([n in mapped for n in names]) | moving
    leg = motionpatch.retargeting.leg_length(target.skeleton, m.target_roles)
    loc_mask = np.abs(locs).max(axis=(0, 1, 3)) > STILL_LOCATION * leg
    if cal is not None:
        loc_mask |= np.array([n == m.target_roles["pelvis"] for n in names])
    return rot_mask, loc_mask


def as_baked(channels: CrowdChannels) -> tuple:
    """(quats, locs) as the bake leaves them: bones without rotation curves at
    rest, bones without location curves at their rest place."""
    quats, locs = np.array(channels.quats), np.array(channels.locs)
    quats[:, :, ~np.asarray(channels.rot_mask, bool)] = (1.0, 0.0, 0.0, 0.0)
    locs[:, :, ~np.asarray(channels.loc_mask, bool)] = 0.0
    return quats, locs
