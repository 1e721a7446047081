"""motionpatch check LIBRARY [--random-walk N] [--json]"""
from __future__ import annotations

import json

from .. import _core


def register(sub) -> None:
    p = sub.add_parser("check", help="verify a tile library: completeness and a random walk over a plane of tiles")
    p.add_argument("library", help="patch library file (.mpl)")
    p.add_argument("--random-walk", type=int, default=0, metavar="N",
                   help="walk N tile-to-tile transitions choosing random connections; dead ends must be 0")
    p.add_argument("--seed", type=int, default=1, help="random seed of the walk")
    p.add_argument("--tolerance", type=float, default=0.1, help="allowed sample/portal gap [m]")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..tiles import check_library, tile_summary

    lib = _core.load_library(args.library)
    results = []
    ok = True
    for i in range(lib.patch_count):
        patch = lib.patch(i)
        if patch.kind != "tile":
            continue
        r = check_library(lib, random_walk=args.random_walk, seed=args.seed, patch=i, tolerance=args.tolerance)
        r["summary"] = tile_summary(lib, i)
        results.append(r)
        ok = ok and r["ok"]
    if args.json:
        print(json.dumps({"library": args.library, "ok": ok, "tiles": results}, indent=2))
        return 0 if ok else 1
    if not results:
        print(f"{args.library}: no tiles")
        return 1
    for r in results:
        s, c = r["summary"], r["check"]
        print(f"tile '{s['name']}' {s['size']:.2f} m: {s['entries']} entries, {s['connections']} connections, "
              f"{s['frames']} frames")
        print(f"  entries missing a side {c['entries_missing_a_side']}, exits without partner "
              f"{c['exits_without_partner']}, partner mismatches {c['partner_mismatches']}, strongly connected "
              f"components {c['components']}")
        print(f"  samples off entry {c['samples_off_entry']} (max gap {c['max_entry_gap']:.3f} m), off exit "
              f"{c['samples_off_exit']} (max gap {c['max_exit_gap']:.3f} m), outside the tile {c['samples_outside']}")
        print("  complete kinds: " + (", ".join(s["complete_kinds"]) or "none"))
        if s["incomplete_kinds"]:
            print("  incomplete kinds: " + ", ".join(s["incomplete_kinds"]))
        if "random_walk" in r:
            w = r["random_walk"]
            print(f"  random walk: {w['transitions']} transitions, {w['dead_ends']} dead ends, {w['frames']} frames "
                  f"played, {w['distinct_tiles']} distinct tiles, farthest {w['max_distance']} tiles from the start")
        print("  " + ("OK" if r["ok"] else "FAILED"))
    return 0 if ok else 1
