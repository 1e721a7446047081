"""motionpatch build-patch MOCAP... --kind seat|box|obstacle|extensible --box CX,CY,CZ,SX,SY,SZ,YAW
[--solid MINX,MINY,MINZ,MAXX,MAXY,MAXZ ...] --out LIB [--to TARGET.bvh [--map MAP.json]] [--suggest]

An existing LIB gets the patch added; when it plays another skeleton the
takes are retargeted onto it first (boxes carried along), see docs/props.md."""
from __future__ import annotations

import json
import os

from ..cli_options import number


def register(sub) -> None:
    p = sub.add_parser("build-patch", help="build a prop patch (seat, box, obstacle, extensible row) into a library")
    p.add_argument("paths", nargs="+", metavar="MOCAP", help="BVH takes of one prop (.bvh or .bvh.gz files, or folders)")
    p.add_argument("--kind", required=True, choices=["seat", "box", "obstacle", "extensible"])
    p.add_argument("--box", action="append", default=[], metavar="CX,CY,CZ,SX,SY,SZ,YAW",
                   help="prop box in the take's ground frame: centre and size [m], yaw [degrees]; once for all "
                        "takes or once per take in order")
    p.add_argument("--solid", action="append", default=[], metavar="MINX,MINY,MINZ,MAXX,MAXY,MAXZ",
                   help="one of the prop's solids in the box frame [m] (origin at the box's minimum corner, z from "
                        "its bottom; a step is two), as --suggest prints them; repeat for each; default: the box")
    p.add_argument("--out", help="library file (.mpl); an existing library gets the patch added (same skeleton)")
    p.add_argument("--suggest", action="store_true",
                   help="print a box suggested from the motion for every take, with its evidence, and stop")
    p.add_argument("--name", help="patch name (default: the kind)")
    p.add_argument("--margin", type=number(0), help="room around the prop inside the patch box [m]")
    p.add_argument("--spacing", type=number(0, above=True), default=2.0, help="extensible: obstacle spacing along the row [m]")
    p.add_argument("--width", type=number(0, above=True), default=1.2, help="extensible: row width [m]")
    p.add_argument("--scale", type=number(0, above=True), help="metres per file unit (default: guessed per file from "
                                                              "human proportions; printed with its evidence)")
    p.add_argument("--position-mode", choices=["replace", "add"], help="BVH position channels (default: guessed)")
    p.add_argument("--fps", type=number(0, 10000, above=True), help="frame rate the takes are resampled to (default: an existing "
                                              "library's, else 30)")
    p.add_argument("--to", metavar="TARGET.bvh",
                   help="retarget the takes onto this character first (default: onto the skeleton of an existing "
                        "--out library when it differs from the takes')")
    p.add_argument("--map", metavar="MAP.json", help="joint mapping file for the retarget (default: from joint names)")
    p.add_argument("--json", action="store_true", help="print the build report as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from .. import _core
    from ..mocap import describe_units
    from ..files import check_target
    from ..props import build_patch_into, format_summaries, load_prop_takes, suggest_box, summary

    if args.suggest:
        db = load_prop_takes(args.paths, scale=args.scale, position_mode=args.position_mode, fps=args.fps or 30.0)
        kind = "obstacle" if args.kind == "extensible" else args.kind
        for t in range(len(db.takes)):
            proposal = suggest_box(db, t, kind)
            print(proposal.describe())
            print(f"  options: {proposal.arguments()}")
        print("check the boxes against the take's path and feet, then pass them with --box (and --solid)")
        return 0
    if not args.box:
        raise _core.MotionPatchError("give the prop box with --box CX,CY,CZ,SX,SY,SZ,YAW (or run with --suggest)")
    if not args.out:
        raise _core.MotionPatchError("give the library file to write with --out")
    check_target(args.out)  # a bad output fails before the build, not after it
    if args.map and not args.to and not os.path.exists(args.out):
        raise _core.MotionPatchError("--map needs a retarget: give --to TARGET.bvh or an existing --out library")
    # Everything is built and merged in memory; the file is replaced (atomically)
    # only at the very end, so an error leaves it byte-identical.
    boxes = args.box
    if args.solid:
        from ..props import parse_solid
        solids = [parse_solid(x) for x in args.solid]
        boxes = [(box, solids) for box in args.box]
    b = build_patch_into(args.paths, args.kind, boxes, args.out, out=args.out, to=args.to, mapping=args.map,
                         name=args.name, margin=args.margin, spacing=args.spacing, width=args.width,
                         scale=args.scale, position_mode=args.position_mode, fps=args.fps)
    units = json.loads(b.patches.build_info or "{}").get("units", [])
    if args.json:
        print(json.dumps({"patches": b.summaries, "build": b.report["build"], "retarget": b.retargeted, "units": units,
                          "library": {"file": args.out, "patches": b.library.patch_count,
                                      "frames": b.library.motion.frame_count}}, indent=2))
    else:
        if units:
            print(describe_units(units))
        if b.retargeted is not None:
            print(f"retargeted onto {b.retargeted['target']} (leg ratio {b.retargeted['leg_ratio']:.3f}); boxes: "
                  + "; ".join(b.retargeted["boxes_retargeted"]))
        print(format_summaries(b.summaries))
        # summary(): one line per patch (with sizes), then removed stays and feet.
        print("\n".join(summary(b.patches, b.report).splitlines()[b.patches.patch_count:]))
        print(f"wrote {args.out}: {b.library.patch_count} patches, {b.library.motion.frame_count} frames")
    return 0
