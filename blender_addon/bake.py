"""The only code that writes keyframes.

Keys are written in bulk: one `keyframe_points.add(n)` per F-curve, then
`foreach_set` for the coordinates and the interpolation (never per-key
inserts: those cost ~20-50 us each and grow with the curve length). On
Blender 4.4+ the curves go into the slotted-action API (slot, layer, keyframe
strip, channelbag); older Blender gets the legacy `action.fcurves`.

Size control for long shots (see docs/addon.md):
  * `frame_step`: keep every k-th frame (and the last), LINEAR in between;
  * channels that do not move (within `tolerance`) get a single key;
  * non-root bones get no location curves at all in crowd bakes (the crowd
    output plays rest offsets for them).
"""
from __future__ import annotations

import re
import contextlib
from dataclasses import dataclass, field

import bpy
import numpy as np

from motionpatch import pose_math

from . import armature as armature_mod
from . import crowd_record, tags, variation
from . import lod as lod_mod

LINEAR = 1  # Keyframe.interpolation enum value ('CONSTANT'=0, 'LINEAR'=1, 'BEZIER'=2)
BEZIER = 2
FREE = 0    # Keyframe.handle_*_type enum value of 'FREE' (never recalculated)

#: FCurve.update() after filling: sorts keys and recomputes Bezier handles.
#: Our keys arrive sorted and LINEAR (handles never evaluated), so it is
#: skipped; the Graph Editor recomputes handles when a key is edited.
UPDATE_HANDLES = False

#: Name of the collection every crowd bake goes into (one per scene).
CROWD_COLLECTION = crowd_record.CROWD_COLLECTION


def has_slotted_actions() -> bool:
    props = bpy.types.Action.bl_rna.properties
    return "slots" in props and "layers" in props


@dataclass
class Curve:
    data_path: str
    index: int
    group: str
    values: np.ndarray  # one value per frame in `frames`
    frames: np.ndarray | None = None  # its own key frames (write_curves with frames=None)
    handles: tuple | None = None  # with `frames`: (left, right) (n, 2) Bezier handles -> FREE Bezier keys


@dataclass
class BakeOptions:
    frame_start: int = 1       # Blender frame of sample 0 (importer convention: 1)
    frame_step: int = 1        # keep every k-th sample [>= 1] (hero bake)
    tolerance: float = 0.0     # curves whose values stay within this of their first get one key (0 = off)
    shared_tolerance: float = 0.005  # shared bake: body corrections below this angle [rad] are not keyed
    seed: int = 0              # per-character variation (variation.py)
    styles: tuple = ()         # per crowd character its walking style's name (variation.STYLE_PROPERTY); () = none


def sample_indices(count: int, step: int) -> np.ndarray:
    step = max(1, int(step))
    idx = np.arange(0, count, step)
    if count and idx[-1] != count - 1:
        idx = np.append(idx, count - 1)
    return idx


def _fill(fcurve, co: np.ndarray, interpolation: np.ndarray, update: bool) -> int:
    """co: (n, 2) float32 C-contiguous (frame, value) pairs."""
    n = len(co)
    kp = fcurve.keyframe_points
    kp.add(n)
    kp.foreach_set("co", co.ravel())
    kp.foreach_set("interpolation", interpolation[:n])
    if update:
        fcurve.update()
    return n


def _still(values: np.ndarray, tolerance: float) -> bool:
    return tolerance > 0 and len(values) > 1 and float(np.max(np.abs(values - values[0]))) <= tolerance


def new_action(name: str, idblock, generated: bool):
    """A new action with a slot for `idblock` (4.4+), assigned to it."""
    action = bpy.data.actions.new(name)
    if generated:
        tags.tag(action)
    slot = action.slots.new(id_type=idblock.id_type, name=idblock.name) if has_slotted_actions() else None
    adt = idblock.animation_data or idblock.animation_data_create()
    adt.action = action
    if slot is not None:
        # Assigning the action already picks the slot named after the ID;
        # only set it when that did not happen.
        if adt.action_slot_handle != slot.handle:
            adt.action_slot = slot
        if adt.action_slot_handle != slot.handle:
            raise RuntimeError(f"could not assign action slot '{slot.identifier}' to '{idblock.name}'")
    return action, slot


def fcurve_container(action, slot):
    """Where F-curves go: the slot's channelbag (4.4+) or the action (legacy)."""
    if slot is None:
        return action
    layer = action.layers[0] if len(action.layers) else action.layers.new("Layer")
    strip = layer.strips[0] if len(layer.strips) else layer.strips.new(type='KEYFRAME')
    return strip.channelbag(slot, ensure=True)


def write_curves(action, slot, curves: list[Curve], frames: np.ndarray | None, tolerance: float = 0.0,
                 update_handles: bool = UPDATE_HANDLES) -> int:
    """Write all curves at `frames` (None: each at its own Curve.frames);
    returns the number of keys written."""
    if frames is None:
        return _write_sparse_curves(fcurve_container(action, slot), slot is None, curves, tolerance, update_handles)
    bag = fcurve_container(action, slot)
    n = len(frames)
    # One (curves, frames, 2) buffer for every curve: interleaving is one
    # NumPy assignment instead of one per curve.
    co = np.empty((len(curves), n, 2), dtype=np.float32)
    co[:, :, 0] = frames
    if curves:
        co[:, :, 1] = np.stack([np.asarray(c.values, dtype=np.float32) for c in curves])
    interpolation = np.full(n, LINEAR, dtype=np.int8)
    groups = {}
    total = 0
    legacy = slot is None
    for k, c in enumerate(curves):
        fc = _new_fcurve(bag, legacy, c, groups)
        keys = co[k, :1] if _still(co[k, :, 1], tolerance) else co[k]
        total += _fill(fc, keys, interpolation, update_handles)
    return total


def _new_fcurve(bag, legacy: bool, c: Curve, groups: dict):
    if legacy:
        return bag.fcurves.new(c.data_path, index=c.index, action_group=c.group)
    fc = bag.fcurves.new(c.data_path, index=c.index)
    g = groups.get(c.group)
    if g is None:
        g = groups[c.group] = bag.groups.new(c.group)
    fc.group = g
    return fc


def _write_sparse_curves(bag, legacy: bool, curves: list[Curve], tolerance: float, update_handles: bool) -> int:
    """Curves with key frames of their own (the shared bake's). The
    coordinates and stillness of all curves are made in one NumPy pass
    each (per-curve NumPy calls cost more than the keys at 10k
    characters); per curve only the bpy calls remain."""
    if not curves:
        return 0
    counts = np.array([len(c.frames) for c in curves], dtype=np.int64)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    co = np.empty((int(counts.sum()), 2), dtype=np.float32)
    co[:, 0] = np.concatenate([np.asarray(c.frames, dtype=np.float32) for c in curves])
    co[:, 1] = np.concatenate([np.asarray(c.values, dtype=np.float32) for c in curves])
    still = _still_rows(co[:, 1], starts, counts, tolerance)
    longest = int(counts.max())
    interpolation = np.full(longest, LINEAR, dtype=np.int8)
    free = np.full(longest, FREE, dtype=np.int8)
    groups = {}
    total = 0
    for i, c in enumerate(curves):
        a, b = starts[i], starts[i] + counts[i]
        fc = _new_fcurve(bag, legacy, c, groups)
        if still[i]:
            total += _fill(fc, co[a:a + 1], interpolation, update_handles)
        elif c.handles is not None:
            total += _fill_bezier(fc, co[a:b], c.handles, free)
        else:
            total += _fill(fc, co[a:b], interpolation, update_handles)
    return total


def _still_rows(values: np.ndarray, starts: np.ndarray, counts: np.ndarray, tolerance: float) -> np.ndarray:
    """Per curve (flat `values`, ragged by starts/counts): `_still`."""
    if tolerance <= 0:
        return np.zeros(len(counts), bool)
    first = np.repeat(values[starts], counts)
    dev = np.maximum.reduceat(np.abs(values - first), starts)
    return (counts > 1) & (dev <= tolerance)


def _fill_bezier(fcurve, co: np.ndarray, handles, free: np.ndarray) -> int:
    """Bezier keys with FREE handles (never recalculated by Blender).
    `keyframe_points.add` makes BEZIER keys whatever the user's
    preferences (the API's fixed default), so only the handles are set."""
    n = len(co)
    kp = fcurve.keyframe_points
    kp.add(n)
    kp.foreach_set("co", co.ravel())
    kp.foreach_set("handle_left_type", free[:n])
    kp.foreach_set("handle_right_type", free[:n])
    # float32 C-contiguous already when they are slices of fitted_curves'
    # arrays (no copy then): foreach_set's fast path needs exactly that.
    kp.foreach_set("handle_left", np.ascontiguousarray(handles[0], dtype=np.float32).ravel())
    kp.foreach_set("handle_right", np.ascontiguousarray(handles[1], dtype=np.float32).ravel())
    return n


def bone_path(bone_name: str, prop: str) -> str:
    return 'pose.bones["%s"].%s' % (bpy.utils.escape_identifier(bone_name), prop)


def pose_curves(names, quats=None, locs=None, eulers=None, loc_mask=None, rot_mask=None) -> list[Curve]:
    """Curves for pose bones. quats (F, J, 4) / eulers (F, J, 3) / locs (F, J, 3)."""
    curves = []
    for j, name in enumerate(names):
        if locs is not None and (loc_mask is None or loc_mask[j]):
            for k in range(3):
                curves.append(Curve(bone_path(name, "location"), k, name, locs[:, j, k]))
        if rot_mask is not None and not rot_mask[j]:
            continue
        if quats is not None:
            for k in range(4):
                curves.append(Curve(bone_path(name, "rotation_quaternion"), k, name, quats[:, j, k]))
        elif eulers is not None:
            for k in range(3):
                curves.append(Curve(bone_path(name, "rotation_euler"), k, name, eulers[:, j, k]))
    return curves


# --------------------------------------------------------------------------
# Crowd bake


@dataclass
class CrowdMotion:
    """The crowd runtime's output convention (see motionpatch.Crowd.simulate).

    rotations: (C, F, J, 4) wxyz; joint 0 = root WORLD orientation in Blender
        axes (= world_rotations(z_up=True)[..., 0, :]), others local in file axes.
    root_positions: (C, F, 3) root joint world position, Blender axes [m].
    """
    rotations: np.ndarray
    root_positions: np.ndarray
    fps: float
    joint_names: list = field(default_factory=list)


def crowd_pose_channels(motion: CrowdMotion, data, names):
    """Pose-bone quaternions (C, F, J, 4) and root locations (C, F, 3)."""
    rest = armature_mod.rest_matrices_file_axes(data, names)
    rot = np.array(motion.rotations, dtype=np.float64)
    g_inv = pose_math.quat_from_matrix(pose_math.Y_UP_TO_Z_UP.T)
    # Root: world orientation Q in Blender axes = G * R_file  ->  R_file = G^-1 * Q.
    rot[..., 0, :] = pose_math.qmul(g_inv, rot[..., 0, :])
    quats = pose_math.make_continuous(pose_math.pose_rotations(rot, rest), axis=1)
    head = armature_mod.rest_heads(data, names)[0]
    rest_z = np.array(data.bones[names[0]].matrix_local.to_3x3())
    locs = (np.asarray(motion.root_positions, dtype=np.float64) - head) @ rest_z  # rest_z^T @ (p - head)
    return quats, locs


def clear_crowd(scene=None) -> int:
    """Delete this scene's crowd (crowd_record's rule: what its last bake
    made, minus what the user renamed or still uses); returns the objects
    removed. Other scenes' crowds and the user's copies stay."""
    scene = scene or bpy.context.scene
    return crowd_record.remove(crowd_record.forget(scene))


class NewCrowd:
    """Everything one bake makes, so it replaces the scene's crowd whole
    (`swap_in`) or leaves no trace (`discard`) when the bake fails."""

    def __init__(self, scene):
        self.scene = scene
        self.made = []  # (ID, the name it was asked for)
        self.frame_range = None  # (start, end): the scene's frame range once swapped in
        self.collection = None  # the crowd collection, once crowd_collection found or made it

    def __enter__(self):
        return self

    def __exit__(self, kind, error, trace) -> bool:
        """The one ending of every bake: on any exception (a cancel's
        GeneratorExit too) discard what was made, the old crowd untouched;
        else swap the new crowd in and set the scene's frame range."""
        if kind is not None:
            self.discard()
            return False
        self.swap_in()
        if self.frame_range is not None:
            self.scene.frame_start, self.scene.frame_end = self.frame_range
        return False

    def add(self, idblock, name: str | None = None):
        """Own `idblock`, which asked for `name` (default: the name it got)."""
        tags.tag(idblock)
        self.made.append((idblock, name or idblock.name))
        return idblock

    def add_fresh(self, idblock):
        """A tagged ID made for this bake before it started (rig, body mesh):
        owned under its name without the `.001` the old crowd's forced on it."""
        if idblock is not None and is_fresh(idblock) and all(i != idblock for i, _ in self.made):
            self.made.append((idblock, re.sub(r"\.\d{3}$", "", idblock.name)))

    def ids(self) -> list:
        return [i for i, _ in self.made]

    def discard(self) -> None:
        crowd_record.remove(self.ids())

    def swap_in(self) -> None:
        """Remove the scene's old crowd, give the new one the names it asked
        for (taken by the old one while both existed) and record it."""
        crowd_record.remove(crowd_record.forget(self.scene), keep=self.ids())
        for idblock, name in self.made:
            if idblock.name != name:
                idblock.name = name
        crowd_record.write(self.scene, self.ids())


def discard_fresh(*ids) -> None:
    """Remove the IDs made for a bake that failed before using them."""
    crowd_record.remove([i for i in ids if crowd_record.exists(i) and is_fresh(i)])


def is_fresh(idblock) -> bool:
    """Made by the add-on and used by nothing yet (no object, no crowd
    record: record pointers count as users): free for this bake to own."""
    return tags.is_generated(idblock) and idblock.users == 0


def joined(new: NewCrowd | None, scene):
    """The NewCrowd a bake fills: its own (None: swapped in when it ends) or
    the caller's (a character set's members bake into one crowd)."""
    return NewCrowd(scene) if new is None else contextlib.nullcontext(new)


def character_indices(indices, count: int) -> list:
    """The crowd index of each of `count` characters (names, variation)."""
    out = list(range(count)) if indices is None else [int(i) for i in indices]
    if len(out) != count:
        raise ValueError(f"{len(out)} character indices for {count} characters")
    return out


def crowd_collection(new: NewCrowd):
    """The scene's crowd collection (a new one if it has none), linked to it."""
    if new.collection is not None:
        return new.collection
    coll = crowd_record.owned_collection(new.scene)
    if coll is None:
        coll = new.add(bpy.data.collections.new(CROWD_COLLECTION))
    elif all(i != coll for i in new.ids()):
        # Reused from the old crowd: the new record must list it too, or
        # Clear Crowd after a re-bake leaves it behind.
        new.made.append((coll, coll.name))
    if coll.name not in new.scene.collection.children:
        new.scene.collection.children.link(coll)
    new.collection = coll
    return coll


@dataclass
class BakeStats:
    objects: int = 0
    keys: int = 0
    curves: int = 0
    strips: int = 0
    shared_keys: int = 0  # of those keys, the shared action's (stored once)
    motion: str = 'HERO'  # how the crowd was baked
    far: int = 0  # characters in the instanced far level (no armature)
    far_poses: int = 0  # its stored poses
    lod: str = ""  # the level of detail used (far_auto.LodChoice.describe)


def rig_from_skeleton(context, names, parents, offsets, name="MP_Character_rig"):
    """Armature data (tagged) with the importer's rest rules for a skeleton
    given in metres, file axes (the crowd output's offsets)."""
    offsets = np.asarray(offsets, dtype=np.float64)
    bones = armature_mod.rest_bones(list(names), [int(p) for p in parents], offsets, None,
                                    [j == 0 for j in range(len(names))], scale=1.0)
    return armature_mod.build_armature_data(name, bones, generated=True)


def bake_crowd(context, motion: CrowdMotion, rig, options: BakeOptions = BakeOptions(),
               body=None, name: str = "MP_Character", user_meshes=(), new=None, indices=None, lod=None,
               far_source=None) -> BakeStats:
    """One armature object per character, all sharing the armature data `rig`
    (already tagged, or the user's: then a tagged copy is shared) and one body
    mesh, each with its own action. Replaces the crowd of `context.scene`
    once the new one is complete (see bake_channels and crowd_record).

    rig: armature data whose bone names include the crowd's joint names (the
        library skeleton, an imported mocap armature, later any retargeted one).
    body: (mesh, vertex groups) from body_mesh.build_body_mesh, a list of
        such variants (each character gets one, variation.variant), or None.
    user_meshes: mesh objects (the user's, parented to the character) whose
        mesh data every character shares through a linked duplicate.
    new, indices, lod: see bake_channels; an instanced `lod` also needs
    far_source (bake_shared.SharedSource: the library frames each character
    played), from which its far characters become the far level's copies.
    """
    names = list(motion.joint_names)
    missing = [n for n in names if n not in rig.bones]
    if missing:
        raise ValueError(f"armature '{rig.name}' lacks bones {missing[:5]} of the crowd skeleton")
    rot = np.asarray(motion.rotations)
    pos = np.asarray(motion.root_positions)
    if rot.ndim != 4 or rot.shape[2] != len(names) or rot.shape[3] != 4:
        raise ValueError(f"rotations must be C x F x {len(names)} x 4, got {rot.shape}")
    if pos.shape != rot.shape[:2] + (3,):
        raise ValueError(f"root_positions must be {rot.shape[:2] + (3,)}, got {pos.shape}")
    if lod is not None and lod.instanced and far_source is None:
        raise ValueError("an instanced far level needs the library frames the characters played (far_source)")
    world = motion
    object_curves, motion = root_motion_on_objects(motion, options.frame_start)
    quats, root_locs = crowd_pose_channels(motion, rig, names)  # the rest pose of `rig` or of its copy
    with joined(new, context.scene) as new:
        # Only the root gets location curves: (C, F, 1, 3) stands for every bone.
        stats = bake_channels(context, rig, names, quats, root_locs[:, :, None, :], options, body, name,
                              user_meshes, loc_mask=[j == 0 for j in range(len(names))], new=new, indices=indices,
                              lod=lod, object_curves=object_curves)
        if lod is not None and lod.instanced and lod.mask.any():
            from . import bake_shared
            # The rig is only read there (bone parents, rest heads): the user's as good as its copy.
            far = bake_shared.instanced_far_level(new, crowd_collection(new), world, far_source, rig, names,
                                                  body_variants(body), user_meshes, lod, options,
                                                  character_indices(indices, quats.shape[0]))
            stats.far, stats.far_poses = far["characters"], far["poses"]
    return stats


def root_motion_on_objects(motion: CrowdMotion, frame_start: int):
    """Hero bakes carry root motion as the shared bake does (root_motion):
    per character the object's x, y, heading Bezier curves (thinned, keyed
    at every frame's fit, so any frame step keeps them), and the motion with
    joint 0 seen from the object those curves evaluate to (exact at every
    whole frame)."""
    from . import bake_shared, root_motion
    rot = np.array(motion.rotations, dtype=np.float64)
    pos = np.asarray(motion.root_positions, dtype=np.float64)
    rows = root_motion.object_rows(rot[:, :, 0], pos)
    slopes, keep, played = root_motion.fit(rows)
    frames = (np.arange(rot.shape[1]) + frame_start).astype(np.float32)
    flat = bake_shared.fitted_curves(rows.reshape(slopes.shape), slopes, keep, frames,
                                     [(path, k, bake_shared.OBJECT_GROUP, True)
                                      for path, k in root_motion.CHANNELS] * rot.shape[0])
    n = len(root_motion.CHANNELS)
    rot[:, :, 0], local = root_motion.in_object_frame(rot[:, :, 0], pos, played.reshape(rows.shape))
    return ([flat[c * n:(c + 1) * n] for c in range(rot.shape[0])],
            CrowdMotion(rot, local, motion.fps, list(motion.joint_names)))


def own_rig(rig, name: str = "MP_Character"):
    """The armature data the characters share: `rig` if it was made for this
    bake (`is_fresh`), else a tagged copy (the user's armature, or one a
    crowd already uses, is never animated or changed)."""
    if is_fresh(rig):
        return rig
    copy = rig.copy()
    copy.name = name + "_rig"
    tags.tag(copy)
    return copy


def bake_channels(context, rig, names, quats, locs, options: BakeOptions = BakeOptions(), body=None,
                  name: str = "MP_Character", user_meshes=(), loc_mask=None, rot_mask=None,
                  object_matrix=None, new=None, indices=None, lod=None, object_curves=None) -> BakeStats:
    """Objects, actions and meshes of a crowd bake from pose channels; they
    replace the crowd of `context.scene` only once all are made (a failure
    removes what this bake made and leaves the old crowd as it was).

    quats (C, F, J, 4) rotation_quaternion and locs (C, F, J, 3) location of
    the pose bones `names` of `rig` (armature data; the user's is copied);
    locs may hold only the first bones loc_mask selects. loc_mask /
    rot_mask: per bone, whether it gets location / rotation curves (default:
    all). object_matrix: 4 x 4 matrix_world of every character (default identity).
    new: the NewCrowd to fill (a character set's; None: this bake's own,
    swapped in at the end); indices: each character's index in the crowd
    (its name and variation; default 0, 1, ...). lod: lod.FarLevel (far
    characters get the far copies of `user_meshes`) or None. object_curves:
    per character a list of Curves with key frames of their own (root
    motion on the object, root_motion_on_objects) or None. The characters
    an instanced `lod` skips get nothing here (bake_crowd draws them)."""
    indices = character_indices(indices, quats.shape[0])
    with joined(new, context.scene) as new:
        rig = own_rig(rig, name)
        new.add_fresh(rig)
        bodies = body_variants(body)
        for mesh, _ in bodies:
            new.add_fresh(mesh)
        lod_mod.own_far_meshes(new, lod)
        grouped = set()
        idx = sample_indices(quats.shape[1], options.frame_step)
        frames = (idx + options.frame_start).astype(np.float32)
        quats = quats[:, idx].astype(np.float32)
        locs = locs[:, idx].astype(np.float32)
        coll = crowd_collection(new)
        stats = BakeStats()
        for i, c in enumerate(indices):
            if lod is not None and lod.skips(i):  # drawn by the instanced far level (bake_crowd)
                continue
            ob_name = f"{name}_{c:03d}"
            ob = _character(new, coll, rig, ob_name, object_matrix)
            action, slot = new_action(ob_name, ob, generated=True)
            new.add(action, ob_name)
            curves = pose_curves(names, quats=quats[i], locs=locs[i], loc_mask=loc_mask, rot_mask=rot_mask)
            stats.keys += write_curves(action, slot, curves, frames, options.tolerance)
            stats.curves += len(curves)
            if object_curves is not None:
                stats.keys += write_curves(action, slot, object_curves[i], None)
                stats.curves += len(object_curves[i])
            meshes = _character_meshes(new, coll, ob, ob_name, pick_body(bodies, options.seed, c), user_meshes,
                                       grouped, None if lod is None else lod.for_character(i))
            variation.apply(ob, meshes, options.seed, c)
            variation.apply_style(ob, meshes, options.styles, c)
            stats.objects += 1
        new.frame_range = (options.frame_start, int(frames[-1]))
    return stats


def _character(new: NewCrowd, coll, rig, name: str, object_matrix):
    ob = new.add(bpy.data.objects.new(name, rig), name)
    coll.objects.link(ob)  # pose bones default to rotation_mode 'QUATERNION'
    if object_matrix is not None:
        from mathutils import Matrix
        ob.matrix_world = Matrix(np.asarray(object_matrix, dtype=np.float64).tolist())
    return ob


def body_variants(body) -> list:
    """`body` as a list of (mesh, vertex groups): None -> [], one -> [it]."""
    if body is None:
        return []
    return [body] if isinstance(body, tuple) else list(body)


def pick_body(bodies, seed: int, index: int):
    """Character `index`'s body among the variants (variation.variant), or None."""
    return bodies[variation.variant(seed, index, len(bodies))] if bodies else None


def _character_meshes(new: NewCrowd, coll, ob, ob_name: str, body, user_meshes, grouped: set, far=None):
    """The body (generated) and the user's meshes, parented to and deformed by
    `ob` (returned). Vertex group names live on the shared mesh: added once
    per mesh (`grouped`: pointers of the meshes that have them). far: user
    mesh object name -> the mesh to use instead (lod.FarLevel), or None."""
    far = far or {}
    meshes = [(f"{ob_name}_body", body[0], None)] if body is not None else []
    meshes += [(f"{ob_name}_{m.name}", far.get(m.name, m.data), m) for m in user_meshes]
    made = []
    for mesh_name, mesh, original in meshes:
        mob = new.add(bpy.data.objects.new(mesh_name, mesh), mesh_name)
        coll.objects.link(mob)
        mob.parent = ob
        if original is not None:  # keep the user's placement relative to the armature
            mob.matrix_parent_inverse = original.matrix_parent_inverse.copy()
            mob.matrix_basis = original.matrix_basis.copy()
        if body is not None and mesh is body[0] and mesh.as_pointer() not in grouped:
            from . import body_mesh
            body_mesh.add_vertex_groups(mob, body[1])
            grouped.add(mesh.as_pointer())
        mod = mob.modifiers.new("Armature", 'ARMATURE')
        mod.object = ob
        made.append(mob)
    return made
