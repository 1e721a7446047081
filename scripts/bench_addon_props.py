"""Time `build-patch ... --out LIB` into a tile library, step by step (what
the add-on's Build Prop Patches runs): load the library, load the takes,
build the retarget target from the library, retarget, check the boxes on the
source takes, build, merge, save. Prints a table.

    python scripts/bench_addon_props.py --library TILES.mpl [--repeat 3]

Without --library a small walking tile is built first from 20 Bandai Namco
takes per walk folder (about 30 s, not timed).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import motionpatch  # noqa: E402
from motionpatch import props  # noqa: E402

CASES = [
    ("box 001_14", ["cmu_iclone_dragonforged/001_14.bvh"], "box", {}),
    ("obstacle hop+jump", ["sfu_motionviewer/HopOverObstacle001.bvh", "sfu_motionviewer/JumpOverObstacle001.bvh"],
     "obstacle", {}),
    ("row hop+jump", ["sfu_motionviewer/HopOverObstacle001.bvh", "sfu_motionviewer/JumpOverObstacle001.bvh"],
     "extensible", {"spacing": 2.0}),
]


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return (time.perf_counter() - t) * 1000.0, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", help="tile library (.mpl); default: build a small one")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    mocap = motionpatch.shared_mocap_dir()
    if args.library:
        lib_path = args.library
    else:
        from addon_props_fixtures import tile_files
        lib_path = os.path.join(tempfile.mkdtemp(), "tile.mpl")
        motionpatch.build_tile(tile_files(), size=1.6, scale=0.01, name="walk", motion_type="walk").save(lib_path)
    rows = []
    for label, takes, kind, options in CASES:
        paths = [str(mocap / t) for t in takes]
        steps: dict = {}
        for _ in range(args.repeat):
            ms, tile = timed(lambda: motionpatch.load_library(lib_path))
            steps.setdefault("load library", []).append(ms)
            ms, db = timed(lambda: props.load_prop_takes(paths, fps=tile.motion.fps))
            steps.setdefault("load takes", []).append(ms)
            boxes = props.suggest_one_prop(db, kind)  # (box, solids) per take: one prop, one shape
            if kind == "extensible":  # a row's obstacle is its box
                boxes = [b for b, _ in boxes]
            ms, _ = timed(lambda: props.build_patch(db, kind, boxes, **options))
            steps.setdefault("check boxes (source)", []).append(ms)
            ms, target = timed(lambda: props.library_target(tile))
            steps.setdefault("target from library", []).append(ms)
            ms, moved = timed(lambda: props.retarget_prop_takes(db, boxes, target))
            steps.setdefault("retarget", []).append(ms)
            out, mboxes, _ = moved
            ms, built = timed(lambda: props.build_patch(out, kind, mboxes, **options))
            steps.setdefault("build", []).append(ms)
            ms, merged = timed(lambda: props.merge_into(tile, built[0]))
            steps.setdefault("merge", []).append(ms)
            with tempfile.TemporaryDirectory() as d:
                ms, _ = timed(lambda: merged.save(os.path.join(d, "out.mpl")))
            steps.setdefault("save", []).append(ms)
        total = sum(statistics.median(v) for v in steps.values())
        rows.append((label, db.frame_count, {k: statistics.median(v) for k, v in steps.items()}, total,
                     [(p.name, len(p.entries), len(p.connections)) for p in built[0].patches]))
    tile = motionpatch.load_library(lib_path)
    print(f"tile library: {lib_path} ({tile.motion.frame_count} frames, {tile.patch_count} patches); "
          f"median of {args.repeat} [ms]")
    names = list(rows[0][2])
    print("| case | frames | " + " | ".join(names) + " | total | patches (entries / connections) |")
    print("|---" * (len(names) + 4) + "|")
    for label, frames, steps, total, patches in rows:
        print(f"| {label} | {frames} | " + " | ".join(f"{steps[n]:.0f}" for n in names) + f" | {total:.0f} | "
              + ", ".join(f"{n} {e}/{c}" for n, e, c in patches) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
