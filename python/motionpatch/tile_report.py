"""Build reports in words: what each source take gave the tile, which tile
kinds were made, and, when the tile is useless, what is missing and what to
capture. The counts come from the C++ build (``Library.build_info``:
"sources", "turns", native/tiles/source_report.h); this module only words
them. Used by ``motionpatch build-tile`` and ``motionpatch check``."""
from __future__ import annotations

import itertools
import json
import os
from typing import Optional

from . import _core

#: A source whose frames are similar to other takes' frames less often than
#: this share is called "not similar to the other takes" in the warnings.
SIMILAR_SHARE_LOW = 0.05
#: A way out (left, right, back, straight) that fewer than this share of the
#: entries have counts as missing: straight takes cut a few corners.
RARE_TURN_SHARE = 0.05


def _report(library) -> dict:
    try:
        return json.loads(library.build_info)
    except (ValueError, TypeError):
        return {}


def _complete_masks(library, patch: int = 0) -> list[int]:
    m = int(library.patch(patch).complete_masks)
    return [k for k in range(1, 16) if (m >> k) & 1]


def playable_layout(complete_masks: list[int], max_side: int = 3) -> Optional[list[tuple[int, int]]]:
    """Cells (i, j) of the smallest layout (up to max_side x max_side cells)
    whose every cell, with the open sides its neighbours give it, has a
    complete kind; None when there is none. A finite layout always has edge
    cells (its south-west-most cell has no south or west neighbour), so a
    tile complete only for straight lanes or omni cells serves no layout."""
    complete = set(complete_masks)
    grid = [(i, j) for j in range(max_side) for i in range(max_side)]
    for count in range(1, len(grid) + 1):
        for cells in itertools.combinations(grid, count):
            present = set(cells)
            ok = True
            for i, j in cells:
                # bits S E N W as patch.h's Side
                m = ((i, j - 1) in present) | ((i + 1, j) in present) << 1 | ((i, j + 1) in present) << 2 \
                    | ((i - 1, j) in present) << 3
                if m not in complete:
                    ok = False
                    break
            if ok:
                return list(cells)
    return None


def serves_a_layout(library, patch: int = 0) -> bool:
    """True when some finite layout of this tile alone has a complete kind in every cell."""
    masks = _complete_masks(library, patch)
    return bool(masks) and playable_layout(masks) is not None


def kinds_words(library, patch: int = 0) -> str:
    """The complete tile kinds in words ('omni (all four sides open), ...')."""
    masks = _complete_masks(library, patch)
    if 15 in masks and len(masks) == 15:
        return "every kind (omni, T, corner, straight and dead-end cells)"
    return ", ".join(_core.tile_kind_words(m) for m in masks) or "none"


def family_words(library, patch: int = 0) -> Optional[str]:
    """Which ways-out rule pruning used, in words, when it was not the omni
    rule (straight-only data builds lanes); None for an omni tile."""
    report = _report(library)
    family = report.get("counts", {}).get("family", "omni")
    turns = report.get("turns", {})
    if family in ("omni", "none"):
        return None
    why = (f"no entry can leave by all four sides ({turns.get('all_four', 0)} of {turns.get('entries', 0)}; "
           f"{turns.get('left', 0)} turn left, {turns.get('right', 0)} right), so no omni tile; ") if turns else ""
    if family == "turns":
        return (why + "built with the turn rule: every entry goes straight on and turns left and right, none "
                "turns back within the tile, so every kind but dead ends is complete (layouts whose cells all "
                "have two or more open sides)")
    if family == "lanes":
        return (why + "built as straight lanes along both axes (east-west and north-south, from the rotated "
                "copies): every entry goes straight on and can turn back, so straight cells and dead ends are "
                "complete (a lane layout, or lanes joined to other tile types)")
    return (why + "no entry can turn back within the tile either, so only straight lanes are complete (no finite "
            "layout can use them alone)")


def _and(words) -> str:
    words = list(words)
    return ", ".join(words[:-1]) + " and " + words[-1] if len(words) > 1 else "".join(words)


def _turn_advice(turns: dict) -> list[str]:
    """What to capture, from the entries' ways out before pruning."""
    n = int(turns.get("entries", 0))
    if n == 0:
        return ["no pelvis path crosses a tile boundary: the takes are shorter than a tile or stand still; "
                "add walking takes several metres long, or lower --size"]
    left, right, back, straight = (int(turns.get(k, 0)) for k in ("left", "right", "back", "straight"))

    def rare(count: int) -> bool:  # a few corner cuts of straight takes are no turning motion
        return count < max(1.0, RARE_TURN_SHARE * n)

    advice = []
    if rare(left) and rare(right):
        advice.append(f"all takes are straight: no entry reaches the left or right side (of {n} entries {left} turn "
                      f"left, {right} right); add turning takes (turns to the left and to the right within one tile)")
    elif rare(left) or rare(right):
        which, other = ("left", "right") if rare(left) else ("right", "left")
        advice.append(f"almost no entry turns {which} ({min(left, right)} of {n}; {max(left, right)} turn {other}); "
                      f"add takes turning {which}")
    if rare(back):
        advice.append(f"almost no entry turns back within the tile ({back} of {n} make a U-turn to the side they "
                      "came in by); add takes that turn around on the spot or in a tight loop")
    if rare(straight):
        advice.append(f"almost no entry goes straight on across the tile ({straight} of {n}); add straight walking "
                      "takes")
    if not advice:
        capture = {"left": "turning left", "right": "turning right", "back": "turning around",
                   "straight": "walking straight on"}
        counts = {"left": left, "right": right, "back": back, "straight": straight}
        weak = sorted((w for w in counts if counts[w] < 0.5 * n), key=counts.get)
        if weak:
            advice.append(f"only {turns.get('all_four', 0)} of {n} entries can leave by all four sides; fewest can go "
                          + _and(f"{w} ({counts[w]})" for w in weak) + "; add takes " + _and(capture[w] for w in weak))
        else:
            advice.append(f"each way out exists, but only {turns.get('all_four', 0)} of {n} entries have all four "
                          "and they do not form one connected network; add more takes of the same motion (similar "
                          "poses let connections switch between takes)")
    return advice


def kinds_problem(library, patch: int = 0) -> Optional[str]:
    """None when the tile serves some layout; else why not, in words, with
    what to capture. build-tile fails with this message."""
    t = library.patch(patch)
    if serves_a_layout(library, patch):
        return None
    masks = _complete_masks(library, patch)
    report = _report(library)
    counts, turns = report.get("counts", {}), report.get("turns", {})
    head = f"tile '{t.name}': "
    if not masks:
        head += (f"no tile kind is complete ({len(t.entries)} of {counts.get('entries_before_pruning', '?')} entries "
                 "survived pruning), so no layout can use it")
    else:
        head += (f"complete only for {kinds_words(library, patch)}; every layout needs cells at its edges "
                 "(dead ends, corners or T's), so no layout can use it")
    if turns:
        head += (f". Of {turns.get('entries', 0)} entries found, {turns.get('straight', 0)} can go straight on, "
                 f"{turns.get('left', 0)} turn left, {turns.get('right', 0)} turn right and {turns.get('back', 0)} "
                 f"turn back (U-turn); the omni rule keeps entries that can leave by all four sides "
                 f"({turns.get('all_four', 0)} could)")
    family = family_words(library, patch)
    if family:
        head += ". Pruning: " + family
    advice = "; ".join(_turn_advice(turns)) if turns else (
        "its build report has no turn counts (an older library); rebuild it with motionpatch build-tile to see "
        "what to capture")
    return head + ". " + advice[:1].upper() + advice[1:] + "."


def source_name(source: str) -> str:
    return os.path.basename(str(source)) or str(source)


def _source_reason(s: dict, takes: int, size: float) -> str:
    # frames_similar_elsewhere counts among the frames whose similarity the
    # build computed (its entries, exits and frames near its end:
    # frames_searched); older reports counted among all frames.
    frames = max(int(s.get("frames_searched", s.get("frames", 0))), 1)
    which = "searched frames" if "frames_searched" in s else "frames"
    similar = int(s.get("frames_similar_elsewhere", 0))
    if int(s.get("crossings", 0)) == 0:
        return f"its pelvis path never crosses a grid line of the {size:g} m tile (too short, or standing still)"
    if takes > 1 and similar < SIMILAR_SHARE_LOW * frames:
        return (f"only {similar} of its {frames} {which} (entry, exit and take-end poses) are within the similarity "
                "threshold of another take's pose (a different skeleton, retarget or style), so no connection can "
                "switch between it and the others")
    if int(s.get("entries_connected", 0)) == 0:
        return "none of its entries found a connection to an exit within the edit limits"
    return (f"its entries could not reach all four sides, or lay outside the largest connected network, so pruning "
            f"removed them ({similar} of its {frames} {which} are similar to another take's pose)")


def source_warnings(library) -> list[str]:
    """A warning in words for every source take that contributes nothing
    (no entry kept, or no frame played), with the likely reason."""
    report = _report(library)
    sources = report.get("sources", [])
    size = float(report.get("params", {}).get("size", 0.0))
    out = []
    if not len(library.patch(0).entries):
        return out  # an empty tile: kinds_problem explains it for all sources at once
    for s in sources:
        kept, played = int(s.get("entries_kept", 0)), int(s.get("frames_played", 0))
        if kept > 0 and played > 0:
            continue
        what = "no entry kept and no frame played" if kept == 0 and played == 0 else (
            "no entry kept" if kept == 0 else "no frame played")
        out.append(f"{source_name(s.get('source', '?'))} contributes nothing ({what}; {s.get('crossings', 0)} "
                   f"crossings): {_source_reason(s, len(sources), size)}")
    return out


def sources_table(library, limit: int = 40) -> list[str]:
    """Per source: frames, crossings, entries kept, frames played by
    connections. Beyond `limit` sources only those that give least are
    listed, with one line for the rest."""
    sources = _report(library).get("sources", [])
    if not sources:
        return []
    shown = sources
    if len(sources) > limit:
        def given(s: dict) -> tuple:
            return int(s.get("frames_played", 0)), int(s.get("entries_kept", 0))
        shown = sorted(sources, key=given)[:limit // 2]
    width = max(12, min(48, max(len(source_name(s.get("source", ""))) for s in shown)))
    lines = [f"{'source':<{width}} {'frames':>7} {'crossings':>9} {'entries kept':>12} {'frames played':>13}"]
    for s in shown:
        lines.append(f"{source_name(s.get('source', ''))[:width]:<{width}} {s.get('frames', 0):>7} "
                     f"{s.get('crossings', 0):>9} {s.get('entries_kept', 0):>12} {s.get('frames_played', 0):>13}")
    if len(shown) < len(sources):
        rest = [s for s in sources if s not in shown]
        least = min(int(s.get("frames_played", 0)) for s in rest)
        lines.append(f"... and {len(rest)} more sources, each with at least {least} frames played (--json lists all)")
    return lines
