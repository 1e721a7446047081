"""motionpatch export-usd --library L --layout LAYOUT --characters N --seconds T --seed S --out crowd.usd
[--props PROPS.json] [--no-instancing] [--quiet] [--json]"""
from __future__ import annotations

import json
import sys

from ..cli_options import integer, number, seed
from ..crowd import MAX_CHARACTERS, MAX_SECONDS, MAX_THREADS


def register(sub) -> None:
    p = sub.add_parser("export-usd", help="run a crowd and stream it into a USD stage (UsdSkel; needs motionpatch[usd])")
    p.add_argument("--library", required=True, help="patch library file (.mpl)")
    p.add_argument("--layout", required=True, help="layout: JSON file (may list props), or a PNG/EXR map")
    p.add_argument("--props", metavar="JSON", help="props from a side JSON file ({\"props\": [...]})")
    p.add_argument("--characters", type=integer(1, MAX_CHARACTERS), default=10, help=f"crowd size (1..{MAX_CHARACTERS})")
    p.add_argument("--seconds", type=number(0, MAX_SECONDS, above=True), default=10.0, help="simulated time [s]")
    p.add_argument("--seed", type=seed(), default=0, help="random seed (0..2^64-1); also picks the variation")
    p.add_argument("--out", required=True, help="USD stage to write (*.usd or *.usdc)")
    p.add_argument("--threads", type=integer(1, MAX_THREADS), default=1)
    p.add_argument("--origin", type=number(), nargs=2, default=None, metavar=("X0", "Y0"),
                   help="origin of an image layout [m]")
    p.add_argument("--no-instancing", action="store_true",
                   help="body references not instanceable (Blender's USD importer skins only those)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


class _Bar:
    def __init__(self, quiet: bool):
        self.quiet = quiet or not sys.stderr.isatty()

    def __call__(self, fraction: float):
        if not self.quiet:
            done = int(30 * max(0.0, min(1.0, fraction)))
            sys.stderr.write(f"\rexport-usd [{'#' * done}{'.' * (30 - done)}] {100 * fraction:5.1f}%")
            if fraction >= 1.0:
                sys.stderr.write("\n")
            sys.stderr.flush()
        return None


def run(args) -> int:
    from ..usd_export import check_target, export_crowd  # check_target: the pxr check, before any work
    check_target(args.out)
    import motionpatch as mp
    from ..crowd import Crowd
    from .simulate import load_layout
    library = mp.load_library(args.library)
    layout = load_layout(args.layout, args.origin, args.props)
    crowd = Crowd(library, layout, characters=args.characters, seed=args.seed, threads=args.threads)
    info = export_crowd(crowd, args.seconds, args.out, seed=args.seed, progress=_Bar(args.quiet or args.json),
                        instance_bodies=not args.no_instancing)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(f"wrote {info['path']}: {info['characters']} characters x {info['frames']} frames at "
              f"{info['fps']:g} fps (time codes {info['start_time_code']}..{info['end_time_code']}), "
              f"{info['bytes'] / 2**20:.1f} MiB")
    return 0
