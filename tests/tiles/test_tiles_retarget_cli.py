"""build-tile --to TARGET: the library plays on the target skeleton and
records the target and the per-source mapping (issue 6 + issue 3)."""
import json

import pytest

import motionpatch as mp
from motionpatch.cli import main


def test_build_tile_to_target_records_skeleton_and_mapping(tmp_path, capsys):
    mocap = mp.shared_mocap_dir()
    walk = mocap / "bandai_namco" / "dataset-2" / "walk"
    target = mocap / "cmu_motionbuilder_creativeinquiry" / "05_20-mb.bvh"
    if not walk.is_dir() or not target.is_file():
        pytest.skip("shared mocap not available")
    files = mp.take_files(walk, "dataset-2_walk_normal_00[1-3].bvh")
    out = tmp_path / "rt.mpl"
    # Three straight walks make no usable tile: build-tile fails (nothing
    # written) but its JSON report still records the target and the mapping.
    assert main(["build-tile", *map(str, files), "--to", str(target), "--out", str(out), "--quiet", "--json"]) == 1
    assert not out.exists()
    printed = json.loads(capsys.readouterr().out)
    assert printed["ok"] is False
    target_names = mp.load_bvh(str(target)).joint_names
    record = printed["report"]["retarget"]
    assert record["target_joints"] == target_names
    assert len(record["sources"]) == 1  # one source skeleton (Bandai)
    assert len(printed["sources"]) == 3  # one row per take


def test_map_without_a_retarget_is_an_error(tmp_path, capsys):
    """--map applies to a retarget (--to, or takes of several skeletons); one
    skeleton without --to has nothing to map."""
    walk = mp.shared_mocap_dir() / "bandai_namco" / "dataset-2" / "walk"
    if not walk.is_dir():
        pytest.skip("shared mocap not available")
    out = tmp_path / "x.mpl"
    f = mp.take_files(walk, "*.bvh")[0]
    assert main(["build-tile", str(f), "--map", "m.json", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "mapping needs a retarget" in err and "--to" in err
    assert not out.exists()
