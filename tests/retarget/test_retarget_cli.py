"""motionpatch retarget: BVH files on the target skeleton, atomic, mapping files."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from motionpatch import cli
from motionpatch import retargeting as rt
from retarget_fixtures import BANDAI_WALK, MB_01_01, limb_directions, angles_deg


def test_cli_writes_target_skeleton_bvh(mocap_dir, tmp_path, capsys):
    out = tmp_path / "out"
    src = mocap_dir / BANDAI_WALK
    target = mocap_dir / MB_01_01
    rc = cli.main(["retarget", str(src), str(mocap_dir / "sfu_motionviewer/HopOverObstacle001.bvh"),
                   "--to", str(target), "--out", str(out), "--save-map", str(tmp_path / "map.json"), "--json"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert [r["output"] for r in report] == [str(out / "dataset-2_walk_normal_001.bvh"),
                                             str(out / "HopOverObstacle001.bvh")]
    written = motionpatch.load_bvh(out / "dataset-2_walk_normal_001.bvh")
    tgt = motionpatch.load_bvh(target)
    assert written.joint_names == tgt.joint_names
    assert np.allclose(written.skeleton.offsets[1:], tgt.skeleton.offsets[1:], atol=1e-5)  # file units kept
    # The written file holds the retargeted motion: limbs point where Bandai's do.
    ban = motionpatch.load_bvh(src)
    rb, _ = rt.find_roles(ban.skeleton)
    rw, _ = rt.find_roles(written.skeleton)
    d0, d1 = limb_directions(ban, rb), limb_directions(written, rw)
    for limb in ("left thigh", "right shin", "left forearm"):
        assert np.percentile(angles_deg(d0[limb], d1[limb]), 99) < 0.01
    assert not list(out.glob("*.tmp-*"))
    saved = rt.Mapping.load(tmp_path / "map.json")
    assert saved.source_roles["left_thigh"] == "UpperLeg_L" and saved.target_roles["left_thigh"] == "LeftUpLeg"


def test_cli_bad_mapping_writes_nothing(mocap_dir, tmp_path, capsys):
    out = tmp_path / "out"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"source": {"roles": {"left_foot": "NoSuchFoot"}}}))
    rc = cli.main(["retarget", str(mocap_dir / BANDAI_WALK), "--to", str(mocap_dir / MB_01_01),
                   "--map", str(bad), "--out", str(out)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "'NoSuchFoot'" in err and "Foot_L" in err  # names the missing joint and lists the real ones
    assert not out.exists() or not list(out.iterdir())
