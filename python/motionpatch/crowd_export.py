"""Writing crowd results: NumPy .npz and bone-animation textures in OpenEXR.

Animation textures (docs/runtime.md): per output frame one row (row 0 = the
first frame, at the top of the image), per character and joint one column
(column = character * joints + joint):
  rotations.exr  channels R, G, B, A = quaternion w, x, y, z (joint 0 world,
                 others local, as CrowdResult.rotations)
  positions.exr  one column per character, channels R, G, B = root x, y, z [m]
float32, no compression, plus crowd.json (skeleton, fps, texture layout).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from . import _core
from ._core import MotionPatchError

TEXTURE_FORMAT = "motionpatch-crowd-textures"
TEXTURE_VERSION = 1


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def save_npz(result, path) -> None:
    if result.rotations is None or result.root_positions is None:
        raise MotionPatchError("save_npz: the result has no poses (stepped with poses=False)")
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}.npz")
    np.savez(tmp, rotations=result.rotations, root_positions=result.root_positions, fps=np.float64(result.fps),
             joint_names=np.array(result.joint_names), parents=result.parents, offsets=result.offsets,
             start_frame=np.int64(result.start_frame), stats=np.array(json.dumps(result.stats)))
    os.replace(tmp, path)


def write_textures(result, folder) -> dict:
    """Write rotations.exr, positions.exr and crowd.json into `folder`; returns the sidecar dict."""
    if result.rotations is None or result.root_positions is None:
        raise MotionPatchError("write_textures: the result has no poses (stepped with poses=False)")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n, frames, joints, _ = result.rotations.shape
    if frames == 0:
        raise MotionPatchError("write_textures: no frames to write")
    rot = np.ascontiguousarray(result.rotations.transpose(1, 0, 2, 3).reshape(frames, n * joints, 4))
    pos = np.ascontiguousarray(result.root_positions.transpose(1, 0, 2))
    attrs = {"motionpatch": TEXTURE_FORMAT}
    _core.write_exr(str(folder / "rotations.exr"), rot, ["R", "G", "B", "A"], attrs)
    _core.write_exr(str(folder / "positions.exr"), pos, ["R", "G", "B"], attrs)
    sidecar = {
        "format": TEXTURE_FORMAT,
        "version": TEXTURE_VERSION,
        "fps": result.fps,
        "frames": frames,
        "start_frame": result.start_frame,
        "characters": n,
        "joints": joints,
        "skeleton": {
            "joint_names": list(result.joint_names),
            "parents": [int(p) for p in result.parents],
            "offsets": np.asarray(result.offsets, float).round(7).tolist(),
            "units": "metres",
        },
        "textures": {
            "rotations": {"file": "rotations.exr", "width": n * joints, "height": frames,
                          "channels": {"R": "w", "G": "x", "B": "y", "A": "z"},
                          "column": "character * joints + joint", "row": "frame - start_frame (row 0 = top)",
                          "joint_0": "world orientation, Blender axes (Z up)",
                          "other_joints": "local, parent-relative, skeleton frames"},
            "positions": {"file": "positions.exr", "width": n, "height": frames,
                          "channels": {"R": "x", "G": "y", "B": "z"},
                          "column": "character", "row": "frame - start_frame (row 0 = top)",
                          "meaning": "joint 0 world position, Blender axes, metres"},
        },
        "pixel_type": "float32",
        "compression": "none",
    }
    _atomic_write_text(folder / "crowd.json", json.dumps(sidecar, indent=1))
    return sidecar
