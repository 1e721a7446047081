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
Standard library only, except `--styles`.

`--styles` also stores the 'feminine' and 'masculine' walk and turn takes the
style tiles need, gzip-compressed (.bvh.gz, read like .bvh everywhere): per
style the first N takes of each folder by name, N the smallest that builds a
complete walk tile at default settings (found by building tiles, so it needs
the motionpatch package importable) plus STYLE_MARGIN spare. With the plain
takes above the sample then exceeds its limit (measured: feminine needs 20
per folder, masculine 9; with the margin 99 takes, 4.3 MB compressed, 14.0
MB in all against the 10 MB limit), so it is not part of the default sample:
the command says so, writes nothing and exits 1.
"""
from __future__ import annotations

import argparse
import gzip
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
STYLES = ("feminine", "masculine")
STYLE_MARGIN = 2  # spare takes per folder beyond the fewest that give a complete tile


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


def first_takes(mocap: Path, style: str, n: int) -> list:
    """The first n takes of `style` in each Bandai walk/turn folder, sorted by name."""
    return [f for folder in BANDAI_FOLDERS for f in sorted((mocap / BANDAI / folder).glob(f"*_{style}_*.bvh"))[:n]]


def fewest_for_a_complete_tile(mocap: Path, style: str) -> int:
    """The smallest n whose first_takes build a complete walk tile (default
    settings, 1.6 m, units guessed), by building tiles for n = 1, 2, ..."""
    import motionpatch
    from motionpatch.tile_report import kinds_problem

    most = min(len(list((mocap / BANDAI / f).glob(f"*_{style}_*.bvh"))) for f in BANDAI_FOLDERS)
    for n in range(1, most + 1):
        lib = motionpatch.build_tile([str(f) for f in first_takes(mocap, style, n)], size=1.6, allow_unusable=True)
        if kinds_problem(lib) is None:
            return n
    raise SystemExit(f"make_sample: the {most} '{style}' takes per folder give no complete walk tile")


def style_plan(mocap: Path) -> list:
    """(relative path, n per folder, fewest) of every style take --styles stores."""
    plan = []
    for style in STYLES:
        fewest = fewest_for_a_complete_tile(mocap, style)
        for f in first_takes(mocap, style, fewest + STYLE_MARGIN):
            plan.append(f.relative_to(mocap).as_posix())
        print(f"make_sample: '{style}': {fewest} takes per folder give a complete tile; storing "
              f"{fewest + STYLE_MARGIN} per folder")
    return plan


def licence_bytes(out: Path) -> int:
    """Bytes of the sample's files that are not takes (licences, README)."""
    return sum(p.stat().st_size for p in out.rglob("*.md") if p.is_file())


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
    ap.add_argument("--styles", action="store_true",
                    help="also store the walking styles' takes as .bvh.gz (needs motionpatch; see above)")
    args = ap.parse_args(argv)
    plan = [(rel, rel, first, count, step) for rel, first, count, step in sample_plan(args.mocap)]
    if args.styles:  # mtime 0: the same takes give the same bytes
        plan += [(rel, rel + ".gz", 0, None, 1) for rel in style_plan(args.mocap)]
    made = {}
    for rel, stored, first, count, step in plan:
        src = (args.mocap / rel).read_bytes()
        data = reduced_bvh(src.decode("ascii"), first, count, step, rel).encode("ascii")
        made[stored] = gzip.compress(data, compresslevel=9, mtime=0) if stored.endswith(".gz") else data
    sums = "".join(f"{hashlib.sha256(d).hexdigest()}  {rel}\n" for rel, d in made.items()).encode()
    total = sum(map(len, made.values())) + len(sums) + licence_bytes(args.out)
    print(f"make_sample: {len(made)} takes, {total / 1e6:.2f} MB with the licences and README in {args.out}")
    if total > LIMIT_BYTES:  # nothing written: the sample stays as it was
        print(f"make_sample: over the {LIMIT_BYTES / 1e6:.0f} MB limit; nothing written", file=sys.stderr)
        return 1
    for rel, data in made.items():
        write_whole(args.out / rel, data)
    write_whole(args.out / "SHA256SUMS", sums)  # `sha256sum -c SHA256SUMS`
    return 0


if __name__ == "__main__":
    sys.exit(main())
