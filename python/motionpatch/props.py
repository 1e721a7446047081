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
from .library_takes import load_library_takes

PropBox = _core.props.PropBox
parse_box = _core.props.parse_box
check_row = _core.props.check_row
#: Per frame of a take: pelvis position, lowest foot points, stillness, ... (native/props/body_tracks.h).
body_tracks = _core.props.body_tracks

#: Room around the prop (the patch box is the prop box grown by this on every
#: side face) per kind [m]: the run-up of a hop needs more than a seat.
DEFAULT_MARGIN = {"seat": 0.4, "box": 0.4, "obstacle": 0.5}
KINDS = ("seat", "box", "obstacle", "extensible")


@dataclass
class BoxProposal:
    """A suggested box with the evidence it came from. Kind box: `solids`
    holds one box per support level (a step is two) in the box frame (origin
    at the box's minimum corner, z from its bottom), shrunk so the take's
    joints stay out; `worst_depth` is the deepest joint left inside [m]."""
    source: str
    kind: str
    box: "PropBox"
    floor_z: float
    notes: str
    evidence: list = field(default_factory=list)
    solids: list = field(default_factory=list)
    levels: list = field(default_factory=list)
    worst_depth: float = 0.0

    def describe(self) -> str:
        lines = [f"{os.path.basename(self.source)}: suggested {self.kind} box {self.box.format()} "
                 f"(CX,CY,CZ,SX,SY,SZ,YAW_DEG; floor at z = {self.floor_z:.3f} m)", f"  {self.notes}"]
        for i, s in enumerate(self.solids):
            lines.append(f"  solid {i}: top {s[5]:.2f} m, --solid={format_solid(s)} (box frame: MINX,MINY,MINZ,"
                         f"MAXX,MAXY,MAXZ)")
        if self.solids:
            lines.append(f"  deepest joint of the take inside the solids: {100 * self.worst_depth:.1f} cm")
        for e in self.evidence[:12]:
            lines.append(f"  {e['what']:<18} frames {e['first']:>5}-{e['last']:<5} at ({e['x']:.2f}, {e['y']:.2f}) "
                         f"height {e['height']:.2f} m")
        if len(self.evidence) > 12:
            lines.append(f"  ... {len(self.evidence) - 12} more")
        return "\n".join(lines)

    def arguments(self) -> str:
        """The build-patch options that pass this proposal back."""
        return " ".join([f"--box={self.box.format()}"] + [f"--solid={format_solid(s)}" for s in self.solids])


def format_solid(s) -> str:
    return ",".join(f"{v:.3f}" for v in s)


def parse_solid(text: str) -> tuple:
    """"MINX,MINY,MINZ,MAXX,MAXY,MAXZ" in metres, box frame (strict)."""
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 6 or not all(math.isfinite(x) for x in v):
        raise _core.MotionPatchError(f"solid '{text}': expected MINX,MINY,MINZ,MAXX,MAXY,MAXZ (six numbers in metres, "
                                     "in the box frame: origin at the box's minimum corner, z from its bottom)")
    return tuple(v)


def load_prop_takes(paths: Union[str, Iterable[str]], scale: float | None = None,
                    position_mode: str | None = None, fps: float = 30.0) -> _core.Database:
    """Prop takes as one database in metres at `fps`: units, up axis and
    position rule guessed per file when not given (mocap.read_takes); takes
    of another skeleton than the first are retargeted onto it."""
    return load_library_takes(paths, scale=scale, position_mode=position_mode, fps=fps).database


def suggest_box(db: _core.Database, take: int = 0, kind: str = "auto") -> BoxProposal:
    """A proposed box for one take (kind "auto", "seat", "box" or "obstacle")."""
    d = _core.props.suggest_box(db, take, "obstacle" if kind == "extensible" else kind)
    # A row's obstacle is its box (build_patch refuses solids for rows).
    solids = [] if kind == "extensible" else [tuple(s) for s in d["solids"]]
    return BoxProposal(db.takes[take][0], d["kind"], d["box"], d["floor_z"], d["notes"], list(d["evidence"]),
                       solids, list(d["levels"]), float(d["worst_depth"]))


def suggest_one_prop(db: _core.Database, kind: str = "auto") -> list:
    """[(box, solids)] per take for takes of one prop: every take's own
    suggestion placed where that take saw it (centre and yaw), with the
    first take's size, height and solids (one prop, one shape)."""
    first = suggest_box(db, 0, kind)
    out = [(first.box, list(first.solids))]
    for t in range(1, len(db.takes)):
        b, a = suggest_box(db, t, kind).box, first.box
        out.append((PropBox(b.cx, b.cy, a.cz, a.sx, a.sy, a.sz, b.yaw), list(first.solids)))
    return out


def _box_and_solids(b):
    """A box given as a PropBox, "CX,..." text, a BoxProposal or (box, solids)."""
    if isinstance(b, BoxProposal):
        return b.box, list(b.solids)
    if isinstance(b, tuple) and len(b) == 2:
        box, solids = b
        return (parse_box(box) if isinstance(box, str) else box), [
            parse_solid(x) if isinstance(x, str) else tuple(x) for x in solids]
    return (parse_box(b) if isinstance(b, str) else b), []


def _sources(db, boxes: Sequence) -> list:
    """[(take, box, solids)] for every take: one box for all or one per take."""
    boxes = [_box_and_solids(b) for b in boxes]
    n = len(db.takes)
    if len(boxes) == 1:
        boxes = boxes * n
    if len(boxes) != n:
        raise _core.MotionPatchError(f"give one box for all takes or one per take: {len(boxes)} boxes for {n} takes")
    return [(t, box, solids) for t, (box, solids) in enumerate(boxes)]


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
        if any(solids for _, _, solids in sources):
            raise _core.MotionPatchError("a row's obstacle is its box: solids are for seat, box and obstacle patches")
        boxes_only = [(t, b) for t, b, _ in sources]
        lib, report = _core.props.build_extensible_row(db, boxes_only, spacing=spacing, width=width, name=name,
                                                       motion_type=params.pop("motion_type", "obstacle"), **params)
    else:
        lib, report = _core.props.build_prop_patch(db, sources, name=name,
                                                   motion_type=params.pop("motion_type", kind),
                                                   margin=DEFAULT_MARGIN[kind] if margin is None else margin, **params)
    report = dict(report)
    report["build"] = json.loads(report["json"])
    return lib, report


def merge_into(existing: _core.Library | None, new: _core.Library) -> _core.Library:
    """`new`'s patches added to `existing` (native/library/library_merge.h).
    A patch of the same name is replaced in its place (a rebuilt prop keeps
    its index), and the frames only it played are dropped (the others keep
    their order, so untouched patches keep their frame indices when the
    dropped frames come after theirs, as prop frames do). The two must play
    one skeleton (retarget prop takes onto the tiles' character first) at one
    frame rate; new frames are appended and re-indexed, their root offsets
    refolded onto the library's rest chain."""
    return _core.merge_libraries(existing, new)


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


# --------------------------------------------------------------------------- into a tile library

def library_database(library: _core.Library, name: str = "<library>", frames=None) -> _core.Database:
    """The frames a library plays (`frames`, None: all) as a Database on its
    skeleton (metres, BVH axes): joint 0 gets the library's root pose turned
    from Blender axes back to file axes, other joints their local rotations
    (native/library/library_database.h). Used as the retarget target's own
    motion (its knee/elbow twist convention is measured there)."""
    return _core.library_database(library, name, None if frames is None else [int(f) for f in frames])


#: Frames of the library's tiles handed to the retarget target (its knee/elbow
#: twist is measured on them) [>= 1]; more only costs time (~0.1 ms a frame).
TARGET_FRAMES = 1500


def library_target(library: _core.Library):
    """The retarget Target for a library's character: its skeleton in metres,
    and for the knee/elbow twist convention the frames its floor tiles play
    (all frames when it has no tile), so adding prop patches never changes how
    the next prop takes are retargeted."""
    from .retargeting import target_from_database

    if library.motion.frame_count == 0 or not library.motion.joint_names:
        raise _core.MotionPatchError("the library has no motion to take a skeleton from")
    tiles = [p.samples["frame"] for p in library.patches if p.kind == "tile" and len(p.samples)]
    frames = np.unique(np.concatenate(tiles)) if tiles else np.arange(library.motion.frame_count)
    if len(frames) > TARGET_FRAMES:  # evenly spaced: plenty for a flexion axis, and fast
        frames = frames[np.linspace(0, len(frames) - 1, TARGET_FRAMES).round().astype(np.int64)]
    return target_from_database(library_database(library, frames=frames), name="library skeleton")


def same_skeleton(a, b) -> bool:
    """True when two skeletons (Database, LibraryMotion) have the same joint names and parents."""
    return list(a.joint_names) == list(b.joint_names) and [int(p) for p in a.parents] == [int(p) for p in b.parents]


def _moved_box(box, k: float, dz: float):
    """A box in the source take's ground frame carried to the retargeted take:
    the retargeted pelvis path is the source's scaled by the leg-length ratio k
    about the origin, then lifted by dz (floor placement); yaw is unchanged."""
    return PropBox(box.cx * k, box.cy * k, box.cz * k + dz, box.sx * k, box.sy * k, box.sz * k, box.yaw)


def _moved_solids(solids, k: float) -> list:
    """Solids in the box frame scale with their box (its corner and bottom are the origin)."""
    return [tuple(k * v for v in s) for s in solids]


def retarget_prop_takes(db: _core.Database, boxes: Sequence, target, mapping=None):
    """Retarget prop takes onto `target` and carry their boxes along.
    Returns (database on the target skeleton, one box per take, record for build_info)."""
    from .retargeting import Mapping, retarget

    if isinstance(mapping, (str, os.PathLike)):
        mapping = Mapping.load(mapping)
    sources = _sources(db, boxes)
    out, rep = retarget(db, target, mapping, return_report=True)
    k = float(rep.leg_ratio)
    shifts = list(rep.floor_shift) or [0.0]
    moved = [(_moved_box(b, k, float(shifts[min(t, len(shifts) - 1)])), _moved_solids(solids, k))
             for t, b, solids in sources]
    record = {"leg_ratio": k, "floor_shift": [float(s) for s in shifts],
              "mapping": json.loads(rep.mapping.to_json()), "unmapped_target": rep.unmapped_target,
              "boxes_source": [b.format() for _, b, _ in sources], "boxes_retargeted": [b.format() for b, _ in moved]}
    if any(solids for _, _, solids in sources):
        record["solids_retargeted"] = [[list(s) for s in solids] for _, solids in moved]
    return out, moved, record


def patch_summaries(lib: _core.Library, report: dict) -> list[dict]:
    """Per patch: name, kind, entries, exits, connections, removed (stays of
    the takes dropped as incomplete: take starts/ends inside, grazes; a row's
    three parts share its build's list)."""
    removed = len(report.get("removed", []))
    return [{"name": p.name, "kind": p.kind, "entries": len(p.entries), "exits": len(p.exits),
             "connections": len(p.connections), "removed": removed} for p in lib.patches]


@dataclass
class PatchBuild:
    """What build_patch_into made: the merged library (not yet written unless
    `out` was given), the prop patches alone, per-patch summaries, the build
    report and how the takes were retargeted (None when they already played
    the library's skeleton)."""
    library: _core.Library
    patches: _core.Library
    summaries: list
    report: dict
    retargeted: dict | None


def build_patch_into(takes, kind: str, boxes: Sequence, library=None, *, out: str | None = None,
                     to=None, mapping=None, name: str | None = None, margin: float | None = None,
                     spacing: float = 2.0, width: float = 1.2, scale: float | None = None,
                     position_mode: str | None = None, fps: float | None = None, **params) -> PatchBuild:
    """Build a prop patch from `takes` (paths or a Database in metres) and add
    it to `library` (a Library, a path, or None for a new library). Takes
    given as paths are loaded at `fps` (default: the library's frame rate).

    Boxes are in the source takes' own ground frames (as --box). When the
    library plays another skeleton than the takes, or `to` (a retarget target:
    BVH path, Target, Database) is given, the takes are retargeted onto the
    library's character (`to`, else the library's own skeleton) with the
    automatic mapping (`mapping` overrides roles), the boxes carried along,
    then the patch is built and merged (props.merge_into). With `out` the
    merged library is written atomically; any error before leaves it as it was."""
    existing, load_error = library, None
    if isinstance(library, (str, os.PathLike)):
        try:
            existing = _core.load_library(str(library)) if os.path.exists(library) else None
        except _core.MotionPatchError as e:  # reported after the boxes (see below)
            existing, load_error = None, e
    if existing is not None and existing.patch_count == 0:
        existing = None
    if fps is None:  # the library's own rate, so merged frames need no resampling
        fps = existing.motion.fps if existing is not None else 30.0
    units = None
    if isinstance(takes, _core.Database):
        db = takes
    else:
        loaded = load_library_takes(takes, scale=scale, position_mode=position_mode, fps=fps)
        db, units = loaded.database, loaded.report()["units"]
    if not _core.same_frame_rate(db.fps, fps):
        db = db.resample(fps)
    retargeted = None
    needs_retarget = to is not None or (existing is not None and not same_skeleton(db, existing.motion))
    if needs_retarget or load_error is not None:
        # Bad boxes are reported first and in the takes' own frame (what was
        # given): a build on the source skeleton costs milliseconds.
        build_patch(db, kind, boxes, name=name, margin=margin, spacing=spacing, width=width, **dict(params))
    if load_error is not None:
        raise load_error
    if needs_retarget:
        target = to if to is not None else library_target(existing)
        db, boxes, retargeted = retarget_prop_takes(db, boxes, target, mapping)
        retargeted["target"] = str(to) if isinstance(to, (str, os.PathLike)) else "library skeleton"
    elif mapping is not None:
        raise _core.MotionPatchError("a mapping needs a retarget: the takes already play the library's skeleton "
                                     "(give --to TARGET.bvh to retarget anyway)")
    try:
        lib, report = build_patch(db, kind, boxes, name=name, margin=margin, spacing=spacing, width=width, **params)
    except _core.MotionPatchError as e:
        if retargeted is None:
            raise
        raise _core.MotionPatchError(
            f"{e} [the takes were retargeted onto {retargeted['target']}: boxes scaled by the leg ratio "
            f"{retargeted['leg_ratio']:.3f} and lifted with the floor; given "
            f"{'; '.join(retargeted['boxes_source'])} -> {'; '.join(retargeted['boxes_retargeted'])}]") from None
    if retargeted is not None or units is not None:
        info = json.loads(lib.build_info) if lib.build_info else {}
        if units is not None:
            info["units"] = units
        if retargeted is not None:
            info["retarget"] = retargeted
        lib.build_info = json.dumps(info)
    merged = merge_into(existing, lib)
    merged.validate()
    if out is not None:
        merged.save(str(out))  # atomic: a temporary file renamed over the old one
    return PatchBuild(merged, lib, patch_summaries(lib, report), report, retargeted)


def format_summaries(summaries: list) -> str:
    return "\n".join(f"{s['name']:<22} {s['kind']:<18} entries {s['entries']:>3}  exits {s['exits']:>3}  "
                     f"connections {s['connections']:>3}  removed {s['removed']:>2}" for s in summaries)
