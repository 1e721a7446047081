"""Fixtures for the add-on tests (bpy wheel, in-process).

The add-on folder is exposed to Python as the package `motion_patches` (its
id) through a symlink in a temporary folder, registered once per session;
every test starts from an empty factory scene.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
ADDON_DIR = REPO / "blender_addon"

bpy = pytest.importorskip("bpy")


@pytest.fixture(scope="session")
def addon(tmp_path_factory):
    root = tmp_path_factory.mktemp("addon_path")
    os.symlink(ADDON_DIR, root / "motion_patches")
    sys.path.insert(0, str(root))
    import motion_patches
    motion_patches.register()
    yield motion_patches
    motion_patches.unregister()
    sys.path.remove(str(root))


@pytest.fixture
def blank(addon):
    """An empty factory scene with the add-on registered."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context


def bone_heads(ob):
    """{bone: world head} of an armature object's evaluated pose."""
    return {pb.name: (ob.matrix_world @ pb.head).copy() for pb in ob.pose.bones}
