"""Shared pytest fixtures (owned by the foundation room; rooms put their own
fixtures in tests/<room>_fixtures.py).

- mocap_dir: the shared mocap folder (skips the test cleanly if missing)
- data_dir: tests/data, tiny hand-written BVH fixtures
- exporter_samples: one small real file per exporter folder
- blender_oracle: runs Blender's own BVH importer (bpy wheel) in a subprocess
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionpatch

TESTS_DIR = Path(__file__).resolve().parent
DATA_DIR = TESTS_DIR / "data"

# One small take per exporter folder: covers every skeleton and channel
# layout in the shared mocap (both iClone variants: CC_Base_Hip root and the
# RL_BoneRoot root above it).
EXPORTER_SAMPLES = [
    "bandai_namco/dataset-1/dataset-1_walk_normal_002.bvh",
    "bandai_namco/dataset-2/walk-turn-left/dataset-2_walk-turn-left_normal_001.bvh",
    "cmu_iclone_dragonforged/007_12.bvh",
    "cmu_iclone_dragonforged/002_03.bvh",
    "cmu_motionbuilder_fairmotion/01_01.bvh",
    "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh",
    "cmu_daz_creativeinquiry/05_20-daz.bvh",
    "cmu_3dsmax_bvh11/131_01.bvh",
    "pymo_sample/AV_8Walk_Meredith_HVHA_Rep1.bvh",
    "sfu_motionviewer/HopOverObstacle001.bvh",
]


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    d = motionpatch.shared_mocap_dir()
    if not d.is_dir():
        pytest.skip(f"shared mocap folder {d} is missing")
    return d


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA_DIR


@pytest.fixture(scope="session")
def exporter_samples(mocap_dir) -> list[Path]:
    return [mocap_dir / rel for rel in EXPORTER_SAMPLES]


def have_bpy() -> bool:
    try:
        import importlib.util

        return importlib.util.find_spec("bpy") is not None
    except (ImportError, ValueError):
        return False


class BlenderOracle:
    """Imports BVH files with Blender's importer (default options) in a fresh
    Python process and returns world-space bone heads."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.calls = 0

    def run(self, jobs: list[tuple[Path, list[int] | None]]) -> list[dict]:
        """jobs: (path, core frames or None for all). Returns per job a dict
        with names (list), frames (array), heads (frames x bones x 3), seconds."""
        self.calls += 1
        out = self.tmp / f"oracle_{self.calls}.npz"
        spec = [{"path": str(p), "frames": None if f is None else [int(x) for x in f]} for p, f in jobs]
        env = dict(os.environ)
        proc = subprocess.run(
            [sys.executable, str(TESTS_DIR / "foundation_blender_oracle.py"), str(out)],
            input=json.dumps(spec), text=True, capture_output=True, env=env, timeout=3600,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"Blender oracle failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
        z = np.load(out)
        return [
            {
                "names": [str(n) for n in z[f"names_{i}"]],
                "frames": z[f"frames_{i}"],
                "heads": z[f"heads_{i}"],
                "seconds": float(z[f"seconds_{i}"]),
            }
            for i in range(len(jobs))
        ]


@pytest.fixture(scope="session")
def blender_oracle(tmp_path_factory) -> BlenderOracle:
    if not have_bpy():
        pytest.skip("the bpy wheel is not installed")
    return BlenderOracle(tmp_path_factory.mktemp("blender"))


def pytest_collection_modifyitems(config, items):
    """Tests marked slow run only when asked for (`-m slow`, or any -m
    expression): the default run stays short."""
    if config.getoption("markexpr", ""):
        return
    keep, drop = [], []
    for item in items:
        (drop if item.get_closest_marker("slow") else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep
