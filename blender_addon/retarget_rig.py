"""The crowd onto any armature: the user's rig (other bone names, rest pose,
rolls and proportions) plays the crowd through the core's retargeting.

Flow (docs/addon.md, "Retargeting onto your rig"):
  crowd output (library skeleton, joint 0 = world orientation, root world
  positions) -> one Database take per character (motionpatch.crowd_database)
  -> motionpatch.retarget onto a Target made from the armature's rest bones
  (motionpatch.target_from_armature) with the panel's Mapping
  -> pose-bone quaternions / locations (motionpatch.retargeting.pose_channels: the same numbers as
  Target.pose_bone_basis, by the io_anim_bvh rule the add-on's import uses),
  baked by bake.bake_channels. No retargeting arithmetic lives here: only the frame
  conventions (Blender axes <-> file axes, object rotation and scale) and the
  root-path rule.

Root path (RetargetOptions.root_path):
  'PATH'   the pelvis ground track is the crowd's (characters stay on the
           layout cells and keep the avoidance distances); pelvis height is
           scaled by the leg ratio. Feet slide by |1 - 1/k| of the stride when
           the rig's legs are k times the library's (foot IK fixes most of it).
  'STRIDE' every character's pelvis displacement from its first frame is scaled
           by the leg ratio (no extra sliding; characters drift off the layout
           by (k - 1) x the distance walked).
The leg ratio k = rig (thigh + shin) / library (thigh + shin), world lengths.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


#: Rotation and scale of the armature object must be a uniform scale times a
#: rotation within this relative tolerance (non-uniform scale is refused).
UNIFORM_SCALE_TOLERANCE = 1e-4


@dataclass
class RetargetOptions:
    root_path: str = 'PATH'      # 'PATH' or 'STRIDE' (see the module doc)
    foot_ik: bool = False        # core two-bone leg IK during the library motion's foot contacts
    place_on_floor: bool = True  # shift each character so the rig's feet stand on z = 0


@dataclass
class RigChannels:
    """What bake.bake_channels writes, on the rig's bone names."""
    names: list          # bone names (the target's joint order)
    quats: np.ndarray    # (C, F, J, 4) rotation_quaternion
    locs: np.ndarray     # (C, F, J, 3) location
    rot_mask: np.ndarray  # (J,) bool: bones that get rotation curves
    loc_mask: np.ndarray  # (J,) bool: bones that get location curves
    object_matrix: np.ndarray  # (4, 4) matrix_world of every baked character
    leg_ratio: float     # world rig leg / library leg
    report: object       # motionpatch RetargetReport


def needs_retarget(armature_ob, joint_names) -> bool:
    """True unless the armature has a bone for every library joint (then the
    direct bake plays the crowd on it, as before retargeting existed)."""
    bones = armature_ob.data.bones
    return any(n not in bones for n in joint_names)


def object_frame(armature_ob):
    """(R, s): the object's world rotation (3 x 3) and uniform scale.
    Raises ValueError for a non-uniform or mirrored scale."""
    m = np.array(armature_ob.matrix_world.to_3x3(), dtype=np.float64)
    s = np.cbrt(np.linalg.det(m))
    if s <= 0:
        raise ValueError(f"armature '{armature_ob.name}' is mirrored (negative scale): apply its scale first")
    r = m / s
    if np.abs(r.T @ r - np.eye(3)).max() > UNIFORM_SCALE_TOLERANCE:
        raise ValueError(f"armature '{armature_ob.name}' has a non-uniform scale {tuple(armature_ob.scale)}: "
                         "apply its scale (Ctrl+A > Scale) first")
    return r, float(s)


def armature_target(armature_ob, roles=None):
    """motionpatch Target from the armature's rest bones, expressed in world
    axes (the object's rotation applied) and armature units. roles: target
    roles overriding the automatic ones (a partial dict is fine)."""
    import motionpatch
    r, _ = object_frame(armature_ob)
    bones = main_hierarchy(armature_ob.data)
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    heads = np.array([tuple(b.head_local) for b in bones]) @ r.T
    tails = np.array([tuple(b.tail_local) for b in bones]) @ r.T
    mats = np.array([np.array(b.matrix_local) for b in bones])
    mats[:, :3, :3] = r @ mats[:, :3, :3]
    mats[:, :3, 3] = heads
    return motionpatch.target_from_armature(names, parents, heads, tails, mats, roles=roles, name=armature_ob.name)


def main_hierarchy(armature_data) -> list:
    """The bones under the root with the most descendants, parents first.
    Other root-level bones (IK targets, props, control bones of game rigs)
    are left out of the retargeting and keep their rest pose."""
    roots = [b for b in armature_data.bones if b.parent is None]
    if not roots:
        raise ValueError(f"armature '{armature_data.name}' has no bones")
    root = max(roots, key=lambda b: len(b.children_recursive))
    out, stack = [], [root]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(b.children))
    return out


def source_skeleton(names, parents, offsets, end_sites=None):
    """The library skeleton as a core Skeleton (offsets in metres, file axes)."""
    import motionpatch
    return motionpatch.make_skeleton(list(names), [int(p) for p in parents], np.asarray(offsets, dtype=np.float64),
                                     None if end_sites is None else np.asarray(end_sites, dtype=np.float64))


def crowd_database(motion, skeleton, world_roots=None):
    """The crowd output as a Database, one take per character (motionpatch.crowd_database);
    world_roots: (C, F, 3) replacement root positions in Blender axes."""
    import motionpatch
    roots = motion.root_positions if world_roots is None else world_roots
    return motionpatch.crowd_database(motion.rotations, roots, motion.fps, skeleton)


def retarget_crowd(motion, skeleton, armature_ob, mapping=None,
                   options: RetargetOptions = RetargetOptions(), reference=None) -> RigChannels:
    """Pose channels that make `armature_ob`'s bones play the crowd
    (motionpatch.crowd_retarget: the arithmetic, shared with the USD export).

    motion: bake.CrowdMotion on the library skeleton `skeleton` (core Skeleton).
    mapping: motionpatch Mapping (library roles -> rig roles) or None (automatic).
    reference: the library (motionpatch Library), where the twists are
    measured, so any part of the crowd retargets as the whole does; None
    measures them in `motion`.
    Raises motionpatch.MotionPatchError / ValueError (nothing changed) on bad input."""
    from motionpatch import crowd_retarget
    if options.root_path not in ('PATH', 'STRIDE'):
        raise ValueError(f"root path must be 'PATH' or 'STRIDE', not {options.root_path!r}")
    r, s = object_frame(armature_ob)
    target = armature_target(armature_ob, mapping.target_roles if mapping else None)
    ch = crowd_retarget.retarget_crowd(motion.rotations, motion.root_positions, motion.fps, skeleton, target,
                                       mapping, scale=s, root_path=options.root_path, foot_ik=options.foot_ik,
                                       place_on_floor=options.place_on_floor, reference=reference)
    matrix = np.eye(4)
    matrix[:3, :3] = s * r
    return RigChannels(ch.names, ch.quats, ch.locs, ch.rot_mask, ch.loc_mask, matrix, ch.leg_ratio, ch.report)


def auto_mapping(skeleton, armature_ob, mapping=None):
    """motionpatch Mapping library skeleton -> armature (names and hierarchy;
    `mapping` overrides). Raises MotionPatchError listing names on bad input."""
    import motionpatch
    target = armature_target(armature_ob, mapping.target_roles if mapping and mapping.target_roles else None)
    return motionpatch.auto_mapping(skeleton, target, mapping)


def load_mapping(path):
    import motionpatch
    return motionpatch.Mapping.load(path)


def channels_for_character(context, motion, result, armature_ob, reference=None) -> RigChannels:
    """The Bake Crowd operator's retarget step (before anything is deleted):
    the crowd result on the library skeleton onto `armature_ob`, with the
    object's mapping rows (automatic when it has none) and the scene's
    Retarget settings. reference: the library (retarget_crowd).
    Raises ValueError / MotionPatchError naming what is wrong."""
    from . import retarget_mapping
    mapping = None
    if retarget_mapping.has_rows(armature_ob):
        retarget_mapping.check_rows(armature_ob)
        mapping = retarget_mapping.read_rows(armature_ob)
    settings = context.scene.motion_patches_retarget
    options = RetargetOptions(settings.root_path, settings.foot_ik, settings.place_on_floor)
    skeleton = source_skeleton(result.joint_names, result.parents, result.offsets)
    channels = retarget_crowd(motion, skeleton, armature_ob, mapping, options, reference)
    if mapping is None:  # show the user what the automatic mapping did
        retarget_mapping.write_rows(armature_ob, channels.report.mapping)
    return channels


def library_skeleton(context):
    """The library's skeleton (what the crowd plays), from the Patches panel's library file."""
    import os
    from . import engine
    path = engine.library_abspath(context.scene.motion_patches)
    if not os.path.isfile(path):
        raise ValueError(f"no library at {path}: build it in the Patches panel first")
    return engine.api().load_library(path).motion.skeleton


def autofill(context, armature_ob) -> bool:
    """Fill the mapping rows of a freshly picked character that needs
    retargeting and has none (quietly does nothing when there is no library
    yet or the automatic mapping fails: Auto Map then reports why)."""
    from . import retarget_mapping
    if armature_ob is None or armature_ob.type != 'ARMATURE' or retarget_mapping.has_rows(armature_ob):
        return False
    import motionpatch
    try:
        skeleton = library_skeleton(context)
        if not needs_retarget(armature_ob, skeleton.joint_names):
            return False
        retarget_mapping.write_rows(armature_ob, auto_mapping(skeleton, armature_ob))
    except (ValueError, OSError, motionpatch.MotionPatchError):
        return False
    return True
