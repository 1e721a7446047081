"""gait_stats on a generated walk whose speed and step length are known by
construction: the feet take turns, each planted for 60 % of a stride and
swung forward two step lengths in the rest, the right foot the left's
motion half a stride later and one step length ahead; the pelvis moves at
constant speed. A step is the ground distance from one foot's plant to
the other's. The same walk in centimetres (leg length too) must read
the same steps, scaled: the plant thresholds are in leg lengths."""
from __future__ import annotations

import numpy as np
import pytest

from motionpatch import gait_stats

FPS = 30.0
SPEED = 1.2  # [m/s]
STEP = 0.6  # [m] forward
WIDTH = 0.2  # [m] between the feet sideways
LEG = 0.85  # [m]
STANCE = 0.6  # share of a stride a foot stays planted
LIFT = 0.12  # [m] swing height


def left_foot(t: np.ndarray) -> np.ndarray:
    """The left ankle at times t: planted, then a smoothstep swing of 2 STEP."""
    stride = 2 * STEP / SPEED
    cycle, phase = np.divmod(t / stride, 1.0)
    swing = np.clip((phase - STANCE) / (1 - STANCE), 0.0, 1.0)
    ease = swing * swing * (3 - 2 * swing)
    x = 2 * STEP * (cycle + ease)
    return np.stack([x, np.full_like(x, 0.1), 0.08 + LIFT * np.sin(np.pi * swing)], axis=1)


def walk(seconds: float = 8.0, scale: float = 1.0):
    t = np.arange(int(seconds * FPS) + 1) / FPS
    half = STEP / SPEED
    left = left_foot(t)
    right = left_foot(t - half) + [STEP, -WIDTH, 0.0]
    pelvis = np.stack([SPEED * t, np.zeros_like(t), np.full_like(t, 0.95)], axis=1)
    return pelvis * scale, (left * scale, right * scale)


@pytest.mark.parametrize("scale", [1.0, 100.0, 1 / 0.0254])
def test_speed_and_step_length_of_a_known_walk(scale):
    pelvis, feet = walk(scale=scale)
    path, duration, steps = gait_stats.track_gait(pelvis, feet, FPS, LEG * scale)
    assert duration == pytest.approx(8.0)
    assert path / duration == pytest.approx(SPEED * scale, rel=1e-9)
    # 8 s of steps every 0.5 s: every plant start but the first begins a step
    assert 13 <= len(steps) <= 16
    assert np.allclose(steps, np.hypot(STEP, WIDTH) * scale, rtol=1e-9)  # plant to plant


def test_a_shuffle_without_plants_has_no_steps():
    """Feet that never slow down (skating at walking speed) plant nowhere."""
    t = np.arange(241) / FPS
    feet = tuple(np.stack([SPEED * t, np.full_like(t, y), np.full_like(t, 0.08)], axis=1) for y in (0.1, -0.1))
    pelvis = np.stack([SPEED * t, np.zeros_like(t), np.full_like(t, 0.95)], axis=1)
    assert gait_stats.track_gait(pelvis, feet, FPS, LEG)[2] == []


def test_summary_weights_speed_by_time_and_pools_steps():
    s = gait_stats.summary([(2.0, 2.0, [0.5, 0.7]), (1.0, 2.0, [0.6])])
    assert s == {"speed": 0.75, "step": pytest.approx(0.6), "steps": 3}
