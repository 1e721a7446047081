"""The same capture exported to two skeletons: retargeting one onto the
other's skeleton must reproduce the other file's limb directions as well as
the two files agree with each other (within 2 degrees, median and p95)."""
from __future__ import annotations

import numpy as np

from retarget_fixtures import DAZ_05_20, ICLONE_01_01, MB_01_01, MB_05_20, format_table, load, oracle_table

TOLERANCE_DEG = 2.0


def test_cmu_05_20_motionbuilder_vs_daz(mocap_dir):
    mb, daz = load(mocap_dir, MB_05_20), load(mocap_dir, DAZ_05_20)
    table = oracle_table(mb, daz)
    print("\n" + format_table("CMU 05_20: A = MotionBuilder (31 joints), B = Daz (43 joints)", table))
    for label, (files_med, files_p95, ab_med, ab_p95, ba_med, ba_p95) in table.items():
        assert ab_med <= files_med + TOLERANCE_DEG, (label, ab_med, files_med)
        assert ba_med <= files_med + TOLERANCE_DEG, (label, ba_med, files_med)
        assert ab_p95 <= files_p95 + TOLERANCE_DEG, (label, ab_p95, files_p95)
        assert ba_p95 <= files_p95 + TOLERANCE_DEG, (label, ba_p95, files_p95)


def test_wrong_rest_alignment_would_show(mocap_dir):
    """The oracle can fail: copying world rotations without rest alignment
    (Daz rotations on the MotionBuilder skeleton) is off by tens of degrees."""
    from motionpatch import retargeting as rt
    from retarget_fixtures import angles_deg, limb_directions

    mb, daz = load(mocap_dir, MB_05_20), load(mocap_dir, DAZ_05_20)
    bandai = load(mocap_dir, "bandai_namco/dataset-1/dataset-1_walk_normal_001.bvh")
    # Bandai's rest pose has every bone along local X: its raw local rotations
    # put on a Y-along-bone skeleton point the limbs tens of degrees wrong.
    on_cmu = rt.retarget(bandai, rt.target_from_database(mb))
    raw = on_cmu.copy()
    rb, _ = rt.find_roles(bandai.skeleton)
    rm, _ = rt.find_roles(mb.skeleton)
    for role in ("left_thigh", "left_shin"):
        raw.local_rotations[:, mb.joint_names.index(rm[role])] = bandai.local_rotations[:, bandai.joint_names.index(rb[role])]
    good = limb_directions(on_cmu, rm)["left shin"]
    bad = limb_directions(raw, rm)["left shin"]
    assert np.median(angles_deg(good, bad)) > 20.0


def test_cmu_01_01_motionbuilder_vs_iclone_report(mocap_dir):
    """The iClone copy was retargeted by another tool onto another body and is
    at 60 fps: report the figures (MotionBuilder resampled to 60 fps)."""
    mb = load(mocap_dir, MB_01_01).resample(60.0)
    ic = load(mocap_dir, ICLONE_01_01)
    table = oracle_table(mb, ic)
    print("\n" + format_table("CMU 01_01: A = MotionBuilder (fairmotion, 60 fps), B = iClone CC", table))
    for label, (files_med, _, ab_med, _, ba_med, _) in table.items():
        # Limbs are transferred by direction: no worse than the files' own disagreement.
        if label != "spine":
            assert ab_med <= files_med + TOLERANCE_DEG and ba_med <= files_med + TOLERANCE_DEG, label
