#!/usr/bin/env python3
"""Crowd runtime benchmark (not a test): prints a table.

    python scripts/bench_crowd.py --library walk.mpl [--quick] [--large LIB] [--baseline DIR]

Cases (goals from the crowd issues):
  * 1,000 characters x 60 s at 30 fps on one core, full pose output into
    reused caller buffers (chunks of 30 frames): goal < 1.7 ms per output frame.
    Also with the motion statistics off, and stats-only (no poses).
  * 10,000 characters on 2 threads, full poses (foot locking on and off):
    goal <= 5 ms per frame.
  * 100,000 characters on 2 threads (on --large, a library with few
    entries, default --library): all planned, poses for 1,000 of them
    (step(poses_for=...)), and stats only: goal real time (<= 33.3 ms/frame).
  * memory: native state per character (bytes_per_character, at steady step
    sizes), plus the pose output per frame.
  * foot locking: the 1,000-character case with locking off as well (goal:
    locking costs <= 25 %), and sliding/step/accel per segment kind before
    and after locking.
Layouts are square grids of walkable cells at ~0.4 characters per cell, made
smaller (denser) where the layout would pass the runtime's 1,000,000,000
planning states (cells x the tile's entries); the grid column says which.
One more 100,000 row, "jam", is a stress row: the grid the old limit of
50,000,000 states allowed (163 x 163 on a 1,880-entry tile, 3.8 characters
per cell), where most decisions find no move clear of the others.
"tables B/cell" is the layout's planning tables (runtime/safety.h) per cell.
"ms/frame" is wall time; "cpu ms" is this process's CPU time per frame (all
threads), the fairer number on a shared, oversubscribed machine.
--baseline DIR runs every case also with DIR first on PYTHONPATH (another
build of the package, e.g. the previous commit's) and prints new/old ratios.
Each case runs in its own process, so the memory column is its own.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

import numpy as np

MAX_STATES = 1_000_000_000  # docs/limits.md: planning states a layout may have
JAM_STATES = 50_000_000  # the limit before the safety tables were stored per distinct row (the "jam" row)


def grid_side(lib, characters: int, max_states: int = MAX_STATES) -> int:
    entries = len(lib.patch(0).entries)
    side = max(4, int(math.ceil(math.sqrt(characters / 0.4))))
    return min(side, int(math.sqrt(max_states / max(1, entries))))


def run_case(library, characters, seconds, threads, poses, measure, posed=None, foot_lock=True, chunk=30, seed=1,
             max_states=MAX_STATES, label=""):
    """posed: pose this many characters (spread over the crowd) via poses_for; None = all."""
    import motionpatch as mp
    lib = mp.load_library(library)
    side = grid_side(lib, characters, max_states)
    t0 = time.perf_counter()
    crowd = mp.Crowd(lib, mp.Layout.grid(side, side), characters=characters, seed=seed, threads=threads,
                     measure=measure, foot_lock=foot_lock)
    setup = time.perf_counter() - t0
    frames = int(round(seconds * crowd.fps))
    J = crowd.joints
    subset = None if posed is None else np.linspace(0, characters - 1, posed).astype(np.int64).tolist()
    rows = characters if subset is None else len(subset)
    rot = np.empty((rows, chunk, J, 4), np.float32) if poses else None
    pos = np.empty((rows, chunk, 3), np.float32) if poses else None
    t0 = time.perf_counter()
    c0 = time.process_time()
    done = 0
    while done < frames:
        n = min(chunk, frames - done)
        if poses and n != chunk:
            rot = np.empty((rows, n, J, 4), np.float32)
            pos = np.empty((rows, n, 3), np.float32)
        kw = {} if subset is None else {"poses_for": subset}
        crowd.step(n, poses=poses, rotations=rot, root_positions=pos, **kw)
        done += n
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    s = crowd.stats
    return {
        "characters": characters, "seconds": seconds, "threads": threads, "poses": poses, "measure": measure,
        "posed": rows if poses else 0, "foot_lock": foot_lock,
        "grid": f"{side}x{side}", "setup_s": setup, "wall_s": wall, "ms_per_frame": 1e3 * wall / frames, "cpu_ms_per_frame": 1e3 * cpu / frames,
        "planning_ms": 1e3 * s["planning_seconds"] / frames, "synthesis_ms": 1e3 * s["synthesis_seconds"] / frames,
        "cfps": characters * frames / wall, "realtime_x": (frames / crowd.fps) / wall,
        "bytes_per_character": s["bytes_per_character"], "label": label,
        "table_bytes_per_cell": s.get("world_table_bytes", 0) / (side * side),
        "output_bytes_per_character_frame": J * 16 + 12,
        "dead_ends": s["dead_ends"], "close_encounters": s["close_encounters"],
        "avoidance_failures": s["avoidance_failures"], "decisions": s["decisions"],
        "motion": s.get("motion"), "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def run_in_process(case: dict, pythonpath=None, may_fail=False) -> dict | None:
    """may_fail: a case the build cannot run (a baseline with a smaller layout limit) gives None."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    done = subprocess.run([sys.executable, __file__, "--case", json.dumps(case)], capture_output=True, text=True,
                          env=env)
    if done.returncode != 0:
        if may_fail:
            print(f"  (baseline cannot run this case: {done.stderr.strip().splitlines()[-1][:160]})", file=sys.stderr)
            return None
        raise SystemExit(f"case {case} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--library", help="a patch library with a walking tile (.mpl)")
    ap.add_argument("--large", help="library for the 100,000-character cases (few tile entries; default --library)")
    ap.add_argument("--quick", action="store_true", help="short runs (10 s instead of 60 s, 5 s for 10k, 2 s for 100k)")
    ap.add_argument("--skip-10k", action="store_true")
    ap.add_argument("--skip-100k", action="store_true")
    ap.add_argument("--only-100k", action="store_true", help="the 100,000-character rows alone")
    ap.add_argument("--baseline", help="folder put first on PYTHONPATH for a second run of every case (ratios)")
    ap.add_argument("--case", help=argparse.SUPPRESS)  # internal: one case as JSON, result as JSON
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(**json.loads(args.case))))
        return 0
    if not args.library:
        ap.error("--library is required")
    long = 10.0 if args.quick else 60.0
    big = args.large or args.library

    def case(lib, n, sec, thr, poses, measure, posed=None, foot_lock=True, max_states=MAX_STATES, label=""):
        return {"library": lib, "characters": n, "seconds": sec, "threads": thr, "poses": poses, "measure": measure,
                "posed": posed, "foot_lock": foot_lock, "max_states": max_states, "label": label}
    cases = [case(args.library, 1000, long, 1, True, True), case(args.library, 1000, long, 1, True, False),
             case(args.library, 1000, long, 1, True, False, foot_lock=False),
             case(args.library, 1000, long, 1, False, False), case(args.library, 1000, long, 2, True, True)]
    if not args.skip_10k:
        ten = 5.0 if args.quick else 10.0
        cases += [case(args.library, 10000, ten, 2, True, False),
                  case(args.library, 10000, ten, 2, True, False, foot_lock=False),
                  case(args.library, 10000, ten, 2, False, False)]
    if not args.skip_100k:
        hundred = 2.0 if args.quick else 5.0
        cases += [case(big, 100000, hundred, 2, True, False, posed=1000), case(big, 100000, hundred, 2, False, False),
                  case(big, 100000, hundred, 2, True, False, posed=1000, max_states=JAM_STATES, label="jam")]
    if args.only_100k:
        cases = [c for c in cases if c["characters"] == 100000]
    hdr = (f"{'chars':>6} {'posed':>6} {'sim s':>5} {'thr':>3} {'stats':>5} {'grid':>8} {'setup s':>8} "
           f"{'ms/frame':>9} {'cpu ms':>7} {'plan ms':>8} {'synth ms':>8} {'x realtime':>10} {'B/char':>6} "
           f"{'dead':>4} {'close':>6} {'lock':>5} {'tables B/cell':>13} {'row':>4}")
    if args.baseline:
        hdr += f" {'old ms':>8} {'old cpu':>8} {'old plan':>8} {'old B':>6} {'cpu new/old':>11} {'same':>4}"
    print(hdr)
    rows = []
    for c in cases:
        r = run_in_process(c)
        rows.append(r)
        line = (f"{r['characters']:>6} {r['posed']:>6} {r['seconds']:>5.0f} {r['threads']:>3} "
                f"{str(r['measure']):>5} {r['grid']:>8} {r['setup_s']:>8.2f} {r['ms_per_frame']:>9.3f} {r['cpu_ms_per_frame']:>7.3f} "
                f"{r['planning_ms']:>8.3f} {r['synthesis_ms']:>8.3f} {r['realtime_x']:>10.1f} {r['bytes_per_character']:>6} "
                f"{r['dead_ends']:>4} {r['close_encounters']:>6} {str(r['foot_lock']):>5} "
                f"{r['table_bytes_per_cell']:>13.1f} {r['label']:>4}")
        if args.baseline:
            # The same case: a baseline from before poses_for and foot_lock
            # (main before #16's pose subsets and #19) would need them left out.
            old_case = dict(c)
            o = run_in_process(old_case, args.baseline, may_fail=True)
            if o is None:
                print(line + " (baseline: over its layout limit)", flush=True)
                continue
            same = all(o[k] == r[k] for k in ("decisions", "close_encounters", "avoidance_failures", "dead_ends"))
            line += (f" {o['ms_per_frame']:>8.3f} {o['cpu_ms_per_frame']:>8.3f} {o['planning_ms']:>8.3f} "
                     f"{o['bytes_per_character']:>6} {r['cpu_ms_per_frame'] / o['cpu_ms_per_frame']:>11.2f} "
                     f"{'yes' if same else 'NO':>4}")
        print(line, flush=True)
    r0 = rows[0]
    print()
    print(f"memory: native state {r0['bytes_per_character']} B per character with full poses; pose output "
          f"{r0['output_bytes_per_character_frame']} B per character-frame "
          f"({r0['output_bytes_per_character_frame'] * 30 / 1024:.1f} KiB per character-second)")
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
    if args.only_100k:
        return 0
    on = next(r for r in rows if r["characters"] == 1000 and r["poses"] and not r["measure"] and r["foot_lock"])
    off = next(r for r in rows if r["characters"] == 1000 and r["poses"] and not r["measure"] and not r["foot_lock"])
    print(f"foot locking cost at 1,000 characters (poses, no stats): synthesis {off['synthesis_ms']:.3f} -> "
          f"{on['synthesis_ms']:.3f} ms/frame, total cpu {off['cpu_ms_per_frame']:.3f} -> {on['cpu_ms_per_frame']:.3f} "
          f"(+{100 * (on['cpu_ms_per_frame'] / off['cpu_ms_per_frame'] - 1):.0f} %; goal <= 25 %)")
    print("goals: 1,000 chars < 1.7 ms per output frame on one core; 10,000 chars <= 5 ms/frame on 2 threads; "
          "100,000 chars real time (<= 33.3 ms/frame) on 2 threads, poses for those asked; <= 1 KB per character")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
