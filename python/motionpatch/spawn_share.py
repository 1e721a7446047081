"""A share of a crowd that starts on the cells of one tile type ("start 20 %
of the crowd on the running lane"): the Crowd panel's Start on tile type /
Share, `motionpatch simulate --start-on TYPE=SHARE`. Mapped onto Crowd's
`spawn_cells`: round(share x characters) characters (at least one when the
share is above 0), picked by the seed, start on the type's walkable cells
(spread over them in a shuffled order); every other character gets None, so
it starts anywhere, exactly as without the option. Same seed, same starts."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ._core import MotionPatchError
from .crowd import MAX_CHARACTERS, SEED_MAX, whole_number
from .crowd_layout import WALKABLE

# Mixed into the seed so the draw here is not the core's own stream.
_STREAM = 0x5354_4152_54  # "START"


def parse_start_on(text: str) -> tuple:
    """'run=0.2' -> ('run', 0.2); MotionPatchError naming the text otherwise
    (the share itself is checked by start_cells)."""
    name, sep, share = str(text).rpartition("=")
    if not sep or not name.strip():
        raise MotionPatchError(f"start on {text!r}: expected TILE_TYPE=SHARE, e.g. run=0.2")
    try:
        value = float(share)
    except ValueError:
        raise MotionPatchError(f"start on {text!r}: the share {share!r} is not a number (0..1)") from None
    return name.strip(), value


def check_share(share) -> float:
    try:
        v = float(share)
    except (TypeError, ValueError):
        raise MotionPatchError(f"start share must be a number from 0 to 1, not {share!r}") from None
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise MotionPatchError(f"start share must be a number from 0 to 1 (the part of the crowd that starts "
                               f"on the tile type), not {share!r}")
    return v


def cells_of_type(layout, tile_type: str) -> list:
    """Walkable cells (i, j) whose tile is `tile_type` (painted, or the
    layout's tile for unpainted cells), row by row."""
    h, w = layout.types.shape
    return [(i, j) for j in range(h) for i in range(w)
            if layout.types[j, i] == WALKABLE and (layout.tiles[j][i] or layout.tile) == tile_type]


def _no_cells(layout, tile_type: str) -> MotionPatchError:
    painted = sorted({t for row in layout.tiles for t in row if t})
    listed = ", ".join(repr(t) for t in painted) if painted else "none (every cell plays the default tile)"
    return MotionPatchError(f"start on tile type {tile_type!r}: no walkable cell of the layout has it "
                            f"(tile types painted: {listed}); paint it first or pick one of those")


def start_count(share: float, characters: int) -> int:
    """Characters a share asks for: round(share x characters), at least one
    for a share above 0."""
    n = min(characters, math.floor(share * characters + 0.5))
    return max(n, 1) if share > 0.0 else n


def start_cells(layout, tile_type: Optional[str], share, characters: int, seed: int) -> Optional[list]:
    """Crowd spawn_cells: one entry per character, a cell (i, j) of
    `tile_type` or None (anywhere); None when nothing is asked (no tile type
    or share 0). MotionPatchError for a share outside 0..1 or a tile type no
    walkable cell has; nothing else happens then."""
    share = check_share(share)
    characters = whole_number(characters, "characters", 1, MAX_CHARACTERS)
    seed = whole_number(seed, "seed", 0, SEED_MAX)
    if not tile_type:
        if share > 0.0:
            raise MotionPatchError(f"start share {share:g} needs a tile type to start on")
        return None
    cells = cells_of_type(layout, str(tile_type))
    if not cells:
        raise _no_cells(layout, str(tile_type))
    count = start_count(share, characters)
    if count == 0:
        return None
    rng = np.random.default_rng([seed, _STREAM])
    chosen = rng.permutation(characters)[:count]
    order = rng.permutation(len(cells))
    out: list = [None] * characters
    for n, k in enumerate(sorted(int(c) for c in chosen)):
        out[k] = cells[int(order[n % len(cells)])]
    return out
