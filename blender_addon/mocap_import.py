"""BVH files -> armatures with actions, through the native reader.

The result matches File > Import > Motion Capture (.bvh) with its defaults:
same rest pose (see armature.py), bone names = joint names, object and
action named after the file, keys at frames frame_start.., LINEAR, pose
rotation = rest^-1 @ R_local @ rest, location = rest^-1 @ (t - OFFSET) with
rest = Bone.matrix_local 3x3 in file axes, exactly as io_anim_bvh computes.
"""
from __future__ import annotations

import os
import re

import bpy
import numpy as np
from mathutils import Euler, Matrix

from motionpatch import pose_math

from . import armature, bake

ROTATE_MODES = (
    ('NATIVE', "Native Euler", "Per-bone Euler order from the file's channel order (Blender's importer default)"),
    ('QUATERNION', "Quaternion", "Quaternion rotation channels (no gimbal flips; what crowd bakes use)"),
)


def rotation_order(channels) -> str:
    order = "".join(c[0].upper() for c in channels if c.lower().endswith("rotation"))
    return order if len(order) == 3 else "XYZ"


def display_name(path: str) -> str:
    if path.lower().endswith(".bvh.gz"):  # a gzip-compressed take: named as its .bvh
        path = path[:-3]
    return bpy.path.display_name_from_filepath(path)


def guess_motion_type(path: str) -> str:
    base = os.path.basename(path).lower()
    if "run" in base or "dash" in base:
        return 'RUN'
    if "turn" in base:
        return 'TURN'
    if "walk" in base:
        return 'WALK'
    if "jump" in base or "hop" in base or "obstacle" in base or "sit" in base:
        return 'PROP'
    return 'OTHER'


#: Style words a take's file name may carry (Bandai Namco's labels, e.g.
#: dataset-2_walk_feminine_001); "normal" and everything else = no style.
STYLE_WORDS = ("feminine", "masculine", "elderly", "childish", "youthful", "tired", "exhausted", "happy",
               "sad", "angry", "proud", "sneaky", "giant")


def guess_style(path: str) -> str:
    """The walking style a file name says ('' = the default tile): the first
    of its words (split at _ - . and spaces) that is one of STYLE_WORDS."""
    words = re.split(r"[_\-. ]+", os.path.basename(path).lower())
    return next((w for w in words if w in STYLE_WORDS), "")


def _eulers(mats: np.ndarray, order: str) -> np.ndarray:
    """(F, 3, 3) -> (F, 3) Euler angles continuous over frames (Blender's
    to_euler with the previous frame as the compatible value)."""
    out = np.empty((len(mats), 3))
    prev = Euler((0.0, 0.0, 0.0))
    for f, m in enumerate(mats):
        prev = Matrix(m.tolist()).to_euler(order, prev)
        out[f] = prev
    return out


def import_database(context, db, name: str, scale: float = 1.0, rotate_mode: str = 'NATIVE',
                    frame_start: int = 1, collection=None):
    """One armature object (and action) for a single-take Database whose
    lengths were already multiplied by `scale`."""
    sk = db.skeleton
    names = list(db.joint_names)
    parents = [int(p) for p in db.parents]
    channels = sk.channels
    has_loc = [any(c.lower().endswith("position") for c in ch) for ch in channels]
    has_rot = [any(c.lower().endswith("rotation") for c in ch) for ch in channels]
    offsets = np.asarray(sk.offsets)
    bones = armature.rest_bones(names, parents, offsets, np.asarray(sk.end_sites), has_loc, scale)
    ob = armature.build_armature(context, name, bones, collection)
    rest = armature.rest_matrices_file_axes(ob.data, names)
    rot = np.asarray(db.local_rotations)
    quats = pose_math.make_continuous(pose_math.pose_rotations(rot, rest), axis=0)
    locs = pose_math.pose_locations(np.asarray(db.local_translations) - offsets, rest)
    eulers = None
    if rotate_mode == 'NATIVE':
        mats = pose_math.matrix_from_quat(quats)
        eulers = np.zeros(quats.shape[:2] + (3,))
        for j, pb_name in enumerate(names):
            order = rotation_order(channels[j])
            ob.pose.bones[pb_name].rotation_mode = order
            if has_rot[j]:
                eulers[:, j] = _eulers(mats[:, j], order)
        quats = None
    else:
        for pb in ob.pose.bones:
            pb.rotation_mode = 'QUATERNION'
    action, slot = bake.new_action(name, ob, generated=False)
    curves = bake.pose_curves(names, quats=quats, locs=locs, eulers=eulers, loc_mask=has_loc, rot_mask=has_rot)
    frames = (np.arange(db.frame_count) + frame_start).astype(np.float32)
    bake.write_curves(action, slot, curves, frames)
    return ob


def unit_guess(path) -> dict:
    """The core's unit guess for one file (scale, unit, evidence), or {"error": why}."""
    import motionpatch

    try:
        return motionpatch.guess_units(path)
    except motionpatch.MotionPatchError as e:
        return {"error": str(e)}


GUESS_HINT = "in Blender: switch off Guess units in the Mocap panel and set Scale"


def read_files(paths, scale=None, position_mode="replace"):
    """[(path, db, guess)] for every BVH file, nothing imported yet.
    scale None: the core's one guesser decides scale, up axis and position
    rule (db in metres, +Y up); a guess that fails raises, naming the file.
    A given scale wins and reads exactly as Blender's importer with that Scale
    (the guess is only shown, or {"error": why})."""
    import motionpatch

    files = motionpatch.find_bvh_files(paths)
    if scale is not None:
        return [(f, motionpatch.load_bvh(f, scale=scale, position_mode=position_mode), unit_guess(f))
                for f in files]
    try:
        takes = motionpatch.read_takes(files)
    except motionpatch.MotionPatchError as e:
        raise motionpatch.MotionPatchError(f"{e} ({GUESS_HINT})") from None
    return [(f, db, guess) for f, (db, guess) in zip(files, takes)]


def import_files(context, paths, scale=None, position_mode="replace", rotate_mode='NATIVE', frame_start=1):
    """Import each BVH file into its own armature; returns [(path, object, db,
    guess)] with guess["scale"] the metres per unit used (see read_files).
    Reads every file first, so a bad file changes nothing in the scene."""
    out = []
    for f, db, guess in read_files(paths, scale, position_mode):
        used = guess["scale"] if scale is None else scale
        out.append((f, import_database(context, db, display_name(f), used, rotate_mode, frame_start), db, guess))
    return out
