"""scripts/shot.py (the main job) writes its outputs whole: a run that fails
part-way leaves the previous outputs untouched and no temporary files."""
from __future__ import annotations

import json
import os
import re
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


@pytest.mark.blender
def test_shot_blend_shows_two_characters_colours_and_when_fed_run_lane_and_styles(tmp_path):
    """A small main job on whatever mocap the pass uses: the saved .blend's
    crowd plays two skeletons (the library rig and the CMU rig of the
    character set), the character meshes' material reads mp_variation into
    several clothing colours, and with run takes (the full set) the grid has
    a running lane with transitions at its ends; with styled takes the crowd
    mixes more than one style, with and without props."""
    out = tmp_path / "shot"
    small = ["--characters", "30", "--grid", "12", "12", "--seconds", "3", "--takes", "20",
             "--resolution", "64", "36", "--samples", "1"]
    for extra in ([], ["--no-props"]):
        r = subprocess.run([sys.executable, str(REPO / "scripts" / "shot.py"), "--out", str(out), *small, *extra],
                           capture_output=True, text=True, timeout=900, env=dict(os.environ))
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        q = subprocess.run([sys.executable, str(REPO / "tests" / "packaging" / "shot_blend_contents.py"),
                            str(out / "shot.blend")], capture_output=True, text=True, timeout=300, check=True)
        got = json.loads(q.stdout.strip().splitlines()[-1])
        assert got["characters"] == 30
        assert sorted(got["skeletons"]) == ["22", "31"] and min(got["skeletons"].values()) >= 3, got
        assert got["unread"] == 0 and got["colours"] >= 4, got
        fed_runs = "running lane left out" not in r.stdout
        assert fed_runs == ("run" in got["tiles"]), (got, r.stdout)
        if fed_runs:
            assert got["tiles"]["walk>run"] == 2 and got["tiles"]["run"] == 12 - 6, got
            # A fifth of the crowd (the default --lane-share) starts on the lane's run cells and runs it.
            ran = re.search(r"running lane: (\d+) of 30 characters ran on it", r.stdout)
            assert ran and int(ran.group(1)) >= 6, r.stdout[-3000:]
        fed_styles = "walking style 'feminine' left out" not in r.stdout
        assert (len(got["styles"]) > 1) == fed_styles, (got, r.stdout)
