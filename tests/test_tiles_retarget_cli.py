"""build-tile --to TARGET: the library plays on the target skeleton and
records the target and the per-source mapping (issue 6 + issue 3)."""
import json

import pytest

import motionpatch as mp
from motionpatch.cli import main


def test_build_tile_to_target_records_skeleton_and_mapping(tmp_path):
    mocap = mp.shared_mocap_dir()
    walk = mocap / "bandai_namco" / "dataset-2" / "walk"
    target = mocap / "cmu_motionbuilder_creativeinquiry" / "05_20-mb.bvh"
    if not walk.is_dir() or not target.is_file():
        pytest.skip("shared mocap not available")
    files = sorted(walk.glob("dataset-2_walk_normal_00[1-3].bvh"))
    out = tmp_path / "rt.mpl"
    assert main(["build-tile", *map(str, files), "--to", str(target), "--out", str(out), "--quiet"]) == 0
    lib = mp.load_library(str(out))
    target_names = mp.load_bvh(str(target)).joint_names
    assert lib.motion.skeleton.joint_names == target_names
    record = json.loads(lib.build_info)["retarget"]
    assert record["target_joints"] == target_names
    assert len(record["sources"]) == 1  # one source skeleton (Bandai)


def test_map_without_to_is_an_error(tmp_path, capsys):
    walk = mp.shared_mocap_dir() / "bandai_namco" / "dataset-2" / "walk"
    if not walk.is_dir():
        pytest.skip("shared mocap not available")
    out = tmp_path / "x.mpl"
    f = sorted(walk.glob("*.bvh"))[0]
    assert main(["build-tile", str(f), "--map", "m.json", "--out", str(out), "--quiet"]) == 1
    assert "--map needs --to" in capsys.readouterr().err
    assert not out.exists()
