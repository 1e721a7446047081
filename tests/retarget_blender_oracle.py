"""Blender as the oracle for pose-bone rotations, run in its own process.

    python retarget_blender_oracle.py IN.npz OUT.npz

IN.npz: path (BVH), frames (core frame indices), and optionally quats
(len(frames) x bones x 4) / locs (len(frames) x bones x 3) in the armature's
bone order. The script imports the BVH with Blender's importer
(rotate_mode='QUATERNION', other options default) and records, in armature
space: bone names, parent indices, head_local, tail_local, matrix_local, edit-bone
rolls, and
at Blender frame core_frame + 1 every pose bone's rotation_quaternion and
location. With quats/locs given it then clears the animation, sets those pose
values frame by frame and records the resulting pose-bone heads (armature
space) — what a user's rig would show.
"""
from __future__ import annotations

import sys

import numpy as np


def main() -> int:
    src = np.load(sys.argv[1], allow_pickle=False)
    import bpy  # noqa: E402

    bpy.ops.wm.read_factory_settings(use_empty=True)
    res = bpy.ops.import_anim.bvh(filepath=str(src["path"]), rotate_mode="QUATERNION")
    if res != {"FINISHED"}:
        raise RuntimeError(f"import failed: {res}")
    ob = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"][0]
    bones = ob.data.bones
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    out = {
        "names": np.array(names),
        "parents": np.array([index[b.parent.name] if b.parent else -1 for b in bones]),
        "heads": np.array([tuple(b.head_local) for b in bones]),
        "tails": np.array([tuple(b.tail_local) for b in bones]),
        "matrices": np.array([[list(r) for r in b.matrix_local] for b in bones]),
    }
    bpy.context.view_layer.objects.active = ob
    bpy.ops.object.mode_set(mode="EDIT")
    rolls = {b.name: b.roll for b in ob.data.edit_bones}
    bpy.ops.object.mode_set(mode="OBJECT")
    out["rolls"] = np.array([rolls[n] for n in names])
    frames = [int(f) for f in src["frames"]]
    scene = bpy.context.scene
    pbs = [ob.pose.bones[n] for n in names]
    q, l = [], []
    for f in frames:
        scene.frame_set(f + 1)
        q.append([tuple(pb.rotation_quaternion) for pb in pbs])
        l.append([tuple(pb.location) for pb in pbs])
    out["quats"] = np.array(q)
    out["locs"] = np.array(l)
    if "quats" in src.files:
        ob.animation_data_clear()
        heads = []
        for k in range(len(frames)):
            for j, pb in enumerate(pbs):
                pb.rotation_mode = "QUATERNION"
                pb.rotation_quaternion = tuple(src["quats"][k, j])
                pb.location = tuple(src["locs"][k, j])
            bpy.context.view_layer.update()
            heads.append([tuple(pb.head) for pb in pbs])
        out["applied_heads"] = np.array(heads)
    np.savez(sys.argv[2], **out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
