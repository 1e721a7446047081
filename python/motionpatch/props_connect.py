"""Joining a placed prop to the tiled floor (native/props/connect.h,
docs/props.md "Connecting a placed patch"): a thin layer over
`_core.props.connect_prop` that takes a `crowd_layout.Layout` and one of its
props (or a plain instance tuple) and returns the links as NumPy arrays."""
from __future__ import annotations

from typing import Any, Union

import numpy as np

from . import _core
from ._core import MotionPatchError

# (name, patch index, x [m], y [m], yaw [rad], periods, capacity, use_probability)
Instance = tuple


def connect_prop(library: _core.Library, layout: Any, instance: Union[str, int, Instance], **params) -> dict:
    """Parts, bridges and blocked tile connections of one prop of `layout`
    (a crowd_layout.Layout): `instance` is the prop's name or index in
    layout.props, or an instance tuple (name, patch index, x, y, yaw[,
    periods[, capacity[, use_probability]]]). Parameters as keywords
    (ConnectParams: max_position_edit, position_edit_per_metre,
    max_heading_edit, heading_edit_per_metre, pose_metric "rotations" |
    "positions", pose_threshold, joint_weights, clearance, min_length,
    max_bridges_per_portal). Returns the dict of `_core.props.connect_prop`
    plus "bridges": a list of per-bridge dicts with their samples."""
    if isinstance(instance, (str, int)) and not isinstance(instance, bool):
        resolved = layout.resolve_props(library)
        if isinstance(instance, int):
            if not 0 <= instance < len(resolved):
                raise MotionPatchError(f"layout has {len(resolved)} props, no prop {instance}")
            inst = resolved[instance]
        else:
            found = [r for r in resolved if r[0] == instance]
            if not found:
                raise MotionPatchError(f"layout has no prop named {instance!r} "
                                       f"(props: {[r[0] for r in resolved]})")
            inst = found[0]
    else:
        inst = tuple(instance)
    types = np.ascontiguousarray(layout.types, dtype=np.uint8)
    tiles = np.ascontiguousarray(layout.resolve_tiles(library), dtype=np.int32)
    tiles = np.where(types == 0, 0, tiles).astype(np.int32)
    links = _core.props.connect_prop(library, types, tiles, tuple(layout.origin), inst, **params)
    links["bridges"] = bridge_list(links)
    return links


def bridge_list(links: dict) -> list:
    """The bridges of a connect_prop result as dicts (into, cell, tile_conn,
    tile_entry, part, portal, edit (dx, dy, dyaw), pose_distance, frames
    (n,), samples (n, 3) world x, y, yaw)."""
    out = []
    off = links["bridge_offsets"]
    for b in range(len(links["bridge_into"])):
        a, z = int(off[b]), int(off[b + 1])
        out.append({
            "into": bool(links["bridge_into"][b]), "cell": int(links["bridge_cell"][b]),
            "tile_conn": int(links["bridge_tile_conn"][b]), "tile_entry": int(links["bridge_tile_entry"][b]),
            "part": int(links["bridge_part"][b]), "portal": int(links["bridge_portal"][b]),
            "edit": tuple(float(v) for v in links["bridge_edit"][b]),
            "pose_distance": float(links["bridge_pose_distance"][b]),
            "frames": links["sample_frame"][a:z], "samples": links["sample_pose"][a:z],
        })
    return out


def unreachable(prop_entries: list) -> list:
    """The props of a crowd's or a layout walk's statistics (`Crowd.prop_stats()`,
    `layout_random_walk(...)["props"]`) that no character can use: no bridge
    into the patch or none out of it (the connect step's report says why:
    which side, the closest pose found), or bridges that all start or end
    where nobody walks (forbidden or empty cells, closed sides, dead ends of
    the floor), or a use probability of 0 (the world's "reach", native
    runtime/prop_reach.h). One dict per such prop: name, x, y, problem (why,
    in words) and advice (what would help)."""
    out = []
    for p in prop_entries:
        reach = p.get("reach") or {}
        joined = p["bridges_in"] > 0 and p["bridges_out"] > 0
        if joined and p.get("reachable", True):
            continue
        report = p.get("connect") or {}
        if joined:
            problem, advice = reach.get("problem", ""), reach.get("advice", "")
        else:
            problem = report.get("problem") or (
                f"prop '{p['name']}' cannot be used: {p['bridges_in']} bridges in, {p['bridges_out']} out")
            advice = report.get("advice", "")
        out.append({"name": p["name"], "x": float(p.get("x", float("nan"))), "y": float(p.get("y", float("nan"))),
                    "problem": problem, "advice": advice})
    return out


def unreachable_message(entry: dict) -> str:
    """One line for a prop of `unreachable()`: where it is, why, what helps."""
    where = f" (placed at {entry['x']:.2f}, {entry['y']:.2f})" if entry["x"] == entry["x"] else ""
    help_ = f"; what would help: {entry['advice']}" if entry["advice"] else ""
    return f"{entry['problem']}{where}{help_}"
