"""motionpatch info FILE_OR_FOLDER... [--json]"""
from __future__ import annotations

import json
import sys

import numpy as np

from ..mocap import find_bvh_files, load_bvh
from .. import _core


def register(sub) -> None:
    p = sub.add_parser("info", help="summarise BVH files: joints, frames, fps, duration, root path")
    p.add_argument("paths", nargs="+", help="BVH files (.bvh or gzip .bvh.gz) or folders (searched recursively)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--position-mode", choices=["replace", "add"], default="replace")
    p.set_defaults(run=run)


def units_of(path: str) -> dict:
    """The core's guess (scale in metres per file unit, unit, up axis,
    position rule, evidence), or {"scale": None, "units_error": why}."""
    try:
        g = _core.guess_units(load_bvh(path, position_mode="replace"))
    except _core.MotionPatchError as e:
        return {"scale": None, "units_error": str(e)}
    return {"scale": g["scale"], "unit": g["unit"], "scale_estimate": g["estimate"], "up": g["up"],
            "position_mode_guess": g["position_mode"], "body_height_m": g["body_height_m"],
            "units": g["description"], "evidence": g["evidence"]}


def summarise(path: str, position_mode: str = "replace") -> dict:
    db = load_bvh(path, position_mode=position_mode)
    pelvis = db.skeleton.pelvis
    world = db.world_positions(z_up=True)[:, pelvis, :2]
    step = np.linalg.norm(np.diff(world, axis=0), axis=1)
    units = units_of(path)
    return {
        "file": path,
        "joints": db.joint_count,
        "root": db.joint_names[0],
        "pelvis": db.joint_names[pelvis],
        "frames": db.frame_count,
        "fps": round(db.fps, 4),
        "duration_s": round(db.frame_count / db.fps, 4),
        "root_path_length": float(step.sum()),
        **units,
    }


def run(args) -> int:
    rows = [summarise(f, args.position_mode) for f in find_bvh_files(args.paths)]
    totals = {
        "files": len(rows),
        "frames": sum(r["frames"] for r in rows),
        "duration_s": round(sum(r["duration_s"] for r in rows), 3),
        "root_path_length": sum(r["root_path_length"] for r in rows),
    }
    if args.json:
        print(json.dumps({"takes": rows, "totals": totals}, indent=2))
    else:
        print(f"{'file':<60} {'joints':>6} {'frames':>7} {'fps':>7} {'seconds':>8} {'path (file units)':>18} "
              f"{'m per unit':>10}  unit")
        for r in rows:
            name = r["file"] if len(r["file"]) <= 60 else "..." + r["file"][-57:]
            scale = "?" if r["scale"] is None else f"{r['scale']:.4g}"
            print(f"{name:<60} {r['joints']:>6} {r['frames']:>7} {r['fps']:>7.2f} {r['duration_s']:>8.2f} "
                  f"{r['root_path_length']:>18.1f} {scale:>10}  {r.get('unit') or 'estimated'}")
        print(f"{'total: ' + str(totals['files']) + ' takes':<60} {'':>6} {totals['frames']:>7} {'':>7} "
              f"{totals['duration_s']:>8.2f} {totals['root_path_length']:>18.1f}")
    # A take whose units cannot be guessed is an error: the builders would refuse it without --scale.
    failed = [r["units_error"] for r in rows if r["scale"] is None]
    for e in failed:
        print(f"motionpatch: error: {e}", file=sys.stderr)
    return 1 if failed else 0
