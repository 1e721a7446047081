"""Fixtures for the prop-patch CLI and add-on tests: a real (small) Bandai
Namco walking tile library, built once per session, and the prop takes.

The tile: 20 normal-style takes per walk folder (the smallest subset that
still gives a non-empty tile with default parameters, ~30 s on 2 cores).
MOTIONPATCH_PROPS_TEST_TILE may name a tile library file to use instead.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

import motionpatch
from mocap_fixtures import mocap_root

TAKES_PER_FOLDER = 20
BOX_TAKE = "cmu_iclone_dragonforged/001_14.bvh"            # climb onto equipment, jump down
OBSTACLE_TAKES = ("sfu_motionviewer/HopOverObstacle001.bvh", "sfu_motionviewer/JumpOverObstacle001.bvh")

_cache: dict = {}


def mocap_file(rel: str) -> Path:
    p = mocap_root() / rel  # the full set, else the embedded sample
    if not p.is_file():
        pytest.skip(f"mocap file {rel} is missing")
    return p


def tile_files() -> list[str]:
    base = mocap_root() / "bandai_namco" / "dataset-2"
    files = []
    for folder in ("walk", "walk-turn-left", "walk-turn-right"):
        found = [str(p) for p in motionpatch.take_files(base / folder, "*_normal_*.bvh")][:TAKES_PER_FOLDER]
        if not found:
            pytest.skip(f"no Bandai Namco {folder} takes")
        files += found  # the embedded sample has 15 per folder
    return files


def tile_library_bytes() -> bytes:
    """The tile library file's bytes (built once per process)."""
    if "tile" not in _cache:
        cached = os.environ.get("MOTIONPATCH_PROPS_TEST_TILE")
        if cached and Path(cached).is_file():
            _cache["tile"] = Path(cached).read_bytes()
        else:
            lib = motionpatch.build_tile(tile_files(), size=1.6, scale=0.01, name="walk", motion_type="walk")
            if lib.motion.frame_count == 0 or not len(lib.patch(0).connections):
                pytest.fail(f"the tile builder made an empty tile from {TAKES_PER_FOLDER} takes per folder")
            _cache["tile"] = lib.to_bytes()
    return _cache["tile"]


@pytest.fixture
def tile_library(tmp_path) -> Path:
    """A fresh copy of the tile library file in the test's folder."""
    path = tmp_path / "library.mpl"
    path.write_bytes(tile_library_bytes())
    return path


def suggested(db, kind: str):
    """Suggested boxes, one per take, with the first take's size and height
    (one prop, one size; props.suggest_one_prop): boxes only, as the CLI's
    --box and rows (whose obstacle is its box) take them."""
    from motionpatch import props
    return [box for box, _ in props.suggest_one_prop(db, kind)]
