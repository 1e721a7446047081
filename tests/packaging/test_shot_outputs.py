"""scripts/shot.py (the main job) writes its outputs whole: a run that fails
part-way leaves the previous outputs untouched and no temporary files."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bpy")

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.blender
def test_failed_shot_leaves_no_partial_blend(tmp_path):
    out = tmp_path / "shot"
    out.mkdir()
    (out / "shot.blend").write_bytes(b"the previous run's file")
    env = dict(os.environ)
    r = subprocess.run([sys.executable, str(REPO / "scripts" / "shot.py"), "--out", str(out), "--takes", "1",
                        "--no-props", "--library", str(tmp_path / "missing.mpl")],  # the bake fails
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "no library at" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["shot.blend"]
    assert (out / "shot.blend").read_bytes() == b"the previous run's file"
    assert "mocap: " in r.stdout  # it said which mocap it used
