"""Blender's own BVH importer as an oracle, run in a separate process.

    python blender_bvh_oracle.py OUT.npz < jobs.json

jobs.json is a list of {"path": str, "frames": [core frame indices] or null
(every frame)}. For each file the script resets Blender
(read_factory_settings(use_empty=True)), imports the file with
bpy.ops.import_anim.bvh and its DEFAULT options, and records every pose bone
head in world space (ob.matrix_world @ pb.head) at Blender frame
core_frame + 1 (the importer keys BVH frame 0 at frame_start=1). OUT.npz
holds, per job index i: names_i (bone names), frames_i, heads_i
(frames x bones x 3), seconds_i (import time).

A separate process keeps bpy's global state away from pytest and lets the
caller time Blender without our module loaded.
"""
from __future__ import annotations

import json
import sys
import time


def import_and_sample(bpy, path: str, frames):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    t0 = time.perf_counter()
    result = bpy.ops.import_anim.bvh(filepath=path)
    seconds = time.perf_counter() - t0
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: Blender's importer returned {result}")
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        raise RuntimeError(f"{path}: expected one armature, found {len(arms)}")
    ob = arms[0]
    if frames is None:
        lo, hi = ob.animation_data.action.frame_range
        frames = list(range(int(round(hi - lo)) + 1))
    names = [pb.name for pb in ob.pose.bones]
    heads = []
    scene = bpy.context.scene
    for f in frames:
        scene.frame_set(f + 1)
        mw = ob.matrix_world
        heads.append([tuple(mw @ pb.head) for pb in ob.pose.bones])
    return names, frames, heads, seconds


def main() -> int:
    import numpy as np

    out = sys.argv[1]
    jobs = json.load(sys.stdin)
    import bpy  # noqa: E402  (after argument parsing: bpy is slow to import)

    arrays = {}
    for i, job in enumerate(jobs):
        names, frames, heads, seconds = import_and_sample(bpy, job["path"], job.get("frames"))
        arrays[f"names_{i}"] = np.array(names)
        arrays[f"frames_{i}"] = np.array(frames, dtype=np.int64)
        arrays[f"heads_{i}"] = np.array(heads, dtype=np.float64)
        arrays[f"seconds_{i}"] = np.array(seconds)
    np.savez(out, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main())
