"""Adding a tile to an existing library (issue 15): `build-tile MOCAP...
--name NAME --out EXISTING.mpl` keeps the existing patches and frames as
they were, writes the file whole, refuses a tile of another size (one cell
size per layout) without touching the file; layouts with several tile types
play each region on its own tile, and `check` reports every tile."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main

FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")


def sample_walks() -> list[str]:
    root = Path(mp.sample_mocap_dir()) / "bandai_namco" / "dataset-2"
    files = [str(p) for sub in FOLDERS for p in mp.take_files(root / sub, "*_normal_*.bvh")]
    if not files:
        pytest.skip("the embedded sample's walk takes are missing")
    return files


@pytest.fixture(scope="module")
def two_tiles(tmp_path_factory):
    """(path of a walk library with a second tile 'stroll' added by the CLI, the walk library alone)."""
    folder = tmp_path_factory.mktemp("add")
    path = folder / "lib.mpl"
    walks = sample_walks()
    assert main(["build-tile", *walks, "--out", str(path), "--quiet"]) == 0
    alone = _core.load_library(str(path))
    before = path.read_bytes()
    # the second type from the same takes under another name (the sample
    # holds one style; any usable tile will do)
    assert main(["build-tile", *walks, "--name", "stroll", "--out", str(path), "--quiet"]) == 0
    return path, alone, before


def test_added_tile_keeps_the_existing_tile_and_frames(two_tiles):
    path, alone, before = two_tiles
    merged = _core.load_library(str(path))
    assert path.read_bytes() != before
    assert [merged.patch(i).name for i in range(merged.patch_count)] == ["walk", "stroll"]
    report = mp.tiles.format_table(merged, 1)
    assert "complete kinds: omni" in report and "no layout of this tile alone" not in report  # serves layouts
    old, new = alone.patch(0), merged.patch(0)
    for field in ("entries", "exits", "connections", "samples"):
        assert np.array_equal(getattr(old, field), getattr(new, field)), field
    assert old.complete_masks == new.complete_masks
    f = alone.motion.frame_count
    assert merged.motion.frame_count > f
    assert np.array_equal(np.asarray(alone.motion.rotations), np.asarray(merged.motion.rotations)[:f])
    assert np.array_equal(np.asarray(alone.motion.root_offsets), np.asarray(merged.motion.root_offsets)[:f])
    assert merged.motion.fps == alone.motion.fps
    stroll = merged.patch(1)
    assert stroll.kind == "tile" and stroll.motion_type == "stroll" and len(stroll.entries) > 0
    assert float(stroll.size[0]) == float(old.size[0])
    # the added tile plays only appended frames or frames of its own
    assert stroll.samples["frame"].max() < merged.motion.frame_count


def test_a_tile_of_another_size_is_refused_and_the_file_is_unchanged(two_tiles, capsys):
    path, _, _ = two_tiles
    before = path.read_bytes()
    assert main(["build-tile", *sample_walks()[:3], "--name", "big", "--size", "2.0", "--out", str(path),
                 "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "1.6 m" in err and "--size 1.6" in err
    assert path.read_bytes() == before


def test_check_reports_every_tile(two_tiles, capsys):
    path, _, _ = two_tiles
    assert main(["check", str(path), "--random-walk", "20000", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [t["summary"]["name"] for t in report["tiles"]] == ["walk", "stroll"]
    assert all(t["ok"] and t["random_walk"]["dead_ends"] == 0 for t in report["tiles"])


def two_region_layout():
    """Walk cells in the west half, stroll cells in the east half: the types
    never open to each other (no transition tiles), each region is closed."""
    w, s = {"type": "walkable", "tile": "walk"}, {"type": "walkable", "tile": "stroll"}
    return mp.Layout.from_json({"cells": [[w, w, w, s, s, s] for _ in range(3)]})


def test_a_crowd_on_two_tile_types_stays_in_its_region_without_dead_ends(two_tiles):
    path, _, _ = two_tiles
    lib = _core.load_library(str(path))
    layout = two_region_layout()
    state = mp.Crowd(lib, layout, characters=1, seed=1).cell_state()
    # masks: the border between the regions is closed on both sides
    assert all(not (state[j, 2, 2] >> 1) & 1 and not (state[j, 3, 2] >> 3) & 1 for j in range(3))
    crowd = mp.Crowd(lib, layout, characters=12, seed=4)
    start = crowd.character_cells()[:, 0] >= 3
    for _ in range(6):
        crowd.step(60, poses=False)
        assert ((crowd.character_cells()[:, 0] >= 3) == start).all()
    assert 0 < start.sum() < len(start)  # both regions are populated
    assert crowd.stats["dead_ends"] == 0
    from motionpatch.crowd import layout_random_walk

    walk = layout_random_walk(lib, layout, 100_000, seed=3)
    assert walk["dead_ends"] == 0
    used = {p["name"]: p["transitions"] for p in walk["patches"]}
    # one walker never crosses between the closed regions
    assert sorted(used[n] > 0 for n in ("walk", "stroll")) == [False, True]


def test_takes_of_another_skeleton_are_retargeted_onto_the_library_character(tmp_path, capsys):
    """A library playing a CMU character gets a tile from Bandai takes: the
    takes are retargeted onto the library's skeleton (as build-patch does),
    and the library keeps its skeleton."""
    target = Path(mp.sample_mocap_dir()) / "cmu_motionbuilder_fairmotion" / "01_01.bvh"
    if not target.is_file():
        pytest.skip("the embedded sample's CMU take is missing")
    walks = sample_walks()
    path = tmp_path / "cmu.mpl"
    assert main(["build-tile", *walks, "--to", str(target), "--out", str(path), "--quiet"]) == 0
    before = _core.load_library(str(path))
    capsys.readouterr()
    assert main(["build-tile", *walks, "--name", "stroll", "--out", str(path), "--quiet", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["patches"] == ["walk", "stroll"]
    assert printed["report"]["retarget"]["target"] == "library skeleton"
    merged = _core.load_library(str(path))
    assert list(merged.motion.joint_names) == list(before.motion.joint_names) != list(
        mp.load_bvh(walks[0], scale=0.01).joint_names)
    assert len(merged.patch(1).entries) > 0
    assert np.array_equal(before.patch(0).connections, merged.patch(0).connections)
