"""motionpatch simulate --library L --layout LAYOUT --characters N --seconds T --seed S --out crowd.npz
[--props PROPS.json] [--exr DIR] [--plot paths.png] [--poses-for 0,5,10-19] [--json]"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..cli_options import index_list, integer, number, seed
from ..crowd import MAX_CHARACTERS, MAX_SECONDS, MAX_THREADS


def register(sub) -> None:
    p = sub.add_parser("simulate", help="run a crowd on a tile layout and export its animation")
    p.add_argument("--library", required=True, help="patch library file (.mpl)")
    p.add_argument("--layout", required=True, help="layout: JSON file (may list props), or a PNG/EXR map (one pixel per cell)")
    p.add_argument("--props", metavar="JSON", help="props from a side JSON file ({\"props\": [...]}), e.g. for an image layout")
    p.add_argument("--connect", action="append", metavar="KEY=VALUE",
                   help="prop connect parameter (ConnectParams field, e.g. pose_threshold=0.5); repeatable")
    p.add_argument("--stay-seconds", type=number(0), default=3.0, help="preferred stay in a seat/box [s] (default 3; 0 = any)")
    p.add_argument("--characters", type=integer(1, MAX_CHARACTERS), default=10,
                   help=f"crowd size (1..{MAX_CHARACTERS}; the poses need characters x frames x (16 x joints + 12) bytes)")
    p.add_argument("--seconds", type=number(0, MAX_SECONDS), default=10.0, help="simulated time [s]")
    p.add_argument("--seed", type=seed(), default=0, help="random seed (0..2^64-1)")
    p.add_argument("--out", help="write the poses as .npz")
    p.add_argument("--poses-for", type=index_list(MAX_CHARACTERS - 1), metavar="INDICES",
                   help="pose only these characters (e.g. 0,5,10-19; all are planned): the outputs hold one row "
                        "per listed character, in that order (docs/runtime.md)")
    p.add_argument("--exr", metavar="DIR", help="write bone-animation textures (EXR) and crowd.json into DIR")
    p.add_argument("--plot", metavar="PNG", help="draw the layout and the paths from above")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--behaviour", choices=["wander", "goal"], default="wander")
    p.add_argument("--goal", type=integer(0, (1 << 31) - 1), nargs=2, metavar=("I", "J"), help="goal cell for --behaviour goal")
    p.add_argument("--avoidance-radius", type=number(0), default=0.4, help="metres; 0 = off (default 0.4)")
    p.add_argument("--blend-halflife", type=number(0), default=0.07, help="seconds; 0 = no smoothing (default 0.07)")
    p.add_argument("--segment-turns", nargs="?", const="default", default="off", metavar="off|default|wide",
                   help="characters may leave a tile connection mid-way for another of the same tile when a repaint, "
                        "the goal or avoidance calls for it: off (the default), default (the default tolerances; "
                        "also the bare flag) or wide (the looser ones that react ~3.5x faster to a repaint, at more "
                        "CPU; docs/runtime.md, Turns inside a segment)")
    p.add_argument("--segment-turn-param", action="append", metavar="NAME=VALUE",
                   help="override one of the setting's turn parameters (position_tolerance, heading_tolerance, "
                        "threshold, stride, min_tail); repeatable")
    p.add_argument("--no-foot-lock", dest="foot_lock", action="store_false",
                   help="do not hold planted feet in place (default: held by leg IK)")
    p.add_argument("--foot-lock-release", type=number(0, 10), default=0.15,
                   help="seconds a released foot takes to rejoin the blended motion (default 0.15)")
    p.add_argument("--foot-lock-start-speed", type=number(0, 100), default=1.0,
                   help="leg lengths per second: a lock starts only where the shown ankle is slower "
                        "(0 = at once; default 1)")
    p.add_argument("--threads", type=integer(1, MAX_THREADS), default=1)
    p.add_argument("--style-weights", metavar="STYLE=W,...",
                   help="walking styles of the crowd by weight, e.g. feminine=1,masculine=2 (styles: the library's "
                        "tiles TYPE-STYLE of one motion type; default: everybody plays the layout's tiles)")
    p.add_argument("--start-on", metavar="TILE_TYPE=SHARE",
                   help="that share (0..1) of the crowd, picked from the seed, starts on cells of the tile type "
                        "(as the layout names it, e.g. run=0.2); the others start anywhere")
    p.add_argument("--origin", type=number(), nargs=2, default=None, metavar=("X0", "Y0"),
                   help="origin of an image layout [m] (JSON layouts carry their own)")
    p.set_defaults(run=run)


def turn_options(args) -> dict:
    """Crowd keywords of --segment-turns and --segment-turn-param; MotionPatchError naming the flag."""
    from ..crowd import segment_turn_preset
    from .._core import MotionPatchError
    overrides = {}
    for item in args.segment_turn_param or ():
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise MotionPatchError(f"--segment-turn-param: expected NAME=VALUE, not {item!r}")
        try:
            overrides[name.strip()] = float(value)
        except ValueError:
            raise MotionPatchError(f"--segment-turn-param {name.strip()}: expected a number, not {value.strip()!r}") from None
    try:
        return segment_turn_preset(args.segment_turns, overrides)
    except MotionPatchError as e:
        raise MotionPatchError(f"--segment-turns / --segment-turn-param: {e}") from None


def load_layout(path: str, origin=None, props=None):
    """A layout from JSON or an image; `props` = a side JSON file of props (added to the layout's)."""
    from ..crowd_layout import Layout, load_props
    suffix = Path(path).suffix.lower()
    if suffix in (".png", ".exr"):
        layout = Layout.from_image(path, origin=origin or (0.0, 0.0))
    else:
        layout = Layout.from_json(path)
        if origin is not None:
            layout.origin = (float(origin[0]), float(origin[1]))
    if props:
        for p in load_props(props):
            layout.add_prop(p.name, p.patch, p.x, p.y, p.yaw, p.periods, p.capacity, p.use_probability)
    return layout


def summary_rows(stats: dict) -> list:
    m = stats.get("motion", {})
    rows = [
        ("characters", stats["characters"]),
        ("frames", stats["frames"]),
        ("character-frames per second", f"{stats['character_frames_per_second']:.0f}"),
        ("ms per output frame", f"{stats['ms_per_frame']:.3f}"),
        ("dead ends", stats["dead_ends"]),
        ("close encounters (< %.2f m)" % stats["encounter_radius"], stats["close_encounters"]),
        ("min distance [m]", "n/a" if stats["min_distance"] is None else f"{stats['min_distance']:.3f}"),
        ("avoidance failures", stats["avoidance_failures"]),
        ("planned entries into forbidden cells", stats["forbidden_entries"]),
        ("junctions / jumps", f"{stats['junctions']} / {stats['jumps']}"),
    ]
    if stats.get("styles"):
        rows.append(("characters per style", ", ".join(f"{k} {v}" for k, v in stats["styles"].items())))
    for p in stats.get("props", []):
        row = f", crossed {p['crossings_forward']}/{p['crossings_backward']}" if p["crossings_forward"] or p["crossings_backward"] else ""
        rows.append((f"prop '{p['name']}' uses (max inside / capacity)",
                     f"{p['uses']} ({p['max_inside']} / {p['capacity'] or 'unlimited'}){row}"))
    if stats.get("props"):
        rows.append(("capacity exceeded", stats["capacity_exceeded"]))
    if m:
        rows += [
            ("junction pose step p95 [m] (source p95)",
             f"{m['junction_step']['p95']:.4f} ({m['source_step']['p95']:.4f}), x{m['junction_step_p95_ratio']:.2f}"),
            ("junction accel p95 [m/f^2] (source p95)",
             f"{m['junction_accel']['p95']:.4f} ({m['source_accel']['p95']:.4f}), x{m['junction_accel_p95_ratio']:.2f}"),
            ("foot sliding mean [m/s] (source)",
             f"{m['foot_sliding']['mean']:.4f} ({m['source_foot_sliding']['mean']:.4f}), x{m['foot_sliding_ratio']:.2f}"),
        ]
    return rows


def run(args) -> int:
    import motionpatch as mp
    from .. import files
    from ..crowd import Crowd, check_pose_memory, parse_connect_options
    from ..extras import require
    if args.plot:
        require("matplotlib", "simulate --plot")
    if Path(args.layout).suffix.lower() == ".png":
        require("matplotlib", "a PNG layout")
    if Path(args.layout).suffix.lower() == ".exr":
        require("OpenEXR", "an EXR layout")
    if args.exr:
        require("OpenEXR", "simulate --exr")
    from ..props_connect import unreachable, unreachable_message
    turns = turn_options(args)  # a bad setting fails before anything is loaded
    library = mp.load_library(args.library)
    layout = load_layout(args.layout, args.origin, args.props)
    starts = None
    if args.start_on:  # a bad tile type or share fails before anything is written or run
        from ..spawn_share import parse_start_on, start_cells
        try:
            starts = start_cells(layout, *parse_start_on(args.start_on), args.characters, args.seed)
        except mp.MotionPatchError as e:
            raise mp.MotionPatchError(f"--start-on: {e}") from None
    want_poses = bool(args.out or args.exr or args.plot)
    for path, folder in ((args.out, False), (args.exr, True), (args.plot, False)):
        if path:  # a bad output fails before the simulation, not after it
            files.check_target(path, folder)
    if args.exr:
        from ..crowd_export import check_texture_folder
        check_texture_folder(Path(args.exr))
    posed = None
    if args.poses_for is not None:
        from ..crowd import pose_subset
        try:  # a bad index fails before the run
            posed = pose_subset(args.poses_for, args.characters).tolist()
        except mp.MotionPatchError as e:
            raise mp.MotionPatchError(f"--poses-for: {e}") from None
    if want_poses:  # before the crowd allocates anything
        frames = int(round(args.seconds * library.motion.fps))
        rows = args.characters if posed is None else len(posed)
        check_pose_memory(rows, frames, len(library.motion.joint_names), "simulate --characters/--seconds")
    crowd = Crowd(library, layout, characters=args.characters, seed=args.seed,
                  avoidance_radius=args.avoidance_radius, behaviour=args.behaviour,
                  goal=tuple(args.goal) if args.goal else None, blend_halflife=args.blend_halflife,
                  threads=args.threads, stay_seconds=args.stay_seconds, connect=parse_connect_options(args.connect),
                  foot_lock=args.foot_lock, foot_lock_release=args.foot_lock_release,
                  foot_lock_start_speed=args.foot_lock_start_speed,
                  style_weights=args.style_weights, spawn_cells=starts, **turns)
    # Props no one can reach: said before the run (stderr, and in --json).
    unjoined = unreachable(crowd.prop_stats())
    warnings = [unreachable_message(u) for u in unjoined]
    for w in warnings:
        print("warning: " + w, file=sys.stderr)
    result = crowd.simulate(args.seconds, poses=want_poses, poses_for=posed)
    outputs = {}
    if args.out:
        result.save_npz(args.out)
        outputs["npz"] = args.out
    if args.exr:
        from ..crowd_export import write_textures
        write_textures(result, args.exr)
        outputs["exr"] = args.exr
    if args.plot:
        from ..crowd_plot import plot_paths
        # the body's path (the pelvis), not joint 0, which some skeletons keep apart from the body
        pelvis = result.joint_positions(library.motion.skeleton.pelvis)
        plot_paths(layout, crowd._core.cell_size, pelvis, args.plot,
                   title=(f"{args.characters} characters" + ("" if posed is None else f" ({len(posed)} posed)") +
                          f", {args.seconds:g} s, seed {args.seed}"),
                   goal=tuple(args.goal) if args.goal else None, prop_parts=crowd.prop_parts())
        outputs["plot"] = args.plot
    stats = result.stats
    # A layout with props none of which can be used is not what was asked for.
    useless = bool(layout.props) and len(unjoined) == len(layout.props)
    if useless:
        warnings.append(f"none of the layout's {len(layout.props)} props can be used: the crowd only walked the floor")
        print("error: " + warnings[-1], file=sys.stderr)
    if args.json:
        print(json.dumps({"stats": stats, "outputs": outputs, "warnings": warnings}, indent=2))
    else:
        for name, value in summary_rows(stats):
            print(f"{name:<44} {value}")
        for kind, path in outputs.items():
            print(f"{'wrote ' + kind:<44} {path}")
    return 1 if useless else 0
