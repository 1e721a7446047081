"""motionpatch export-usd --library L --layout LAYOUT --characters N --seconds T --seed S --out crowd.usd
[--props PROPS.json] [--connect KEY=VALUE] [--stay-seconds S] [--character RIG.usd[:WEIGHT] ...]
[--no-instancing] [--quiet] [--json]

The same crowd as `simulate` with the same options (same seed: same poses);
props no one can reach are warned about, and a layout none of whose props
can be used fails before anything is written."""
from __future__ import annotations

import json
import sys

from ..cli_options import ProgressBar, add_quiet, integer, number, seed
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
    p.add_argument("--style-weights", metavar="STYLE=W,...", help="walking styles by weight, as simulate's")
    p.add_argument("--connect", action="append", metavar="KEY=VALUE",
                   help="prop connect parameter (ConnectParams field, e.g. pose_threshold=0.5); repeatable")
    p.add_argument("--stay-seconds", type=number(0), default=3.0, help="preferred stay in a seat/box [s] (default 3)")
    p.add_argument("--origin", type=number(), nargs=2, default=None, metavar=("X0", "Y0"),
                   help="origin of an image layout [m]")
    p.add_argument("--character", action="append", metavar="RIG.usd[:WEIGHT]",
                   help="a character of the set: a USD file with one skeleton and the meshes skinned to it (e.g. "
                        "Blender's File > Export > USD of the armature); repeat for several, picked by weight "
                        "(default 1) as Bake Crowd does; the crowd is retargeted onto each")
    p.add_argument("--no-instancing", action="store_true",
                   help="body references not instanceable (Blender's USD importer skins only those)")
    add_quiet(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def _check_props(crowd, layout, out) -> None:
    """Props no one can reach are said before the run; a layout none of whose props can be
    used is not what was asked for (as simulate: nothing is written)."""
    from .._core import MotionPatchError
    from ..props_connect import unreachable, unreachable_message
    unjoined = unreachable(crowd.prop_stats())
    for u in unjoined:
        print("warning: " + unreachable_message(u), file=sys.stderr)
    if layout.props and len(unjoined) == len(layout.props):
        raise MotionPatchError(f"none of the layout's {len(layout.props)} props can be used: the crowd would only "
                               f"walk the floor; nothing was written to {out}")


def run(args) -> int:
    from .._core import MotionPatchError
    from ..usd_export import check_target, export_crowd  # check_target: the pxr check, before any work
    check_target(args.out)
    from ..usd_characters import parse_character, read_character
    characters = [(read_character(path), weight) for path, weight in map(parse_character, args.character or [])]
    if characters and not sum(w for _, w in characters) > 0:
        raise MotionPatchError("--character: the weights are all 0: give at least one character a weight above 0")
    import motionpatch as mp
    from ..crowd import Crowd, parse_connect_options
    from .simulate import load_layout
    library = mp.load_library(args.library)
    layout = load_layout(args.layout, args.origin, args.props)
    crowd = Crowd(library, layout, characters=args.characters, seed=args.seed, threads=args.threads,
                  stay_seconds=args.stay_seconds, connect=parse_connect_options(args.connect),
                  style_weights=args.style_weights)
    _check_props(crowd, layout, args.out)
    bar = ProgressBar("export-usd", args.quiet or args.json)
    if characters:
        from ..usd_characters import export_character_set
        info = export_character_set(crowd, args.seconds, args.out, characters, seed=args.seed, progress=bar,
                                    instance_bodies=not args.no_instancing)
    else:
        info = export_crowd(crowd, args.seconds, args.out, seed=args.seed, progress=bar,
                            instance_bodies=not args.no_instancing)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(f"wrote {info['path']}: {info['characters']} characters x {info['frames']} frames at "
              f"{info['fps']:g} fps (time codes {info['start_time_code']}..{info['end_time_code']}), "
              f"{info['bytes'] / 2**20:.1f} MiB")
    return 0
