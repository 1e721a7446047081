#!/usr/bin/env python3
"""Benchmark of the walk tile build (issue #3 goals) on the Bandai Namco
dataset-2 walk + walk-turn-left + walk-turn-right takes at 1.6 m.

Prints one table row per data set (normal style only; all three styles):
similarity seconds, build seconds per stage, entries, connections, frames
used, library file size (MB; and "MB v3", the same library with its samples
stored as format 3 did, read from the file's own tables, with the ratio),
random-walk dead ends; and the paper's Table 1 row
for comparison (516 entries, 18,988 connections from 21,084 frames).
Goals: similarity < 1.5 s, whole build < 5 s on 2 cores.

    scripts/bench_tiles.py [--styles normal all] [--size 1.6] [--threads 0]
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import tempfile
import time
from pathlib import Path

import motionpatch
from motionpatch import _core

FOLDERS = ["walk", "walk-turn-left", "walk-turn-right"]


def paths_for(style: str) -> list[str]:
    base = motionpatch.shared_mocap_dir() / "bandai_namco" / "dataset-2"
    pattern = "*.bvh" if style == "all" else f"*_{style}_*.bvh"
    out = []
    for folder in FOLDERS:
        out += sorted(str(p) for p in (base / folder).glob(pattern))
    return out


def ptch_tables(body: bytes) -> list[tuple[int, int, int]]:
    """(offset, count, record size) of each record table of a PTCH chunk."""
    pos = 0
    for _ in range(3):  # name, motion type, field record
        pos += 4 + struct.unpack_from("<I", body, pos)[0]
    tables = []
    while pos < len(body):
        n, rec = struct.unpack_from("<II", body, pos)
        tables.append((pos, n, rec))
        pos += 8 + n * rec
    return tables


def samples_stored_bytes(data: bytes) -> int:
    """The size of the same library with every patch storing its samples (16
    bytes each, as format 3 did): the file without its ground path chunk and
    recipe records, plus the samples the recipes remake (each connection's
    sample count, read from the file's own tables; docs/library_format.md)."""
    size = len(data)
    for i in range(struct.unpack_from("<I", data, 12)[0]):
        tag, _, offset, length = struct.unpack_from("<4sIQQ", data, 32 + 24 * i)
        if tag == b"GRND":
            size -= 24 + length + (-length) % 8  # table entry, chunk, padding
        if tag != b"PTCH":
            continue
        tables = ptch_tables(data[offset:offset + length])
        if len(tables) < 7 or tables[5][1] == 0:
            continue  # the patch stores its samples
        (cpos, conns, crec), recipes, runs = tables[2], tables[5], tables[6]
        samples = sum(struct.unpack_from("<i", data, offset + cpos + 8 + k * crec + 12)[0] for k in range(conns))
        size += 16 * samples - recipes[1] * recipes[2] - runs[1] * runs[2]
    return size


def bench(style: str, size: float, threads: int) -> dict:
    paths = paths_for(style)
    t = time.perf_counter()
    db = motionpatch.load_bvh(paths, scale=0.01)
    load_s = time.perf_counter() - t
    threshold = 0.15
    t, c = time.perf_counter(), time.process_time()
    sim = motionpatch.similarity(db, threshold=threshold, threads=threads)
    sim_s, sim_cpu = time.perf_counter() - t, time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    lib = motionpatch.build_tile(db, size, similarity=sim, threads=threads)
    build_s, build_cpu = time.perf_counter() - t, time.process_time() - c
    report = motionpatch.build_report(lib)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "walk.mpl")
        lib.save(path)
        file_mb = os.path.getsize(path) / 1e6
        stored_mb = samples_stored_bytes(Path(path).read_bytes()) / 1e6
        t = time.perf_counter()
        motionpatch.load_library(path)
        load_lib_s = time.perf_counter() - t
    t = time.perf_counter()
    walk = _core.random_walk(lib, 1_000_000)
    walk_s = time.perf_counter() - t
    counts = report["counts"]
    return {
        "data": f"{style} ({len(paths)} takes)", "frames": db.frame_count, "load_s": load_s,
        "similarity_s": sim_s, "similarity_cpu_s": sim_cpu, "similar_per_frame": sim.pair_count / db.frame_count,
        "build_s": build_s, "build_cpu_s": build_cpu, "stages": report["seconds"], "counts": counts,
        "file_mb": file_mb, "samples_stored_mb": stored_mb, "library_load_s": load_lib_s, "walk_1e6_s": walk_s, "dead_ends": walk["dead_ends"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--styles", nargs="+", default=["normal", "all"])
    ap.add_argument("--size", type=float, default=1.6)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = [bench(s, args.size, args.threads) for s in args.styles]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (wall times inflate under load; "
          "cpu = process CPU seconds)")
    head = (f"{'data':<20} {'frames':>7} {'sim s':>6} {'sim cpu':>7} {'build s':>7} {'cpu':>6} {'entries':>7} "
            f"{'conns':>7} {'used':>6} {'MB':>6} {'MB v3':>6} {'ratio':>5} {'dead':>4}")
    print(head)
    for r in rows:
        c = r["counts"]
        print(f"{r['data']:<20} {r['frames']:>7} {r['similarity_s']:>6.2f} {r['similarity_cpu_s']:>7.2f} "
              f"{r['build_s']:>7.2f} {r['build_cpu_s']:>6.2f} {c['entries']:>7} {c['connections']:>7} "
              f"{c['frames_used']:>6} {r['file_mb']:>6.1f} {r['samples_stored_mb']:>6.1f} "
              f"{r['samples_stored_mb'] / r['file_mb']:>5.1f} {r['dead_ends']:>4}")
    print(f"{'paper (Table 1)':<20} {21084:>7} {'':>6} {'':>7} {'':>7} {'':>6} {516:>7} {18988:>7} {21084:>6}")
    for r in rows:
        st = ", ".join(f"{k} {v:.2f}" for k, v in r["stages"].items() if k != "similarity")
        c = r["counts"]
        print(f"\n{r['data']}: stages (s): {st}")
        print(f"  crossings {c['crossings']}, entries before pruning {c['entries_before_pruning']}, connections "
              f"found {c['connections_before_pruning']}, removed by omni {c['removed_by_omni']}, by SCC "
              f"{c['removed_by_scc']}, by thinning {c.get('removed_by_thinning', 0)}; similar frames per frame "
              f"{r['similar_per_frame']:.0f}; walks {c['start_frames']}, steps {c['steps']}, exit tests "
              f"{c['exit_tests']}")
        print(f"  library load {r['library_load_s']:.2f} s, 10^6-transition random walk {r['walk_1e6_s']:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
