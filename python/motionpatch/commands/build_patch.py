"""motionpatch build-patch MOCAP... --kind seat|box|obstacle|extensible --box CX,CY,CZ,SX,SY,SZ,YAW --out LIB [--suggest]"""
from __future__ import annotations

import json
import os


def register(sub) -> None:
    p = sub.add_parser("build-patch", help="build a prop patch (seat, box, obstacle, extensible row) into a library")
    p.add_argument("paths", nargs="+", metavar="MOCAP", help="BVH takes of one prop (files or folders)")
    p.add_argument("--kind", required=True, choices=["seat", "box", "obstacle", "extensible"])
    p.add_argument("--box", action="append", default=[], metavar="CX,CY,CZ,SX,SY,SZ,YAW",
                   help="prop box in the take's ground frame: centre and size [m], yaw [degrees]; once for all "
                        "takes or once per take in order")
    p.add_argument("--out", help="library file (.mpl); an existing library gets the patch added (same skeleton)")
    p.add_argument("--suggest", action="store_true",
                   help="print a box suggested from the motion for every take, with its evidence, and stop")
    p.add_argument("--name", help="patch name (default: the kind)")
    p.add_argument("--margin", type=float, help="room around the prop inside the patch box [m]")
    p.add_argument("--spacing", type=float, default=2.0, help="extensible: obstacle spacing along the row [m]")
    p.add_argument("--width", type=float, default=1.2, help="extensible: row width [m]")
    p.add_argument("--scale", type=float, help="metres per file unit (default: guessed per file)")
    p.add_argument("--position-mode", choices=["replace", "add"], help="BVH position channels (default: guessed)")
    p.add_argument("--fps", type=float, default=30.0, help="library frame rate (default 30)")
    p.add_argument("--json", action="store_true", help="print the build report as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from .. import _core
    from ..props import build_patch, load_prop_takes, merge_into, suggest_box, summary

    db = load_prop_takes(args.paths, scale=args.scale, position_mode=args.position_mode, fps=args.fps)
    if args.suggest:
        kind = "obstacle" if args.kind == "extensible" else args.kind
        for t in range(len(db.takes)):
            print(suggest_box(db, t, kind).describe())
        print("check the boxes against the take's path and feet, then pass them with --box")
        return 0
    if not args.box:
        raise _core.MotionPatchError("give the prop box with --box CX,CY,CZ,SX,SY,SZ,YAW (or run with --suggest)")
    if not args.out:
        raise _core.MotionPatchError("give the library file to write with --out")
    lib, report = build_patch(db, args.kind, args.box, name=args.name, margin=args.margin, spacing=args.spacing,
                              width=args.width)
    existing = _core.load_library(args.out) if os.path.exists(args.out) else None
    merged = merge_into(existing, lib)
    merged.save(args.out)  # atomic; nothing is written before this point
    if args.json:
        print(json.dumps(report["build"], indent=2))
    else:
        print(summary(lib, report))
        print(f"wrote {args.out}: {merged.patch_count} patches, {merged.motion.frame_count} frames")
    return 0
