"""variation.member (no bpy): character-set members by weight, the same per
seed, independent of the colour value."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "variation", Path(__file__).resolve().parents[2] / "blender_addon" / "variation.py")
variation = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(variation)


def test_members_follow_the_weights():
    picks = np.array([variation.member(9, c, [1.0, 0.0, 3.0]) for c in range(20000)])
    assert not (picks == 1).any()  # weight 0: never
    assert abs((picks == 2).mean() - 0.75) < 0.015
    assert list(picks[:50]) == [variation.member(9, c, [1.0, 0.0, 3.0]) for c in range(50)]
    other = np.array([variation.member(10, c, [1.0, 0.0, 3.0]) for c in range(200)])
    assert (other != picks[:200]).any()
    colours = np.array([variation.value(9, c) for c in range(20000)])
    assert abs(np.corrcoef(colours, picks == 2)[0, 1]) < 0.03  # its own stream


def test_all_zero_weights_are_refused():
    with pytest.raises(ValueError, match="all 0"):
        variation.member(1, 0, [0.0, 0.0])
