"""Shared pytest fixtures (owned by the foundation room; rooms put their own
fixtures in tests/<room>_fixtures.py).

- mocap_dir: the full shared mocap set, or when it is missing the repository's
  embedded sample (data/sample, same layout); a path the sample lacks skips
  the test, and tests marked `full_mocap` (numbers of the full set's files)
  skip on the sample. The header says which is used; the summary counts skips
  by reason.
- data_dir: tests/data, tiny hand-written BVH fixtures
- exporter_samples: one small real file per exporter folder
- blender_oracle: runs Blender's own BVH importer (bpy wheel) in a subprocess
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import motionpatch
from bvh_reference import plain_copy
from mocap_fixtures import mocap_root, mocap_source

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


def pytest_report_header(config):
    found = mocap_source()
    if found is None:
        return "mocap: none found (tests that need it skip)"
    folder, kind = found
    return f"mocap: {'full set' if kind == 'full' else 'embedded sample (the full set is missing)'} at {folder}"


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    return mocap_root()


@pytest.fixture(autouse=True)
def _full_mocap_only(request):
    """Tests marked full_mocap compare with numbers of the full set's files."""
    if request.node.get_closest_marker("full_mocap"):
        found = mocap_source()
        if found is None or found[1] != "full":
            pytest.skip("needs the full mocap set (set MOTIONPATCH_MOCAP or run scripts/get_mocap)")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """The number of skipped tests and why, so a pass that skipped half the
    tests cannot look green."""
    skipped = terminalreporter.stats.get("skipped", [])
    found = mocap_source()
    where = "none" if found is None else f"{found[1]} ({found[0]})"
    terminalreporter.section(f"{len(skipped)} skipped; mocap: {where}")
    reasons = Counter()
    for report in skipped:
        longrepr = report.longrepr
        reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
        reasons[reason.removeprefix("Skipped: ")] += 1
    for reason, n in reasons.most_common():
        terminalreporter.write_line(f"{n:5d}  {reason}")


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
        plain = self.tmp / f"plain_{self.calls}"  # Blender's importer reads plain BVH files only
        spec = [{"path": str(plain_copy(p, plain)), "frames": None if f is None else [int(x) for x in f]}
                for p, f in jobs]
        env = dict(os.environ)
        proc = subprocess.run(
            [sys.executable, str(TESTS_DIR / "blender_bvh_oracle.py"), str(out)],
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
