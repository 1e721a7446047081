#!/usr/bin/env python3
"""Crowd runtime benchmark (not a test): prints a table.

    python scripts/bench_crowd.py --library walk.mpl [--quick]

Cases (goals from the crowd issue):
  * 1,000 characters x 60 s at 30 fps on one core, full pose output into
    reused caller buffers (chunks of 30 frames): goal < 1.7 ms per output frame.
    Also with the motion statistics off, and stats-only (no poses).
  * 10,000 characters on 2 threads: goal real time (< 33.3 ms per frame).
  * memory: native state per character, plus the pose output per frame.
  * foot locking: the 1,000-character case with locking off as well (goal:
    locking costs <= 25 %), and sliding/step/accel per segment kind before
    and after locking.
Layouts are square grids of walkable cells at ~0.4 characters per cell.
"ms/frame" is wall time; "cpu ms" is this process's CPU time per frame (all
threads), the fairer number on a shared, oversubscribed machine.
"""
from __future__ import annotations

import argparse
import math
import resource
import time

import numpy as np

import motionpatch as mp


def run_case(lib, characters, seconds, threads, poses, measure, foot_lock=True, chunk=30, seed=1):
    side = max(4, int(math.ceil(math.sqrt(characters / 0.4))))
    t0 = time.perf_counter()
    crowd = mp.Crowd(lib, mp.Layout.grid(side, side), characters=characters, seed=seed, threads=threads,
                     measure=measure, foot_lock=foot_lock)
    setup = time.perf_counter() - t0
    frames = int(round(seconds * crowd.fps))
    J = crowd.joints
    rot = np.empty((characters, chunk, J, 4), np.float32) if poses else None
    pos = np.empty((characters, chunk, 3), np.float32) if poses else None
    t0 = time.perf_counter()
    c0 = time.process_time()
    done = 0
    while done < frames:
        n = min(chunk, frames - done)
        if poses and n != chunk:
            rot = np.empty((characters, n, J, 4), np.float32)
            pos = np.empty((characters, n, 3), np.float32)
        crowd.step(n, poses=poses, rotations=rot, root_positions=pos)
        done += n
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    s = crowd.stats
    return {
        "characters": characters, "seconds": seconds, "threads": threads, "poses": poses, "measure": measure,
        "foot_lock": foot_lock,
        "grid": f"{side}x{side}", "setup_s": setup, "wall_s": wall, "ms_per_frame": 1e3 * wall / frames, "cpu_ms_per_frame": 1e3 * cpu / frames,
        "planning_ms": 1e3 * s["planning_seconds"] / frames, "synthesis_ms": 1e3 * s["synthesis_seconds"] / frames,
        "cfps": characters * frames / wall, "realtime_x": (frames / crowd.fps) / wall,
        "bytes_per_character": s["bytes_per_character"],
        "output_bytes_per_character_frame": J * 16 + 12,
        "dead_ends": s["dead_ends"], "close_encounters": s["close_encounters"],
        "avoidance_failures": s["avoidance_failures"], "decisions": s["decisions"],
        "motion": s.get("motion"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", required=True, help="a patch library with a walking tile (.mpl)")
    ap.add_argument("--quick", action="store_true", help="short runs (10 s instead of 60 s, 5 s for 10k)")
    ap.add_argument("--skip-10k", action="store_true")
    args = ap.parse_args()
    lib = mp.load_library(args.library)
    long = 10.0 if args.quick else 60.0
    cases = [
        (1000, long, 1, True, True),
        (1000, long, 1, True, False),
        (1000, long, 1, True, False, False),
        (1000, long, 1, False, False),
        (1000, long, 2, True, True),
    ]
    if not args.skip_10k:
        cases += [(10000, 5.0 if args.quick else 10.0, 2, True, False),
                  (10000, 5.0 if args.quick else 10.0, 2, False, False)]
    rows = []
    print(f"library: {lib}  tile: {lib.patch(0)}")
    hdr = (f"{'chars':>6} {'sim s':>6} {'thr':>3} {'poses':>5} {'stats':>5} {'grid':>8} {'setup s':>8} "
           f"{'ms/frame':>9} {'cpu ms':>7} {'plan ms':>8} {'synth ms':>8} {'char-frames/s':>14} {'x realtime':>10} "
           f"{'dead':>4} {'close':>6} {'lock':>5}")
    print(hdr)
    for c in cases:
        r = run_case(lib, *c)
        rows.append(r)
        print(f"{r['characters']:>6} {r['seconds']:>6.0f} {r['threads']:>3} {str(r['poses']):>5} "
              f"{str(r['measure']):>5} {r['grid']:>8} {r['setup_s']:>8.2f} {r['ms_per_frame']:>9.3f} {r['cpu_ms_per_frame']:>7.3f} "
              f"{r['planning_ms']:>8.3f} {r['synthesis_ms']:>8.3f} {r['cfps']:>14,.0f} {r['realtime_x']:>10.1f} "
              f"{r['dead_ends']:>4} {r['close_encounters']:>6} {str(r['foot_lock']):>5}", flush=True)
    r0 = rows[0]
    print()
    print(f"memory: native state {r0['bytes_per_character']} B per character; pose output "
          f"{r0['output_bytes_per_character_frame']} B per character-frame "
          f"({r0['output_bytes_per_character_frame'] * 30 / 1024:.1f} KiB per character-second)")
    print(f"peak RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    m = r0["motion"]
    if m:
        print(f"junction pose step p95 {m['junction_step']['p95']:.4f} m vs source {m['source_step']['p95']:.4f} m "
              f"(x{m['junction_step_p95_ratio']:.2f}); junction accel p95 x{m['junction_accel_p95_ratio']:.2f}; "
              f"foot sliding {m['foot_sliding']['mean']:.3f} m/s vs source {m['source_foot_sliding']['mean']:.3f} "
              f"(x{m['foot_sliding_ratio']:.2f})")
        for kind, k in m["kinds"].items():
            for when in ("unlocked", "output"):
                if k[when] and k[when]["foot_sliding"]["count"]:
                    v = k[when]
                    print(f"  {kind:>8} {'before' if when == 'unlocked' else 'after':>6} locking: sliding x{v['foot_sliding_ratio']:.2f}"
                          f" of the source, junction step p99.9 x{v['junction_step_p999_ratio']:.2f}, accel p99.9"
                          f" x{v['junction_accel_p999_ratio']:.2f}")
    on = next(r for r in rows if r["characters"] == 1000 and r["poses"] and not r["measure"] and r["foot_lock"])
    off = next(r for r in rows if r["characters"] == 1000 and r["poses"] and not r["measure"] and not r["foot_lock"])
    print(f"foot locking cost at 1,000 characters (poses, no stats): synthesis {off['synthesis_ms']:.3f} -> "
          f"{on['synthesis_ms']:.3f} ms/frame, total cpu {off['cpu_ms_per_frame']:.3f} -> {on['cpu_ms_per_frame']:.3f} "
          f"(+{100 * (on['cpu_ms_per_frame'] / off['cpu_ms_per_frame'] - 1):.0f} %; goal <= 25 %)")
    print("goals: 1,000 chars < 1.7 ms per output frame on one core; 10,000 chars real time (< 33.3 ms/frame) on 2")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
