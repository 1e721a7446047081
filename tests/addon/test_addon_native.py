"""When the native module cannot load, every panel says so clearly (instead of
raising) and the operators that need it are greyed out with the same reason;
the rest of the add-on keeps working (issue #14)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import types

import pytest

from addon_fixtures import ADDON_DIR, addon, blank, bpy  # noqa: F401

NEEDS_NATIVE = ["import_bvh", "build", "bake_crowd", "box_suggest", "take_path", "build_props", "link_prop",
                "mapping_auto", "mapping_save", "mapping_load"]
WITHOUT_NATIVE = ["source_remove", "mark_patch_box", "grid_create", "grid_paint", "clear_crowd", "unlink_prop",
                  "mapping_clear"]


class Recorder:
    """Stands for a UILayout in background mode (there is no real one): logs
    every call and attribute set, returns a child layout for each call."""

    def __init__(self, log):
        object.__setattr__(self, "log", log)

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self.log.append((name, args, kwargs))
            return Recorder(self.log)
        return call

    def __setattr__(self, name, value):
        self.log.append(("set " + name, (value,), {}))


def addon_panels(module):
    mods = [getattr(module, n) for n in ("panels", "panels_props", "panels_retarget")]
    return [c for m in mods for c in m.classes if issubclass(c, bpy.types.Panel)]


def draw_log(panel_cls):
    log = []
    panel_cls.draw(types.SimpleNamespace(layout=Recorder(log)), bpy.context)
    return log


def labels(log):
    return " ".join(k.get("text", "") for name, _, k in log if name == "label")


@pytest.fixture
def broken_native(addon, monkeypatch):
    """The compiled module fails to import (as on a wrong platform or Python)."""
    from motion_patches import native
    monkeypatch.setitem(sys.modules, "motionpatch._core", None)
    native.retry()
    yield
    monkeypatch.undo()
    native.retry()
    assert native.load_error() is None


def test_every_panel_shows_the_failure_and_nothing_else(blank, addon, broken_native):
    panels = addon_panels(addon)
    assert len(panels) >= 6  # Mocap, Patches, Layout, Crowd, Retarget, Props
    for cls in panels:
        log = draw_log(cls)
        text = labels(log)
        assert "native module could not load" in text and "motionpatch._core" in text, cls.__name__
        assert f"Blender {bpy.app.version_string}" in text and "Reinstall" in text, cls.__name__
        assert {name for name, _, _ in log} <= {"box", "label", "set alert"}, (cls.__name__, log)


def test_panels_draw_normally_when_the_module_loads(blank, addon):
    for cls in addon_panels(addon):
        log = draw_log(cls)
        assert "could not load" not in labels(log), cls.__name__
        assert log, cls.__name__  # its real contents


def test_operators_needing_the_module_are_greyed_out_with_the_reason(blank, broken_native):
    for name in NEEDS_NATIVE:
        op = getattr(bpy.ops.motion_patches, name)
        assert not op.poll(), name
        with pytest.raises(RuntimeError, match="native module could not load"):
            op()
    for name in WITHOUT_NATIVE:
        assert getattr(bpy.ops.motion_patches, name).poll(), name
    assert bpy.ops.motion_patches.grid_create() == {'FINISHED'}  # the rest keeps working


def test_operators_poll_true_when_the_module_loads(blank):
    for name in NEEDS_NATIVE:
        assert getattr(bpy.ops.motion_patches, name).poll(), name


SCRIPT = r"""
import json, os, sys, tempfile, types
sys.modules["motionpatch"] = None   # the package itself cannot be imported
import bpy
root = tempfile.mkdtemp()
os.symlink(sys.argv[1], os.path.join(root, "motion_patches"))
sys.path.insert(0, root)
import motion_patches
motion_patches.register()
bpy.ops.wm.read_factory_settings(use_empty=True)
sys.path[:0] = sys.argv[2:]  # this file's folder and tests/ (its fixtures)
from test_addon_native import addon_panels, draw_log, labels
out = {"panels": {c.__name__: labels(draw_log(c)) for c in addon_panels(motion_patches)}}
try:
    bpy.ops.motion_patches.bake_crowd()
    out["bake"] = "ran"
except RuntimeError as e:
    out["bake"] = str(e)
motion_patches.unregister()
print("RESULT " + json.dumps(out), flush=True)
os._exit(0)  # the bpy 4.2 wheel can crash in its own exit handlers; the result is out
"""


def test_a_blender_without_the_package_registers_and_explains(tmp_path):
    """A fresh Blender process where `motionpatch` is not importable at all:
    the add-on still registers, panels explain, Bake says why it cannot run."""
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(ADDON_DIR), os.path.dirname(__file__),
                        os.path.dirname(os.path.dirname(__file__))],
                       capture_output=True, text=True, timeout=300, env=env)
    line = next((x for x in r.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert r.returncode == 0 and line, r.stderr[-3000:]
    out = json.loads(line[7:])
    assert len(out["panels"]) >= 6
    for name, text in out["panels"].items():
        assert "native module could not load" in text and "motionpatch" in text, name
    assert "native module could not load" in out["bake"]
