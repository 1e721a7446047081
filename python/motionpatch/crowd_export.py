"""Writing crowd results: NumPy .npz and bone-animation textures in OpenEXR.

Animation textures (docs/runtime.md): per output frame one row (row 0 = the
first frame, at the top of the image), per character and joint one column
(column = character * joints + joint; with a pose subset, "character" is the
result's row r, which shows crowd character posed[r]):
  rotations.exr  channels R, G, B, A = quaternion w, x, y, z (joint 0 world,
                 others local, as CrowdResult.rotations)
  positions.exr  one column per character, channels R, G, B = root x, y, z [m]
float32, no compression (motionpatch.exr_image, through the OpenEXR wheel),
plus crowd.json (skeleton, fps, texture layout).

Every output is written whole (motionpatch.files): the .npz through a
temporary renamed into place; the texture folder as one unit (filled as a
temporary folder beside it, then swapped in), so the textures and their
sidecar always come from the same run.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from . import files
from .exr_image import write_exr
from ._core import MotionPatchError

TEXTURE_FORMAT = "motionpatch-crowd-textures"
TEXTURE_VERSION = 1         # every character posed, row r = character r
TEXTURE_VERSION_SUBSET = 2  # a pose subset: crowd.json "posed" names each row's character
TEXTURE_FILES = ("rotations.exr", "positions.exr", "crowd.json")
# Temporaries of those files (left inside an old folder by earlier versions).
_OWN_TEMP = re.compile(r"^\.?(rotations\.exr|positions\.exr|crowd\.json)\.tmp-")


def save_npz(result, path) -> None:
    """The arrays of `result` as .npz. A pose subset adds `posed` (rows,) int32,
    the crowd character of each row, and `characters` (the crowd's size); a
    run posing everybody writes neither (row r = character r), so its file is
    what it always was."""
    if result.rotations is None or result.root_positions is None:
        raise MotionPatchError("save_npz: the result has no poses (stepped with poses=False)")
    arrays = dict(rotations=result.rotations, root_positions=result.root_positions, fps=np.float64(result.fps),
                  joint_names=np.array(result.joint_names), parents=result.parents, offsets=result.offsets,
                  start_frame=np.int64(result.start_frame), stats=np.array(json.dumps(result.stats)))
    if result.posed is not None:
        arrays.update(posed=_posed_rows(result), characters=np.int64(result.characters))
    if getattr(result, "styles", None) is not None:  # only crowds with style weights (older files stay as they were)
        arrays.update(styles=np.asarray(result.styles, np.int32), style_names=np.array(result.style_names))
    with files.temp_file(path, ".npz") as tmp:  # the suffix keeps np.savez from appending one
        np.savez(tmp, **arrays)


def _posed_rows(result) -> np.ndarray:
    """result.posed, checked against the arrays it describes."""
    posed = np.asarray(result.posed, np.int32)
    if posed.ndim != 1 or posed.size != result.rotations.shape[0] or posed.size != result.root_positions.shape[0]:
        raise MotionPatchError(f"the result's posed list has {posed.size} entries for "
                               f"{result.rotations.shape[0]} rows of poses")
    return posed


def check_texture_folder(folder: Path) -> None:
    """The folder is replaced as a whole, so it may hold only a texture set."""
    if not folder.is_dir():
        return
    try:
        others = sorted(e.name for e in folder.iterdir() if e.name not in TEXTURE_FILES and not _OWN_TEMP.match(e.name))
    except OSError as e:
        raise MotionPatchError(f"{folder}: cannot list the texture folder: {e.strerror}") from None
    if others:
        shown = ", ".join(others[:5]) + (", ..." if len(others) > 5 else "")
        raise MotionPatchError(f"{folder}: the texture folder is replaced as a whole but also holds {shown}; "
                               "give a new or an empty folder (or one holding only a texture set)")


def write_textures(result, folder) -> dict:
    """Write rotations.exr, positions.exr and crowd.json into `folder`; returns the sidecar dict."""
    if result.rotations is None or result.root_positions is None:
        raise MotionPatchError("write_textures: the result has no poses (stepped with poses=False)")
    folder = Path(folder)
    n, frames, joints, _ = result.rotations.shape
    if frames == 0:
        raise MotionPatchError("write_textures: no frames to write")
    if n == 0:
        raise MotionPatchError("write_textures: no characters were posed (poses_for was empty)")
    check_texture_folder(folder)
    sidecar = _sidecar(result, n, frames, joints)
    rot = np.ascontiguousarray(result.rotations.transpose(1, 0, 2, 3).reshape(frames, n * joints, 4))
    pos = np.ascontiguousarray(result.root_positions.transpose(1, 0, 2))
    attrs = {"motionpatch": TEXTURE_FORMAT}
    with files.temp_folder(folder) as tmp:
        write_exr(Path(tmp) / "rotations.exr", rot, ["R", "G", "B", "A"], attrs)
        write_exr(Path(tmp) / "positions.exr", pos, ["R", "G", "B"], attrs)
        files.write_text(Path(tmp) / "crowd.json", json.dumps(sidecar, indent=1))
    return sidecar


def _sidecar(result, n: int, frames: int, joints: int) -> dict:
    # A subset is version 2, with "posed" (the crowd character of each row)
    # and "crowd_characters": a reader of version 1 that checks the version
    # refuses it rather than take row r for character r. Everybody posed:
    # version 1, unchanged.
    subset = result.posed is not None
    row_of_posed = " (character = row of posed)" if subset else ""
    doc = {
        "format": TEXTURE_FORMAT,
        "version": TEXTURE_VERSION_SUBSET if subset else TEXTURE_VERSION,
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
                          "column": "character * joints + joint" + row_of_posed,
                          "row": "frame - start_frame (row 0 = top)",
                          "joint_0": "world orientation, Blender axes (Z up)",
                          "other_joints": "local, parent-relative, skeleton frames"},
            "positions": {"file": "positions.exr", "width": n, "height": frames,
                          "channels": {"R": "x", "G": "y", "B": "z"},
                          "column": "character" + row_of_posed, "row": "frame - start_frame (row 0 = top)",
                          "meaning": "joint 0 world position, Blender axes, metres"},
        },
        "pixel_type": "float32",
        "compression": "none",
    }
    if subset:
        doc["posed"] = _posed_rows(result).tolist()
        doc["crowd_characters"] = result.characters
    return doc
