"""Blender's own USD importer as an oracle (run in a fresh process: bpy
keeps one scene per process). Usage: usd_blender_oracle.py STAGE OUT.npz FRAME...

Imports STAGE with bpy.ops.wm.usd_import (default options), then at each
frame writes the evaluated world head of every pose bone of every imported
armature. Armatures are identified by their parent object (the character's
SkelRoot, "c000012" -> character 12). Also records the scene's frame range."""
import sys

import bpy
import numpy as np


def main(stage: str, out: str, frames: list) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if bpy.ops.wm.usd_import(filepath=stage) != {'FINISHED'}:
        raise SystemExit(f"usd_import failed on {stage}")
    scene = bpy.context.scene
    arms = sorted((int(o.parent.name[1:]), o) for o in bpy.data.objects
                  if o.type == 'ARMATURE' and o.parent is not None and o.parent.name.startswith("c"))
    names = [pb.name for pb in arms[0][1].pose.bones]
    heads = np.zeros((len(frames), len(arms), len(names), 3))
    for i, f in enumerate(frames):
        scene.frame_set(f)
        for k, (_, ob) in enumerate(arms):
            m = ob.matrix_world
            heads[i, k] = [tuple(m @ ob.pose.bones[n].head) for n in names]
    skinned = sum(1 for o in bpy.data.objects if o.type == 'MESH' and any(
        md.type == 'ARMATURE' and md.object is not None for md in o.modifiers))
    np.savez(out, heads=heads, characters=np.array([c for c, _ in arms]), names=np.array(names),
             frame_range=np.array([scene.frame_start, scene.frame_end]), skinned=np.int64(skinned))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [int(x) for x in sys.argv[3:]])
