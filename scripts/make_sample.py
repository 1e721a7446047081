#!/usr/bin/env python3
"""Regenerate the embedded mocap sample (data/sample/) from the full shared set.

    python scripts/make_sample.py [--mocap DIR] [--out data/sample]

The sample keeps the shared folder's layout (same relative paths), so code
and tests address a take the same way in both. It is small enough to live in
the repository (< 10 MB) and holds what the main job needs: enough Bandai
Namco walk and turn takes for a complete omni walk tile, ten run takes
for a run lane (joined to the walk by transition tiles), one climbing take
and two obstacle takes for the prop patches, and 6 s of a CMU take on
the common 31-joint CMU skeleton (a retargeting target). To fit, takes are changed in two
documented ways (data/sample/README.md): MOTION values are rounded to 3
decimals (1e-3 degrees, 1e-3 file units), and the CMU climbing take is cut
to its first 16 s and thinned from 60 to 30 fps. The HIERARCHY is untouched.
Standard library only.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BANDAI = "bandai_namco/dataset-2"
BANDAI_FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")
BANDAI_TAKES = 15  # per folder: the first 13 already give a complete tile (2 spare)
RUN_FOLDER = "run"
RUN_TAKES = 10  # 'normal' runs: the first 8 already give a complete run lane and walk<->run transitions
# (relative path, first frame, frame count or None for all, keep every n-th frame)
PROP_TAKES = (
    ("cmu_iclone_dragonforged/001_14.bvh", 0, 960, 2),  # climb + jump down; the dangling after 16 s is cut
    ("sfu_motionviewer/HopOverObstacle001.bvh", 0, None, 1),  # three hops over the obstacle, whole take
    ("sfu_motionviewer/JumpOverObstacle001.bvh", 0, None, 1),  # the same obstacle, stepped and jumped over
    ("cmu_motionbuilder_fairmotion/01_01.bvh", 0, 720, 1),  # a CMU 31-joint character (retarget target), 6 s
)
LIMIT_BYTES = 10_000_000


def value_text(token: str) -> str:
    """A MOTION value rounded to 3 decimals, shortest form ('0' not '-0.000')."""
    s = f"{float(token):.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def reduced_bvh(text: str, first: int, count: int | None, step: int, name: str) -> str:
    """The same take with frames [first, first+count) every `step`-th, values rounded."""
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise SystemExit(f"{name}: no MOTION section")
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    frames_line, time_line, rows = lines[0], lines[1], lines[2:]
    declared = int(frames_line.split(":")[1])
    if declared != len(rows):
        raise SystemExit(f"{name}: header says {declared} frames, file has {len(rows)}")
    end = len(rows) if count is None else min(len(rows), first + count)
    kept = rows[first:end:step]
    frame_time = float(time_line.split(":")[1])
    if abs(1 / frame_time - round(1 / frame_time)) < 0.01:  # 0.016667 is 60 fps, written rounded
        frame_time = 1 / round(1 / frame_time)
    frame_time *= step
    out = [head.rstrip("\r\n").replace("\r\n", "\n"), "MOTION", f"Frames:\t{len(kept)}",
           f"Frame Time:\t{frame_time:.7g}"]
    out += [" ".join(value_text(v) for v in row.split()) for row in kept]
    return "\n".join(out) + "\n"


def sample_plan(mocap: Path):
    """(relative path, first, count, step) for every take of the sample."""
    plan = []
    for folder in BANDAI_FOLDERS:
        found = sorted((mocap / BANDAI / folder).glob("*_normal_*.bvh"))[:BANDAI_TAKES]
        if len(found) < BANDAI_TAKES:
            raise SystemExit(f"{mocap / BANDAI / folder}: {len(found)} 'normal' takes, need {BANDAI_TAKES}")
        plan += [(f.relative_to(mocap).as_posix(), 0, None, 1) for f in found]
    runs = sorted((mocap / BANDAI / RUN_FOLDER).glob("*_normal_*.bvh"))[:RUN_TAKES]
    if len(runs) < RUN_TAKES:
        raise SystemExit(f"{mocap / BANDAI / RUN_FOLDER}: {len(runs)} 'normal' takes, need {RUN_TAKES}")
    plan += [(f.relative_to(mocap).as_posix(), 0, None, 1) for f in runs]
    return plan + list(PROP_TAKES)


def write_whole(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mocap", type=Path, default=REPO.parent / "shared" / "mocap", help="full shared set")
    ap.add_argument("--out", type=Path, default=REPO / "data" / "sample")
    args = ap.parse_args(argv)
    total, lines = 0, []
    for rel, first, count, step in sample_plan(args.mocap):
        src = (args.mocap / rel).read_bytes()
        data = reduced_bvh(src.decode("ascii"), first, count, step, rel).encode("ascii")
        write_whole(args.out / rel, data)
        total += len(data)
        lines.append(f"{hashlib.sha256(data).hexdigest()}  {rel}")  # `sha256sum -c SHA256SUMS`
    write_whole(args.out / "SHA256SUMS", ("\n".join(lines) + "\n").encode())
    print(f"make_sample: {len(lines)} takes, {total / 1e6:.2f} MB in {args.out}")
    if total > LIMIT_BYTES:
        print(f"make_sample: over the {LIMIT_BYTES / 1e6:.0f} MB limit", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
