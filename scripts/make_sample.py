#!/usr/bin/env python3
"""Regenerate the embedded mocap sample (data/sample/) from the full shared set.

    python scripts/make_sample.py [--mocap DIR] [--out data/sample] [--measure-styles]

The sample keeps the shared folder's layout (same relative paths), so code
and tests address a take the same way in both (`x.bvh`; every take here is
stored gzip-compressed as `x.bvh.gz`, which motionpatch.take_path finds for
`x.bvh` and every loader reads like `.bvh`). It is small enough to live in
the repository (< 10 MB) and holds what the main job needs: enough Bandai
Namco walk and turn takes for a complete omni walk tile, ten run takes
for a run lane (joined to the walk by transition tiles), the 'feminine' and
'masculine' walk and turn takes of the style tiles, one climbing take
and two obstacle takes for the prop patches, and 6 s of a CMU take on
the common 31-joint CMU skeleton (a retargeting target). To fit, takes are changed in two
documented ways (data/sample/README.md): MOTION values are rounded to 3
decimals (1e-3 degrees, 1e-3 file units), and the CMU climbing take is cut
to its first 16 s and thinned from 60 to 30 fps. The HIERARCHY is untouched.
The gzip stream is deterministic (no file name, mtime 0, level 9, fixed
header), so the same full set gives the same bytes and SHA256SUMS.
Standard library only, except `--measure-styles`.

Style takes: per style the first N takes of each folder by name, N the
smallest that builds what the main job builds from them at default
settings (a complete walk tile, and the walk<->run transition tiles to the
run lane of the sample's run takes), plus STYLE_MARGIN spare. N is found by
building tiles, which needs the motionpatch package, so the measured N is
kept in STYLE_FEWEST; `--measure-styles` measures it again (and uses the
measured N, saying when it differs from STYLE_FEWEST). The sample holds the
N + STYLE_MARGIN takes, so the rule can be checked on the sample itself
(tests/packaging/test_make_sample.py).
"""
from __future__ import annotations

import argparse
import gzip
import hashlib
import os
import sys
import zlib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "python" / "motionpatch"))
import mocap_paths  # noqa: E402  (standard library only: take_files lists plain and .bvh.gz takes)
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
# Per style the fewest takes per folder that build what the main job builds
# from them at default settings: a complete walk tile (feminine 20,
# masculine 9) and its walk<->run transitions (masculine then needs 12),
# measured with --measure-styles on the full set.
STYLE_FEWEST = {"feminine": 20, "masculine": 12}
STYLE_MARGIN = 2  # spare takes per folder beyond the fewest that give a complete tile
GZIP_LEVEL = 9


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
        found = style_takes(mocap, folder, "normal")[:BANDAI_TAKES]
        if len(found) < BANDAI_TAKES:
            raise SystemExit(f"{mocap / BANDAI / folder}: {len(found)} 'normal' takes, need {BANDAI_TAKES}")
        plan += [(f.relative_to(mocap).as_posix(), 0, None, 1) for f in found]
    runs = style_takes(mocap, RUN_FOLDER, "normal")[:RUN_TAKES]
    if len(runs) < RUN_TAKES:
        raise SystemExit(f"{mocap / BANDAI / RUN_FOLDER}: {len(runs)} 'normal' takes, need {RUN_TAKES}")
    plan += [(f.relative_to(mocap).as_posix(), 0, None, 1) for f in runs]
    return plan + list(PROP_TAKES)


def style_takes(mocap: Path, folder: str, style: str) -> list:
    """The takes of `style` in a Bandai dataset-2 folder (plain or .bvh.gz), sorted by name."""
    return mocap_paths.take_files(mocap / BANDAI / folder, f"*_{style}_*.bvh")


def first_takes(mocap: Path, style: str, n: int) -> list:
    """The first n takes of `style` in each Bandai walk/turn folder, sorted by name."""
    return [f for folder in BANDAI_FOLDERS for f in style_takes(mocap, folder, style)[:n]]


def serves_the_main_job(mocap: Path, style: str, n: int) -> bool:
    """Whether the first n takes per folder of `style` build what the main
    job builds from them (default settings, 1.6 m, units guessed): a walk
    tile some layout can use, and the walk<->run transition tiles between
    it and the run lane tile of the sample's run takes."""
    import motionpatch
    from motionpatch.props import merge_into
    from motionpatch.tile_report import kinds_problem
    from motionpatch.tiles import build_tile_into
    from motionpatch.transitions import build_transition

    name = f"walk-{style}"
    lib = motionpatch.build_tile([str(f) for f in first_takes(mocap, style, n)], size=1.6, name=name,
                                 motion_type="walk", allow_unusable=True)
    if kinds_problem(lib) is not None:
        return False
    runs = [str(f) for f in style_takes(mocap, RUN_FOLDER, "normal")[:RUN_TAKES]]
    merged, run = build_tile_into(runs, lib, name="run", motion_type="run", allow_unusable=True)
    try:
        build_transition(merge_into(lib, run) if merged is lib else merged, name, "run")
    except motionpatch.MotionPatchError:
        return False
    return True


def fewest_for_the_main_job(mocap: Path, style: str) -> int:
    """The smallest n that serves_the_main_job, trying n = 1, 2, ..."""
    most = min(len(style_takes(mocap, f, style)) for f in BANDAI_FOLDERS)
    for n in range(1, most + 1):
        if serves_the_main_job(mocap, style, n):
            return n
    raise SystemExit(f"make_sample: the {most} '{style}' takes per folder give no complete walk tile "
                     "joined to the run lane")


def style_plan(mocap: Path, measure: bool) -> list:
    """Relative paths of every style take the sample stores: per style the
    first fewest + STYLE_MARGIN of each folder (fewest measured again when
    `measure`, else STYLE_FEWEST)."""
    plan = []
    for style in STYLES:
        fewest = STYLE_FEWEST[style]
        if measure:
            measured = fewest_for_the_main_job(mocap, style)
            if measured != fewest:
                print(f"make_sample: '{style}': measured {measured} takes per folder, STYLE_FEWEST says {fewest}; "
                      "using the measured number (update STYLE_FEWEST and data/sample/README.md)")
            fewest = measured
        found = first_takes(mocap, style, fewest + STYLE_MARGIN)
        if len(found) < len(BANDAI_FOLDERS) * (fewest + STYLE_MARGIN):
            raise SystemExit(f"{mocap / BANDAI}: fewer than {fewest + STYLE_MARGIN} '{style}' takes in a folder")
        plan += [f.relative_to(mocap).as_posix() for f in found]
        print(f"make_sample: '{style}': {fewest} takes per folder give a complete tile and its transitions; storing "
              f"{fewest + STYLE_MARGIN} per folder")
    return plan


def deterministic_gzip(data: bytes) -> bytes:
    """gzip of `data` whose bytes depend on `data` alone (with one zlib): a
    fixed header (no file name, mtime 0, 'maximum compression' flag, OS
    unknown), raw deflate at GZIP_LEVEL, CRC-32 and length."""
    header = b"\x1f\x8b\x08\x00" + b"\x00\x00\x00\x00" + b"\x02\xff"
    deflate = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, -zlib.MAX_WBITS)
    body = deflate.compress(data) + deflate.flush()
    trailer = (zlib.crc32(data) & 0xFFFFFFFF).to_bytes(4, "little") + (len(data) & 0xFFFFFFFF).to_bytes(4, "little")
    return header + body + trailer


def licence_bytes(out: Path) -> int:
    """Bytes of the sample's files that are not takes (licences, README)."""
    return sum(p.stat().st_size for p in out.rglob("*.md") if p.is_file())


def stale_takes(out: Path, made: dict) -> list:
    """Take files in `out` the new sample does not hold (e.g. a take stored
    plain before it was stored compressed)."""
    return sorted(p for p in out.rglob("*") if mocap_paths.is_bvh_name(p.name) and p.is_file()
                  and p.relative_to(out).as_posix() not in made)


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
    ap.add_argument("--measure-styles", action="store_true",
                    help="find each style's fewest takes again by building tiles (needs motionpatch; see above)")
    args = ap.parse_args(argv)
    plan = sample_plan(args.mocap) + [(rel, 0, None, 1) for rel in style_plan(args.mocap, args.measure_styles)]
    made = {}
    for rel, first, count, step in plan:
        path = mocap_paths.take_path(args.mocap, rel)
        src = path.read_bytes()
        if mocap_paths.is_compressed_name(path.name):
            src, rel = gzip.decompress(src), rel[:-3]
        made[rel + ".gz"] = deterministic_gzip(reduced_bvh(src.decode("ascii"), first, count, step, rel).encode("ascii"))
    sums = "".join(f"{hashlib.sha256(d).hexdigest()}  {rel}\n" for rel, d in made.items()).encode()
    total = sum(map(len, made.values())) + len(sums) + licence_bytes(args.out)
    print(f"make_sample: {len(made)} takes, {total / 1e6:.2f} MB with the licences and README in {args.out}")
    if total > LIMIT_BYTES:  # nothing written: the sample stays as it was
        print(f"make_sample: over the {LIMIT_BYTES / 1e6:.0f} MB limit; nothing written", file=sys.stderr)
        return 1
    for rel, data in made.items():
        write_whole(args.out / rel, data)
    write_whole(args.out / "SHA256SUMS", sums)  # `sha256sum -c SHA256SUMS`
    for stale in stale_takes(args.out, made):
        stale.unlink()
        print(f"make_sample: removed {stale.relative_to(args.out).as_posix()} (not in the sample any more)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
