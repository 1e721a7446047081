#!/usr/bin/env python3
"""Benchmark of the crowd bake (bpy wheel): bulk foreach_set keys vs
pose_bone.keyframe_insert, 100 characters x 300 frames end to end, and the
.blend size with the size options. Prints a table; no asserts.

    PYTHONPATH=build-dev/<name>/pkg python scripts/bench_bake.py [--characters 100 --frames 300]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def addon():
    tmp = tempfile.mkdtemp(prefix="mp_addon_")
    os.symlink(REPO / "blender_addon", Path(tmp) / "motion_patches")
    sys.path.insert(0, tmp)
    import motion_patches
    import motion_patches.bake  # noqa: F401
    import motion_patches.body_mesh  # noqa: F401
    motion_patches.register()
    return motion_patches


def crowd_arrays(db, characters, frames):
    """A Database's motion in the crowd output convention, repeated with
    offsets (looping the take when it is shorter than `frames`)."""
    wr = np.asarray(db.world_rotations(True))
    wp = np.asarray(db.world_positions(True))
    idx = np.arange(frames) % db.frame_count
    rot = np.repeat(np.asarray(db.local_rotations, np.float32)[idx][None], characters, 0)
    rot[:, :, 0] = wr[idx, 0]
    pos = np.repeat(wp[idx, 0][None], characters, 0).astype(np.float32)
    pos[:, :, 0] += np.arange(characters)[:, None] * 1.0
    return rot, pos


def bake(ctx, mp_addon, db, rot, pos, **options):
    bake_mod = mp_addon.bake
    bake_mod.clear_crowd(ctx.scene)
    rig = bake_mod.rig_from_skeleton(ctx, db.joint_names, db.parents, db.skeleton.offsets)
    motion = bake_mod.CrowdMotion(rot, pos, db.fps, list(db.joint_names))
    t = time.perf_counter()
    stats = bake_mod.bake_crowd(ctx, motion, rig, bake_mod.BakeOptions(**options),
                                body=mp_addon.body_mesh.build_body_mesh(rig))
    return time.perf_counter() - t, stats


def insert_keys(ctx, mp_addon, db, rot, pos):
    """The slow way, for comparison: one keyframe_insert per channel and frame."""
    import bpy
    bake_mod = mp_addon.bake
    bake_mod.clear_crowd(ctx.scene)
    rig = bake_mod.rig_from_skeleton(ctx, db.joint_names, db.parents, db.skeleton.offsets)
    motion = bake_mod.CrowdMotion(rot, pos, db.fps, list(db.joint_names))
    quats, locs = bake_mod.crowd_pose_channels(motion, rig, list(db.joint_names))
    t = time.perf_counter()
    keys = 0
    root = db.joint_names[0]
    for c in range(rot.shape[0]):
        ob = bpy.data.objects.new(f"insert_{c}", rig)
        ctx.scene.collection.objects.link(ob)
        ctx.view_layer.update()
        for f in range(rot.shape[1]):
            for j, name in enumerate(db.joint_names):
                pb = ob.pose.bones[name]
                pb.rotation_quaternion = quats[c, f, j]
                pb.keyframe_insert("rotation_quaternion", frame=f + 1)
                keys += 4
            pb = ob.pose.bones[root]
            pb.location = locs[c, f]
            pb.keyframe_insert("location", frame=f + 1)
            keys += 3
    return time.perf_counter() - t, keys


def blend_size(path, compress):
    import bpy
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=compress)
    return os.path.getsize(path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--characters", type=int, default=100)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--small", type=int, nargs=2, default=(4, 100), metavar=("C", "F"),
                    help="characters and frames of the keyframe_insert comparison")
    a = ap.parse_args(argv)
    import bpy
    import motionpatch
    mp_addon = addon()
    db = motionpatch.load_bvh(motionpatch.shared_mocap_dir() / "sfu_motionviewer/HopOverObstacle001.bvh",
                              scale=0.0254)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    ctx = bpy.context
    rows = []
    c, f = a.small
    rot, pos = crowd_arrays(db, c, f)
    t_ins, k_ins = insert_keys(ctx, mp_addon, db, rot, pos)
    rows.append((f"keyframe_insert {c} x {f}", k_ins, t_ins, ""))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    t_b, s_b = bake(bpy.context, mp_addon, db, rot, pos)
    rows.append((f"bulk bake {c} x {f}", s_b.keys, t_b, ""))
    tmp = Path(tempfile.mkdtemp(prefix="mp_bench_"))
    for label, opts in (("bulk bake", {}), ("bulk, still tol 1e-5", {"tolerance": 1e-5}),
                        ("bulk, frame step 2 + tol", {"frame_step": 2, "tolerance": 1e-5})):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        rot, pos = crowd_arrays(db, a.characters, a.frames)
        t, s = bake(bpy.context, mp_addon, db, rot, pos, **opts)
        raw = blend_size(tmp / "raw.blend", False)
        comp = blend_size(tmp / "comp.blend", True)
        rows.append((f"{label} {a.characters} x {a.frames}", s.keys, t,
                     f"{raw / 1e6:.1f} MB / {comp / 1e6:.1f} MB zstd ({raw / max(s.keys, 1):.0f} B/key)"))
    print(f"{'case':44s} {'keys':>10s} {'seconds':>8s} {'keys/s':>11s}  .blend (raw / compressed)")
    for label, keys, t, size in rows:
        print(f"{label:44s} {keys:10d} {t:8.3f} {keys / t:11.0f}  {size}")
    print(f"bulk / keyframe_insert speed-up: {(rows[1][1] / rows[1][2]) / (rows[0][1] / rows[0][2]):.0f}x")


if __name__ == "__main__":
    # The bpy wheel can hang in its exit handlers (seen after an uncaught
    # exception); flush and leave with os._exit so the exit code always arrives.
    code = 0
    try:
        main()
    except BaseException:
        import traceback
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
