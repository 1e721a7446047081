"""Fixtures for the add-on tests (bpy wheel, in-process).

The add-on folder is exposed to Python as the package `motion_patches` (its
id) through a symlink in a temporary folder, registered once per session;
every test starts from an empty factory scene.
"""
from __future__ import annotations

import atexit
import os
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
ADDON_DIR = REPO / "blender_addon"

bpy = pytest.importorskip("bpy")


_STATE = {"module": None}


def registered_addon():
    """Import and register the add-on once per process (test modules share it)."""
    if _STATE["module"] is None:
        root = tempfile.mkdtemp(prefix="mp_addon_path_")
        os.symlink(ADDON_DIR, os.path.join(root, "motion_patches"))
        sys.path.insert(0, root)
        import motion_patches
        motion_patches.register()
        # The bpy wheel hangs in its exit handlers when a process ends with
        # the add-on still registered; Python's atexit runs before them.
        atexit.register(motion_patches.unregister)
        _STATE["module"] = motion_patches
    return _STATE["module"]


@pytest.fixture
def addon():
    return registered_addon()


@pytest.fixture
def blank(addon):
    """An empty factory scene with the add-on registered."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context


def bone_heads(ob):
    """{bone: world head} of an armature object's evaluated pose."""
    return {pb.name: (ob.matrix_world @ pb.head).copy() for pb in ob.pose.bones}


#: Bandai takes per folder the add-on pipelines build their tile from (fewer give an empty tile with default parameters).
BANDAI_TAKES = 20


def bandai_walk_files(mocap_dir, takes: int = BANDAI_TAKES) -> list:
    """The first `takes` normal-style walk, turn-left and turn-right Bandai takes (skips without them)."""
    import motionpatch  # here: a Blender without the package imports this module too (test_addon_native)
    base = Path(mocap_dir) / "bandai_namco" / "dataset-2"
    files = []
    for folder in ("walk", "walk-turn-left", "walk-turn-right"):
        files += motionpatch.take_files(base / folder, "*_normal_*.bvh")[:takes]
    if len(files) < 3 * takes:
        pytest.skip("Bandai Namco takes missing")
    return files
