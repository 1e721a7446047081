"""Blender is the oracle for pose-bone rotations: pose_bone_basis reproduces
what Blender's BVH importer keys, and a Target made from an armature's edit
bones plays retargeted motion on that armature where the core says it is."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionpatch
from motionpatch import retargeting as rt
from bvh_reference import plain_copy
from retarget_fixtures import BANDAI_WALK, DAZ_05_20, MB_01_01

ORACLE = Path(__file__).resolve().parents[1] / "retarget_blender_oracle.py"


def run_blender(tmp_path, bvh, frames, quats=None, locs=None):
    pytest.importorskip("bpy")
    inp, out = tmp_path / "in.npz", tmp_path / "out.npz"
    extra = {} if quats is None else {"quats": quats, "locs": locs}
    np.savez(inp, path=str(plain_copy(bvh, tmp_path / "plain")), frames=np.asarray(frames), **extra)
    proc = subprocess.run([sys.executable, str(ORACLE), str(inp), str(out)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dict(np.load(out))


def test_pose_bone_basis_matches_blender_importer(mocap_dir, tmp_path):
    path = mocap_dir / MB_01_01
    db = motionpatch.load_bvh(path)
    n = db.frame_count  # the sample's copy is cut to 720 frames
    frames = [0, n // 5, n - 1]
    z = run_blender(tmp_path, path, frames)
    assert list(z["names"]) == db.joint_names
    q, loc = rt.pose_bone_basis(db, z["matrices"])
    dot = np.abs((q[frames] * z["quats"]).sum(-1))
    assert np.abs(dot - 1).max() < 1e-6
    assert np.abs(loc[frames] - z["locs"]).max() < 1e-4


def test_armature_target_plays_in_blender(mocap_dir, tmp_path):
    # The "user's rig": the Daz skeleton as Blender's importer builds it
    # (armature space, Z up, bones with the importer's own rolls).
    rig = mocap_dir / DAZ_05_20
    z = run_blender(tmp_path, rig, [0])
    names = [str(n) for n in z["names"]]
    target = rt.target_from_armature(names, z["parents"], z["heads"], z["tails"], z["matrices"])
    assert target.roles["left_thigh"] == "lThigh"
    # Rolls instead of matrices: Blender's own bone matrices are rebuilt.
    from_rolls = rt.target_from_armature(names, z["parents"], z["heads"], z["tails"], rolls=z["rolls"])
    assert np.abs(from_rolls.rest_matrices[:, :3, :3] - target.rest_matrices[:, :3, :3]).max() < 1e-5
    assert np.abs(from_rolls.rest_matrices[:, :3, 3] - target.rest_matrices[:, :3, 3]).max() < 1e-4
    src = motionpatch.load_bvh(mocap_dir / BANDAI_WALK)
    out = rt.retarget(src, target, foot_ik=True)
    frames = [0, 40, 120]
    q, loc = target.pose_bone_basis(out)
    order = [target.joint_names.index(n) for n in names]  # Blender bone order
    applied = run_blender(tmp_path, rig, frames, q[frames][:, order], loc[frames][:, order])["applied_heads"]
    ours = out.world_positions(z_up=True)[frames][:, order]
    scale = np.ptp(ours[..., 2])
    assert np.abs(applied - ours).max() < 1e-4 * scale, np.abs(applied - ours).max()
