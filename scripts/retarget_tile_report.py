#!/usr/bin/env python3
"""A walk tile from Bandai walking on its own skeleton beside the same takes
retargeted onto the CMU MotionBuilder skeleton (entries, connections).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/retarget_tile_report.py [--takes N] [--style normal|all|...] [--size 1.6]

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
    ap.add_argument("--takes", type=int, default=1000,
                    help="takes per Bandai dataset-2 folder (walk, walk-turn-left, walk-turn-right), sorted by name")
    ap.add_argument("--style", default="normal",
                    help="Bandai style in the file names (the tile tests' set is 'normal'); 'all' = every style")
    ap.add_argument("--size", type=float, default=1.6, help="tile side [m]")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="tile builder parameter (native/tiles/tile_params.h), e.g. require_omni=false")
    args = ap.parse_args()
    params = {}
    for p in args.param:
        k, v = p.split("=", 1)
        params[k] = {"true": True, "false": False}.get(v.lower(), None)
        if params[k] is None:
            params[k] = float(v) if "." in v else int(v)
    mocap = motionpatch.shared_mocap_dir()
    files = []
    for folder in ("walk", "walk-turn-left", "walk-turn-right"):
        found = motionpatch.find_bvh_files(mocap / "bandai_namco/dataset-2" / folder)
        if args.style != "all":
            found = [f for f in found if f"_{args.style}_" in f.rsplit("/", 1)[-1]]
        files += found[: args.takes]
    native = motionpatch.load_bvh(files, scale=0.01, fps=30.0)
    cmu = rt.target_from_bvh(mocap / "cmu_motionbuilder_fairmotion/01_01.bvh")
    retargeted, _ = rt.load_retargeted(files, cmu, fps=30.0)
    rows = []
    for label, db in (("Bandai native (22 joints)", native), ("Bandai -> CMU skeleton (31 joints)", retargeted)):
        t0 = time.perf_counter()
        lib = tiles.build_tile(db, size=args.size, scale=1.0, fps=30.0, **params)
        s = tiles.tile_summary(lib)
        s["counts"] = tiles.build_report(lib).get("counts", {})
        rows.append((label, s, time.perf_counter() - t0))
    print(f"params {params or 'defaults'}")
    print(f"walk tile {args.size} m from {len(files)} Bandai walk/turn takes ({native.frame_count} frames at 30 fps)")
    print(f"{'database':36s} {'entries':>8s} {'connections':>12s} {'per side (entries)':>22s} {'seconds':>8s}")
    for label, s, sec in rows:
        print(f"{label:36s} {s['entries']:8d} {s['connections']:12d} {str(s['entries_per_side']):>22s} {sec:8.1f}")
        c = s.get("counts", {})
        if c:
            print(f"{'':36s} before pruning: entries {c.get('entries_before_pruning')}, connections "
                  f"{c.get('connections_before_pruning')}; similar pairs of the searched rows "
                  f"{c.get('similar_pairs_searched')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
