"""BVH files written for the io room's tests (other rooms may use them too):
a database turned into a Z-up file, and a hand-written stick figure whose
proportions the unit guesser can be asked about."""
from __future__ import annotations

import numpy as np

from motionpatch import _core


def write_z_up(db: _core.Database, path, scale: float) -> None:
    """db (root joint at the Hips, OFFSET 0) written as a Z-up BVH: the root
    turned +90 degrees about X, so file Y (up) becomes Z."""
    z_up = db.copy()
    rot = z_up.local_rotations  # NumPy views of the buffers
    trans = z_up.local_translations
    q = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = np.moveaxis(rot[:, 0].copy(), -1, 0)
    rot[:, 0] = np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                          w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)
    t = trans[:, 0].copy()
    trans[:, 0] = np.stack([t[:, 0], -t[:, 2], t[:, 1]], -1)
    z_up.write_bvh(str(path), scale=scale)


STICK_FIGURE = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftThigh
  {
    OFFSET 10 -HIP 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftShin
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
  JOINT RightThigh
  {
    OFFSET -10 -HIP 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightShin
    {
      OFFSET 0 -40 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightFoot
      {
        OFFSET 0 -40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -5 10
        }
      }
    }
  }
  JOINT Spine
  {
    OFFSET 0 STRETCH 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Chest
    {
      OFFSET 0 20 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Neck
      {
        OFFSET 0 15 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT Head
        {
          OFFSET 0 10 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 15 0
          }
        }
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
"""


def stick_figure(tmp_path, pelvis_y: float = 88.0, spine: float = 20.0, hip: float = 0.0):
    """A standing figure: thigh and shin 40 units each, pelvis at pelvis_y,
    `hip` units of bone between the pelvis and each thigh."""
    frame = " ".join(["0", str(pelvis_y + hip), "0"] + ["0"] * 33)
    path = tmp_path / "figure.bvh"
    path.write_text(STICK_FIGURE.replace("STRETCH", str(spine)).replace("HIP", str(hip)) + frame + "\n" + frame + "\n")
    return path
