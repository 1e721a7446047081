"""Blender's own USD importer as an oracle (run in a fresh process: bpy
keeps one scene per process). Usage: usd_blender_oracle.py STAGE OUT.npz FRAME...

Imports STAGE with bpy.ops.wm.usd_import (default options), then at each
frame writes the evaluated world head of every pose bone of every imported
armature. Armatures are identified by their parent object (the character's
SkelRoot, "c000012" -> character 12). Also records the scene's frame range,
per armature its bone names and heads (names_K, heads_K: the K-th character
in index order; characters of a character set have different bones), and
the evaluated world vertices of every skinned mesh (verts_C_MESH: frames x
vertices x 3, C the character its SkelRoot names, MESH the prim name)."""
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
    same = all(sorted(pb.name for pb in ob.pose.bones) == sorted(names) for _, ob in arms)
    heads = np.zeros((len(frames), len(arms) if same else 0, len(names), 3))  # all armatures alike only
    for i, f in enumerate(frames):
        scene.frame_set(f)
        for k, (_, ob) in enumerate(arms if same else ()):
            m = ob.matrix_world
            heads[i, k] = [tuple(m @ ob.pose.bones[n].head) for n in names]
    skinned = [o for o in bpy.data.objects if o.type == 'MESH' and any(
        md.type == 'ARMATURE' and md.object is not None for md in o.modifiers)]
    per = {}
    for k, (_, ob) in enumerate(arms):
        bones = [pb.name for pb in ob.pose.bones]
        per[f"names_{k}"] = np.array(bones)
        per[f"heads_{k}"] = np.zeros((len(frames), len(bones), 3))
    for i, f in enumerate(frames):
        scene.frame_set(f)
        dg = bpy.context.evaluated_depsgraph_get()
        for k, (_, ob) in enumerate(arms):
            m = ob.matrix_world
            per[f"heads_{k}"][i] = [tuple(m @ pb.head) for pb in ob.pose.bones]
        for o in skinned:
            ev = o.evaluated_get(dg)
            mesh = ev.to_mesh()
            key = f"verts_{_character_of(o)}_{o.name.split('.')[0]}"
            per.setdefault(key, np.zeros((len(frames), len(mesh.vertices), 3)))[i] = [
                tuple(ev.matrix_world @ v.co) for v in mesh.vertices]
            ev.to_mesh_clear()
    np.savez(out, heads=heads, characters=np.array([c for c, _ in arms]), names=np.array(names),
             frame_range=np.array([scene.frame_start, scene.frame_end]), skinned=np.int64(len(skinned)), **per)


def _character_of(ob) -> int:
    """The character index of the SkelRoot "cNNNNNN" above `ob` (-1: none)."""
    p = ob.parent
    while p is not None:
        if p.name.startswith("c") and p.name[1:].isdigit():
            return int(p.name[1:])
        p = p.parent
    return -1


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], [int(x) for x in sys.argv[3:]])
