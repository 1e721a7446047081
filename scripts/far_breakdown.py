#!/usr/bin/env python3
"""Where the instanced far level's pose error is (bpy wheel): every joint of
a walk-tile crowd against the runtime's own forward kinematics, split by
joint group (legs: the pelvis's subtrees that start below it; upper body:
the rest), by frames since the last junction (a played frame that does not
follow the one before), and by whether the foot lock changed the legs that
frame (the same crowd simulated without foot locking is the oracle: locking
is a layer on top of the same poses). No asserts; one table.

    PYTHONPATH=build-dev/<name>/pkg python scripts/far_breakdown.py --library walk.mpl \\
        [--characters 100] [--seconds 20]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_bake  # noqa: E402  (its add-on loader)


def leg_joints(parents, heads, pelvis: int) -> np.ndarray:
    """(J,) bool: joints in a subtree of the pelvis that reaches down to
    the lower half of the pelvis height (the legs, whatever their names)."""
    J = len(parents)
    top = [j for j in range(J) if int(parents[j]) == pelvis]
    low = heads[pelvis][2] - 0.5 * (heads[pelvis][2] - heads[:, 2].min())
    leg = np.zeros(J, bool)
    for t in top:
        sub = np.zeros(J, bool)
        sub[t] = True
        for j in range(t + 1, J):
            sub[j] = int(parents[j]) >= 0 and sub[int(parents[j])]
        if heads[sub, 2].min() < low:
            leg |= sub
    return leg


def since_junction(played: np.ndarray) -> np.ndarray:
    """(C, F) frames since the last frame whose played frame does not follow
    the previous one (a large number before the first)."""
    C, F = played.shape
    jump = np.zeros((C, F), bool)
    jump[:, 1:] = played[:, 1:] != played[:, :-1] + 1
    idx = np.where(jump, np.arange(F)[None], -10 ** 6)
    return np.arange(F)[None] - np.maximum.accumulate(idx, axis=1)


def placed(far_poses, local, position, heading):
    """(C, F, J, 3) anchored joints turned by heading and put at position."""
    q = far_poses.z_turn(heading)[:, :, None]
    return far_poses.pose_math.qrotate(np.broadcast_to(q, local.shape[:3] + (4,)), local) + position[:, :, None]


def motion_tails(x: np.ndarray):
    """p99.9 of the frame-to-frame step and acceleration [cm] of joints x (C, F, J, 3)."""
    step = np.linalg.norm(np.diff(x, axis=1), axis=-1) * 100.0
    acc = np.linalg.norm(np.diff(x, 2, axis=1), axis=-1) * 100.0
    return float(np.percentile(step, 99.9)), float(np.percentile(acc, 99.9))


def runtime_joints(result, n: int, J: int) -> np.ndarray:
    return np.stack([result.joint_positions(j)[:n] for j in range(J)], axis=2)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", type=Path, required=True)
    ap.add_argument("--characters", type=int, default=100)
    ap.add_argument("--seconds", type=float, default=20.0)
    a = ap.parse_args(argv)
    import bpy
    import motionpatch
    from motionpatch.crowd_playback import simulate_played
    mp_addon = bench_bake.addon()
    far_poses = mp_addon.far_poses
    lib = motionpatch.load_library(str(a.library))
    side = max(4, math.ceil(math.sqrt(a.characters)))
    runs = {}
    for lock in (True, False):
        crowd = motionpatch.Crowd(lib, motionpatch.Layout.grid(side, side, "walkable"), characters=a.characters,
                                  seed=1, foot_lock=lock)
        runs[lock] = simulate_played(crowd, a.seconds)
    result, played = runs[True]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    rig = mp_addon.bake.rig_from_skeleton(bpy.context, result.joint_names, result.parents, result.offsets)
    names, parents, pelvis = list(result.joint_names), result.parents, lib.motion.skeleton.pelvis
    heads = mp_addon.armature.rest_heads(rig, names)
    n, J = a.characters, len(names)
    anchor = far_poses.anchor_path(result.rotations[:n], result.root_positions[:n], parents, heads, pelvis)
    pose, position, heading, used = far_poses.pose_table(played[:n], *anchor, 1)
    lib_rot, lib_pos = far_poses.library_joints(np.asarray(lib.motion.rotations)[used], parents, heads, pelvis)
    shown = far_poses.instanced_joints(lib_pos, pose, position, heading)
    fix = mp_addon.far_correction.fit(result.rotations, np.arange(n), pose, lib_rot, lib_pos, parents, heads,
                                      mp_addon.far_instances.rest_tails(rig, names), pelvis)
    local = mp_addon.far_correction.corrected_joints(lib_pos, pose, fix)
    fixed = placed(far_poses, local, position, heading)
    locked_run = runtime_joints(result, n, J)
    unlocked_run = runtime_joints(runs[False][0], n, J)
    d0 = np.linalg.norm(locked_run - shown, axis=-1) * 100.0  # (C, F, J) cm
    d1 = np.linalg.norm(locked_run - fixed, axis=-1) * 100.0
    legs = leg_joints(parents, lib_pos[0], pelvis)  # a posed frame: Blender world axes, Z up
    locked = np.linalg.norm(locked_run - unlocked_run, axis=-1)[..., legs].max(axis=-1) > 5e-3  # (C, F): 5 mm
    since = since_junction(played[:n])
    print(f"{n} characters x {a.seconds:g} s, {J} joints ({legs.sum()} leg joints), "
          f"{locked.mean() * 100:.1f}% frames where the lock moves a leg 5 mm or more, "
          f"{(since < 10).mean() * 100:.1f}% frames within 10 of a junction")
    print(f"{fix.shapes.shape[0]} correction shapes")
    print(f"{'subset':40s} {'share':>6s} {'p50':>6s} {'p99':>6s} {'max':>6s} | corrected p99 max  (cm)")
    d = d0

    def row(label, mask):
        v, w = d0[mask], d1[mask]
        if v.size:
            print(f"{label:40s} {v.size / d.size * 100:5.1f}% {np.percentile(v, 50):6.2f} "
                  f"{np.percentile(v, 99):6.2f} {v.max():6.2f} | {np.percentile(w, 99):6.2f} {w.max():6.2f}")
    every = np.ones(d.shape, bool)
    leg3 = np.broadcast_to(legs, d.shape)
    near = np.broadcast_to((since < 10)[..., None], d.shape)
    lock3 = np.broadcast_to(locked[..., None], d.shape)
    row("all joints", every)
    row("legs", leg3)
    row("upper body", ~leg3)
    row("within 10 frames of a junction", near)
    row("mid-segment (10+ frames)", ~near)
    row("legs, lock changed them", leg3 & lock3)
    row("legs, no lock", leg3 & ~lock3)
    row("legs, mid-segment, no lock", leg3 & ~lock3 & ~near)
    row("upper body, mid-segment", ~leg3 & ~near)
    row("upper body, near a junction", ~leg3 & near)
    # Against the unlocked runtime: what the far level would miss without the lock.
    du = np.linalg.norm(unlocked_run - shown, axis=-1) * 100.0
    print("pose step / acceleration p99.9 [cm/frame, cm/frame^2] of the anchored joints:")
    # The source takes: the library's own consecutive frames (triples played in a run), anchored.
    p = played[:n]
    run = (p[:, 1:-1] == p[:, :-2] + 1) & (p[:, 2:] == p[:, 1:-1] + 1)
    mid = np.unique(p[:, 1:-1][run])
    _, src = far_poses.library_joints(np.asarray(lib.motion.rotations)[np.concatenate((mid - 1, mid, mid + 1))],
                                      parents, heads, pelvis)
    src = src.reshape(3, len(mid), J, 3).transpose(1, 0, 2, 3)  # (triples, 3 frames, J, 3)
    step, acc = motion_tails(src)
    print(f"  {'source takes':22s} step {step:.2f} accel {acc:.2f}")
    for label, x in (("runtime", locked_run), ("far level before", shown), ("far level corrected", fixed)):
        step, acc = motion_tails(x - x[:, :, pelvis:pelvis + 1])
        print(f"  {label:22s} step {step:.2f} accel {acc:.2f}")
    print(f"against the unlocked runtime: p99 {np.percentile(du, 99):.2f} max {du.max():.2f}; "
          f"mid-segment p99 {np.percentile(du[~near], 99):.2f}")


if __name__ == "__main__":
    bench_bake.run_then_exit(main)
