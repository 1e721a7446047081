#!/usr/bin/env python3
"""Benchmark of motionpatch.similarity on the Bandai Namco walking data
(walk, walk-turn-left, walk-turn-right at 30 fps, scale 0.01).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_similarity.py \
        [--styles normal,masculine] [--thresholds 0.06,0.08,0.1] [--threads 2] [--check 3000]

Prints one row per threshold: frames, pairs kept (directed, both ends),
neighbours per frame, wall and CPU seconds, seconds per stage, candidate
counts per pruning stage and the result's memory. Wall time on a shared
machine is noisy: CPU seconds / threads is the better estimate of an idle
machine's wall time. --check N compares the first N frames with the brute
force search (must be identical).
"""
from __future__ import annotations

import argparse
import resource
import time

import numpy as np

import motionpatch


def cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--styles", default="normal,masculine")
    ap.add_argument("--max-frames", type=int, default=21084, help="cut the database at this many frames (whole takes)")
    ap.add_argument("--thresholds", default="0.06,0.08,0.1")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--check", type=int, default=0)
    args = ap.parse_args()

    base = motionpatch.shared_mocap_dir() / "bandai_namco" / "dataset-2"
    files = []
    for content in ("walk", "walk-turn-left", "walk-turn-right"):
        for style in args.styles.split(","):
            files += sorted(str(p) for p in (base / content).glob(f"*_{style}_*.bvh"))
    # Interleave contents so a frame cap keeps all three kinds of motion.
    groups = {}
    for f in files:
        groups.setdefault(f.split("/")[-2], []).append(f)
    order = [f for trio in zip(*groups.values()) for f in trio]
    db = None
    for f in order:
        take = motionpatch.load_bvh(f, scale=0.01)
        if db is not None and db.frame_count + take.frame_count > args.max_frames:
            break
        db = take if db is None else (db.append(take) or db)
    print(f"{db.frame_count} frames in {len(db.takes)} takes ({args.styles}), threads {args.threads}")
    header = (f"{'thr':>5} {'pairs':>9} {'/frame':>7} {'wall s':>7} {'cpu s':>7} {'feat':>6} {'bound':>6} "
              f"{'pairs s':>7} {'lists':>6} {'window':>11} {'proj ok':>9} {'emb ok':>9} {'MB':>6}")
    print(header)
    for thr in (float(t) for t in args.thresholds.split(",")):
        c0, t0 = cpu_seconds(), time.perf_counter()
        s = motionpatch.similarity(db, threshold=thr, threads=args.threads)
        wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
        st = s.stats
        mb = (s.offsets.nbytes + s.neighbours.nbytes + s.distances.nbytes) / 2**20
        print(f"{thr:5.3f} {s.pair_count:9d} {s.pair_count / db.frame_count:7.1f} {wall:7.3f} {cpu:7.3f} "
              f"{st['seconds_features']:6.3f} {st['seconds_bounds']:6.3f} {st['seconds_pairs']:7.3f} "
              f"{st['seconds_lists']:6.3f} {st['window_pairs']:11d} {st['projected_survivors']:9d} "
              f"{st['embedded_survivors']:9d} {mb:6.1f}")
    if args.check:
        n = min(args.check, db.frame_count)
        sub = None
        for src, first, count in db.takes:
            if first >= n:
                break
            take = motionpatch.load_bvh(src, scale=0.01)
            sub = take if sub is None else (sub.append(take) or sub)
        thr = float(args.thresholds.split(",")[-1])
        fast = motionpatch.similarity(sub, threshold=thr, threads=args.threads)
        t0 = time.perf_counter()
        slow = motionpatch.similarity(sub, threshold=thr, threads=args.threads, brute_force=True)
        same = np.array_equal(fast.offsets, slow.offsets) and np.array_equal(fast.neighbours, slow.neighbours)
        print(f"check on {sub.frame_count} frames at {thr}: brute force {time.perf_counter() - t0:.2f} s, "
              f"identical: {same}")


if __name__ == "__main__":
    main()
