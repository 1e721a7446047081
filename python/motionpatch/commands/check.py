"""motionpatch check LIBRARY [--random-walk N] [--json]
motionpatch check LIBRARY --layout LAYOUT [--props PROPS.json] --random-walk N [--json]"""
from __future__ import annotations

import json

from .. import _core
from ..cli_options import COUNT_MAX, integer, number, seed


def register(sub) -> None:
    p = sub.add_parser("check", help="verify a tile library: completeness and a random walk over a plane of tiles")
    p.add_argument("library", help="patch library file (.mpl)")
    p.add_argument("--random-walk", type=integer(0, COUNT_MAX), default=0, metavar="N",
                   help="walk N tile-to-tile transitions choosing random connections; dead ends must be 0")
    p.add_argument("--seed", type=seed(), default=1, help="random seed of the walk")
    p.add_argument("--tolerance", type=number(0, above=True), default=0.1, help="allowed sample/portal gap [m]")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--layout", metavar="LAYOUT",
                   help="walk this layout (JSON with props, or a PNG/EXR map) instead of a plane of each tile: "
                        "tile connections, bridges and prop patches, as the crowd plays them")
    p.add_argument("--props", metavar="JSON", help="props for the layout from a side JSON file (image layouts)")
    p.add_argument("--connect", action="append", metavar="KEY=VALUE",
                   help="prop connect parameter (ConnectParams field, e.g. pose_threshold=0.5); repeatable")
    p.set_defaults(run=run)


def run_layout(args) -> int:
    from ..crowd import layout_random_walk, parse_connect_options
    from ..props_connect import unreachable, unreachable_message
    from .simulate import load_layout
    lib = _core.load_library(args.library)
    layout = load_layout(args.layout, None, args.props)
    n = args.random_walk or 100000
    walk = layout_random_walk(lib, layout, n, args.seed, parse_connect_options(args.connect))
    used = {p["index"] for p in walk["patches"] if p["transitions"] > 0}
    # patches the layout plays: its tiles, each prop's patch (rows: both ends, the middle when periods > 0)
    in_play = {int(x) for x in layout.resolve_tiles(lib).ravel() if x >= 0}
    for _, k, _, _, _, periods, _, _ in layout.resolve_props(lib):
        in_play.add(k)
        if lib.patch(k).kind != "prop":
            in_play.add(k + 2)
            if periods > 0:
                in_play.add(k + 1)
    played = [p for p in walk["patches"] if p["index"] in in_play]
    unused = [p["name"] for p in played if p["index"] not in used]
    ok = walk["dead_ends"] == 0 and not unused
    walk["unused_patches"] = unused
    unjoined = unreachable(walk["props"])
    walk["unreachable_props"] = [unreachable_message(u) for u in unjoined]
    reasons = []
    if walk["dead_ends"]:
        reasons.append(f"{walk['dead_ends']} dead ends")
    if unjoined:
        joined = {p["name"] for p in walk["props"] if p["bridges_in"] > 0 and p["bridges_out"] > 0}
        apart = sum(u["name"] not in joined for u in unjoined)
        if apart:
            reasons.append(f"{apart} of {len(walk['props'])} props cannot be joined to the floor")
        if len(unjoined) > apart:
            reasons.append(f"{len(unjoined) - apart} of {len(walk['props'])} props are joined but no one can use them")
    if unused:
        reasons.append("patches never used: " + ", ".join(unused))
    walk["failed_because"] = reasons
    if args.json:
        print(json.dumps({"library": args.library, "layout": args.layout, "ok": ok, "random_walk": walk}, indent=2))
        return 0 if ok else 1
    print(f"layout {args.layout}: {layout.width} x {layout.height} cells, {len(layout.props)} props")
    print(f"  states: {walk['tile_states']} tile ({walk['safe_floor_states']} safe, {walk['unsafe_floor_states']} cut "
          f"off by props), {walk['prop_states']} prop ({walk['safe_prop_states']} safe); "
          f"{walk['blocked_connections']} tile connections blocked, {walk['idle_bridges']} idle bridges")
    m = walk["moves"]
    print(f"  random walk: {walk['transitions']} transitions in {walk['seconds']:.3f} s, {walk['dead_ends']} dead ends, "
          f"{walk['distinct_states']} distinct states, {walk['frames']} frames played")
    print(f"  moves: {m['tile']} tile, {m['bridge in']} bridges in, {m['patch']} prop patch, {m['bridge out']} bridges out")
    for p in played:
        print(f"  patch '{p['name']}': {p['transitions']} transitions")
    for p in walk["props"]:
        row = f", row crossed {p['crossings_forward']} forward / {p['crossings_backward']} backward" if p["parts"] > 1 else ""
        print(f"  prop '{p['name']}' ({p['patch']}, {p['parts']} parts; {p['bridges_in']} bridges in, {p['bridges_out']} "
              f"out, {p['blocked']} blocked): used {p['uses']} times, {p['patch_transitions']} patch transitions{row}")
    for u in unjoined:
        print("  " + unreachable_message(u))
    if unused:
        print("  never used: " + ", ".join(unused))
    print("  " + ("OK" if ok else "FAILED: " + "; ".join(reasons)))
    return 0 if ok else 1


def run(args) -> int:
    if args.layout:
        return run_layout(args)
    from ..tile_report import kinds_problem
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
        r["problem"] = kinds_problem(lib, i)  # in words: why no layout can use the tile (None: some can)
        r["ok"] = r["ok"] and r["problem"] is None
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
              f"components {c['components']}" + (f" (a lane tile: {c['expected_components']} expected, one per "
                                                 "axis or direction of travel)" if c.get("lanes") else ""))
        print(f"  samples off entry {c['samples_off_entry']} (max gap {c['max_entry_gap']:.3f} m), off exit "
              f"{c['samples_off_exit']} (max gap {c['max_exit_gap']:.3f} m), outside the tile {c['samples_outside']}")
        print("  complete kinds: " + (", ".join(s["complete_kinds"]) or "none"))
        if s["incomplete_kinds"]:
            print("  incomplete kinds: " + ", ".join(s["incomplete_kinds"]))
        if "random_walk" in r:
            w = r["random_walk"]
            print(f"  random walk: {w['transitions']} transitions, {w['dead_ends']} dead ends, {w['frames']} frames "
                  f"played, {w['distinct_tiles']} distinct tiles, farthest {w['max_distance']} tiles from the start")
        if r["problem"]:
            print("  " + r["problem"])
        print("  " + ("OK" if r["ok"] else "FAILED"))
    return 0 if ok else 1
