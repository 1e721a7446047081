"""motionpatch build-transition LIB walk run [--blend 0.4] [--json]

Adds the transition tiles between two tile types of LIB (written whole:
a temporary file renamed over it; nothing is written on an error)."""
from __future__ import annotations

import json

from ..cli_options import integer, number


def register(sub) -> None:
    p = sub.add_parser("build-transition", help="add transition tiles between two tile types of a library (.mpl)")
    p.add_argument("library", metavar="LIB", help="library file with both tiles (.mpl); the transitions are added to it")
    p.add_argument("a", metavar="TYPE_A", help="first tile type (a tile name, e.g. walk)")
    p.add_argument("b", metavar="TYPE_B", help="second tile type (e.g. run)")
    p.add_argument("--blend", type=number(0, 10, above=True), default=None,
                   help="root path blend before the switch [s] (default 0.4)")
    p.add_argument("--max-position-edit", type=number(0, 10), default=None, help="largest switch offset [m] (default 0.1)")
    p.add_argument("--max-heading-edit", type=number(0, 3.14159), default=None,
                   help="largest switch turn [rad] (default 0.35)")
    p.add_argument("--phase-window", type=number(0, 1), default=None,
                   help="poses compared around a switch, the gait phase [s] (default 1/15: 3 frames at 30 fps)")
    p.add_argument("--max-connections", type=integer(1, 1000), default=None,
                   help="connections kept per entry (default 8)")
    p.add_argument("--out", default=None, help="write here instead of over LIB")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..files import check_target
    from ..transitions import build_transition, transition_words

    params = {}
    for key, value in (("blend_seconds", args.blend), ("max_position_edit", args.max_position_edit),
                       ("max_heading_edit", args.max_heading_edit), ("phase_window", args.phase_window),
                       ("max_connections_per_entry", args.max_connections)):
        if value is not None:
            params[key] = value
    out = args.out or args.library
    check_target(out)
    lib, report = build_transition(args.library, args.a, args.b, **params)
    lib.save(out)  # atomic: a temporary file renamed over the old one
    if args.json:
        print(json.dumps({"library": out, "ok": True, "patches": [lib.patch(i).name for i in range(lib.patch_count)],
                          "report": report}, indent=2))
    else:
        print(transition_words(report))
        print(f"wrote {out}: " + ", ".join(lib.patch(i).name for i in range(lib.patch_count)))
    return 0
