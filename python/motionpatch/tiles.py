"""Square motion tiles (docs/technique.md, "Square tiles"): build, report, check.

The work is done by the C++ core (native/tiles/); this module chooses units,
loads files, and turns the build report (``Library.build_info``, JSON) into
tables. Parameters are documented with units and limits in
native/tiles/tile_params.h and docs/tiles.md.
"""
from __future__ import annotations

import json
import os
from typing import Callable, Iterable, Optional, Union

import numpy as np

from . import _core
from .library_takes import load_library_takes
from .mocap import describe_units

PathLike = Union[str, os.PathLike]
Progress = Optional[Callable[[str, float], Optional[bool]]]

SIDE_NAMES = ("south", "east", "north", "west")

#: Open-side masks of the usual tile kinds (bit s = side s open, sides as in patch.h).
TILE_KINDS = {
    "omni": 0b1111,
    "straight south-north": 0b0101,
    "straight east-west": 0b1010,
    "corner south-east": 0b0011,
    "corner east-north": 0b0110,
    "corner north-west": 0b1100,
    "corner west-south": 0b1001,
    "T without west": 0b0111,
    "T without south": 0b1110,
    "T without east": 0b1101,
    "T without north": 0b1011,
    "dead end south": 0b0001,
    "dead end east": 0b0010,
    "dead end north": 0b0100,
    "dead end west": 0b1000,
}


def build_tile(
    db_or_paths: Union[_core.Database, PathLike, Iterable[PathLike]],
    size: float = 1.6,
    *,
    scale: Optional[float] = None,
    fps: float = 30.0,
    to=None,
    mapping=None,
    similarity: Optional[_core.SimilarityIndex] = None,
    progress: Progress = None,
    allow_unusable: bool = False,
    **params,
) -> _core.Library:
    """Build one square walk tile and return a Library holding it.

    db_or_paths: a Database in metres, or BVH files/folders (units, up axis
        and position rule guessed per file unless `scale` is given; takes of
        another skeleton than the first are retargeted onto it, or every take
        onto `to`; library_takes.load_library_takes). The build report
        (build_info) records the units used per file and any retarget.
    size: tile side [m]. fps: the library's frame rate (takes are resampled).
    similarity: a precomputed motionpatch.similarity(db) of the same database
        (else computed with `similarity_threshold`, `velocity_weight`, ...).
    progress: callable(stage, fraction) -> True to cancel.
    allow_unusable: return the library even when no layout can use it (no
        complete tile kind, or only straight lanes / omni cells); by default
        that raises MotionPatchError saying in words which sides or turns
        are missing and what to capture (tile_report.kinds_problem, the
        words `motionpatch build-tile` fails with).
    params: any parameter of native/tiles/tile_params.h by name (max_jumps,
        grid_offsets, symmetry, max_position_edit, ...).
    """
    extra = {}
    if isinstance(db_or_paths, _core.Database):
        db = db_or_paths if scale in (None, 1.0) else db_or_paths.scaled(scale)
        if to is not None:
            from .retargeting import retarget

            db = retarget(db, to, mapping)
        if not _core.same_frame_rate(db.fps, fps):
            db = db.resample(fps)
    else:
        takes = load_library_takes(db_or_paths, scale=scale, fps=fps, to=to, mapping=mapping)
        db, extra = takes.database, takes.report()
    lib = _core.build_tile(db, size=size, fps=fps, similarity=similarity, progress=progress, **params)
    if extra:
        info = build_report(lib)
        info.update(extra)
        lib.build_info = json.dumps(info)
    if not allow_unusable:
        from .tile_report import kinds_problem

        problem = kinds_problem(lib)
        if problem:
            raise _core.MotionPatchError(problem)
    return lib


def tile_size_of(library: _core.Library) -> Optional[float]:
    """The side of the library's tiles (layouts have one cell size), None without tiles."""
    sizes = [float(p.size[0]) for p in library.patches if p.kind == "tile"]
    return sizes[0] if sizes else None


def build_tile_into(paths, library: Union[PathLike, _core.Library], size: Optional[float] = None, *,
                    scale: Optional[float] = None, to=None, mapping=None, progress: Progress = None,
                    allow_unusable: bool = False, **params):
    """Build a tile from BVH files/folders and add it to an existing library
    (a Library or a .mpl path; nothing is written here). Returns (merged
    library, the new tile's own library: its build report).

    The takes are loaded at the library's frame rate and, when they play
    another skeleton than the library's, retargeted onto its character
    (props.library_target, as build-patch does), or onto `to`. The tile's
    size defaults to the library's tiles' size and must equal it (a layout
    has one cell size). The existing patches and frames are kept unchanged;
    a patch of the same name is replaced in its place (props.merge_into).
    With allow_unusable a tile no layout can use is returned with the
    library unchanged (never merged)."""
    from .props import library_target, merge_into, same_skeleton

    existing = _core.load_library(os.fspath(library)) if isinstance(library, (str, os.PathLike)) else library
    if existing.patch_count == 0:
        raise _core.MotionPatchError(f"{library}: the library has no patches to add a tile to")
    fps = float(existing.motion.fps)
    current = tile_size_of(existing)
    size = current if size is None else float(size)
    if size is None:
        size = 1.6
    if current is not None and abs(size - current) > 1e-6 * current:
        raise _core.MotionPatchError(
            f"{library}: its tiles are {current:g} m, the new tile would be {size:g} m; a layout has one cell size, "
            f"so build the tile with --size {current:g}")
    takes = load_library_takes(paths, scale=scale, fps=fps, to=to, mapping=mapping)
    if to is None and not same_skeleton(takes.database, existing.motion):
        takes = load_library_takes(paths, scale=scale, fps=fps, to=library_target(existing), mapping=mapping)
        extra = takes.report()
        if isinstance(extra.get("retarget"), dict):
            extra["retarget"]["target"] = "library skeleton"
    elif mapping is not None and to is None:
        raise _core.MotionPatchError("a mapping needs a retarget: the takes already play the library's skeleton "
                                     "(give --to TARGET.bvh to retarget anyway)")
    else:
        extra = takes.report()
    tile = build_tile(takes.database, size, fps=fps, progress=progress, allow_unusable=allow_unusable, **params)
    info = build_report(tile)
    info.update({k: v for k, v in extra.items() if v is not None})
    tile.build_info = json.dumps(info)
    from .tile_report import kinds_problem

    if kinds_problem(tile):  # allow_unusable: the caller judges the tile; an unusable one is never merged
        return existing, tile
    merged = merge_into(existing, tile)
    merged.validate()
    return merged, tile


def build_report(library: _core.Library) -> dict:
    """The builder's report (parameters, counts, seconds per stage) as a dict."""
    try:
        return json.loads(library.build_info)
    except (ValueError, TypeError):
        return {}


def tile_summary(library: _core.Library, patch: int = 0) -> dict:
    """Counts read from the tile itself (what the runtime sees)."""
    t = library.patch(patch)
    entries, exits, conns = t.entries, t.exits, t.connections
    side_of_exit = exits["side"][conns["exit"]] if len(conns) else np.zeros(0, int)
    return {
        "name": t.name,
        "motion_type": t.motion_type,
        "size": float(t.size[0]),
        "frames": int(library.motion.frame_count),
        "entries": int(len(entries)),
        "exits": int(len(exits)),
        "connections": int(len(conns)),
        "entries_per_side": [int(np.sum(entries["side"] == s)) for s in range(4)],
        "connections_to_side": [int(np.sum(side_of_exit == s)) for s in range(4)],
        "jumps": int(conns["jumps"].sum()) if len(conns) else 0,
        "mean_connection_seconds": float(conns["sample_count"].mean() / library.motion.fps) if len(conns) else 0.0,
        "complete_kinds": [k for k, m in TILE_KINDS.items() if (t.complete_masks >> m) & 1],
        "incomplete_kinds": [k for k, m in TILE_KINDS.items() if not (t.complete_masks >> m) & 1],
    }


def check_library(library: _core.Library, random_walk: int = 0, seed: int = 1, patch: int = 0,
                  tolerance: float = 0.1) -> dict:
    """Completeness checks (every entry reaches every side, partners match,
    one strongly connected component, samples start at the entry and end at
    the exit) and optionally a random walk of `random_walk` transitions over
    an unbounded plane of the tile (dead ends must be 0)."""
    result = {"check": _core.check_tile(library, patch, tolerance)}
    if random_walk > 0:
        result["random_walk"] = _core.random_walk(library, random_walk, patch=patch, seed=seed)
    result["ok"] = bool(result["check"]["ok"] and result.get("random_walk", {}).get("dead_ends", 0) == 0)
    return result


def _rule_words(family: str) -> str:
    return {"lanes": "lane rule (straight on and back)", "straight lanes": "straight-on rule",
            "turns": "turn rule (straight on, left and right)"}.get(family, "omni rule")


def format_table(library: _core.Library, patch: int = 0) -> str:
    """A table like Table 1 of the paper, plus the pruning and timing detail."""
    s = tile_summary(library, patch)
    r = build_report(library)
    c, sec = r.get("counts", {}), r.get("seconds", {})
    lines = [
        f"{'block':<12} {'size (m)':>10} {'frames':>8} {'entries (= exits)':>18} {'connections':>12}",
        f"{s['name'] + ' tile':<12} {s['size']:>4.2f} x {s['size']:<4.2f} {s['frames']:>8} {s['entries']:>18} "
        f"{s['connections']:>12}",
        "",
        "per side              " + "  ".join(f"{n:>6}" for n in SIDE_NAMES),
        "  entries             " + "  ".join(f"{v:>6}" for v in s["entries_per_side"]),
        "  connections to      " + "  ".join(f"{v:>6}" for v in s["connections_to_side"]),
    ]
    if c:
        lines += [
            "",
            f"source frames {c.get('source_frames')} in {c.get('takes')} takes; crossings {c.get('crossings')}; "
            f"entries before pruning {c.get('entries_before_pruning')}; connections before pruning "
            f"{c.get('connections_before_pruning')}",
            f"pruning: removed by the {_rule_words(c.get('family', 'omni'))} {c.get('removed_by_omni')}, outside the "
            "largest strongly "
            f"connected component {c.get('removed_by_scc')} ({c.get('pruning_rounds')} rounds)",
            f"jumps inside connections {c.get('jumps')}; mean connection {s['mean_connection_seconds']:.2f} s",
        ]
    from .tile_report import family_words, serves_a_layout

    family = family_words(library, patch)
    if family:
        lines.append("tile family: " + family)
    lines.append("complete kinds: " + (", ".join(s["complete_kinds"]) or "none"))
    if s["complete_kinds"] and not serves_a_layout(library, patch):
        # e.g. straight lanes: complete inside a layout, but a layout's edge cells need dead ends, corners or T's
        lines.append("no layout of this tile alone: its edge cells need a kind it lacks; lay it out as a lane "
                     "that another tile type ends (motionpatch build-transition)")
    if s["incomplete_kinds"]:
        lines.append("incomplete kinds: " + ", ".join(s["incomplete_kinds"]))
    if r.get("units"):
        lines.append(describe_units(r["units"]))
    if sec:
        lines.append("seconds: " + ", ".join(f"{k} {v:.3f}" for k, v in sec.items()))
    return "\n".join(lines)
