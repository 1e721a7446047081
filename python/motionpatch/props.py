"""Prop patches: seats, boxes and obstacles as 3D motion patches, and rows of
obstacles as one-direction extensible patches (native/props, docs/props.md).

A box is centre, size and yaw in the take's ground frame (metres, Blender
axes: Z up, yaw about +Z in radians; the CLI takes degrees). The prop is not
in the BVH: give the box where the prop stood, or ask `suggest_box` for a
proposal with its evidence and check it by eye first (never used silently).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Iterable, Sequence, Union

import numpy as np

from . import _core
from .mocap import find_bvh_files

PropBox = _core.props.PropBox
parse_box = _core.props.parse_box
check_row = _core.props.check_row

#: Room around the prop (the patch box is the prop box grown by this on every
#: side face) per kind [m]: the run-up of a hop needs more than a seat.
DEFAULT_MARGIN = {"seat": 0.4, "box": 0.4, "obstacle": 0.5}
KINDS = ("seat", "box", "obstacle", "extensible")


@dataclass
class BoxProposal:
    """A suggested box with the evidence it came from."""
    source: str
    kind: str
    box: "PropBox"
    floor_z: float
    notes: str
    evidence: list = field(default_factory=list)

    def describe(self) -> str:
        lines = [f"{os.path.basename(self.source)}: suggested {self.kind} box {self.box.format()} "
                 f"(CX,CY,CZ,SX,SY,SZ,YAW_DEG; floor at z = {self.floor_z:.3f} m)", f"  {self.notes}"]
        for e in self.evidence[:12]:
            lines.append(f"  {e['what']:<18} frames {e['first']:>5}-{e['last']:<5} at ({e['x']:.2f}, {e['y']:.2f}) "
                         f"height {e['height']:.2f} m")
        if len(self.evidence) > 12:
            lines.append(f"  ... {len(self.evidence) - 12} more")
        return "\n".join(lines)


def guess_units(path: str) -> tuple[float, str]:
    """(scale, position_mode) for a BVH file from its own numbers: the standing
    pelvis height says centimetres (> 50 units), inches (> 20) or metres; a
    root with position channels and a non-zero OFFSET is an iClone CC export
    whose channels add to OFFSET."""
    db = _core.read_bvh(path)
    root = db.skeleton
    add = bool(np.linalg.norm(root.offsets[0]) > 1e-3 and any(c.endswith("position") for c in root.channels[0]))
    mode = "add" if add else "replace"
    if add:
        db = _core.read_bvh(path, position_mode="add")
    pelvis = _core.props.locomotion_joint(db.skeleton)
    world = db.world_positions(True)
    height = float(np.median(world[:, pelvis, 2] - world[:, :, 2].min(axis=1)))
    scale = 0.01 if height > 50 else 0.0254 if height > 20 else 1.0
    return scale, mode


def load_prop_takes(paths: Union[str, Iterable[str]], scale: float | None = None,
                    position_mode: str | None = None, fps: float = 30.0) -> _core.Database:
    """Prop takes as one database in metres at `fps` (units guessed per file
    when not given; all files must share one skeleton topology)."""
    files = find_bvh_files(paths)
    db = None
    for f in files:
        s, m = guess_units(f)
        one = _core.read_bvh(f, scale=scale or s, position_mode=position_mode or m).resample(fps)
        if db is None:
            db = one
        else:
            db.append(one)
    return db


def suggest_box(db: _core.Database, take: int = 0, kind: str = "auto") -> BoxProposal:
    """A proposed box for one take (kind "auto", "seat", "box" or "obstacle")."""
    d = _core.props.suggest_box(db, take, "obstacle" if kind == "extensible" else kind)
    return BoxProposal(db.takes[take][0], d["kind"], d["box"], d["floor_z"], d["notes"], list(d["evidence"]))


def _sources(db, boxes: Sequence) -> list:
    boxes = [parse_box(b) if isinstance(b, str) else b for b in boxes]
    n = len(db.takes)
    if len(boxes) == 1:
        boxes = boxes * n
    if len(boxes) != n:
        raise _core.MotionPatchError(f"give one box for all takes or one per take: {len(boxes)} boxes for {n} takes")
    return list(enumerate(boxes))


def build_patch(db: _core.Database, kind: str, boxes: Sequence, name: str | None = None,
                margin: float | None = None, spacing: float = 2.0, width: float = 1.2, **params):
    """Build a prop patch (seat/box/obstacle) or an extensible row from every
    take of `db`, each with its box (one box for all, or one per take).
    Returns (Library, report dict). Nothing is written."""
    if kind not in KINDS:
        raise _core.MotionPatchError(f"kind must be one of {', '.join(KINDS)}, not '{kind}'")
    sources = _sources(db, boxes)
    name = name or kind
    if kind == "extensible":
        lib, report = _core.props.build_extensible_row(db, sources, spacing=spacing, width=width, name=name,
                                                       motion_type=params.pop("motion_type", "obstacle"), **params)
    else:
        lib, report = _core.props.build_prop_patch(db, sources, name=name,
                                                   motion_type=params.pop("motion_type", kind),
                                                   margin=DEFAULT_MARGIN[kind] if margin is None else margin, **params)
    report = dict(report)
    report["build"] = json.loads(report["json"])
    return lib, report


def merge_into(existing: _core.Library | None, new: _core.Library) -> _core.Library:
    """`new`'s patches added to `existing` (patches of the same name replaced).
    The two must play one skeleton (retarget prop takes onto the tiles'
    character first); frames are appended and re-indexed."""
    if existing is None or existing.patch_count == 0:
        return new
    a, b = existing.motion, new.motion
    if list(a.joint_names) != list(b.joint_names) or list(a.parents) != list(b.parents):
        raise _core.MotionPatchError(
            "the library plays another skeleton than these prop takes: retarget the prop takes onto the library's "
            f"character first (library {len(a.joint_names)} joints, takes {len(b.joint_names)} joints)")
    if abs(a.fps - b.fps) > 1e-6:
        raise _core.MotionPatchError(f"frame rates differ: library {a.fps} fps, prop patch {b.fps} fps")
    shift = a.frame_count
    added = []
    for p in new.patches:
        s = p.samples
        s["frame"] += shift
        p.samples = s
        for attr in ("entries", "exits"):
            q = getattr(p, attr)
            q["pose_frame"] += shift
            setattr(p, attr, q)
        added.append(p)
    names = {p.name for p in added}
    kept = [p for p in existing.patches if p.name not in names]
    info = {"library": existing.build_info, "added": new.build_info}
    sk = a.skeleton
    return _core.Library.from_arrays(
        list(a.joint_names), list(a.parents), np.asarray(sk.offsets), a.fps,
        np.concatenate([np.asarray(a.rotations), np.asarray(b.rotations)]),
        np.concatenate([np.asarray(a.root_offsets), np.asarray(b.root_offsets)]),
        kept + added, json.dumps(info), list(a.sources) + list(b.sources))


def summary(lib: _core.Library, report: dict) -> str:
    """One line per patch: entries, exits, connections, removed stays, feet."""
    lines = []
    for p in lib.patches:
        lines.append(f"{p.name:<22} {p.kind:<18} size {p.size[0]:.2f} x {p.size[1]:.2f} x {p.size[2]:.2f} m  "
                     f"entries {len(p.entries):>3}  exits {len(p.exits):>3}  connections {len(p.connections):>3}")
    b = report["build"]
    feet = b.get("feet", {})
    lines.append(f"removed stays: {len(report['removed'])}" + "".join(
        f"\n  {os.path.basename(r[0])} frames {r[1]}-{r[2]}: {r[3]}" for r in report["removed"]))
    if feet:
        lines.append(
            f"feet: floor contacts {feet['floor_contacts']} (error median {feet['floor_error_cm_median']:.1f} cm, "
            f"p95 {feet['floor_error_cm_p95']:.1f}, max {feet['floor_error_cm_max']:.1f}); top contacts "
            f"{feet['top_contacts']} (median {feet['top_error_cm_median']:.1f} cm, max {feet['top_error_cm_max']:.1f}); "
            f"min clearance over the prop {feet['min_clearance_cm']:.1f} cm, max penetration "
            f"{feet['max_penetration_cm']:.1f} cm")
    return "\n".join(lines)
