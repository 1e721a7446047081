#!/usr/bin/env python3
"""A walk tile from Bandai walking on its own skeleton beside the same takes
retargeted onto the CMU MotionBuilder skeleton (entries, connections).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/retarget_tile_report.py [--takes N] [--size 1.6]

Uses the tile builder's public call (motionpatch.tiles.build_tile) on a Database
in metres; the retargeted one comes from motionpatch.load_retargeted, so this is
exactly what `build-tile --to TARGET.bvh` would do.
"""
from __future__ import annotations

import argparse
import time

import motionpatch
from motionpatch import retargeting as rt
from motionpatch import tiles


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--takes", type=int, default=20, help="Bandai dataset-2 walk takes to use (sorted by name)")
    ap.add_argument("--size", type=float, default=1.6, help="tile side [m]")
    args = ap.parse_args()
    mocap = motionpatch.shared_mocap_dir()
    files = motionpatch.find_bvh_files(mocap / "bandai_namco/dataset-2/walk")[: args.takes]
    native = motionpatch.load_bvh(files, scale=0.01, fps=30.0)
    cmu = rt.target_from_bvh(mocap / "cmu_motionbuilder_fairmotion/01_01.bvh")
    retargeted, _ = rt.load_retargeted(files, cmu, fps=30.0)
    rows = []
    for label, db in (("Bandai native (22 joints)", native), ("Bandai -> CMU skeleton (31 joints)", retargeted)):
        t0 = time.perf_counter()
        lib = tiles.build_tile(db, size=args.size, scale=1.0, fps=30.0)
        s = tiles.tile_summary(lib)
        rows.append((label, s, time.perf_counter() - t0))
    print(f"walk tile {args.size} m from {len(files)} Bandai walk takes ({native.frame_count} frames at 30 fps)")
    print(f"{'database':36s} {'entries':>8s} {'connections':>12s} {'per side (entries)':>22s} {'seconds':>8s}")
    for label, s, sec in rows:
        print(f"{label:36s} {s['entries']:8d} {s['connections']:12d} {str(s['entries_per_side']):>22s} {sec:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
