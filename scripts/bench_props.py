#!/usr/bin/env python3
"""Prop patch build times and sizes on the real prop takes, beside the paper's
Table 1. Prints a table; no asserts (speed is measured here, not tested).

    PYTHONPATH=build-dev/NAME/pkg python3 scripts/bench_props.py
"""
from __future__ import annotations

import time

import motionpatch as mp
from motionpatch import props

PAPER = {"box": "box 11 / 11 (2505 frames)", "seat": "chair 20 / 20 (5836 frames)",
         "extensible": "stairs 31 / 62 / 31 entries, 31 / 326 / 31 connections (9503 frames)"}


def timed(fn, repeat=3):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def bench_builds() -> None:
    """Build time, counts and feet report of each prop patch from its takes."""
    m = mp.shared_mocap_dir()
    rows = []
    cases = [
        ("box (climb, sit, lower)", [m / "cmu_iclone_dragonforged/001_08.bvh"], "box", 0.1),  # ends among its solids
        ("box (climb, jump down)", [m / "cmu_iclone_dragonforged/001_14.bvh"], "box", 0.4),
        ("obstacle (hop + jump)", [m / "sfu_motionviewer/HopOverObstacle001.bvh",
                                   m / "sfu_motionviewer/JumpOverObstacle001.bvh"], "obstacle", 0.5),
        ("row of obstacles", [m / "sfu_motionviewer/HopOverObstacle001.bvh",
                              m / "sfu_motionviewer/JumpOverObstacle001.bvh"], "extensible", None),
    ]
    for label, files, kind, margin in cases:
        db = props.load_prop_takes(files)
        t0 = time.perf_counter()
        boxes = props.suggest_one_prop(db, kind)  # one prop, one size and shape; (box, solids) per take
        t_suggest = time.perf_counter() - t0
        if kind == "extensible":  # a row's obstacle is its box
            boxes = [b for b, _ in boxes]
        t_build, (lib, rep) = timed(lambda: props.build_patch(db, kind, boxes, margin=margin))
        parts = " / ".join(f"{len(p.entries)}" for p in lib.patches)
        conns = " / ".join(f"{len(p.connections)}" for p in lib.patches)
        feet = rep["build"].get("feet", {})
        rows.append((label, db.frame_count, parts, conns, len(rep["removed"]), t_suggest * 1000, t_build * 1000,
                     feet.get("floor_error_cm_p95", 0), feet.get("top_error_cm_median", 0),
                     feet.get("min_clearance_cm", 0), feet.get("max_penetration_cm", 0), PAPER.get(kind, "-")))
    head = ("patch", "frames", "entries", "connections", "removed", "suggest ms", "build ms", "floor p95 cm",
            "top med cm", "clear cm", "penetr cm", "paper Table 1")
    print(" | ".join(head))
    for r in rows:
        print(f"{r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.1f} | {r[6]:.1f} | {r[7]:.1f} | {r[8]:.1f} | "
              f"{r[9]:.1f} | {r[10]:.1f} | {r[11]}")



def connect_library(path: str | None):
    """The merged real library (walk tile + prop patches on its skeleton):
    from `path` (a saved .mpl) or built as tests/props_fixtures.py builds it."""
    if path:
        return mp.load_library(path)
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import props_fixtures
    import tiles_fixtures
    m = mp.shared_mocap_dir()
    db = tiles_fixtures.real_database(m)
    tile = mp.build_tile(db, 1.6, similarity=tiles_fixtures.real_similarity(m))
    return props_fixtures.build_props_library(tile, db, m)[0]


PROPS = [("seat (sit_box)", "sit_box", 0), ("box (climb_box)", "climb_box", 0),
         ("obstacle (hurdle)", "hurdle", 0), ("row, 2 middles", "hurdles.lower", 2)]


def links_digest(d: dict, h) -> None:
    """Feed everything connect_prop returned (arrays, report) into hash h:
    two builds agree on a placement bit for bit when their digests do."""
    import json
    import numpy as np
    for key in sorted(d):
        h.update(key.encode())
        v = d[key]
        if isinstance(v, np.ndarray):
            h.update(str((v.dtype, v.shape)).encode())
            h.update(np.ascontiguousarray(v).tobytes())
        else:
            h.update(json.dumps(v, sort_keys=True, default=repr).encode())


def time_connect(lib, placements: int) -> dict:
    """label -> per-placement CPU times [s] (connect_prop runs on the calling
    thread), wall times and counts of connect_prop at the defaults, on the
    same random placements for any build (seeded), and a digest of every
    output (links_digest) over the placements."""
    import hashlib
    import numpy as np
    from motionpatch import _core
    names = [p.name for p in lib.patches]
    types, tiles = np.ones((8, 8), np.uint8), np.zeros((8, 8), np.int32)
    params: dict = {}  # the defaults (positions metric, 0.2 m, widening, joint clearance 0.02 m)
    if hasattr(_core.props, "ConnectCache"):  # the caller's cache (an older build kept a process-wide one)
        params["cache"] = _core.props.ConnectCache()
    t = time.perf_counter()
    _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("warm", names.index("sit_box"), 6.4, 6.4, 0.0), **params)
    out = {"first": time.perf_counter() - t}
    rng = np.random.default_rng(3)
    for label, name, periods in PROPS:
        k = names.index(name)
        row = {"times": [], "cpu": [], "wall": [], "in": [], "out": [], "blocked": [], "widened": 0, "unjoined": 0}
        digest = hashlib.sha256()
        for _ in range(placements):
            yaw = rng.uniform(-np.pi, np.pi)
            x, y = rng.uniform(4.5, 8.3), rng.uniform(4.5, 8.3)
            if periods:  # keep the row on the floor
                x, y = 6.4 - 3.0 * np.cos(yaw), 6.4 - 3.0 * np.sin(yaw)
            t, c, p = time.perf_counter(), time.thread_time(), time.process_time()
            d = _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, x, y, yaw, periods), **params)
            row["times"].append(time.thread_time() - c)  # CPU time: steadier than wall time on a shared machine
            row["cpu"].append(time.process_time() - p)  # every thread's (the joint pass runs on several)
            row["wall"].append(time.perf_counter() - t)
            row["in"].append(int(d["bridge_into"].sum()))
            row["out"].append(int((~d["bridge_into"]).sum()))
            row["blocked"].append(len(d["blocked"]))
            rep = d["report"]
            row["widened"] += int(rep["into"]["widen_steps"] > 0 or rep["out"]["widen_steps"] > 0)
            row["unjoined"] += int(bool(rep["problem"]))
            links_digest(d, digest)
        row["digest"] = digest.hexdigest()
        out[label] = row
    return out


def time_phases(lib, placements: int) -> None:
    """Where the time of connect_prop goes, on the placements time_connect
    uses: per prop, median / max CPU ms of the defaults, without the bridge
    search over the library's motion (motion_search_below=0), and with no
    bridge search at all (a pose threshold no pose meets, no widening: the
    blocked-connection pass and the placement alone). Each call is its own
    run of connect_prop; the differences are the phases' costs."""
    import numpy as np
    from motionpatch import _core
    names = [p.name for p in lib.patches]
    types, tiles = np.ones((8, 8), np.uint8), np.zeros((8, 8), np.int32)
    cache = _core.props.ConnectCache()
    _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), ("warm", names.index("sit_box"), 6.4, 6.4, 0.0),
                             cache=cache)
    variants = [("defaults", {}), ("no motion search", {"motion_search_below": 0}),
                ("blocked pass only", {"motion_search_below": 0, "pose_threshold": 1e-9, "widen_steps": 0})]
    rng = np.random.default_rng(3)  # the same placements as time_connect
    print("\nprop | " + " | ".join(f"{v} median / max CPU ms" for v, _ in variants))
    for label, name, periods in PROPS:
        k = names.index(name)
        times: list[list[float]] = [[] for _ in variants]
        for _ in range(placements):
            yaw = rng.uniform(-np.pi, np.pi)
            x, y = rng.uniform(4.5, 8.3), rng.uniform(4.5, 8.3)
            if periods:
                x, y = 6.4 - 3.0 * np.cos(yaw), 6.4 - 3.0 * np.sin(yaw)
            for i, (_, kw) in enumerate(variants):
                c = time.thread_time()
                _core.props.connect_prop(lib, types, tiles, (0.0, 0.0), (name, k, x, y, yaw, periods), cache=cache, **kw)
                times[i].append(1000 * (time.thread_time() - c))
        print(f"{label} | " + " | ".join(f"{np.median(t):.1f} / {max(t):.1f}" for t in times))


def baseline_times(path: str, baseline: str, placements: int) -> dict:
    """time_connect of another build (its package folder on PYTHONPATH), in a
    subprocess on the same library file and placements."""
    import json
    import os
    import subprocess
    import sys
    env = dict(os.environ, PYTHONPATH=baseline)
    r = subprocess.run([sys.executable, __file__, "--only-connect", "--library", path, "--placements", str(placements),
                        "--emit-json"], env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_connect(path: str | None = None, placements: int = 40, baseline: str | None = None) -> None:
    """connect_prop per random placement (position in the middle of an 8 x 8
    floor, any yaw) of the seat, box, hurdle and a row of 2 middles: median
    and max, after the first call (which builds the tile's index, cached).
    With `baseline` (another build's package folder) the same placements are
    timed with it first, in a subprocess, and the table gives the ratio.
    CPU ms are the calling thread's (connect_prop's joint pass also runs on
    other threads, ConnectParams::threads) and every thread's; the measured
    tables are in docs/props.md (Speed)."""
    import numpy as np
    lib = connect_library(path)
    if baseline and not path:
        raise SystemExit("--baseline needs --library (both builds read the same file)")
    base = baseline_times(path, baseline, placements) if baseline else None
    got = time_connect(lib, placements)
    tile = lib.patch(0)
    print(f"\nconnect_prop on the real merged library: tile {len(tile.entries)} entries, {len(tile.connections)} "
          f"connections, {len(tile.samples)} samples; first call (builds the tile index) {1000 * got['first']:.0f} ms")
    head = "prop | placements | median CPU ms | max CPU ms | all threads median / max CPU ms | median wall ms | " \
           "bridges in (median) | " \
           "bridges out (median) | blocked (median) | widened | not joined | digest"
    print(head + (" | baseline median CPU ms | baseline max CPU ms | speed-up (median) | speed-up (max) | "
                  "speed-up all threads (median / max) | outputs as baseline's" if base else ""))
    for label, _, _ in PROPS:
        r = got[label]
        med, top = 1000 * np.median(r["times"]), 1000 * max(r["times"])
        cpu = r.get("cpu", r["times"])
        line = (f"{label} | {placements} | {med:.1f} | {top:.1f} | {1000 * np.median(cpu):.1f} / {1000 * max(cpu):.1f} | "
                f"{1000 * np.median(r['wall']):.1f} | "
                f"{int(np.median(r['in']))} | "
                f"{int(np.median(r['out']))} | {int(np.median(r['blocked']))} | {r['widened']} | {r['unjoined']} | "
                f"{r['digest'][:12]}")
        if base:
            bm, bt = 1000 * np.median(base[label]["times"]), 1000 * max(base[label]["times"])
            same = {None: "?", True: "identical", False: "DIFFERENT"}[
                base[label]["digest"] == r["digest"] if "digest" in base[label] else None]
            bc = base[label].get("cpu", base[label]["times"])
            line += (f" | {bm:.1f} | {bt:.1f} | {bm / med:.2f}x | {bt / top:.2f}x | "
                     f"{np.median(bc) / np.median(cpu):.2f}x / {max(bc) / max(cpu):.2f}x | {same}")
        print(line)


def main() -> None:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", help="a saved merged library for the connect timing (default: build it, ~100 s)")
    ap.add_argument("--only-connect", action="store_true", help="only the connect timing")
    ap.add_argument("--placements", type=int, default=40, help="placements per prop (default 40)")
    ap.add_argument("--baseline", help="another build's package folder (PYTHONPATH) to time on the same placements")
    ap.add_argument("--phases", action="store_true",
                    help="with --only-connect: the connect time split into its phases (see time_phases)")
    ap.add_argument("--emit-json", action="store_true", help=argparse.SUPPRESS)  # baseline_times' subprocess
    args = ap.parse_args()
    if args.phases:
        time_phases(connect_library(args.library), args.placements)
        return
    if args.emit_json:
        import json
        print(json.dumps(time_connect(connect_library(args.library), args.placements)))
        return
    if not args.only_connect:
        bench_builds()
    bench_connect(args.library, args.placements, args.baseline)


if __name__ == "__main__":
    main()
