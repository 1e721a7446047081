"""Transition tiles between two tile types of one library (docs/tiles.md,
"Transition tiles"): the C++ builder (native/tiles/transition_tile.h) makes
them; this module is the Python API and words the report."""
from __future__ import annotations

import json
import os
from typing import Union

from . import _core

PathLike = Union[str, "os.PathLike[str]"]


def build_transition(library: Union[PathLike, _core.Library], a: str, b: str, **params) -> tuple[_core.Library, dict]:
    """(library with the four transition tiles between tiles `a` and `b`
    added, the build report). `library` is a Library or a .mpl path (nothing
    is written here). Keywords: blend_seconds, max_position_edit,
    max_heading_edit, inside_tolerance, switch_begin, switch_end,
    phase_window, max_connections_per_entry (native/tiles/transition_tile.h). A transition
    of the same name is replaced in its place; the library's motion is not
    changed (transitions play its frames). Raises MotionPatchError naming
    the tile when a or b is missing, the sizes differ or a direction finds
    no connection."""
    existing = _core.load_library(os.fspath(library)) if isinstance(library, (str, os.PathLike)) else library
    merged, report_text = _core.build_transition(existing, a, b, **params)
    report = json.loads(report_text)
    merged.build_info = json.dumps(_with_transition(existing.build_info, report))
    merged.validate()
    return merged, report


def _with_transition(build_info: str, report: dict) -> dict:
    """The library's build_info with this transition's report under
    "transitions" (one entry per pair of tile types, replaced on a rebuild)."""
    try:
        info = json.loads(build_info) if build_info else {}
    except ValueError:
        info = {"text": build_info}
    if not isinstance(info, dict):
        info = {"library": info}
    key = f"{report['from']}>{report['to']}"
    info.setdefault("transitions", {})[key] = report
    return info


def transition_words(report: dict) -> str:
    """The report in words, one line per orientation and direction."""
    a, b = report["from"], report["to"]
    lines = [f"transition tiles {a} <-> {b} (blend {report['blend_seconds']:g} s, phase: {report['phase']})"]
    for o in report["orientations"]:
        for key in (f"{a}_to_{b}", f"{b}_to_{a}"):
            d = o[key]
            lines.append(f"  {o['name']:<22} {key.replace('_to_', ' -> '):<14} entries {d['entries_kept']:>4} of "
                         f"{d['entries_available']:<4} connections {d['connections']:>5}  switch pose distance mean "
                         f"{d.get('switch_pose_distance_mean', float('nan')):.4f}, offset mean "
                         f"{100 * d.get('switch_offset_mean_m', float('nan')):.1f} cm")
    return "\n".join(lines)
