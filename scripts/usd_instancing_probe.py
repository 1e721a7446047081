#!/usr/bin/env python3
"""Which forms of instanced skinned bodies Blender's USD importer animates
(docs/export.md, "What is written"). Writes a minimal two-character UsdSkel
stage in each form, imports it with bpy.ops.wm.usd_import in a fresh
process per Blender (this Python's bpy, then build/venvs/bpy-*/bin/python),
with Scene Instancing on and off, and prints per form how many armatures
and meshes came in, how many meshes are skinned (an Armature modifier) and
whether a skinned vertex moves between two frames.

    python3 scripts/usd_instancing_probe.py [PYTHON ...]

Forms:
  body       Body instanceable, the skinned mesh in the prototype, skel:skeleton inherited (the export's default)
  bound      the mesh binds a Skeleton inside the instanced prototype; skel:animationSource on the instance
  skelroot   the whole SkelRoot (Skeleton + bound mesh) is the instance, skel:animationSource on the instance prim
  plain      Body a plain (non-instanceable) reference: the export's --no-instancing
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

IMPORT = r"""
import json, sys, bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.usd_import(filepath=sys.argv[1], support_scene_instancing=sys.argv[2] == "on")
scene = bpy.context.scene
meshes = [o for o in bpy.data.objects if o.type == 'MESH']
skinned = [o for o in meshes if any(m.type == 'ARMATURE' and m.object for m in o.modifiers)]
def tip(f):
    scene.frame_set(f)
    dg = bpy.context.evaluated_depsgraph_get()
    return [tuple(round(x, 4) for x in o.evaluated_get(dg).matrix_world @ o.evaluated_get(dg).data.vertices[2].co)
            for o in skinned]
print(json.dumps({"armatures": sum(o.type == 'ARMATURE' for o in bpy.data.objects), "meshes": len(meshes),
                  "skinned": len(skinned), "animated": tip(1) != tip(3)}))
"""


def _skeleton(stage, path):
    from pxr import Gf, UsdSkel, Vt
    sk = UsdSkel.Skeleton.Define(stage, path)
    sk.CreateJointsAttr(["a", "a/b"])
    up = Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 0, 1))
    sk.CreateBindTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(1), up]))
    sk.CreateRestTransformsAttr(Vt.Matrix4dArray([Gf.Matrix4d(1), up]))
    return sk


def _mesh(stage, path, skeleton=None):
    from pxr import Gf, UsdGeom, UsdSkel
    m = UsdGeom.Mesh.Define(stage, path)
    m.CreatePointsAttr([(0, 0, 1), (0.2, 0, 1), (0, 0.2, 1.5), (0, 0, 0.1)])
    m.CreateFaceVertexCountsAttr([3, 3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 0, 1, 3])
    b = UsdSkel.BindingAPI.Apply(m.GetPrim())
    b.CreateJointIndicesPrimvar(False, 1).Set([1, 1, 1, 0])
    b.CreateJointWeightsPrimvar(False, 1).Set([1.0] * 4)
    b.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    if skeleton is not None:
        b.CreateSkeletonRel().SetTargets([skeleton])


def _animation(stage, path, k):
    from pxr import Gf, UsdSkel, Vt
    a = UsdSkel.Animation.Define(stage, path)
    a.CreateJointsAttr(["a", "a/b"])
    a.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2))
    rot, trans = a.CreateRotationsAttr(), a.CreateTranslationsAttr()
    for f in (1, 2, 3):
        bend = Gf.Quatf(Gf.Rotation(Gf.Vec3d(1, 0, 0), 30 * f).GetQuat())
        rot.Set(Vt.QuatfArray([Gf.Quatf(1), bend]), f)
        trans.Set(Vt.Vec3fArray([(2.0 * k, 0.1 * f, 0), (0, 0, 1)]), f)
    return a


def _stage(path):
    from pxr import Usd, UsdGeom
    st = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(st, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(st, 1.0)
    st.SetStartTimeCode(1)
    st.SetEndTimeCode(3)
    st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/Crowd").GetPrim())
    st.CreateClassPrim("/P")
    return st


def write_form(form: str, path) -> None:
    from pxr import UsdGeom, UsdSkel
    st = _stage(path)
    if form == "skelroot":
        root = UsdSkel.Root.Define(st, "/P/Character")
        sk = _skeleton(st, "/P/Character/Skeleton")
        _mesh(st, "/P/Character/Mesh", sk.GetPath())
        UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets([sk.GetPath()])
    else:
        UsdGeom.Xform.Define(st, "/P/Body")
        sk = _skeleton(st, "/P/Body/Skeleton" if form == "bound" else "/P/Skeleton")
        _mesh(st, "/P/Body/Mesh", sk.GetPath() if form == "bound" else None)
    for k in range(2):
        c = f"/Crowd/c{k}"
        if form == "skelroot":
            UsdGeom.Xform.Define(st, c)
            a = _animation(st, f"{c}/Animation", k)
            rig = UsdSkel.Root.Define(st, f"{c}/Rig").GetPrim()
            rig.GetReferences().AddInternalReference("/P/Character")
            UsdSkel.BindingAPI.Apply(rig).CreateAnimationSourceRel().SetTargets([a.GetPath()])
            rig.SetInstanceable(True)
            continue
        root = UsdSkel.Root.Define(st, c)
        a = _animation(st, f"{c}/Animation", k)
        body = UsdGeom.Xform.Define(st, f"{c}/Body").GetPrim()
        body.GetReferences().AddInternalReference("/P/Body")
        body.SetInstanceable(form != "plain")
        if form == "bound":
            UsdSkel.BindingAPI.Apply(body).CreateAnimationSourceRel().SetTargets([a.GetPath()])
        else:
            sk = UsdSkel.Skeleton.Define(st, f"{c}/Skeleton")
            sk.GetPrim().GetReferences().AddInternalReference("/P/Skeleton")
            UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets([sk.GetPath()])
            UsdSkel.BindingAPI.Apply(sk.GetPrim()).CreateAnimationSourceRel().SetTargets([a.GetPath()])
    st.Save()


def main(pythons) -> int:
    pythons = pythons or [sys.executable] + sorted(str(p) for p in (ROOT / "build").glob("venvs/bpy-*/bin/python"))
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'python':40} {'form':9} {'instancing':10} armatures meshes skinned animated")
        for form in ("body", "bound", "skelroot", "plain"):
            stage = Path(tmp) / f"{form}.usda"
            write_form(form, stage)
            for python in pythons:
                for inst in ("on", "off"):
                    proc = subprocess.run([python, "-c", IMPORT, str(stage), inst], capture_output=True,
                                          text=True, timeout=300)
                    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
                    if proc.returncode or not lines:
                        print(f"{python:40} {form:9} {inst:10} failed: {proc.stderr.strip()[-200:]}")
                        continue
                    r = json.loads(lines[-1])
                    print(f"{python[-40:]:40} {form:9} {inst:10} {r['armatures']:9} {r['meshes']:6} "
                          f"{r['skinned']:7} {str(r['animated']):8}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
