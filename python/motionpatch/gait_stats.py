"""Gait statistics of walking motion: mean pelvis ground speed and mean step
length, for telling walking styles apart in a crowd's output and in the
takes it came from (the main job logs them per style; docs/runtime.md
"Styles").

Foot plants are the retargeter's foot contacts (_core.foot_contacts: the
ankle near its standing height above the track's floor and slow, both in
leg lengths, so any unit and body size reads alike); a step joins the
start of a plant of one foot to the start of the next plant of the other.
Positions are world positions in metres, Z up (Blender axes)."""
from __future__ import annotations

import numpy as np

from . import _core

_UP = 2  # Z up


def plant_starts(feet: np.ndarray, side: int, floor: float, fps: float, leg: float) -> np.ndarray:
    """Frames where a plant of foot `side` (0 left, 1 right) of feet
    (frames, 2, 3) starts."""
    down = np.asarray(_core.foot_contacts(feet, side, floor, fps, leg, _UP), bool)
    return np.flatnonzero(down & ~np.r_[False, down[:-1]])


def track_gait(pelvis: np.ndarray, feet: tuple, fps: float, leg: float) -> tuple:
    """(pelvis ground path length [m], duration [s], step lengths [m]) of
    one track: pelvis (frames, 3), feet (left, right) as (frames, 3), leg
    the skeleton's leg length [m]."""
    path = float(np.linalg.norm(np.diff(pelvis[:, :2], axis=0), axis=1).sum())
    both = np.ascontiguousarray(np.stack(feet, axis=1), np.float64)
    floor = _core.detect_floor(both, [0, 1], fps, leg, _UP)
    plants = sorted((int(t), side) for side in (0, 1) for t in plant_starts(both, side, floor, fps, leg))
    steps = [float(np.linalg.norm(feet[b][tb, :2] - feet[a][ta, :2]))
             for (ta, a), (tb, b) in zip(plants, plants[1:]) if a != b]
    return path, (len(pelvis) - 1) / fps, steps


def summary(tracks) -> dict:
    """{"speed": m/s, "step": m, "steps": n} over (path, duration, steps)
    tracks: speed = total path / total time, step = mean over all steps."""
    tracks = list(tracks)
    time = sum(t[1] for t in tracks)
    steps = [s for t in tracks for s in t[2]]
    return {"speed": sum(t[0] for t in tracks) / time if time > 0 else float("nan"),
            "step": float(np.mean(steps)) if steps else float("nan"), "steps": len(steps)}


def foot_joints(skeleton) -> tuple:
    """(pelvis, left foot, right foot) joint indices of a humanoid skeleton."""
    roles = _roles(skeleton)
    names = list(skeleton.joint_names)
    return int(skeleton.pelvis), names.index(roles["left_foot"]), names.index(roles["right_foot"])


def leg_length(skeleton) -> float:
    """The skeleton's leg length [its units], the scale of the contacts' thresholds."""
    return float(_core.leg_length(skeleton, _roles(skeleton)))


def _roles(skeleton) -> dict:
    from .retargeting import find_roles
    return find_roles(skeleton)[0]


def takes_gait(databases) -> dict:
    """summary() of takes (Databases in metres, as read_takes gives them),
    each read with its own skeleton's joints and leg length."""
    tracks = []
    for db in databases:
        pelvis, left, right = foot_joints(db.skeleton)
        pos = np.asarray(db.world_positions(), np.float64)
        tracks.append(track_gait(pos[:, pelvis], (pos[:, left], pos[:, right]), db.fps, leg_length(db.skeleton)))
    return summary(tracks)


def result_gait(pelvis: np.ndarray, left: np.ndarray, right: np.ndarray, fps: float, leg: float, rows) -> dict:
    """summary() of crowd output rows: pelvis, left, right are (rows,
    frames, 3) joint positions (CrowdResult.joint_positions)."""
    return summary(track_gait(pelvis[r], (left[r], right[r]), fps, leg) for r in rows)
