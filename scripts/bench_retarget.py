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
import time

import numpy as np

import motionpatch
from motionpatch import _core
from motionpatch import retargeting as rt

LIMBS = [
    ("left thigh", "left_thigh", "left_shin"), ("right thigh", "right_thigh", "right_shin"),
    ("left shin", "left_shin", "left_foot"), ("right shin", "right_shin", "right_foot"),
    ("left upper arm", "left_upper_arm", "left_forearm"), ("right upper arm", "right_upper_arm", "right_forearm"),
    ("left forearm", "left_forearm", "left_hand"), ("right forearm", "right_forearm", "right_hand"),
    ("spine", "pelvis", "head"),
]


def load(path, **kw):
    mode = rt._guess_position_mode(str(path)) if path.is_file() else "replace"
    return motionpatch.load_bvh(path, position_mode=mode, **kw)


def directions(db, roles):
    pos = db.world_positions(z_up=False)
    n = db.joint_names
    out = {}
    for label, a, b in LIMBS:
        d = pos[:, n.index(roles[b])] - pos[:, n.index(roles[a])]
        out[label] = d / np.linalg.norm(d, axis=1, keepdims=True)
    return out


def angles(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(1), -1, 1)))


def oracle(title, a, b):
    ra, _ = rt.find_roles(a.skeleton)
    rb, _ = rt.find_roles(b.skeleton)
    ab = rt.retarget(a, rt.target_from_database(b))
    ba = rt.retarget(b, rt.target_from_database(a))
    da, db_, dab, dba = directions(a, ra), directions(b, rb), directions(ab, rb), directions(ba, ra)
    n = min(a.frame_count, b.frame_count)
    print(f"\n{title}  (degrees; 'files' = A vs B as exported; A->B = A retargeted onto B's skeleton vs B)")
    print(f"{'limb':16s} {'files med':>9s} {'p95':>6s} | {'A->B med':>8s} {'p95':>6s} | {'B->A med':>8s} {'p95':>6s}")
    for label, _, _ in LIMBS:
        f, x, y = (angles(da[label][:n], db_[label][:n]), angles(dab[label][:n], db_[label][:n]),
                   angles(dba[label][:n], da[label][:n]))
        print(f"{label:16s} {np.median(f):9.2f} {np.percentile(f, 95):6.2f} | {np.median(x):8.2f} "
              f"{np.percentile(x, 95):6.2f} | {np.median(y):8.2f} {np.percentile(y, 95):6.2f}")


def sliding(db, roles, contacts):
    pos = db.world_positions(z_up=False)
    n = db.joint_names
    v = []
    for side in ("left", "right"):
        a = pos[:, n.index(roles[f"{side}_foot"])]
        d = a[2:] - a[:-2]
        s = np.full(len(a), np.nan)
        s[1:-1] = np.hypot(d[:, 0], d[:, 2]) * db.fps / 2
        for _, first, count in db.takes:  # no differences across take boundaries
            s[first] = s[first + count - 1] = np.nan
        sel = s[contacts[side]]
        v.append(sel[np.isfinite(sel)])
    v = np.concatenate(v)
    return float(v.mean()), int(len(v))


def contacts_of(db, roles):
    pos = db.world_positions(z_up=False)
    n = db.joint_names
    leg = _core.leg_length(db.skeleton, roles)
    feet = [n.index(roles[k]) for k in ("left_foot", "right_foot", "left_toe", "right_toe") if roles.get(k)]
    out = {}
    for side in ("left", "right"):
        flags = np.zeros(db.frame_count, bool)
        for _, first, count in db.takes:
            p = pos[first:first + count]
            floor = _core.detect_floor(p, feet, db.fps, leg)
            flags[first:first + count] = _core.foot_contacts(p, n.index(roles[f"{side}_foot"]), floor, db.fps, leg)
        out[side] = flags
    return out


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
        src = src.scaled(_core.guess_unit_scale(src.skeleton, roles))
        c = contacts_of(src, roles)
        s0, n = sliding(src, roles, c)
        for tname, target in (("CMU MotionBuilder", cmu), ("Daz", daz)):
            if tname == "CMU MotionBuilder" and "01_01" in str(path):
                continue
            off, rep = rt.retarget(src, target, return_report=True)
            on = rt.retarget(src, target, foot_ik=True)
            s1, _ = sliding(off, target.roles, c)
            s2, _ = sliding(on, target.roles, c)
            print(f"{label + ' -> ' + tname:52s} {n:10d} {s0:8.4f} {s1:8.4f} {s2:8.4f} {rep.leg_ratio:6.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
