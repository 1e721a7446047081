#!/usr/bin/env python3
"""Benchmark of the walk tile build (issue #16 goals) on the Bandai Namco
dataset-2 walk + walk-turn-left + walk-turn-right takes at 1.6 m.

One row per data set (normal style only; all three styles), timing what
`motionpatch build-tile FILES --out LIB` does: loading the BVH files (units
guessed per file, as the CLI does), `build_tile` of that database (which
computes the similarity of the rows its search reads: "sim s" is that part of
"build s", from the build report), and writing the library file; "total" is
the three together, wall and process CPU seconds (all threads). Then
entries, connections, frames used, library file size (MB; and "MB v3", the
same library with its samples stored as format 3 did, read from the file's
own tables, with the ratio), random-walk dead ends; and the paper's Table 1
row for comparison (516 entries, 18,988 connections from 21,084 frames).
Goals (issue #16): total <= 2 s for the 93 normal takes, <= 10 s and a
library <= 25 MB for all 267, on 2 cores.

The calling thread's own CPU seconds of the build and the save are printed
too: it runs every serial stage and its share of the parallel ones, so on
idle cores it is about the wall time, and it does not inflate under load.

--full-similarity also times `motionpatch.similarity` of every frame (the
full index: the build does not need it). --compare PKG runs the same rows
first with the motionpatch package in PKG (another build's
build-dev/NAME/pkg) in a subprocess, so old and new are measured in one run.

    scripts/bench_tiles.py [--styles normal all] [--size 1.6] [--threads 0] [--compare PKG]

Measured (93 normal takes, 2 threads; docs/tiles.md, "Cheaper exit tests,
counted" and "Serial share of a build"):

| | main 9dc8ffe | tileconnect |
|---|---|---|
| total wall s (quiet machine, the lead's run) | 2.66 (load 0.16, sim 0.38, build 2.27, save 0.22; cpu 4.28) | not timeable (load 14-23) |
| search instructions, 15 takes (callgrind) | 426.6 M | 387.5 M (-9.2 %) |
| search CPU s, 93 takes, 1 thread (alternated, loaded) | 2.58-2.75 | 2.54-2.74 |
| search CPU s, 93 takes, 1 thread (alternated, load 1.5) | 2.33, 2.28 | 2.25, 2.26 |
| build_tile wall / CPU s, 2 threads (bench_tile_build, load 1.7) | 1.98-2.57 / 3.50-3.83 | 1.94-2.23 / 3.34-3.44 |
| serial share of the build's instructions (callgrind, 1 thread) | | 13.7 % |

Goal 2 s: not met (the instruction savings did not show as CPU time on
the loaded machine; the serial share bounds a 2-core build from below).
tilewall (docs/tiles.md, "Serial remainders"): save calling thread's CPU
0.20-0.24 -> 0.10-0.13 s, pruning wall about halved, 15 takes' callgrind
-3.1 % (serial part 35.0 -> 30.9 %); same counts and file; 2 s still
probably not met (not timeable at load 13-14).
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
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
        out += [str(p) for p in motionpatch.take_files(base / folder, pattern)]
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


def timed(fn, main: list | None = None):
    """(result, wall s, process CPU s) of fn(); appends the calling thread's
    own CPU seconds to `main` when given."""
    t, c, m = time.perf_counter(), time.process_time(), time.thread_time()
    out = fn()
    if main is not None:
        main.append(time.thread_time() - m)
    return out, time.perf_counter() - t, time.process_time() - c


def bench(style: str, size: float, threads: int, full_similarity: bool) -> dict:
    from motionpatch.library_takes import load_library_takes

    paths = paths_for(style)
    main: list[float] = []
    takes, load_s, load_cpu = timed(lambda: load_library_takes(paths, fps=30.0))
    db = takes.database
    lib, build_s, build_cpu = timed(lambda: motionpatch.build_tile(db, size, threads=threads), main)
    report = motionpatch.build_report(lib)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "walk.mpl")
        _, save_s, save_cpu = timed(lambda: lib.save(path), main)
        file_mb = os.path.getsize(path) / 1e6
        stored_mb = samples_stored_bytes(Path(path).read_bytes()) / 1e6
        _, load_lib_s, _ = timed(lambda: motionpatch.load_library(path))
    walk, walk_s, _ = timed(lambda: _core.random_walk(lib, 1_000_000))
    row = {
        "data": f"{style} ({len(paths)} takes)", "frames": db.frame_count, "load_s": load_s, "load_cpu_s": load_cpu,
        "build_s": build_s, "build_cpu_s": build_cpu, "save_s": save_s, "save_cpu_s": save_cpu,
        "total_s": load_s + build_s + save_s, "total_cpu_s": load_cpu + build_cpu + save_cpu,
        "build_main_cpu_s": main[0], "save_main_cpu_s": main[1],
        "stages": report["seconds"], "counts": report["counts"], "file_mb": file_mb, "samples_stored_mb": stored_mb,
        "library_load_s": load_lib_s, "walk_1e6_s": walk_s, "dead_ends": walk["dead_ends"],
    }
    if full_similarity:
        sim, row["full_similarity_s"], row["full_similarity_cpu_s"] = timed(
            lambda: motionpatch.similarity(db, threshold=0.15, threads=threads))
        row["similar_per_frame"] = sim.pair_count / db.frame_count
    return row


def compare_rows(pkg: str, style: str, args) -> list[dict]:
    """The rows of `style` measured with the motionpatch package in `pkg`."""
    env = dict(os.environ, PYTHONPATH=pkg)
    cmd = [sys.executable, __file__, "--json", "--styles", style, "--size", str(args.size),
           "--threads", str(args.threads)] + (["--full-similarity"] if args.full_similarity else [])
    rows = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout)
    for r in rows:
        r["data"] = f"{r['data']} [{Path(pkg).resolve().parent.name}]"
    return rows


def print_rows(rows: list[dict]) -> None:
    head = (f"{'data':<28} {'frames':>7} {'load s':>6} {'sim s':>6} {'build s':>7} {'save s':>6} {'total s':>7} "
            f"{'cpu':>6} {'entries':>7} {'conns':>7} {'used':>6} {'MB':>6} {'MB v3':>6} {'ratio':>5} {'dead':>4}")
    print(head)
    for r in rows:
        c = r["counts"]
        print(f"{r['data']:<28} {r['frames']:>7} {r['load_s']:>6.2f} {r['stages']['similarity']:>6.2f} "
              f"{r['build_s']:>7.2f} {r['save_s']:>6.2f} {r['total_s']:>7.2f} {r['total_cpu_s']:>6.2f} "
              f"{c['entries']:>7} {c['connections']:>7} {c['frames_used']:>6} {r['file_mb']:>6.1f} "
              f"{r['samples_stored_mb']:>6.1f} {r['samples_stored_mb'] / r['file_mb']:>5.1f} {r['dead_ends']:>4}")
    print(f"{'paper (Table 1)':<28} {21084:>7} {'':>6} {'':>6} {'':>7} {'':>6} {'':>7} {'':>6} {516:>7} {18988:>7} "
          f"{21084:>6}")
    for r in rows:
        st = ", ".join(f"{k} {v:.2f}" for k, v in r["stages"].items())
        c = r["counts"]
        print(f"\n{r['data']}: cpu s: load {r['load_cpu_s']:.2f}, build {r['build_cpu_s']:.2f} (calling thread "
              f"{r['build_main_cpu_s']:.2f}), save {r['save_cpu_s']:.2f} (calling thread {r['save_main_cpu_s']:.2f}); "
              f"build stages (wall s): {st}")
        print(f"  crossings {c['crossings']}, entries before pruning {c['entries_before_pruning']}, connections "
              f"found {c['connections_before_pruning']}, removed by omni {c['removed_by_omni']}, by SCC "
              f"{c['removed_by_scc']}, by thinning {c.get('removed_by_thinning', 0)}; similarity rows "
              f"{c.get('similarity_rows', '?')}, pairs {c.get('similar_pairs_searched', '?')}; walks "
              f"{c['start_frames']}, steps {c['steps']}, exit tests {c['exit_tests']}")
        if "full_similarity_s" in r:
            print(f"  full similarity index (not used by the build): {r['full_similarity_s']:.2f} s wall, "
                  f"{r['full_similarity_cpu_s']:.2f} cpu, {r['similar_per_frame']:.0f} similar frames per frame")
        print(f"  library load {r['library_load_s']:.2f} s, 10^6-transition random walk {r['walk_1e6_s']:.2f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--styles", nargs="+", default=["normal", "all"])
    ap.add_argument("--size", type=float, default=1.6)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--full-similarity", action="store_true")
    ap.add_argument("--compare", metavar="PKG", help="also measure the motionpatch package in PKG, first")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for s in args.styles:
        if args.compare:
            rows += compare_rows(args.compare, s, args)
        rows.append(bench(s, args.size, args.threads, args.full_similarity))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (wall times inflate under load; "
          "cpu = process CPU seconds)")
    print_rows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
