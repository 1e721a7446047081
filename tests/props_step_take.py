"""A generated take of a two-level block for the prop tests: a walker goes
up onto the lower level, then the higher one, steps down the other side,
turns round and crosses again at a slight angle, so a box suggestion must
find two support levels, use both crossings and align with the travel.

The shared capture has no such take (README of the mocap set: playground
climbs, hops; no steps), so it is made here: footholds along a path, each
on the terrain under it, the swing foot on an arc that clears the next
level, the pelvis as high as both legs reach, and two-bone leg IK with the
feet kept flat. Positions are exact by construction, so the truth (the
block) is known. Written as a BVH in centimetres (Y up, as most exporters),
so the tests also go through unit guessing and axis conversion.

`write_step_take(path, yaw, dx, dy)` moves and turns the whole take in the
ground plane; `block_boxes(yaw, dx, dy)` gives the block's two boxes in the
same frame: (centre x, centre y, size x, size y, top, yaw).
"""
from __future__ import annotations

import math

import numpy as np

FPS = 60.0
THIGH = SHIN = 0.45          # m
ANKLE_UP, TOE_FWD = 0.08, 0.14
HIP_HALF = 0.10              # lateral half distance of the hips
STEP = 0.5                   # m between consecutive footholds
STEP_TIME = 0.55             # s per step
# The block (canonical frame): the lower level covers the whole footprint,
# the higher one sits on its far part.
LOWER = (2.0, 3.5, -1.0, 1.0, 0.30)   # x0, x1, y0, y1, top
UPPER = (2.6, 3.5, -1.0, 1.0, 0.60)
WAYPOINTS = [(-1.25, -0.25), (5.0, -0.25), "turn", (5.0, 0.9), (-1.25, 0.2)]
TURN_CENTRE, TURN_RADIUS = (5.0, 0.325), 0.575


def terrain(x: float, y: float) -> float:
    h = 0.0
    for x0, x1, y0, y1, top in (LOWER, UPPER):
        if x0 <= x <= x1 and y0 <= y <= y1:
            h = max(h, top)
    return h


def block_boxes(yaw: float = 0.0, dx: float = 0.0, dy: float = 0.0) -> list[tuple]:
    """The two boxes in the take's ground frame after `place`."""
    out = []
    for x0, x1, y0, y1, top in (LOWER, UPPER):
        cx, cy = place(np.array([[0.5 * (x0 + x1), 0.5 * (y0 + y1)]]), yaw, dx, dy)[0]
        out.append((cx, cy, x1 - x0, y1 - y0, top, yaw))
    return out


def place(xy: np.ndarray, yaw: float, dx: float, dy: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([c * xy[:, 0] - s * xy[:, 1] + dx, s * xy[:, 0] + c * xy[:, 1] + dy], axis=1)


def _path_points(spacing: float = 0.01) -> np.ndarray:
    pts = []
    a, b = WAYPOINTS[0], WAYPOINTS[1]
    for t in np.arange(0, 1, spacing / math.dist(a, b)):
        pts.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    n = int(math.pi * TURN_RADIUS / spacing)
    for k in range(n):
        ang = -math.pi / 2 + math.pi * k / n
        pts.append((TURN_CENTRE[0] + TURN_RADIUS * math.cos(ang), TURN_CENTRE[1] + TURN_RADIUS * math.sin(ang)))
    a, b = WAYPOINTS[3], WAYPOINTS[4]
    for t in np.arange(0, 1 + 1e-9, spacing / math.dist(a, b)):
        pts.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return np.array(pts)


def _along(pts: np.ndarray):
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    d = np.gradient(pts, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))

    def at(q):
        return (np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1]), np.interp(q, s, heading))
    return s[-1], at


def _smoothstep(u):
    u = np.clip(u, 0, 1)
    return u * u * (3 - 2 * u)


def _footholds(length, at):
    holds = []  # (x, y, z, side)
    k = 0
    for q in list(np.arange(0, length, STEP)) + [length, length]:
        x, y, h = at(q)
        side = k % 2  # 0 left, 1 right
        lat = HIP_HALF if side == 0 else -HIP_HALF
        fx, fy = x - lat * math.sin(h), y + lat * math.cos(h)
        # The height under the middle of the foot, not only the ankle.
        mid = (fx + 0.5 * TOE_FWD * math.cos(h), fy + 0.5 * TOE_FWD * math.sin(h))
        holds.append((fx, fy, terrain(*mid), side))
        k += 1
    return holds


def _trajectories():
    """Per frame: pelvis (x, y, z), heading, ankles (2 x 3); canonical frame."""
    length, at = _along(_path_points())
    holds = _footholds(length, at)
    K = len(holds)
    rest = 0.6  # s standing still at both ends
    T = rest * 2 + (K - 1) * STEP_TIME
    t = np.arange(0, T, 1 / FPS)
    ankle = np.zeros((len(t), 2, 3))
    for side in (0, 1):
        mine = [i for i in range(K) if holds[i][3] == side]
        # hold i is reached at rest + i * STEP_TIME; the swing before it takes
        # 60 % of the two steps since the same foot's previous hold.
        for f, tf in enumerate(t):
            i_next = next((i for i in mine if rest + i * STEP_TIME > tf), None)
            i_prev = max([i for i in mine if rest + i * STEP_TIME <= tf], default=None)
            if i_prev is None:
                i_prev = mine[0]
            if i_next is None or i_next == i_prev:
                p = holds[i_prev]
                ankle[f, side] = (p[0], p[1], p[2] + ANKLE_UP)
                continue
            a, b = holds[i_prev], holds[i_next]
            t1 = rest + i_next * STEP_TIME
            dur = 0.6 * (t1 - (rest + i_prev * STEP_TIME))
            u = (tf - (t1 - dur)) / dur
            if u <= 0:
                ankle[f, side] = (a[0], a[1], a[2] + ANKLE_UP)
                continue
            w = _smoothstep(u)
            rise = _smoothstep(u / 0.6) if b[2] > a[2] else _smoothstep((u - 0.4) / 0.6)
            lift = 0.12 + 0.4 * abs(b[2] - a[2])
            z = a[2] + (b[2] - a[2]) * rise + lift * math.sin(math.pi * min(1.0, u))
            ankle[f, side] = (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), z + ANKLE_UP)
    # Pelvis along the path between the feet, heading of the path there.
    q = np.clip((t - rest) / STEP_TIME - 0.5, 0, K - 1) * STEP
    q = np.minimum(q, length)
    px, py, heading = at(q)
    reach = 0.96 * (THIGH + SHIN)
    pz = np.full(len(t), np.inf)
    for side in (0, 1):
        lat = HIP_HALF if side == 0 else -HIP_HALF
        hx, hy = px - lat * np.sin(heading), py + lat * np.cos(heading)
        horiz2 = (ankle[:, side, 0] - hx) ** 2 + (ankle[:, side, 1] - hy) ** 2
        pz = np.minimum(pz, ankle[:, side, 2] + np.sqrt(np.maximum(reach ** 2 - horiz2, 0.05)))
    pz = np.minimum(pz, np.minimum(ankle[:, 0, 2], ankle[:, 1, 2]) + 0.86)
    kernel = np.ones(9) / 9
    pz = np.convolve(np.pad(pz, 4, mode="edge"), kernel, mode="valid")
    return np.stack([px, py, pz], axis=1), heading, ankle


def _leg_angles(hip_local: np.ndarray, ankle_local: np.ndarray):
    """(roll, thigh pitch, knee, ankle pitch) for a leg in the pelvis frame
    (x forward, y up, z = -left: BVH local axes)."""
    d = ankle_local - hip_local
    r = math.atan2(-d[2], -d[1])
    rho = math.hypot(d[1], d[2])
    phi = math.atan2(d[0], rho)
    dist = min(math.hypot(d[0], rho), 0.999 * (THIGH + SHIN))
    beta = math.acos(dist / (THIGH + SHIN))
    return r, phi + beta, -2 * beta, -(phi - beta)


HIERARCHY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Chest
    {
      OFFSET 0 25 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Head
      {
        OFFSET 0 25 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 18 0
        }
      }
      JOINT LeftArm
      {
        OFFSET 0 18 -18
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT LeftForeArm
        {
          OFFSET 0 -28 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 -25 0
          }
        }
      }
      JOINT RightArm
      {
        OFFSET 0 18 18
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT RightForeArm
        {
          OFFSET 0 -28 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 -25 0
          }
        }
      }
    }
  }
LEGS}
"""

LEG = """  JOINT {side}UpLeg
  {{
    OFFSET 0 0 {z}
    CHANNELS 3 Xrotation Zrotation Yrotation
    JOINT {side}Leg
    {{
      OFFSET 0 -45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT {side}Foot
      {{
        OFFSET 0 -45 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT {side}Toe
        {{
          OFFSET 14 -8 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {{
            OFFSET 4 0 0
          }}
        }}
      }}
    }}
  }}
"""


def step_take_text(yaw: float = 0.0, dx: float = 0.0, dy: float = 0.0) -> str:
    pelvis, heading, ankle = _trajectories()
    F = len(pelvis)
    pel_xy = place(pelvis[:, :2], yaw, dx, dy)
    legs = LEG.format(side="Left", z=-100 * HIP_HALF) + LEG.format(side="Right", z=100 * HIP_HALF)
    lines = [HIERARCHY.replace("LEGS", legs), "MOTION", f"Frames: {F}", f"Frame Time: {1 / FPS:.8f}"]
    for f in range(F):
        h = heading[f]
        fwd, left = np.array([math.cos(h), math.sin(h), 0]), np.array([-math.sin(h), math.cos(h), 0])
        up = np.array([0, 0, 1.0])

        def local(v):  # canonical Blender-frame vector -> pelvis-local BVH axes
            return np.array([v @ fwd, v @ up, -(v @ left)])
        row = [100 * pel_xy[f, 0], 100 * pelvis[f, 2], -100 * pel_xy[f, 1], 0.0, 0.0, math.degrees(h + yaw)]
        row += [0.0] * 21  # spine, chest, head, arms: upright
        for side in (0, 1):
            hip = np.array([0, 0, -HIP_HALF if side == 0 else HIP_HALF])
            a = local(ankle[f, side] - pelvis[f])
            r, thigh, knee, ank = _leg_angles(hip, a)
            row += [math.degrees(r), math.degrees(thigh), 0.0, math.degrees(knee), 0.0, 0.0,
                    math.degrees(ank), math.degrees(-r), 0.0, 0.0, 0.0, 0.0]
        lines.append(" ".join(f"{v:.5f}" for v in row))
    return "\n".join(lines) + "\n"


def write_step_take(path, yaw: float = 0.0, dx: float = 0.0, dy: float = 0.0) -> str:
    with open(path, "w") as f:
        f.write(step_take_text(yaw, dx, dy))
    return str(path)
