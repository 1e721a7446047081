"""Oracles for USD stages, with no MotionPatch code in between: USD's own
UsdSkel (a character's joint world positions and skinned points, by
SkeletonQuery and SkinningQuery), USD's validators, and Blender's USD
importer in a fresh process (usd_blender_oracle.py) for this Python's bpy
and the other Blenders' venvs."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

TESTS_DIR = Path(__file__).resolve().parent


def blender_read_back(stage, frames, tmp_path, python=sys.executable) -> dict:
    """usd_blender_oracle.py's arrays for `stage` at `frames` (bone heads, skinned vertices...)."""
    out = Path(tmp_path) / "blender_read_back.npz"
    proc = subprocess.run([python, str(TESTS_DIR / "usd_blender_oracle.py"), str(stage), str(out),
                           *map(str, frames)], capture_output=True, text=True, timeout=900, env=dict(os.environ))
    if proc.returncode != 0:
        raise RuntimeError(f"Blender USD oracle failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    return dict(np.load(out))


def blender_pythons() -> list:
    """This Python's bpy, then the other Blenders' venvs scripts/bpy-venv made (when present)."""
    build = Path(os.environ.get("MP_BUILD_ROOT", TESTS_DIR.parent / "build"))
    return [sys.executable] + sorted(str(p) for p in build.glob("venvs/bpy-*/bin/python"))


def validation_errors(path) -> list:
    """(name, message) of every error all of USD's registered validators report on the stage."""
    from pxr import Usd, UsdValidation
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(Usd.Stage.Open(str(path)))
    return [(e.GetName(), e.GetMessage()) for e in errors]


def joints_and_points(stage_path, c, times):
    """Character c's joint world positions (T, J, 3) and skinned points (T, V, 3), by USD's own UsdSkel."""
    from pxr import Usd, UsdGeom, UsdSkel, Vt
    stage = Usd.Stage.Open(str(stage_path))
    root = UsdSkel.Root(stage.GetPrimAtPath(f"/Crowd/c{c:06d}"))
    cache = UsdSkel.Cache()
    cache.Populate(root, Usd.TraverseInstanceProxies())
    binding = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())[0]
    query = cache.GetSkelQuery(binding.GetSkeleton())
    skinning = binding.GetSkinningTargets()[0]
    joints, points = [], []
    for t in times:
        world = query.ComputeJointWorldTransforms(UsdGeom.XformCache(t))
        joints.append([np.array(m)[3, :3] for m in world])
        skel_xf = query.ComputeSkinningTransforms(t)
        pts = Vt.Vec3fArray(UsdGeom.Mesh(skinning.GetPrim()).GetPointsAttr().Get(t))
        assert skinning.ComputeSkinnedPoints(skel_xf, pts, t)
        points.append(np.array(pts))
    return np.array(joints), np.array(points)
