#!/usr/bin/env python3
"""Prop patch build times and sizes on the real prop takes, beside the paper's
Table 1. Prints a table; no asserts (speed is measured here, not tested).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_props.py
"""
from __future__ import annotations

import time

import motionpatch as mp
from motionpatch import props

PAPER = {"box": "box 11 / 11 (2505 frames)", "seat": "chair 20 / 20 (5836 frames)",
         "extensible": "stairs 31 / 62 / 31 entries, 31 / 326 / 31 connections (9503 frames)"}


def timed(fn, repeat=3):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    m = mp.shared_mocap_dir()
    rows = []
    cases = [
        ("box (climb, sit, lower)", [m / "cmu_iclone_dragonforged/001_08.bvh"], "box", 0.3),
        ("box (climb, jump down)", [m / "cmu_iclone_dragonforged/001_14.bvh"], "box", 0.4),
        ("obstacle (hop + jump)", [m / "sfu_motionviewer/HopOverObstacle001.bvh",
                                   m / "sfu_motionviewer/JumpOverObstacle001.bvh"], "obstacle", 0.5),
        ("row of obstacles", [m / "sfu_motionviewer/HopOverObstacle001.bvh",
                              m / "sfu_motionviewer/JumpOverObstacle001.bvh"], "extensible", None),
    ]
    for label, files, kind, margin in cases:
        db = props.load_prop_takes(files)
        t0 = time.perf_counter()
        boxes = [props.suggest_box(db, t, "obstacle" if kind == "extensible" else kind).box for t in range(len(db.takes))]
        t_suggest = time.perf_counter() - t0
        if len(boxes) > 1:  # one prop, one size
            a = boxes[0]
            boxes = [a] + [props.PropBox(b.cx, b.cy, a.cz, a.sx, a.sy, a.sz, b.yaw) for b in boxes[1:]]
        t_build, (lib, rep) = timed(lambda: props.build_patch(db, kind, boxes, margin=margin))
        parts = " / ".join(f"{len(p.entries)}" for p in lib.patches)
        conns = " / ".join(f"{len(p.connections)}" for p in lib.patches)
        feet = rep["build"].get("feet", {})
        rows.append((label, db.frame_count, parts, conns, len(rep["removed"]), t_suggest * 1000, t_build * 1000,
                     feet.get("floor_error_cm_p95", 0), feet.get("top_error_cm_median", 0),
                     feet.get("min_clearance_cm", 0), feet.get("max_penetration_cm", 0), PAPER.get(kind, "-")))
    head = ("patch", "frames", "entries", "connections", "removed", "suggest ms", "build ms", "floor p95 cm",
            "top med cm", "clear cm", "penetr cm", "paper Table 1")
    print(" | ".join(head))
    for r in rows:
        print(f"{r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.1f} | {r[6]:.1f} | {r[7]:.1f} | {r[8]:.1f} | "
              f"{r[9]:.1f} | {r[10]:.1f} | {r[11]}")


if __name__ == "__main__":
    main()
