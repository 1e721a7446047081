"""Tiles per walking style in one library (issue 15; docs/tiles.md "Tile
families" and "Adding a tile to a library"): `build-tile --name walk --style
S` makes tile 'walk-S' of motion type 'walk'. Bandai's feminine and
masculine walk and turn takes never reverse within a 1.6 m tile, so no omni
tile exists; the default family falls back to the turn rule (every kind but
dead ends), which `check` recognises. Before the turn rule, build-tile
failed on them ("no tile kind is complete")."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import motionpatch as mp
from motionpatch.cli import main

FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")
DEAD_ENDS = (1, 2, 4, 8)  # one open side: S, E, N, W


def takes(mocap_dir: Path, style: str) -> list[str]:
    base = Path(mocap_dir) / "bandai_namco" / "dataset-2"
    per_folder = [mp.take_files(base / f, f"*_{style}_*.bvh") for f in FOLDERS]
    if not all(per_folder):  # the full set and the embedded sample have them
        pytest.skip(f"needs Bandai Namco dataset-2 {style} walk and turn takes")
    return [str(p) for found in per_folder for p in found]


def test_style_tiles_build_with_the_turn_rule_into_one_library(mocap_dir, tmp_path, capsys):
    out = tmp_path / "styles.mpl"
    assert main(["build-tile", *takes(mocap_dir, "feminine"), "--name", "walk", "--style", "feminine",
                 "--out", str(out), "--json", "--quiet"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["patches"] == ["walk-feminine"]
    assert report["report"]["counts"]["family"] == "turns"
    assert main(["build-tile", *takes(mocap_dir, "masculine"), "--name", "walk", "--style", "masculine",
                 "--out", str(out), "--quiet"]) == 0
    assert "turn rule" in capsys.readouterr().out
    lib = mp.load_library(str(out))
    assert [(p.name, p.motion_type) for p in lib.patches] == [("walk-feminine", "walk"), ("walk-masculine", "walk")]
    assert mp.library_styles(lib) == ["feminine", "masculine"]
    for k in range(2):
        tile = lib.patch(k)
        c = tile.connections
        entry_side = tile.entries["side"][c["entry"]]
        exit_side = tile.exits["side"][c["exit"]]
        assert not (entry_side == exit_side).any()  # no U-turn connection is kept
        masks = [m for m in range(1, 16) if (tile.complete_masks >> m) & 1]
        assert 15 in masks and not set(DEAD_ENDS) & set(masks)
        assert len(masks) == 11, masks
    assert main(["check", str(out), "--random-walk", "50000", "--json"]) == 0
    checked = json.loads(capsys.readouterr().out)
    assert all(t["ok"] and t["check"]["turns"] and t["random_walk"]["dead_ends"] == 0 for t in checked["tiles"])


def test_bad_style_name_is_refused(tmp_path, capsys):
    out = tmp_path / "x.mpl"
    sample = Path(mp.sample_mocap_dir()) / "bandai_namco" / "dataset-2" / "walk"
    files = [str(p) for p in mp.take_files(sample, "*_normal_*.bvh")][:2]
    assert main(["build-tile", *files, "--name", "walk", "--style", "a=b", "--out", str(out), "--quiet"]) == 1
    assert "--style 'a=b'" in capsys.readouterr().err
    assert not out.exists()
