#!/usr/bin/env python3
"""Benchmark of motionpatch.similarity: how the pruned search grows with the
number of frames, against the brute force (every pair) on the same frames.

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_similarity.py \
        [--sizes 10000,50000,100000] [--thresholds 0.08,0.15] [--threads 2] [--brute-max 10000]

Data: the Bandai Namco dataset-2 walk, walk-turn-left and walk-turn-right
takes of every style (267 takes, 50,809 frames at 30 fps, scale 0.01),
interleaved so a cut keeps all three kinds of motion, cut at whole takes;
sizes beyond them append mirrored copies of the same takes
(tests/similarity_fixtures.py: reflected across x = 0, left and right
swapped). 0.15 is the tile builder's threshold, 0.08 the similarity default.

One row per size and threshold: frames, pairs kept (directed), neighbours
per frame, pruned wall and CPU seconds with the seconds per stage, candidate
counts per stage (pairs in boxes within reach, passing the projected bound,
passing the embedded bound), and the brute force's wall seconds with the
ratio brute / pruned, both timed in this run. The brute force runs up to
--brute-max frames (it is quadratic) and must return identical lists and
distances; above that its time is extrapolated from the largest measured
size by the pair count (marked ~). Wall time on a shared machine is noisy;
the ratio from one run is the figure to compare.
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

import motionpatch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from similarity_fixtures import mirror_in_place  # noqa: E402

FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")


def cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def take_paths() -> list[str]:
    base = motionpatch.shared_mocap_dir() / "bandai_namco" / "dataset-2"
    groups = [[str(p) for p in motionpatch.take_files(base / folder, "*.bvh")] for folder in FOLDERS]
    if not all(groups):
        sys.exit(f"bench_similarity: no Bandai walk takes under {base} (set MOTIONPATCH_MOCAP to the full set)")
    order = []
    for i in range(max(len(g) for g in groups)):
        order += [g[i] for g in groups if i < len(g)]
    return order


def database(paths: list[str], frames: int) -> motionpatch.Database:
    """Whole takes until `frames` is reached: the originals, then mirrored copies."""
    db = None
    for mirrored in (False, True):
        for path in paths:
            if db is not None and db.frame_count >= frames:
                return db
            take = motionpatch.load_bvh(path, scale=0.01)
            if mirrored:
                mirror_in_place(take)
            db = take if db is None else (db.append(take) or db)
    return db


def timed(fn):
    c0, t0 = cpu_seconds(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, cpu_seconds() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="10000,50000,100000")
    ap.add_argument("--thresholds", default="0.08,0.15")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--brute-max", type=int, default=10000, help="largest size the brute force runs on")
    args = ap.parse_args()
    paths = take_paths()
    print(f"threads {args.threads}")
    print(f"{'frames':>7} {'thr':>5} {'pairs':>10} {'/frame':>7} {'wall s':>7} {'cpu s':>7} {'feat':>6} {'bound':>6} "
          f"{'pairs s':>7} {'lists':>6} {'in boxes':>12} {'proj ok':>10} {'emb ok':>10} {'brute s':>8} {'ratio':>6}")
    brute_rate = {}  # threshold -> brute-force seconds per pair compared
    for size in (int(s) for s in args.sizes.split(",")):
        db = database(paths, size)
        n = db.frame_count
        all_pairs = n * (n - 1) / 2
        for thr in (float(t) for t in args.thresholds.split(",")):
            s, wall, cpu = timed(lambda: motionpatch.similarity(db, threshold=thr, threads=args.threads))
            st = s.stats
            if size <= args.brute_max:
                slow, brute, _ = timed(lambda: motionpatch.similarity(db, threshold=thr, threads=args.threads,
                                                                       brute_force=True))
                same = (np.array_equal(s.offsets, slow.offsets) and np.array_equal(s.neighbours, slow.neighbours)
                        and s.distances.tobytes() == slow.distances.tobytes())
                if not same:
                    sys.exit(f"bench_similarity: pruned and brute force differ at {n} frames, threshold {thr}")
                del slow
                brute_rate[thr] = brute / all_pairs
                brute_text = f"{brute:8.2f}"
            elif thr in brute_rate:
                brute = brute_rate[thr] * all_pairs
                brute_text = f"~{brute:7.0f}"
            else:
                brute, brute_text = float("nan"), f"{'-':>8}"
            print(f"{n:7d} {thr:5.3f} {s.pair_count:10d} {s.pair_count / n:7.1f} {wall:7.2f} {cpu:7.2f} "
                  f"{st['seconds_features']:6.2f} {st['seconds_bounds']:6.2f} {st['seconds_pairs']:7.2f} "
                  f"{st['seconds_lists']:6.2f} {st['window_pairs']:12d} {st['projected_survivors']:10d} "
                  f"{st['embedded_survivors']:10d} {brute_text} {brute / wall:6.1f}", flush=True)
            del s


if __name__ == "__main__":
    main()
