#!/usr/bin/env python3
"""Benchmark of the crowd bake onto a user's rig (bpy wheel): N characters x
F frames of real Bandai Namco takes (the library skeleton, in the crowd
runtime's output convention) baked onto the library's own armature (direct
bake, the baseline) and retargeted onto two user rigs (the CMU MotionBuilder
skeleton through Blender's BVH importer; a Mixamo-style rig as FBX imports
leave it). Prints a table; no asserts.

    PYTHONPATH=build-dev/<name>/pkg python scripts/bench_addon_retarget.py [--characters 50 --frames 300]
"""
from __future__ import annotations

import motionpatch

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--characters", type=int, default=50)
    ap.add_argument("--frames", type=int, default=300)
    args = ap.parse_args()

    import motionpatch
    from addon_fixtures import bpy, registered_addon
    import addon_retarget_fixtures as fx
    registered_addon()
    from motion_patches import bake as bake_mod, retarget_rig

    mocap = motionpatch.shared_mocap_dir()
    folder = mocap / "bandai_namco" / "dataset-2" / "walk"
    files = motionpatch.take_files(folder, "*.bvh")[:args.characters]
    dbs = [motionpatch.load_bvh(files[c % len(files)], scale=0.01) for c in range(args.characters)]
    crowd = fx.crowd_from_takes(dbs, args.frames, spacing=1.0)
    motion, sk = crowd["motion"], crowd["skeleton"]
    ctx = bpy.context
    C, F = args.characters, args.frames
    print(f"{C} characters x {F} frames of Bandai walks (22 joints), bpy {bpy.app.version_string}; "
          "wall clock on a shared 2-core machine")
    print(f"{'character rig':34s} {'bones':>5s} {'retarget s':>10s} {'bake s':>7s} {'total s':>8s} "
          f"{'keys':>9s} {'keys/s':>9s} {'curves/char':>11s}")

    def row(label, bones, t_rt, t_bake, stats):
        total = t_rt + t_bake
        print(f"{label:34s} {bones:5d} {t_rt:10.2f} {t_bake:7.2f} {total:8.2f} {stats.keys:9d} "
              f"{stats.keys / total:9.0f} {stats.curves // max(1, stats.objects):11d}")

    for tolerance in (0.0, 1e-5):
        opts = bake_mod.BakeOptions(tolerance=tolerance)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        rig = bake_mod.rig_from_skeleton(ctx, sk.joint_names, sk.parents, sk.offsets)
        t = time.perf_counter()
        stats = bake_mod.bake_crowd(ctx, motion, rig, opts)
        row(f"library armature (direct), tol {tolerance:g}", len(sk.joint_names), 0.0, time.perf_counter() - t, stats)
        for name, make in (("CMU MB 05_20 (Blender import)", lambda: fx.cmu_rig(ctx, mocap)),
                           ("Mixamo-style (FBX-like)", lambda: fx.mixamo_rig(ctx))):
            bpy.ops.wm.read_factory_settings(use_empty=True)
            user = make()
            t = time.perf_counter()
            ch = retarget_rig.retarget_crowd(motion, sk, user)
            t_rt = time.perf_counter() - t
            t = time.perf_counter()
            stats = bake_mod.bake_channels(ctx, user.data, ch.names, ch.quats, ch.locs, opts, loc_mask=ch.loc_mask,
                                           rot_mask=ch.rot_mask, object_matrix=ch.object_matrix)
            row(f"{name}, tol {tolerance:g}", len(ch.names), t_rt, time.perf_counter() - t, stats)
    # Where the retarget step's time goes, on the Mixamo-style rig.
    bpy.ops.wm.read_factory_settings(use_empty=True)
    user = fx.mixamo_rig(ctx)
    target = retarget_rig.armature_target(user)
    m = motionpatch.auto_mapping(sk, target)
    t0 = time.perf_counter()
    db = retarget_rig.crowd_database(motion, sk)
    t1 = time.perf_counter()
    out = motionpatch.retarget(db, target, m)
    t2 = time.perf_counter()
    motionpatch.retargeting.pose_channels(out, target)
    t3 = time.perf_counter()
    target.pose_bone_basis(out)
    t4 = time.perf_counter()
    print(f"retarget step (Mixamo-style): crowd -> Database {t1 - t0:.2f} s, core retarget {t2 - t1:.2f} s "
          f"({C * F / (t2 - t1):.0f} frames/s), pose channels {t3 - t2:.2f} s "
          f"(Target.pose_bone_basis, same numbers: {t4 - t3:.2f} s)")
    foot_sliding(ctx, fx, crowd, bake_mod, retarget_rig, characters=min(C, 6), frames=min(F, 200))
    return 0


def foot_sliding(ctx, fx, crowd, bake_mod, retarget_rig, characters, frames):
    """Mean horizontal ankle speed [m/s] during the library motion's foot
    contacts, measured on Blender's evaluated pose of the baked rig."""
    import motionpatch
    import bpy
    names, pos, fps = crowd["names"], crowd["positions"], crowd["motion"].fps
    sub = bake_mod.CrowdMotion(np.asarray(crowd["motion"].rotations)[:characters, :frames],
                               np.asarray(crowd["motion"].root_positions)[:characters, :frames], fps, names)
    roles, _ = motionpatch.find_roles(crowd["skeleton"])
    leg = fx.library_leg(crowd)
    ankles = [names.index(roles[f"{s}_foot"]) for s in ("left", "right")]
    contacts = [[motionpatch._core.foot_contacts(pos[c, :frames], a, 0.0, fps, leg, 2, 0.06, 0.5, 0.05)
                 for a in ankles] for c in range(characters)]

    def speed(track, c, side):  # track: frames x 3 world positions
        v = np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1) * fps
        flags = contacts[c][side][1:] & contacts[c][side][:-1]
        return v[flags].sum(), int(flags.sum())

    src = [speed(pos[c, :frames, ankles[s]], c, s) for c in range(characters) for s in (0, 1)]
    print(f"\nfoot sliding during the library motion's contacts ({characters} characters x {frames} frames, "
          f"{sum(n for _, n in src)} contact frames); source ankle {sum(v for v, _ in src) / sum(n for _, n in src):.4f} m/s")
    print(f"{'rig, root path, foot IK':44s} {'leg ratio':>9s} {'ankle m/s':>9s}")
    for label, opts in (("PATH, IK off", dict(root_path='PATH')), ("PATH, IK on", dict(root_path='PATH', foot_ik=True)),
                        ("STRIDE, IK off", dict(root_path='STRIDE')),
                        ("STRIDE, IK on", dict(root_path='STRIDE', foot_ik=True))):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        rig = fx.mixamo_rig(ctx)
        ch, _ = fx.bake_onto(ctx, {"motion": sub, "skeleton": crowd["skeleton"]}, rig, **opts)
        m = ch.report.mapping
        bones = [m.target_roles[f"{s}_foot"] for s in ("left", "right")]
        chars = fx.characters()
        tracks = np.empty((characters, 2, frames, 3))
        for f in range(frames):
            ctx.scene.frame_set(f + 1)
            for c, ob in enumerate(chars):
                heads = fx.evaluated_heads(ctx, ob)
                tracks[c, :, f] = [heads[b] for b in bones]
        got = [speed(tracks[c, s], c, s) for c in range(characters) for s in (0, 1)]
        print(f"{'Mixamo-style, ' + label:44s} {ch.leg_ratio:9.3f} {sum(v for v, _ in got) / sum(n for _, n in got):9.4f}")


if __name__ == "__main__":
    code = 1
    try:
        code = main()
    finally:
        sys.stdout.flush()
        os._exit(code)  # the bpy wheel hangs in its exit handlers with the add-on registered
