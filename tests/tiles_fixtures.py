"""Fixtures and oracles for the tile tests: a tile built once per session from
real Bandai Namco walk and turn takes (the normal-style takes, 17k frames:
smaller subsets, e.g. 20 takes per folder, prune to an empty tile, so the
fixture cannot be cut further; all styles are in scripts/bench_tiles.py),
synthetic straight-line walking BVH, and the entry/exit graph as a networkx
DiGraph."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import motionpatch
from motionpatch import _core

FOLDERS = ["walk", "walk-turn-left", "walk-turn-right"]
TAKES_PER_FOLDER = 1000   # normal style: all of them (24 + 34 + 35 takes)
SIMILARITY_THRESHOLD = 0.15  # the tile builder's default (build_tile.h)


def subset_paths(mocap_dir: Path, per_folder: int = TAKES_PER_FOLDER) -> list[str]:
    base = Path(mocap_dir) / "bandai_namco" / "dataset-2"
    out = []
    for folder in FOLDERS:
        out += [str(p) for p in motionpatch.take_files(base / folder, "*_normal_*.bvh")][:per_folder]
    return out


_cache: dict = {}


def real_database(mocap_dir: Path) -> motionpatch.Database:
    if "db" not in _cache:
        paths = subset_paths(mocap_dir)
        if len(paths) < 45:  # the embedded sample's 3 x 15 normal takes give a complete tile
            pytest.skip("Bandai Namco dataset-2 walk takes missing")
        _cache["db"] = motionpatch.load_bvh(paths, scale=0.01)
    return _cache["db"]


def real_similarity(mocap_dir: Path):
    if "sim" not in _cache:
        _cache["sim"] = motionpatch.similarity(real_database(mocap_dir), threshold=SIMILARITY_THRESHOLD)
    return _cache["sim"]


@pytest.fixture(scope="session")
def real_db(mocap_dir):
    return real_database(mocap_dir)


@pytest.fixture(scope="session")
def real_tile(mocap_dir):
    """(library, database) of a walk tile built from the subset with default parameters."""
    db = real_database(mocap_dir)
    lib = motionpatch.build_tile(db, 1.6, similarity=real_similarity(mocap_dir))
    return lib, db


@pytest.fixture(scope="session")
def unpruned_tile(mocap_dir):
    """The same build with both pruning rules off: every entry, exit and connection found."""
    db = real_database(mocap_dir)
    return motionpatch.build_tile(db, 1.6, similarity=real_similarity(mocap_dir), require_omni=False, allow_unusable=True,
                                  keep_largest_scc=False)


def entry_exit_graph(patch):
    """networkx DiGraph: ('n', i) entries, ('x', j) exits; connection edges and exit -> partner edges."""
    import networkx as nx

    g = nx.DiGraph()
    g.add_nodes_from(("n", i) for i in range(len(patch.entries)))
    g.add_nodes_from(("x", j) for j in range(len(patch.exits)))
    for c in patch.connections:
        g.add_edge(("n", int(c["entry"])), ("x", int(c["exit"])))
    for j, p in enumerate(patch.exits["partner"]):
        if p >= 0:
            g.add_edge(("x", j), ("n", int(p)))
    return g


def straight_walk_bvh(direction: float, y0: float, frames: int = 300, speed: float = 1.3, fps: float = 30.0) -> str:
    """A synthetic walker in metres going straight along +X (direction=+1) or
    -X (-1) at height 0.9, offset y0 sideways: Hips with a spine and two legs
    swinging, so frames differ by gait phase (BVH Y-up: Blender y = -BVH z)."""
    head = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 0.1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0.5 0
    }
  }
  JOINT LeftLeg
  {
    OFFSET 0.1 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -0.85 0
    }
  }
  JOINT RightLeg
  {
    OFFSET -0.1 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -0.85 0
    }
  }
}
MOTION
"""
    lines = [f"Frames: {frames}", f"Frame Time: {1.0 / fps:.7f}"]
    yaw_deg = 90.0 if direction > 0 else -90.0  # BVH Y rotation turning the body's +Z forward onto +X / -X
    for f in range(frames):
        t = f / fps
        x = direction * speed * t
        phase = 2 * math.pi * t / 1.1
        swing = 25 * math.sin(phase)
        lines.append(" ".join(f"{v:.6f}" for v in (
            x, 0.9 + 0.02 * math.cos(2 * phase), -y0, 0, 0, yaw_deg,
            0, 3 * math.sin(2 * phase), 0,
            0, swing, 0,
            0, -swing, 0)))
    return head + "\n".join(lines) + "\n"


def straight_walk_database(tmp_path: Path) -> motionpatch.Database:
    paths = []
    for i, (d, y0) in enumerate([(1, 0.3), (1, 0.9), (1, 1.3), (-1, 0.5), (-1, 1.1)]):
        p = tmp_path / f"straight_{i}.bvh"
        # Start each take at a different x so the crossings fall at different frames.
        p.write_text(straight_walk_bvh(d, y0 + 0.05 * i))
        paths.append(str(p))
    return motionpatch.load_bvh(paths, scale=1.0)
