"""motionpatch build-tile MOCAP... --size 1.6 --out walk.mpl [--plot tile.png] [--json]

An existing --out library gets the tile added (retargeted onto its
character, at its frame rate and tile size); --new replaces the file."""
from __future__ import annotations

import json
import sys
import time

from .. import _core
from ..cli_options import ProgressBar, add_quiet, integer, number
from ..mocap import find_bvh_files


def register(sub) -> None:
    p = sub.add_parser("build-tile", help="build a square motion tile from mocap into a patch library (.mpl)")
    p.add_argument("paths", nargs="+", metavar="MOCAP", help="BVH files (.bvh or gzip .bvh.gz) or folders (searched recursively)")
    p.add_argument("--size", type=number(0, 1000, above=True), default=None,
                   help="tile side [m] (default 1.6, or an existing --out library's tile size)")
    p.add_argument("--out", required=True,
                   help="library file to write (.mpl); an existing library gets the tile added (its other patches "
                        "kept unchanged; a tile of the same name replaced)")
    p.add_argument("--new", action="store_true", help="write a new library even when --out exists (replacing it)")
    p.add_argument("--plot", help="also draw the tile (PNG/SVG/PDF) like the paper's Figure 2")
    p.add_argument("--json", action="store_true", help="print the build report as JSON instead of a table")
    p.add_argument("--scale", type=number(0, above=True), default=None,
                   help="metres per file unit (default: guessed per file from leg length, pelvis height and walking "
                        "speed; the report shows the guess and its evidence)")
    p.add_argument("--fps", type=number(0, 10000, above=True), default=None,
                   help="library frame rate; takes are resampled (default 30; an existing --out library's rate)")
    p.add_argument("--name", default="walk", help="tile name and motion type (default walk)")
    p.add_argument("--style", help="a walking style of motion type --name: the tile is named NAME-STYLE (e.g. --name "
                                   "walk --style feminine: 'walk-feminine'); crowds give each character one style "
                                   "(simulate --style-weights)")
    p.add_argument("--threshold", type=number(0, above=True), default=None, help="frame similarity threshold [weighted rad]")
    p.add_argument("--max-jumps", type=integer(0, 1000), default=None, help="jumps allowed inside one connection")
    p.add_argument("--grid-offsets", type=integer(1, 8), default=None, help="grid placements per take (1..8)")
    p.add_argument("--no-symmetry", action="store_true", help="do not add the 90/180/270 degree copies")
    p.add_argument("--max-position-edit", type=number(0), default=None, help="largest end-point move [m]")
    p.add_argument("--max-heading-edit", type=number(0), default=None, help="largest end-point turn [rad]")
    p.add_argument("--max-duration", type=number(0, above=True), default=None, help="longest connection [s]")
    p.add_argument("--to", metavar="TARGET.bvh",
                   help="retarget every take onto this character skeleton first (default: takes of other skeletons "
                        "than the first take's are retargeted onto it)")
    p.add_argument("--map", metavar="MAP.json", help="joint mapping file for the retarget (default: from joint names)")
    add_quiet(p)
    p.set_defaults(run=run)


def _Bar(quiet: bool):
    """build-tile's progress callback, (stage, fraction): the CLI's bar (cli_options.ProgressBar)."""
    return ProgressBar("build-tile", quiet).stage


def run(args) -> int:
    from ..files import check_target
    from ..tiles import build_report, build_tile, format_table, tile_summary

    params = {}
    if args.threshold is not None:
        params["similarity_threshold"] = args.threshold
    if args.max_jumps is not None:
        params["max_jumps"] = args.max_jumps
    if args.grid_offsets is not None:
        params["grid_offsets"] = args.grid_offsets
    if args.no_symmetry:
        params["symmetry"] = False
    if args.max_position_edit is not None:
        params["max_position_edit"] = args.max_position_edit
    if args.max_heading_edit is not None:
        params["max_heading_edit"] = args.max_heading_edit
    if args.max_duration is not None:
        params["max_duration"] = args.max_duration
    if args.plot:
        from ..extras import require

        require("matplotlib", "build-tile --plot")
    for path in (args.out, args.plot):
        if path:  # a bad output fails before the build, not after it
            check_target(path)
    files = find_bvh_files(args.paths)
    started = time.perf_counter()
    lib, tile = _build(files, args, params)
    # allow_unusable: the command judges the tile itself, to print the
    # per-source table (or --json report) with the error.
    problem, warnings = _judge(tile, args)
    if problem:
        raise _core.MotionPatchError(problem + f" Nothing was written to {args.out}.")
    lib.save(args.out)  # atomic: a temporary file renamed over the old one
    if args.plot:
        from ..tile_plot import plot_tile

        plot_tile(tile, args.plot)
    seconds = time.perf_counter() - started
    if args.json:
        report = build_report(tile)
        print(json.dumps({"library": args.out, "files": len(files), "ok": True, "summary": tile_summary(tile),
                          "patches": [lib.patch(i).name for i in range(lib.patch_count)],
                          "sources": report.get("sources", []), "warnings": warnings, "report": report,
                          "seconds_with_loading": seconds}, indent=2))
    else:
        print(format_table(tile))
        _print_words(tile, warnings)
        if lib is not tile:
            print(f"added tile '{tile.patch(0).name}' to {args.out}: "
                  + ", ".join(lib.patch(i).name for i in range(lib.patch_count)))
        print(f"wrote {args.out}" + (f" and {args.plot}" if args.plot else "") + f" ({seconds:.1f} s with loading)")
    return 0


def _build(files, args, params):
    """(library to write, the new tile's own library). Units are guessed per
    file (an explicit --scale wins); takes of other skeletons are retargeted
    onto the first take's, --to, or an existing library's character."""
    import os

    from ..tiles import build_tile, build_tile_into

    name = args.name if not args.style else f"{args.name}-{_style_name(args.style)}"
    common = dict(scale=args.scale, to=args.to, mapping=args.map, name=name, motion_type=args.name,
                  progress=_Bar(args.quiet or args.json), allow_unusable=True, **params)
    if os.path.exists(args.out) and not args.new:
        if args.fps is not None:
            params_fps = float(args.fps)
            existing = _core.load_library(args.out)
            if not _core.same_frame_rate(existing.motion.fps, params_fps):
                raise _core.MotionPatchError(
                    f"{args.out} plays {existing.motion.fps:g} fps; a tile added to it is resampled to that rate "
                    f"(drop --fps {args.fps:g}, or write a new library with --new)")
        return build_tile_into(files, args.out, args.size, **common)
    tile = build_tile(files, size=1.6 if args.size is None else args.size, fps=30.0 if args.fps is None else args.fps,
                      **common)
    return tile, tile


def _style_name(style: str) -> str:
    style = style.strip()
    if not style or "," in style or "=" in style:
        raise _core.MotionPatchError(f"--style {style!r}: a style is a non-empty name without ',' or '=' "
                                     f"(it is a key of simulate --style-weights)")
    return style


def _judge(lib, args):
    """(problem, warnings) in words: a problem (no layout can use the tile)
    fails the command; warnings name sources that contribute nothing."""
    from ..tile_report import kinds_problem, source_warnings
    from ..tiles import build_report, format_table

    problem, warnings = kinds_problem(lib), source_warnings(lib)
    if problem and args.json:
        print(json.dumps({"library": None, "ok": False, "error": problem, "warnings": warnings,
                          "sources": build_report(lib).get("sources", []), "report": build_report(lib)}, indent=2))
    elif problem:  # the whole report, so the user sees what was found
        print(format_table(lib))
        _print_words(lib, warnings)
    return problem, warnings


def _print_words(lib, warnings) -> None:
    """The per-source table (stdout) and the warnings (stderr); the kinds
    made are in format_table's "complete kinds" line."""
    from ..tile_report import sources_table

    print("")
    print("\n".join(sources_table(lib)))
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
