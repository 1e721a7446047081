"""Patch boxes in the scene <-> prop boxes in a take's ground frame.

A patch box is an empty (display CUBE, tagged `motion_patches_box`, made by
*Mark Patch Box* or *Suggest Box*) whose settings (`Object.motion_patches_box`)
name the take it was lined up with: the armature the take was imported as.
The builder reads the take itself (native reader, metres per file unit and
position rule guessed per file, exactly as `motionpatch build-patch` does), so
the box is carried from the armature's space into that ground frame:

    take point [m] = (p_armature - d) * m / u

u = Blender units per file unit of the imported armature (measured from its
rest bones against the file's OFFSETs), m = metres per file unit the builder
uses, d = the armature's root head minus the builder's root position (scaled)
on the current frame: zero when the take was imported with the same position
rule, the root OFFSET when not (iClone files need 'add'). Box size = 2 x the
empty's scale x its display size (a CUBE empty spans -size..size), yaw = the
box X axis' heading in the armature's space. Everything here but the bpy
reading is plain NumPy, so the maths is tested without a viewport.
"""
from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import tags

#: How far the builder's root may be from the armature's root after removing
#: a constant offset before we refuse to guess [Blender units per unit u].
FRAME_TOLERANCE = 1e-3


def is_box(ob) -> bool:
    return ob is not None and ob.type == 'EMPTY' and tags.PATCH_BOX in ob


def scene_boxes(scene):
    return [o for o in scene.objects if is_box(o)]


class TakeFrame:
    """The map between an imported take's armature space and the builder's
    ground frame for that take (see the module docstring)."""

    def __init__(self, path: str, u: float, m: float, d, position_mode: str, scale_guess: float):
        self.path, self.u, self.m = path, float(u), float(m)
        self.d = np.asarray(d, float)
        self.position_mode, self.scale_guess = position_mode, scale_guess

    def to_take(self, p_arm) -> np.ndarray:
        return (np.asarray(p_arm, float) - self.d) * (self.m / self.u)

    def to_armature(self, p_take) -> np.ndarray:
        return np.asarray(p_take, float) * (self.u / self.m) + self.d


def _bone_scale(armature_ob, db_unscaled) -> float:
    """Blender units per file unit: summed rest bone head distances over the
    file's summed OFFSET lengths (bones whose offset is not zero)."""
    bones = armature_ob.data.bones
    names = list(db_unscaled.joint_names)
    parents = list(db_unscaled.parents)
    offsets = np.asarray(db_unscaled.skeleton.offsets, float)
    num = den = 0.0
    for j, name in enumerate(names):
        p = parents[j]
        if p < 0 or name not in bones or names[p] not in bones:
            continue
        length = float(np.linalg.norm(offsets[j]))
        if length < 1e-9:
            continue
        num += (bones[name].head_local - bones[names[p]].head_local).length
        den += length
    if den == 0.0:
        raise ValueError(f"armature '{armature_ob.name}' does not match its take's joints: cannot measure its scale")
    return num / den


def take_frame(context, armature_ob, path: str) -> TakeFrame:
    """The TakeFrame of the take `path` imported as `armature_ob`."""
    from . import engine
    mp = engine.api()
    from motionpatch import mocap
    guess = mocap.guess_units(path)
    m, mode = guess["scale"], guess["position_mode"]
    raw = mp.load_bvh(path, scale=1.0, position_mode=mode)
    u = _bone_scale(armature_ob, raw)
    scene = context.scene
    frames = raw.frame_count
    f = min(max(scene.frame_current - 1, 0), frames - 1)  # Blender frame = core frame + 1
    root = raw.joint_names[0]
    if root not in armature_ob.pose.bones:
        raise ValueError(f"armature '{armature_ob.name}' has no bone '{root}' (its take's root joint)")
    head = np.array(armature_ob.pose.bones[root].head)
    builder = raw.world_positions(True)[f, 0] * m  # metres, Blender axes
    d = head - builder * (u / m)
    return TakeFrame(path, u, m, d, mode, m)


def source_of(settings, armature_ob):
    for s in settings.sources:
        if s.armature == armature_ob:
            return s
    return None


# --------------------------------------------------------------------------- boxes

def box_in_take(box_ob, armature_ob, frame: TakeFrame):
    """(cx, cy, cz, sx, sy, sz, yaw) of a box object in its take's ground frame [m, rad]."""
    local = armature_ob.matrix_world.inverted() @ box_ob.matrix_world
    loc, rot, scale = local.decompose()
    half = np.array(scale) * box_ob.empty_display_size
    centre = frame.to_take(np.array(loc))
    size = 2.0 * half * (frame.m / frame.u)
    x_axis = rot @ Vector((1.0, 0.0, 0.0))
    yaw = math.atan2(x_axis.y, x_axis.x)
    return (*centre.tolist(), *size.tolist(), yaw)


def set_box_from_take(box_ob, armature_ob, frame: TakeFrame, box) -> None:
    """Place a box object so that box_in_take gives `box` back."""
    cx, cy, cz, sx, sy, sz, yaw = box
    loc = frame.to_armature([cx, cy, cz])
    half = np.array([sx, sy, sz]) * (frame.u / frame.m) / 2.0
    local = Matrix.Translation(Vector(loc.tolist())) @ Matrix.Rotation(yaw, 4, 'Z')
    world = armature_ob.matrix_world @ local
    box_ob.empty_display_type = 'CUBE'
    box_ob.empty_display_size = 1.0
    box_ob.matrix_world = world
    box_ob.scale = [max(h, 1e-6) for h in half]


# ---------------------------------------------------------------- solids
# A suggested box may carry several solids (a step's support levels), kept
# on the box object as fractions of its size (box frame: origin at its min
# corner, z from its bottom), so they follow the box when it is scaled.
SOLIDS_KEY = "motion_patches_solids"


def set_solids(box_ob, solids, size) -> None:
    """Store `solids` [(min x, min y, min z, max x, max y, max z)] in metres
    for a box of `size` (sx, sy, sz); no solids removes the property."""
    if not solids:
        if SOLIDS_KEY in box_ob:
            del box_ob[SOLIDS_KEY]
        return
    sx, sy, sz = size
    box_ob[SOLIDS_KEY] = [float(v) / d for s in solids for v, d in zip(s, (sx, sy, sz, sx, sy, sz))]


def solids_of(box_ob, size) -> list:
    """The box's solids in metres for its current `size` (see set_solids)."""
    flat = list(box_ob.get(SOLIDS_KEY, []))
    sx, sy, sz = size
    return [tuple(flat[i + k] * d for k, d in enumerate((sx, sy, sz, sx, sy, sz))) for i in range(0, len(flat) - 5, 6)]


def solid_edges_local(box_ob) -> list:
    """Line pairs (the 12 edges of each solid) in the box object's local
    space: a CUBE empty spans -display_size..display_size on each axis."""
    flat = list(box_ob.get(SOLIDS_KEY, []))
    d = box_ob.empty_display_size
    out = []
    for i in range(0, len(flat) - 5, 6):
        lo = [(2 * f - 1) * d for f in flat[i:i + 3]]
        hi = [(2 * f - 1) * d for f in flat[i + 3:i + 6]]
        corner = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        for a in range(8):
            for b in range(a + 1, 8):
                if bin(a ^ b).count("1") == 1:  # corners differing on one axis share an edge
                    out += [corner[a], corner[b]]
    return out


def new_box_object(context, name: str = "MP Patch Box"):
    box = bpy.data.objects.new(name, None)
    box.empty_display_type = 'CUBE'
    box.empty_display_size = 1.0
    box[tags.PATCH_BOX] = "prop"
    context.collection.objects.link(box)
    return box


def format_box(box) -> str:
    """CX,CY,CZ,SX,SY,SZ,YAW_DEG, as `build-patch --box` takes it."""
    cx, cy, cz, sx, sy, sz, yaw = box
    return f"{cx:.6f},{cy:.6f},{cz:.6f},{sx:.6f},{sy:.6f},{sz:.6f},{math.degrees(yaw):.6f}"
