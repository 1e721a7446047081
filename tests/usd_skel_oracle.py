"""USD's own UsdSkel as an oracle: a character's joint world positions and
skinned points as pxr computes them (SkeletonQuery, SkinningQuery), with no
MotionPatch code in between."""
from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel, Vt


def joints_and_points(stage_path, c, times):
    """Character c's joint world positions (T, J, 3) and skinned points (T, V, 3), by USD's own UsdSkel."""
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
