"""Which library patch each layout cell plays (docs/runtime.md, "Cells of
several types"). A cell names a tile by Patch.name or motion type, or a
transition tile: by its full name (``walk>run@west``: the walk side on the
west), by its pair (``walk>run`` or ``run>walk``: the orientation whose two
sides meet a cell of each type), or as ``transition`` (any transition tile of
the library whose two sides meet its neighbours). The runtime then opens a
side between two cells only where their portals meet (the transition's are
copies of its tiles'), so a transition turned the wrong way is an error naming
the cell, never a silent dead end."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ._core import MotionPatchError

SIDE_NAMES = ("south", "east", "north", "west")
STEP = ((0, -1), (1, 0), (0, 1), (-1, 0))  # (di, dj) across each side
ANY_TRANSITION = "transition"


def _transitions(library, tile_names):
    """name -> (index, first tile, second tile, side of the first) of every transition patch."""
    out = {}
    for k, p in enumerate(library.patches):
        if p.kind != "transition" or "@" not in p.name:
            continue
        pair, side = p.name.rsplit("@", 1)
        if side not in SIDE_NAMES:
            continue
        for a in tile_names:
            if pair.startswith(a + ">") and pair[len(a) + 1:] in tile_names:
                out[p.name] = (k, a, pair[len(a) + 1:], SIDE_NAMES.index(side))
    return out


class TileNames:
    """The library's tile and transition names, and the lookup of one cell's name."""

    def __init__(self, library):
        tiles = [(k, p) for k, p in enumerate(library.patches) if p.kind == "tile"]
        if not tiles:
            raise MotionPatchError("the library has no floor tile")
        self.first = tiles[0][0]
        self.names = {p.name: k for k, p in tiles}
        self.types: dict = {}
        for k, p in tiles:
            self.types.setdefault(p.motion_type, k)
        self.name_of = {k: p.name for k, p in tiles}
        self.transitions = _transitions(library, set(self.names))

    def is_pair(self, name: str) -> bool:
        """A transition named without its side: resolved from the neighbours."""
        if name == ANY_TRANSITION:
            return bool(self.transitions)
        return any(name in (f"{a}>{b}", f"{b}>{a}") for _, a, b, _ in self.transitions.values())

    def lookup(self, name: Optional[str], where: str) -> int:
        if name is None:
            return self.first
        if name in self.names:
            return self.names[name]
        if name in self.transitions:
            return self.transitions[name][0]
        if name in self.types:
            return self.types[name]
        extra = f", transitions {sorted(self.transitions)}" if self.transitions else ""
        raise MotionPatchError(f"{where}: unknown tile {name!r}; the library has tiles "
                               f"{sorted(self.names)} (motion types {sorted(self.types)}){extra}")

    def orient(self, name: str, i: int, j: int, resolved: np.ndarray) -> int:
        """The transition patch for cell (i, j) named by pair (or 'transition')
        whose first tile's side meets a cell of that tile and whose opposite
        side meets one of the second tile; an error naming the cell otherwise."""
        h, w = resolved.shape

        def tile_at(side: int) -> Optional[str]:
            ni, nj = i + STEP[side][0], j + STEP[side][1]
            if 0 <= ni < w and 0 <= nj < h:
                return self.name_of.get(int(resolved[nj, ni]))
            return None

        fits = [(tname, k) for tname, (k, a, b, side) in sorted(self.transitions.items())
                if (name == ANY_TRANSITION or name in (f"{a}>{b}", f"{b}>{a}"))
                and tile_at(side) == a and tile_at((side + 2) % 4) == b]
        if len(fits) == 1:
            return fits[0][1]
        around = ", ".join(f"{SIDE_NAMES[s]} {tile_at(s)!r}" if tile_at(s) else f"{SIDE_NAMES[s]} none"
                           for s in range(4))
        where = f"layout cell ({i}, {j})"
        if not fits:
            raise MotionPatchError(
                f"{where}: transition {name!r} fits no orientation: one of its tiles must be on one side and the "
                f"other on the opposite side, but its neighbours are {around}. Paint the neighbours, or name "
                f"the transition with its side (one of {sorted(t for t in self.transitions)})")
        raise MotionPatchError(f"{where}: transition {name!r} fits more than one orientation "
                               f"({', '.join(t for t, _ in fits)}; neighbours {around}); name one of them")


def resolve_cells(layout, library) -> np.ndarray:
    """(height, width) int32 patch index per cell (-1 for empty cells), the
    transitions named by pair oriented from their neighbours' tiles."""
    names = TileNames(library)
    default = names.lookup(layout.tile, "layout")
    out = np.full(layout.types.shape, -1, np.int32)
    pending = []
    for j in range(layout.height):
        for i in range(layout.width):
            t = layout.tiles[j][i]
            if layout.types[j, i] == 0 and t is None:
                continue
            if t is not None and names.is_pair(t):
                if layout.types[j, i] != 0:
                    pending.append((i, j, t))
                continue
            out[j, i] = default if t is None else names.lookup(t, f"layout cell ({i}, {j})")
    # Oriented against the tiles around them (resolved above), not against each other.
    oriented = [(i, j, names.orient(t, i, j, out)) for i, j, t in pending]
    for i, j, k in oriented:
        out[j, i] = k
    return out
