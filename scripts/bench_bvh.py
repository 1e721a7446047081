#!/usr/bin/env python3
"""BVH reader benchmark: our reader vs Blender's own importer, same files,
same run. Not a test (no timing asserts); prints a table.

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_bvh.py [--files N] [--repeat R] [paths...]

Default: the N (=5) largest BVH files of the shared mocap. Our reader is
timed with motionpatch._core.read_bvh (file read + parse, best of R, all
threads); "cpu MB/s" divides by the process CPU time instead of wall time, a
rough figure for a loaded machine; "main MB/s" by the CPU time of the calling
thread alone, which runs the serial steps (read set-up, header, allocation)
and one chunk: the wall time a quiet machine shows when the other threads
keep up, and the figure that serial work lowers. Blender is timed around
bpy.ops.import_anim.bvh with default options (one import per file, in a
separate process, after read_factory_settings). Goal (issue #2): >= 500 MB/s
and >= 100x Blender.

--baseline DIR also times the same files with DIR first on PYTHONPATH
(another build of the package, e.g. main's `build-dev/NAME/pkg`): both
readers run in child processes, in interleaved rounds (--rounds), best of
all; the table gains the baseline's cpu MB/s and the new/old ratio of cpu
MB/s, the comparison a loaded machine does not spoil.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import motionpatch
from motionpatch import _core

ROOT = Path(__file__).resolve().parent.parent
ORACLE = ROOT / "tests" / "blender_bvh_oracle.py"


def time_ours(path: str, repeat: int, threads: int) -> tuple[float, float, float, int]:
    best_wall, best_cpu, best_main, frames = float("inf"), float("inf"), float("inf"), 0
    for _ in range(repeat):
        w0, c0, t0 = time.perf_counter(), time.process_time(), time.thread_time()
        db = _core.read_bvh(path, threads=threads)
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
        best_main = min(best_main, time.thread_time() - t0)
        frames = db.frame_count
    return best_wall, best_cpu, best_main, frames


def time_files(files: list[str], repeat: int, threads: int) -> list[tuple[float, float, float, int]]:
    return [time_ours(path, repeat, threads) for path in files]


def time_in_child(files: list[str], repeat: int, threads: int, pythonpath: str | None) -> list[tuple[float, float, float, int]]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    case = json.dumps({"files": files, "repeat": repeat, "threads": threads})
    done = subprocess.run([sys.executable, __file__, "--case", case], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise SystemExit(f"timing run failed (PYTHONPATH first: {pythonpath or 'as is'}):\n{done.stderr[-3000:]}")
    return [tuple(r) for r in json.loads(done.stdout.strip().splitlines()[-1])]


def best_of(runs: list[list[tuple[float, float, float, int]]]) -> list[tuple[float, float, float, int]]:
    """Per file, the best wall, process CPU and calling-thread CPU times over several runs."""
    return [tuple(min(r[i][k] for r in runs) for k in range(3)) + (runs[0][i][3],) for i in range(len(runs[0]))]


def time_blender(paths: list[str]) -> list[float]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "t.npz"
        spec = json.dumps([{"path": p, "frames": [0]} for p in paths])
        proc = subprocess.run([sys.executable, str(ORACLE), str(out)], input=spec, text=True,
                              capture_output=True)
        if proc.returncode != 0:
            raise SystemExit(f"Blender run failed:\n{proc.stderr[-3000:]}")
        z = np.load(out)
        return [float(z[f"seconds_{i}"]) for i in range(len(paths))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*", help="BVH files (default: the largest shared mocap files)")
    ap.add_argument("--files", type=int, default=5, help="how many of the largest files [default 5]")
    ap.add_argument("--repeat", type=int, default=5, help="best of R runs of our reader [default 5]")
    ap.add_argument("--threads", type=int, default=0, help="reader threads, 0 = all cores [default 0]")
    ap.add_argument("--no-blender", action="store_true", help="skip Blender's importer")
    ap.add_argument("--baseline", help="package folder put first on PYTHONPATH for a second timing (ratios)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds with --baseline [default 3]")
    ap.add_argument("--case", help=argparse.SUPPRESS)  # internal: files to time as JSON, results as JSON
    args = ap.parse_args()
    if args.case:
        print(json.dumps(time_files(**json.loads(args.case))))
        return 0
    if args.paths:
        files = motionpatch.find_bvh_files(args.paths)
    else:
        files = sorted(motionpatch.find_bvh_files(motionpatch.shared_mocap_dir()), key=os.path.getsize)
        files = files[::-1][: args.files]
    blender = [float("nan")] * len(files) if args.no_blender else time_blender(files)
    if args.baseline:
        new_runs, old_runs = [], []
        for _ in range(max(args.rounds, 1)):
            new_runs.append(time_in_child(files, args.repeat, args.threads, None))
            old_runs.append(time_in_child(files, args.repeat, args.threads, args.baseline))
        ours, old = best_of(new_runs), best_of(old_runs)
    else:
        ours, old = time_files(files, args.repeat, args.threads), None
    print_table(files, ours, old, blender)
    return 0


def print_table(files, ours, old, blender) -> None:
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}")
    extra = f" {'old cpu MB/s':>12} {'cpu new/old':>11} {'old main':>8} {'main new/old':>12}" if old else ""
    head = (f"{'file':<44} {'MB':>6} {'frames':>7} {'ours MB/s':>10} {'cpu MB/s':>9} {'main MB/s':>9} {'ours fr/s':>10}"
            f" {'Blender MB/s':>12} {'Blender fr/s':>12} {'ratio':>7}{extra}")
    print(head)
    print("-" * len(head))
    tot = {"mb": 0.0, "frames": 0, "ours": 0.0, "cpu": 0.0, "main": 0.0, "blender": 0.0, "old": 0.0, "old_main": 0.0}
    for i, (path, tb) in enumerate(zip(files, blender)):
        mb = os.path.getsize(path) / 1e6
        wall, cpu, main, frames = ours[i]
        name = os.path.relpath(path, motionpatch.shared_mocap_dir())
        name = name if len(name) <= 44 else "..." + name[-41:]
        row = (f"{name:<44} {mb:>6.2f} {frames:>7} {mb / wall:>10.0f} {mb / max(cpu, 1e-9):>9.0f}"
               f" {mb / max(main, 1e-9):>9.0f} {frames / wall:>10.0f}"
               f" {mb / tb:>12.2f} {frames / tb:>12.0f} {tb / wall:>7.0f}x")
        if old:
            row += (f" {mb / max(old[i][1], 1e-9):>12.0f} {old[i][1] / max(cpu, 1e-9):>10.2f}x"
                    f" {mb / max(old[i][2], 1e-9):>8.0f} {old[i][2] / max(main, 1e-9):>11.2f}x")
            tot["old"] += old[i][1]
            tot["old_main"] += old[i][2]
        print(row)
        tot["mb"] += mb
        tot["frames"] += frames
        tot["ours"] += wall
        tot["cpu"] += cpu
        tot["main"] += main
        tot["blender"] += tb
    print("-" * len(head))
    row = (f"{'total':<44} {tot['mb']:>6.2f} {tot['frames']:>7} {tot['mb'] / tot['ours']:>10.0f}"
           f" {tot['mb'] / max(tot['cpu'], 1e-9):>9.0f} {tot['mb'] / max(tot['main'], 1e-9):>9.0f}"
           f" {tot['frames'] / tot['ours']:>10.0f}"
           f" {tot['mb'] / tot['blender']:>12.2f} {tot['frames'] / tot['blender']:>12.0f}"
           f" {tot['blender'] / tot['ours']:>7.0f}x")
    if old:
        row += (f" {tot['mb'] / max(tot['old'], 1e-9):>12.0f} {tot['old'] / max(tot['cpu'], 1e-9):>10.2f}x"
                f" {tot['mb'] / max(tot['old_main'], 1e-9):>8.0f} {tot['old_main'] / max(tot['main'], 1e-9):>11.2f}x")
    print(row)


if __name__ == "__main__":
    sys.exit(main())
