#!/usr/bin/env python3
"""Retargeting benchmark and report (prints tables; no asserts).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_retarget.py [--quick]

1. Speed: load the whole Bandai Namco set, retarget it onto the CMU
   MotionBuilder skeleton (without and with foot IK): frames per second.
2. Per-limb world-direction angles for the two oracle pairs (the same capture
   from two exporters): the files' own disagreement beside ours.
3. Ankle sliding during the source's foot contacts, source vs retargeted
   with foot IK off and on.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


import motionpatch
from motionpatch import _core
from motionpatch import retargeting as rt

# The measurements are the retarget tests' own NumPy oracles.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from retarget_fixtures import ankle_sliding, format_table, oracle_table, source_contacts  # noqa: E402



def load(path, **kw):
    mode = motionpatch.mocap.guess_units(path)["position_mode"] if path.is_file() else "replace"
    return motionpatch.load_bvh(path, position_mode=mode, **kw)


def oracle(title, a, b):
    print("\n" + format_table(f"{title}  (degrees; 'files' = A vs B as exported; A->B = A retargeted onto B's "
                                f"skeleton vs B)", oracle_table(a, b)))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only dataset-1 for the speed table")
    args = ap.parse_args()
    mocap = motionpatch.shared_mocap_dir()
    cmu = rt.target_from_bvh(mocap / "cmu_motionbuilder_fairmotion/01_01.bvh")

    folder = mocap / "bandai_namco" / ("dataset-1" if args.quick else "")
    def timed(fn):
        w, c = time.perf_counter(), time.process_time()
        r = fn()
        return r, time.perf_counter() - w, time.process_time() - c

    ban, w_load, c_load = timed(lambda: motionpatch.load_bvh(folder))
    out, w_rt, c_rt = timed(lambda: rt.retarget(ban, cmu))
    _, w_ik, c_ik = timed(lambda: rt.retarget(ban, cmu, foot_ik=True))
    F = ban.frame_count
    print(f"Speed ({F} frames in {len(ban.takes)} Bandai takes, 22 -> {out.joint_count} joints; wall clock on a "
          f"shared machine, CPU = all threads)")
    print(f"{'step':34s} {'wall s':>7s} {'frames/s':>10s} {'CPU s':>7s} {'frames/CPU s':>13s}")
    for label, w, c in (("load BVH (parallel parse)", w_load, c_load), ("retarget onto CMU", w_rt, c_rt),
                        ("retarget onto CMU + foot IK", w_ik, c_ik)):
        print(f"{label:34s} {w:7.2f} {F / w:10.0f} {c:7.2f} {F / c:13.0f}")

    oracle("CMU 05_20: A = MotionBuilder (31 joints), B = Daz (43 joints)",
           load(mocap / "cmu_motionbuilder_creativeinquiry/05_20-mb.bvh"),
           load(mocap / "cmu_daz_creativeinquiry/05_20-daz.bvh"))
    oracle("CMU 01_01: A = MotionBuilder (fairmotion, resampled 120 -> 60 fps), B = iClone CC (100 joints)",
           load(mocap / "cmu_motionbuilder_fairmotion/01_01.bvh").resample(60.0),
           load(mocap / "cmu_iclone_dragonforged/001_01.bvh"))

    daz = rt.target_from_bvh(mocap / "cmu_daz_creativeinquiry/05_20-daz.bvh")
    print("\nAnkle sliding during the source's foot contacts (mean horizontal ankle speed, m/s)")
    print(f"{'source -> target':52s} {'contact fr':>10s} {'source':>8s} {'IK off':>8s} {'IK on':>8s} {'ratio':>6s}")
    sources = [("Bandai walk (76 takes)", mocap / "bandai_namco/dataset-2/walk"),
               ("Bandai run (144 takes)", mocap / "bandai_namco/dataset-2/run"),
               ("SFU hop over obstacle", mocap / "sfu_motionviewer/HopOverObstacle001.bvh"),
               ("CMU 01_01 playground", mocap / "cmu_motionbuilder_fairmotion/01_01.bvh")]
    if args.quick:
        sources = sources[2:]
    for label, path in sources:
        src = load(path)
        roles, _ = rt.find_roles(src.skeleton)
        src = src.scaled(motionpatch.mocap.guess_units(path)["scale"])
        c = source_contacts(src, roles)
        s0, n = ankle_sliding(src, roles, c, with_count=True)
        for tname, target in (("CMU MotionBuilder", cmu), ("Daz", daz)):
            if tname == "CMU MotionBuilder" and "01_01" in str(path):
                continue
            off, rep = rt.retarget(src, target, return_report=True)
            on = rt.retarget(src, target, foot_ik=True)
            s1 = ankle_sliding(off, target.roles, c)
            s2 = ankle_sliding(on, target.roles, c)
            print(f"{label + ' -> ' + tname:52s} {n:10d} {s0:8.4f} {s1:8.4f} {s2:8.4f} {rep.leg_ratio:6.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
