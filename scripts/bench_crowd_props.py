#!/usr/bin/env python3
"""Props in the crowd runtime, benchmark (not a test): prints a table.

    python scripts/bench_crowd_props.py --library props.mpl [--pose-metric positions --pose-threshold 0.3] [--quick]

The library holds the walk tile and the prop patches (sit_box, climb_box,
hurdle, hurdles.* as tests/props_fixtures.py builds them). Cases:
  * world build with 4 props (props connect for each, then the tables);
  * layout random walk, 10^6 transitions (goal: well under a second);
  * a crowd on the same layout, stats only, with and without props
    (planning cost of bridges, occupancy and the attraction to props);
  * move_prop of the seat (re-connect + rebuild).
"ms" is wall time, "cpu ms" this process's CPU time (fairer on a shared machine).
"""
from __future__ import annotations

import argparse
import time

import motionpatch as mp
from motionpatch.crowd import layout_random_walk


def layout_with_props(lib, props=True):
    layout = mp.Layout.grid(12, 8)
    if props:
        layout.add_prop("seat", "sit_box", 4.0, 4.0, 0.0)
        layout.add_prop("box", "climb_box", 12.0, 4.0, 0.0)
        layout.add_prop("hurdle", "hurdle", 16.0, 8.8, 0.0)
        layout.add_prop("row", "hurdles", 4.0, 9.6, 0.0, periods=1)
    return layout


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, 1e3 * (time.perf_counter() - t0), 1e3 * (time.process_time() - c0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", required=True)
    ap.add_argument("--pose-metric", choices=["rotations", "positions"], default="positions", help="props connect pose metric")
    ap.add_argument("--pose-threshold", type=float, default=0.3, help="props connect pose threshold (metric's unit)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    lib = mp.load_library(args.library)
    connect = {"pose_metric": args.pose_metric, "pose_threshold": args.pose_threshold}
    rows = []
    walk, ms, cpu = timed(lambda: layout_random_walk(lib, layout_with_props(lib), 1, 1, connect))
    rows.append(("world build, 4 props (connect + tables)", ms, cpu, f"{walk['blocked_connections']} blocked, "
                 f"{sum(p['bridges_in'] + p['bridges_out'] for p in walk['props'])} bridges"))
    n = 10 ** 5 if args.quick else 10 ** 6
    walk, ms, cpu = timed(lambda: layout_random_walk(lib, layout_with_props(lib), n, 1, connect))
    rows.append((f"random walk {n} transitions (walk only)", 1e3 * walk["seconds"], float("nan"),
                 f"{walk['dead_ends']} dead ends, {walk['moves']['bridge in']} bridges in"))
    chars, seconds = (100, 10) if args.quick else (300, 30)
    for props in (False, True):
        crowd = mp.Crowd(lib, layout_with_props(lib, props), characters=chars, seed=1, measure=False, connect=connect)
        res, ms, cpu = timed(lambda: crowd.simulate(seconds, poses=False))
        frames = res.stats["frames"]
        st = res.stats
        extra = f"{st['close_encounters']} close encounters, min {st['min_distance']:.3f} m"
        if props:
            extra += "; " + ", ".join(f"{p['name']} {p['uses']}" for p in st["props"]) + " uses"
        rows.append((f"crowd {chars} x {seconds} s stats only, {'with' if props else 'no'} props, per frame",
                     ms / frames, cpu / frames, extra))
    crowd = mp.Crowd(lib, layout_with_props(lib), characters=chars, seed=1, measure=False, connect=connect)
    crowd.step(60, poses=False)
    _, ms, cpu = timed(lambda: crowd.move_prop("seat", 8.0, 5.6, 0.5))
    rows.append(("move_prop seat (connect + rebuild)", ms, cpu, ""))
    print(f"{'case':<60} {'ms':>10} {'cpu ms':>10}  notes")
    for name, ms, cpu, note in rows:
        print(f"{name:<60} {ms:>10.3f} {cpu:>10.3f}  {note}")


if __name__ == "__main__":
    main()
