"""`motionpatch info --json`: numbers checked against an independent
computation (plain-Python parser + NumPy FK) and against the values the
shared mocap README lists (hips path length, file units)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from bvh_reference import forward_kinematics, read_bvh

pytestmark = pytest.mark.full_mocap  # compares with the numbers the full set's README publishes

# (file, joint whose ground path the README measured, README path length)
README_PATHS = [
    ("sfu_motionviewer/HopOverObstacle001.bvh", "Hips", 565),
    ("sfu_motionviewer/JumpOverObstacle001.bvh", "Hips", 547),
    ("bandai_namco/dataset-1/dataset-1_walk_normal_001.bvh", "Hips", 810),
    ("cmu_3dsmax_bvh11/131_01.bvh", "Hips", 80),
    ("pymo_sample/AV_8Walk_Meredith_HVHA_Rep1.bvh", "Hips", 592),
    ("cmu_iclone_dragonforged/001_01.bvh", "CC_Base_Hip", 1398),
]


def run_info(*args: str) -> dict:
    proc = subprocess.run([sys.executable, "-m", "motionpatch", "info", "--json", *args],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def ground_path(world: np.ndarray) -> float:
    """Summed frame-to-frame movement on the Blender ground plane (X, Y)."""
    return float(np.linalg.norm(np.diff(world[:, :2], axis=0), axis=1).sum())


@pytest.fixture(scope="module")
def info(mocap_dir):
    return run_info(*[str(mocap_dir / rel) for rel, _, _ in README_PATHS])


def test_info_counts_match_headers(info, mocap_dir):
    assert len(info["takes"]) == len(README_PATHS)
    for row, (rel, _, _) in zip(info["takes"], README_PATHS):
        ref = read_bvh(mocap_dir / rel)
        assert row["file"] == str(mocap_dir / rel)
        assert row["joints"] == len(ref.joints)
        assert row["root"] == ref.joints[0].name
        assert row["frames"] == ref.values.shape[0]
        assert row["fps"] == pytest.approx(1 / ref.frame_time, abs=1e-3)
        assert row["duration_s"] == pytest.approx(ref.values.shape[0] * ref.frame_time, abs=1e-3)
    totals = info["totals"]
    assert totals["files"] == len(README_PATHS)
    assert totals["frames"] == sum(r["frames"] for r in info["takes"])
    assert totals["root_path_length"] == pytest.approx(sum(r["root_path_length"] for r in info["takes"]))


def test_info_path_length_matches_numpy_and_readme(info, mocap_dir):
    for row, (rel, hips, readme) in zip(info["takes"], README_PATHS):
        ref = read_bvh(mocap_dir / rel)
        names = [j.name for j in ref.joints]
        pelvis = names.index(row["pelvis"])
        expected = ground_path(forward_kinematics(ref)[:, pelvis])
        assert row["root_path_length"] == pytest.approx(expected, rel=1e-9), rel
        # The README measured the hips joint; the pelvis is it or sits on it.
        hips_path = ground_path(forward_kinematics(ref)[:, names.index(hips)])
        assert hips_path == pytest.approx(readme, abs=1.0), rel
        assert row["root_path_length"] == pytest.approx(readme, rel=0.01, abs=1.0), rel


def test_info_on_a_folder_and_table_output(mocap_dir):
    folder = mocap_dir / "bandai_namco/dataset-1"
    data = run_info(str(folder))
    assert data["totals"]["files"] == 7
    assert data["totals"]["frames"] == 571  # README overview table
    assert data["totals"]["duration_s"] == pytest.approx(571 / 30, abs=0.01)
    proc = subprocess.run([sys.executable, "-m", "motionpatch", "info", str(folder)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and "total: 7 takes" in proc.stdout


def test_info_reports_bad_file_cleanly(data_dir):
    proc = subprocess.run([sys.executable, "-m", "motionpatch", "info", str(data_dir / "bad_nan.bvh")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1
    assert f"{data_dir / 'bad_nan.bvh'}:20:" in proc.stderr
