"""The shared bake: the library's motion stored once, characters as NLA strips.

A crowd plays frames of one library. This bake writes those frames once, as
one action ("MP Library Motion": the body's pose-bone rotations at library
frame f keyed at action frame f + 1, only the frames the crowd plays), and
gives every character only what is its own:

  * an NLA track with one strip of the shared action per run of consecutive
    played frames (strip time = output frame, action time = library frame,
    scale 1: Blender's per-strip time mapping is exact at whole frames);
  * its own action, blended in COMBINE mode over the track: the root chain
    (joint 0 and the joints down to the pelvis, which carry the placement,
    the path edit and the floor root) keyed every frame, and for the body
    only the junction blends: per bone the rotation `c = P^-1 Q` that takes
    the shared pose P to the runtime's output Q, keyed while its angle
    exceeds the bone's tolerance (bone_tolerances) and identity around (COMBINE multiplies quaternions:
    lower @ c = Q; the root chain combines with the rest pose, so its keys
    are absolute).

What Blender evaluates is therefore the runtime's pose at every whole frame
up to each bone's tolerance (docs/addon.md measures it). Nothing
needs the add-on to play it: no drivers, handlers or custom nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from motionpatch import pose_math

from . import bake as bake_mod
from . import bake_keys, root_motion, variation
from . import lod as lod_mod

#: Name of the action holding the library frames the crowd plays.
SHARED_ACTION = "MP Library Motion"
#: Name of each character's NLA track of shared strips.
TRACK = "MP Library Motion"
#: F-curve group of the object's own channels (root motion).
OBJECT_GROUP = "Object Transforms"


@dataclass
class SharedSource:
    """What the crowd played, for the shared bake.

    library_rotations: (L, J, 4) the library motion's local rotations, wxyz,
        file axes (Library.motion.rotations).
    played: (C, F) int32 library frame each character played per output frame
        (motionpatch.crowd_playback.simulate_played).
    pelvis: index of the pelvis joint (Library.motion.skeleton.pelvis).
    """
    library_rotations: np.ndarray
    played: np.ndarray
    pelvis: int


def root_chain(parents, pelvis: int) -> np.ndarray:
    """(J,) bool: joint 0 and the joints from it down to the pelvis."""
    chain = np.zeros(len(parents), bool)
    j = int(pelvis)
    while j > 0:
        chain[j] = True
        j = int(parents[j])
    chain[0] = True
    return chain


#: A bone's correction tolerance is at most this many times the setting's
#: (a hand or toe, whose turn moves little, would otherwise get a tolerance
#: its own mesh shows).
TOLERANCE_SPREAD = 10.0


def subtree_reach(parents, heads: np.ndarray, tails: np.ndarray) -> np.ndarray:
    """(J,) [m]: how far the bone and everything below it reach from its
    head in the rest pose (the farthest head or tail of it and its
    descendants): a turn of the bone by a radians moves its subtree by at
    most a times this."""
    heads, tails = np.asarray(heads, dtype=np.float64), np.asarray(tails, dtype=np.float64)
    reach = np.zeros(len(parents))
    for k in range(len(parents)):
        j = k
        while j >= 0:  # k's head and tail against every ancestor's head (k included)
            far = max(np.linalg.norm(heads[k] - heads[j]), np.linalg.norm(tails[k] - heads[j]))
            reach[j] = max(reach[j], far)
            j = int(parents[j])
    return reach


def bone_tolerances(tolerance: float, reach: np.ndarray, body: np.ndarray) -> np.ndarray:
    """(J,) correction tolerance [rad] per bone: `tolerance` at the body bone
    that reaches farthest, and for the others the angle that moves their
    subtree as far (tolerance x that reach / their reach), at most
    TOLERANCE_SPREAD x tolerance. So the setting bounds how far any bone's
    correction error moves the body, in metres, instead of costing a foot
    or a hand the keys of a thigh. Tolerance 0 stays exact."""
    reach = np.asarray(reach, dtype=np.float64)
    longest = float(reach[np.asarray(body, dtype=bool)].max(initial=0.0))
    if tolerance <= 0 or longest <= 0:
        return np.full(len(reach), max(float(tolerance), 0.0))
    spread = np.clip(longest / np.maximum(reach, 1e-9), 1.0, TOLERANCE_SPREAD)
    return float(tolerance) * spread


def check_source(source: SharedSource, rotations: np.ndarray) -> None:
    lib = np.asarray(source.library_rotations)
    played = np.asarray(source.played)
    C, F, J = rotations.shape[:3]
    if lib.ndim != 3 or lib.shape[1:] != (J, 4):
        raise ValueError(f"library rotations must be L x {J} x 4, got {lib.shape}")
    if played.shape != (C, F):
        raise ValueError(f"played frames must be {C} x {F}, got {played.shape}")
    if played.size and (played.min() < 0 or played.max() >= len(lib)):
        raise ValueError(f"played frames must lie in 0..{len(lib) - 1}, got {played.min()}..{played.max()}")
    if not 0 <= source.pelvis < J:
        raise ValueError(f"pelvis joint {source.pelvis} is not in 0..{J - 1}")


# --------------------------------------------------------------------------
# Strips: runs of consecutive played frames


def runs(played: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) output frames of each run where the played frame goes up
    by one per output frame."""
    F = len(played)
    if F == 0:
        return []
    cut = np.flatnonzero(np.diff(played) != 1) + 1
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut - 1, [F - 1]))
    return list(zip(starts.tolist(), ends.tolist()))


def strip_runs(played: np.ndarray) -> list[tuple[int, int]]:
    """The runs that get a strip: those of two frames or more (a strip of
    one frame has no length; its frame is left to the neighbour's hold and
    the correction keys)."""
    return [(a, b) for a, b in runs(played) if b > a]


def evaluated_frames(played: np.ndarray, strips: list[tuple[int, int]]) -> np.ndarray:
    """The library frame Blender's NLA plays per output frame: inside a
    strip its own frame; before the first strip the first strip's start
    (HOLD), after a strip its end (HOLD_FORWARD)."""
    F = len(played)
    out = np.empty(F, np.int64)
    if not strips:
        out[:] = played[0] if F else 0
        return out
    out[:strips[0][0]] = played[strips[0][0]]
    for k, (a, b) in enumerate(strips):
        out[a:b + 1] = played[a:b + 1]
        nxt = strips[k + 1][0] if k + 1 < len(strips) else F
        out[b + 1:nxt] = played[b]
    return out


def add_strips(ob, action, strips, played, frame_start: int) -> int:
    """One NLA track of `action` strips on `ob` (action frame = library frame + 1)."""
    adt = ob.animation_data or ob.animation_data_create()
    track = adt.nla_tracks.new()
    track.name = TRACK
    for k, (a, b) in enumerate(strips):
        # A new strip spans the whole action from its start; strips are added
        # in time order and shortened at once, so it never meets a later one.
        s = track.strips.new(f"run {k}", int(a + frame_start), action)
        s.action_frame_start = float(played[a] + 1)
        s.action_frame_end = float(played[b] + 1)
        s.extrapolation = 'HOLD' if k == 0 else 'HOLD_FORWARD'
    return len(strips)


# --------------------------------------------------------------------------
# Keys


def shared_curves(names, lib_pose: np.ndarray, used: np.ndarray, body: np.ndarray) -> list:
    """Curves of the shared action: the body bones' pose rotations at the
    used library frames (keyed at frame + 1)."""
    frames = (used + 1).astype(np.float32)
    curves = []
    for j, name in enumerate(names):
        if not body[j]:
            continue
        for k in range(4):
            curves.append(bake_mod.Curve(bake_mod.bone_path(name, "rotation_quaternion"), k, name,
                                         lib_pose[:, j, k], frames))
    return curves


def character_rows(names, quats, root_loc, shared_pose, body, tolerance):
    """What one character's own action holds, sampled every frame: (rows
    (curves, F), specs [(bone, property, index, key tolerance)], must
    (curves, F) frames that get a key: the edges of identity stretches). quats
    (F, J, 4) pose rotations of the output, shared_pose (F, J, 4) what the
    NLA plays there, root_loc (F, 3). The root chain's rotations and joint
    0's location are absolute; a body bone gets the correction
    `shared^-1 @ output` where its angle exceeds its tolerance (identity
    elsewhere; bones that never need one get no curve). tolerance: one
    angle [rad] or one per joint (bone_tolerances). Key tolerances:
    quaternion components tolerance / 2 (about `tolerance` radians), joint
    0's location the smallest tolerance, in metres."""
    tol = np.broadcast_to(np.asarray(tolerance, dtype=np.float64), (len(names),))
    corr = pose_math.qmul(pose_math.qconj(shared_pose), quats)
    corr *= np.where(corr[..., :1] < 0, -1.0, 1.0)
    needed = 2.0 * np.arccos(np.clip(corr[..., 0], -1.0, 1.0)) > tol  # (F, J)
    corr[~needed] = (1.0, 0.0, 0.0, 0.0)
    corr = half_tangent(corr)
    # Keys at both sides of every edge of an identity stretch: the stretch
    # between them stays flat (bake_keys.cubic_keys never splits it).
    edge = np.zeros_like(needed)
    flip = needed[1:] != needed[:-1]
    edge[1:] |= flip
    edge[:-1] |= flip
    rows, specs, must = [], [], []
    for k in range(3):
        rows.append(root_loc[:, k])
        specs.append((names[0], "location", k, float(tol.min())))
        must.append(np.zeros(len(root_loc), bool))
    for j, name in enumerate(names):
        if body[j] and not needed[:, j].any():
            continue
        values = corr[:, j] if body[j] else quats[:, j]
        # A correction's w is the constant 1 (half_tangent): no curve, the
        # channel's default (1, as the rest pose's) is what NLA uses for it.
        for k in range(1 if body[j] else 0, 4):
            rows.append(values[:, k])
            specs.append((name, "rotation_quaternion", k, tol[j] / 2))
            must.append(edge[:, j] if body[j] else np.zeros(len(root_loc), bool))
    return np.stack(rows), specs, np.stack(must)


def half_tangent(corr: np.ndarray) -> np.ndarray:
    """(..., 4) corrections wxyz with w >= 0 -> (1, x/w, y/w, z/w): the
    same rotation once normalised, which Blender does to both quaternions
    before COMBINE multiplies them (and again before posing a bone). The w
    channel is then constant and gets no curve at all (NLA plays its
    default, 1: bpy 4.2, 4.5 and 5.0 evaluate it exactly,
    test_shared_bake_without_tolerance_is_exact), which saves about a fifth
    of the own keys and curves, and x, y, z are tan(angle / 2) times the
    axis, as smooth as before. w is bounded away from 0 (a correction of 180 degrees, which
    a junction blend never makes, would stay finite)."""
    out = np.empty_like(corr)
    w = np.maximum(corr[..., :1], 1e-6)
    out[..., :1] = 1.0
    out[..., 1:] = corr[..., 1:] / w
    return out


def keyed_curves(batch, frames: np.ndarray) -> list:
    """[(rows, specs, must)] of several characters -> per character its Curves,
    keyed where Hermite interpolation needs it (bake_keys.cubic_keys; all
    characters' curves in one pass). Tolerance 0 keeps every frame, LINEAR."""
    values = np.concatenate([rows for rows, _, _ in batch])
    tol = np.array([spec[3] for _, specs, _ in batch for spec in specs])
    slopes = bake_keys.slopes(values)
    keep = bake_keys.cubic_keys(values, slopes, tol, np.concatenate([must for _, _, must in batch]))
    flat = fitted_curves(values, slopes, keep, frames,
                         [(bake_mod.bone_path(name, prop), k, name, tk > 0)
                          for _, specs, _ in batch for name, prop, k, tk in specs])
    bounds = np.cumsum([0] + [len(specs) for _, specs, _ in batch])
    return [flat[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def fitted_curves(values, slopes, keep, frames: np.ndarray, specs) -> list:
    """Curves of the kept keys of `values` (rows, output frames); specs per
    row (data path, index, group, Bezier?): Bezier keys with the handles
    bake_keys.hermite_handles draws, else LINEAR."""
    rows, t, left, right = bake_keys.hermite_handles(values, slopes, keep)
    # Handles are frame offsets from output frame 0: shift to Blender frames.
    left[:, 0] += frames[0]
    right[:, 0] += frames[0]
    bounds = np.searchsorted(rows, np.arange(len(values) + 1)).tolist()
    # Flat arrays in key order, once: each curve's data are slices (views).
    key_values = values[rows, t].astype(np.float32)
    key_frames = np.asarray(frames, dtype=np.float32)[t]
    left, right = left.astype(np.float32), right.astype(np.float32)
    curves = []
    for i, (path, k, group, bezier) in enumerate(specs):
        a, b = bounds[i], bounds[i + 1]
        curves.append(bake_mod.Curve(path, k, group, key_values[a:b], key_frames[a:b],
                                     (left[a:b], right[a:b]) if bezier else None))
    return curves


#: Characters whose key reduction runs as one NumPy pass.
BATCH = 32


def write_shared_action(new, names, lib_pose, used, body):
    """The shared action (tagged, owned by `new`) and its key count. A second
    rig of a character set gets its own (its rest pose differs): named
    SHARED_ACTION + " 2", " 3", ..."""
    asked = {n for _, n in new.made}
    name = next(n for n in (SHARED_ACTION, *(f"{SHARED_ACTION} {k}" for k in range(2, len(asked) + 3)))
                if n not in asked)
    action = new.add(bpy.data.actions.new(name), name)
    slot = action.slots.new(id_type='OBJECT', name=SHARED_ACTION) if bake_mod.has_slotted_actions() else None
    keys = bake_mod.write_curves(action, slot, shared_curves(names, lib_pose, used, body), None)
    return action, keys


def bake_shared(context, motion, source: SharedSource, rig, options, body=None, name: str = "MP_Character",
                user_meshes=(), new=None, indices=None, lod=None) -> "bake_mod.BakeStats":
    """bake_shared_steps run to the end."""
    steps = bake_shared_steps(context, motion, source, rig, options, body, name, user_meshes, new, indices, lod)
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def bake_shared_steps(context, motion, source: SharedSource, rig, options, body=None, name: str = "MP_Character",
                      user_meshes=(), new=None, indices=None, lod=None):
    """The crowd of `motion` (bake.CrowdMotion) as shared strips plus its own
    keys per character. A generator: yields (characters done, total) after
    each character and returns the BakeStats. The new crowd replaces the
    scene's only once complete (as bake.bake_channels); closing the
    generator early (a cancel) removes what it made and keeps the old crowd.
    new, indices, lod: as bake.bake_channels (a character set's members, far meshes)."""
    names = list(motion.joint_names)
    rot = np.asarray(motion.rotations)
    check_source(source, rot)
    played = np.asarray(source.played, dtype=np.int64)
    body_mask = ~root_chain(bone_parents(rig, names), source.pelvis)
    stats = bake_mod.BakeStats(motion='SHARED')
    indices = bake_mod.character_indices(indices, rot.shape[0])
    with bake_mod.joined(new, context.scene) as new:  # a cancel (GeneratorExit) discards it
        rig = bake_mod.own_rig(rig, name)
        new.add_fresh(rig)
        bodies = bake_mod.body_variants(body)
        for mesh, _ in bodies:
            new.add_fresh(mesh)
        lod_mod.own_far_meshes(new, lod)
        grouped = set()
        used = np.unique(played)
        # Pose rotations of the used frames, continuous in library time (the
        # hemisphere the shared action keys and the corrections start from).
        lib_pose = pose_math.make_continuous(pose_math.pose_rotations(
            np.asarray(source.library_rotations, dtype=np.float64)[used], armature_rest(rig, names)), axis=0)
        near = [c for c in range(rot.shape[0]) if lod is None or not lod.skips(c)]
        if near:  # an all-far crowd plays no strip: no shared action either
            shared, stats.shared_keys = write_shared_action(new, names, lib_pose, used, body_mask)
        stats.keys = stats.shared_keys
        coll = bake_mod.crowd_collection(new)
        frames = (np.arange(rot.shape[1]) + options.frame_start).astype(np.float32)
        tolerance = bone_tolerances(options.shared_tolerance, armature_reach(rig, names), body_mask)
        pending = {}
        for n, c in enumerate(near):
            if c not in pending:  # the next batch's own curves
                pending = _batch_curves(motion, rig, names, played, lib_pose, used, body_mask, tolerance, frames,
                                        near[n:n + BATCH])
            strips, curves = pending.pop(c)
            ob_name = f"{name}_{indices[c]:03d}"
            ob = bake_mod._character(new, coll, rig, ob_name, None)
            stats.strips += add_strips(ob, shared, strips, played[c], options.frame_start)
            action, slot = bake_mod.new_action(ob_name, ob, generated=True)
            new.add(action, ob_name)
            ob.animation_data.action_blend_type = 'COMBINE'
            stats.keys += bake_mod.write_curves(action, slot, curves, None, options.tolerance)
            stats.curves += len(curves)
            body_c = bake_mod.pick_body(bodies, options.seed, indices[c])
            meshes = bake_mod._character_meshes(new, coll, ob, ob_name, body_c, user_meshes, grouped,
                                                None if lod is None else lod.for_character(c))
            variation.apply(ob, meshes, options.seed, indices[c])
            variation.apply_style(ob, meshes, options.styles, indices[c])
            stats.objects += 1
            yield n + 1, rot.shape[0]
        if len(near) < rot.shape[0]:
            far = instanced_far_level(new, coll, motion, source, rig, names, bodies, user_meshes, lod, options,
                                      indices)
            stats.far, stats.far_poses = far["characters"], far["poses"]
            yield rot.shape[0], rot.shape[0]
        new.frame_range = (options.frame_start, int(frames[-1]))
    return stats


def instanced_far_level(new, coll, motion, source: SharedSource, rig, names, bodies, user_meshes, lod, options,
                        indices):
    """The far characters of `lod` (FarLevel, instanced) as far_instances'
    level: the far copies of the artist's meshes (placed as on the
    character), or each character's generated body variant (as
    bake.pick_body), with its variation value (variation.value)."""
    from . import far_instances
    far = np.flatnonzero(lod.mask)
    if user_meshes:
        variants = [[(lod.meshes.get(m.name, m.data), np.array(m.matrix_parent_inverse @ m.matrix_basis), m)
                     for m in user_meshes]]
        pick = np.zeros(len(far), np.int64)
    elif bodies:
        variants = [[(mesh, None, groups)] for mesh, groups in bodies]
        pick = np.array([variation.variant(options.seed, indices[c], len(bodies)) for c in far], np.int64)
    else:
        raise ValueError("the instanced far level needs a body: turn on Generate body or parent a mesh "
                         "to the character")
    from . import far_poses
    parents = bone_parents(rig, names)
    # The anchor's path from the whole crowd's arrays (read joint by joint, no copy of the poses).
    q, p = far_poses.anchor_path(np.asarray(motion.rotations), np.asarray(motion.root_positions), parents,
                                 armature_rest_heads(rig, names), source.pelvis)
    values = np.array([variation.value(options.seed, indices[c]) for c in far])
    return far_instances.build(new, coll, rig, names, parents, source.pelvis, source.library_rotations,
                               np.asarray(source.played)[far], q[far], p[far], variants, options.frame_start,
                               lod.pose_step, variant=pick, variation=values,
                               runtime_rotations=np.asarray(motion.rotations), characters=far)


def _batch_curves(motion, rig, names, played, lib_pose, used, body_mask, tolerance, frames, characters) -> dict:
    """{character: (strips, own Curves)} for a batch of characters: the
    object's root motion (root_motion) and the bones' keys against it."""
    cs = np.asarray(characters)
    rot = np.array(np.asarray(motion.rotations)[cs], dtype=np.float64)
    pos = np.asarray(motion.root_positions)[cs]
    obj_rows = root_motion.object_rows(rot[:, :, 0], pos)
    obj_slopes, obj_keep, obj_played = root_motion.fit(obj_rows)
    obj_curves = fitted_curves(obj_rows.reshape(obj_slopes.shape), obj_slopes, obj_keep, frames,
                               [(path, k, OBJECT_GROUP, True) for path, k in root_motion.CHANNELS] * len(cs))
    rot[:, :, 0], local_pos = root_motion.in_object_frame(rot[:, :, 0], pos, obj_played.reshape(obj_rows.shape))
    quats, locs = bake_mod.crowd_pose_channels(bake_mod.CrowdMotion(rot, local_pos, motion.fps, names), rig, names)
    strips, batch = [], []
    for i, c in enumerate(cs):
        runs_c = strip_runs(played[c])
        shared_pose = lib_pose[np.searchsorted(used, evaluated_frames(played[c], runs_c))]
        strips.append(runs_c)
        batch.append(character_rows(names, quats[i], locs[i], shared_pose, body_mask, tolerance))
    n = len(root_motion.CHANNELS)
    own = [obj_curves[i * n:(i + 1) * n] + bones for i, bones in enumerate(keyed_curves(batch, frames))]
    return dict(zip(characters, zip(strips, own)))


def bone_parents(rig, names) -> list[int]:
    """Parent index of each bone among `names` (-1: none of them)."""
    index = {n: j for j, n in enumerate(names)}
    return [index.get(rig.bones[n].parent.name, -1) if rig.bones[n].parent else -1 for n in names]


def armature_rest_heads(rig, names) -> np.ndarray:
    from . import armature as armature_mod
    return armature_mod.rest_heads(rig, names)


def armature_reach(rig, names) -> np.ndarray:
    """subtree_reach of the rig's bones (rest pose, armature space)."""
    tails = np.array([tuple(rig.bones[n].tail_local) for n in names])
    return subtree_reach(bone_parents(rig, names), armature_rest_heads(rig, names), tails)


def armature_rest(rig, names) -> np.ndarray:
    from . import armature as armature_mod
    return armature_mod.rest_matrices_file_axes(rig, names)

