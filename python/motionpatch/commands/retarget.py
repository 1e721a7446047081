"""motionpatch retarget SRC... --to TARGET.bvh [--map MAP.json] --out DIR

Writes one BVH per source file on the target skeleton (atomic writes), in the
target file's own units so the result imports onto the target rig unchanged.
--save-map writes the mapping used (for the first source skeleton) to edit."""
from __future__ import annotations

import json
from pathlib import Path

from .. import _core
from ..cli_options import number
from ..files import check_target
from ..mocap import find_bvh_files, read_takes
from .. import retargeting as rt


def register(sub) -> None:
    p = sub.add_parser("retarget", help="retarget BVH files onto one character skeleton")
    p.add_argument("sources", nargs="+", help="BVH files (.bvh or gzip .bvh.gz) or folders (searched recursively)")
    p.add_argument("--to", required=True, metavar="TARGET.bvh", help="BVH file whose skeleton is the target")
    p.add_argument("--map", metavar="MAP.json", help="mapping file overriding the automatic joint roles")
    p.add_argument("--save-map", metavar="MAP.json", help="write the mapping used (first source skeleton)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--foot-ik", action="store_true", help="two-bone leg IK keeping planted feet in place")
    p.add_argument("--no-floor", action="store_true", help="do not move the feet onto the floor (height 0)")
    p.add_argument("--target-scale", type=number(0, above=True), default=None,
                   help="metres per unit of TARGET.bvh (default: guessed from human proportions)")
    p.add_argument("--position-mode", choices=["auto", "replace", "add"], default="auto",
                   help="how the SOURCES' position channels relate to OFFSET (default: guessed per file)")
    p.add_argument("--fps", type=number(0, 10000, above=True), default=None, help="resample the output to this frame rate "
                                                            "(default: keep each source's)")
    p.add_argument("--json", action="store_true", help="print a JSON report instead of text")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.fps is not None and not args.fps > 0:
        raise _core.MotionPatchError(f"--fps must be > 0, not {args.fps}")
    target = rt.target_from_bvh(args.to, scale=args.target_scale)
    mapping = rt.Mapping.load(args.map) if args.map else None
    files = find_bvh_files(args.sources)
    out_dir = Path(args.out)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _core.MotionPatchError(f"{out_dir}: cannot create output folder: {e.strerror}") from None
    if args.save_map:
        check_target(args.save_map)
    # Retarget everything first: a bad source stops the run before any file is written.
    results = []
    names = set()
    mode = None if args.position_mode == "auto" else args.position_mode
    for f in files:
        src, units = read_takes(f, position_mode=mode)[0]  # units, up axis and position rule guessed
        db, rep = rt.retarget(src, target, mapping, foot_ik=args.foot_ik, place_on_floor=not args.no_floor,
                              return_report=True)
        if args.fps is not None and not _core.same_frame_rate(db.fps, args.fps):
            db = db.resample(args.fps)
        name = Path(f).name[: -len(".gz")] if f.lower().endswith(".bvh.gz") else Path(f).stem + ".bvh"
        if name in names:
            raise _core.MotionPatchError(f"{f}: two sources would write {out_dir / name}; retarget them separately")
        names.add(name)
        results.append((f, out_dir / name, db, rep, units))
    if args.save_map and results:
        results[0][3].mapping.save(args.save_map)
    for f, path, db, rep, units in results:
        db.write_bvh(str(path), scale=target.unit_scale)
    report = [{"source": f, "output": str(path), "frames": db.frame_count, "fps": db.fps,
               "source_scale": units["scale"], "source_units": units["description"],
               "target_scale": target.unit_scale, "leg_ratio": round(rep.leg_ratio, 4),
               "floor_shift_m": [round(x, 4) for x in rep.floor_shift], "unmapped_target": rep.unmapped_target,
               "doubtful": rep.doubtful, "ik_frames": rep.ik_frames} for f, path, db, rep, units in results]
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"target {args.to}: {target.unit_scale:.4g} m per unit")
    for r in report:
        print(f"{r['source']} ({r['source_scale']:.4g} m per unit) -> {r['output']}: {r['frames']} frames, leg ratio {r['leg_ratio']}, "
              f"floor shift {r['floor_shift_m']} m" + (f", IK frames {r['ik_frames']}" if args.foot_ik else ""))
        for d in r["doubtful"]:
            print(f"  doubtful: {d}")
    if report:
        print(f"target joints left at rest: {', '.join(report[0]['unmapped_target']) or 'none'}")
    return 0
