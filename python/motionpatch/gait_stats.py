"""Gait statistics of walking motion: mean pelvis ground speed and mean step
length, for telling walking styles apart in a crowd's output and in the
takes it came from (the main job logs them per style; docs/runtime.md
"Styles").

A foot is planted where its ground speed drops below PLANT_SPEED while it
is within PLANT_HEIGHT of its lowest height in the track; a step joins the
start of a plant of one foot to the start of the next plant of the other.
Positions are world positions in metres, Z up (Blender axes)."""
from __future__ import annotations

import numpy as np

PLANT_SPEED = 0.5  # [m/s]
PLANT_HEIGHT = 0.04  # [m] above the foot's lowest point in the track


def plant_starts(foot: np.ndarray, fps: float) -> np.ndarray:
    """Frames where a plant of this foot ((frames, 3) positions) starts."""
    ground_speed = np.r_[np.inf, np.linalg.norm(np.diff(foot[:, :2], axis=0), axis=1) * fps]
    down = (ground_speed < PLANT_SPEED) & (foot[:, 2] < foot[:, 2].min() + PLANT_HEIGHT)
    return np.flatnonzero(down & ~np.r_[False, down[:-1]])


def track_gait(pelvis: np.ndarray, feet: tuple, fps: float) -> tuple:
    """(pelvis ground path length [m], duration [s], step lengths [m]) of
    one track: pelvis (frames, 3) and feet (left, right) as (frames, 3)."""
    path = float(np.linalg.norm(np.diff(pelvis[:, :2], axis=0), axis=1).sum())
    plants = sorted((int(t), side) for side, foot in enumerate(feet) for t in plant_starts(foot, fps))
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
    from .retargeting import find_roles
    roles, _ = find_roles(skeleton)
    names = list(skeleton.joint_names)
    return int(skeleton.pelvis), names.index(roles["left_foot"]), names.index(roles["right_foot"])


def takes_gait(databases, joints: tuple) -> dict:
    """summary() of takes (Databases in metres, as read_takes gives them)."""
    pelvis, left, right = joints
    tracks = []
    for db in databases:
        pos = np.asarray(db.world_positions(), np.float64)
        tracks.append(track_gait(pos[:, pelvis], (pos[:, left], pos[:, right]), db.fps))
    return summary(tracks)


def result_gait(pelvis: np.ndarray, left: np.ndarray, right: np.ndarray, fps: float, rows) -> dict:
    """summary() of crowd output rows: pelvis, left, right are (rows,
    frames, 3) joint positions (CrowdResult.joint_positions)."""
    return summary(track_gait(pelvis[r], (left[r], right[r]), fps) for r in rows)
