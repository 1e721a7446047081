"""Crowd layouts: a grid of square cells, each walkable, forbidden or empty,
each holding one library tile. See docs/runtime.md for the JSON schema and the
image-map rules.

Indexing: ``types[j, i]`` is cell (i, j): i = column along +X, j = row along +Y
(j = 0 is the southmost row). Cell (i, j) covers
[x0 + i*size, x0 + (i+1)*size] x [y0 + j*size, y0 + (j+1)*size] (Blender axes,
metres), size = the tile's size. JSON ``rows`` and image maps are drawn as
seen from above: their first row is the northmost one (j = height - 1).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from ._core import MotionPatchError

EMPTY, WALKABLE, FORBIDDEN = 0, 1, 2
TYPE_NAMES = ("empty", "walkable", "forbidden")
TYPE_CODES = {name: code for code, name in enumerate(TYPE_NAMES)}
DEFAULT_LEGEND = {".": "walkable", "#": "walkable", "x": "forbidden", "g": "forbidden", " ": "empty", "-": "empty"}
LAYOUT_FORMAT = "motionpatch-layout"
LAYOUT_VERSION = 1


def _type_code(value: Any, where: str) -> int:
    if isinstance(value, str):
        if value not in TYPE_CODES:
            raise MotionPatchError(f"{where}: cell type must be 'walkable', 'forbidden' or 'empty', not {value!r}")
        return TYPE_CODES[value]
    if isinstance(value, (int, np.integer)) and 0 <= int(value) <= 2:
        return int(value)
    raise MotionPatchError(f"{where}: cell type must be 'walkable', 'forbidden', 'empty' or 0/1/2, not {value!r}")


class Layout:
    """A grid of cells. ``tiles[j][i]`` is a tile name (Patch.name or motion
    type) or None for the layout's ``tile`` (None = the library's first tile)."""

    def __init__(self, types: np.ndarray, origin: Sequence[float] = (0.0, 0.0), tile: Optional[str] = None,
                 tiles: Optional[Sequence[Sequence[Optional[str]]]] = None, cell_size: Optional[float] = None):
        types = np.asarray(types)
        if types.ndim != 2 or types.size == 0:
            raise MotionPatchError("layout: cell types must be a non-empty 2-D grid (height x width)")
        self.types = types.astype(np.uint8)
        if np.any(self.types > 2):
            raise MotionPatchError("layout: cell type codes are 0 empty, 1 walkable, 2 forbidden")
        if len(origin) != 2 or not all(np.isfinite(origin)):
            raise MotionPatchError("layout: origin must be two finite numbers (x0, y0)")
        self.origin = (float(origin[0]), float(origin[1]))
        self.tile = tile
        h, w = self.types.shape
        if tiles is None:
            self.tiles = [[None] * w for _ in range(h)]
        else:
            if len(tiles) != h or any(len(r) != w for r in tiles):
                raise MotionPatchError("layout: tiles must have the grid's shape")
            self.tiles = [list(r) for r in tiles]
        self.cell_size = cell_size
        if not np.any(self.types == WALKABLE):
            raise MotionPatchError("layout: no walkable cell")

    # ---- construction ----------------------------------------------------
    @classmethod
    def grid(cls, width: int, height: int, cell_types: Any = "walkable", origin: Sequence[float] = (0.0, 0.0),
             tile: Optional[str] = None) -> "Layout":
        """width x height cells; cell_types is one type for all, or a
        (height, width) grid indexed [j][i] (j = 0 south) of names or codes."""
        if int(width) < 1 or int(height) < 1:
            raise MotionPatchError(f"layout: width and height must be >= 1, got {width} x {height}")
        if isinstance(cell_types, (str, int, np.integer)):
            code = _type_code(cell_types, "layout")
            types = np.full((int(height), int(width)), code, np.uint8)
        else:
            rows = list(cell_types)
            if len(rows) != height or any(len(r) != width for r in rows):
                raise MotionPatchError(f"layout: cell_types must be {height} rows of {width} cells (non-rectangular grid)")
            types = np.array([[_type_code(v, f"cell ({i}, {j})") for i, v in enumerate(r)] for j, r in enumerate(rows)],
                             np.uint8)
        return cls(types, origin=origin, tile=tile)

    @classmethod
    def from_json(cls, source: Union[str, os.PathLike, Mapping[str, Any]]) -> "Layout":
        """From a JSON file path, a JSON string, or an already-parsed dict."""
        where = "layout"
        if isinstance(source, Mapping):
            doc = dict(source)
        else:
            text = str(source)
            if text.lstrip().startswith("{"):
                where = "layout JSON"
            else:
                where = str(source)
                try:
                    text = Path(source).read_text()
                except OSError as e:
                    raise MotionPatchError(f"{source}: cannot read layout: {e.strerror}") from None
            try:
                doc = json.loads(text)
            except json.JSONDecodeError as e:
                raise MotionPatchError(f"{where}:{e.lineno}: not valid JSON: {e.msg}") from None
        if not isinstance(doc, dict):
            raise MotionPatchError(f"{where}: a layout is a JSON object")
        if doc.get("format", LAYOUT_FORMAT) != LAYOUT_FORMAT:
            raise MotionPatchError(f"{where}: format must be {LAYOUT_FORMAT!r}")
        if int(doc.get("version", LAYOUT_VERSION)) > LAYOUT_VERSION:
            raise MotionPatchError(f"{where}: layout version {doc['version']} is newer than this reader ({LAYOUT_VERSION})")
        legend = dict(DEFAULT_LEGEND)
        for key, value in (doc.get("legend") or {}).items():
            if len(key) != 1:
                raise MotionPatchError(f"{where}: legend keys are single characters, not {key!r}")
            legend[key] = value
        rows = doc.get("rows")
        cells = doc.get("cells")
        if (rows is None) == (cells is None):
            raise MotionPatchError(f"{where}: give either 'rows' (strings) or 'cells' (lists), north row first")
        grid_rows = rows if rows is not None else cells
        if not isinstance(grid_rows, list) or not grid_rows:
            raise MotionPatchError(f"{where}: 'rows'/'cells' must be a non-empty list")
        width = len(grid_rows[0])
        types, tiles = [], []
        for r, row in enumerate(grid_rows):
            if len(row) != width:
                raise MotionPatchError(f"{where}: row {r} has {len(row)} cells but row 0 has {width}: the grid must be rectangular")
            trow, tilerow = [], []
            for i, item in enumerate(row):
                cw = f"{where}: row {r} column {i}"
                tile_name = None
                if rows is not None:
                    if item not in legend:
                        raise MotionPatchError(f"{cw}: character {item!r} is not in the legend {sorted(legend)}")
                    item = legend[item]
                if isinstance(item, Mapping):
                    tile_name = item.get("tile")
                    item = item.get("type", "walkable")
                trow.append(_type_code(item, cw))
                tilerow.append(tile_name)
            types.append(trow)
            tiles.append(tilerow)
        # rows are listed north first; store south first
        types.reverse()
        tiles.reverse()
        origin = doc.get("origin", [0.0, 0.0])
        return cls(np.array(types, np.uint8), origin=origin, tile=doc.get("tile"), tiles=tiles,
                   cell_size=doc.get("cell_size"))

    @classmethod
    def from_image(cls, path: Union[str, os.PathLike], origin: Sequence[float] = (0.0, 0.0),
                   tile: Optional[str] = None) -> "Layout":
        """One pixel per cell, the image's top row = the north row. PNG (via
        matplotlib) or EXR (via the native OpenEXR reader). Pixel values in
        [0, 1]: a green pixel (G exceeds R and B by 0.2) is forbidden ("grass");
        otherwise luminance < 0.25 empty, < 0.75 forbidden, else walkable. A
        fully transparent pixel (alpha < 0.5) is empty."""
        path = Path(path)
        if not path.is_file():
            raise MotionPatchError(f"{path}: no such layout image")
        if path.suffix.lower() == ".exr":
            from . import _core
            pixels, names = _core.read_exr(str(path))
            lookup = {n.split(".")[-1].upper(): k for k, n in enumerate(names)}
            if "R" in lookup and "G" in lookup and "B" in lookup:
                rgb = pixels[..., [lookup["R"], lookup["G"], lookup["B"]]]
            else:
                first = lookup.get("Y", 0)
                rgb = np.repeat(pixels[..., first:first + 1], 3, axis=2)
            alpha = pixels[..., lookup["A"]] if "A" in lookup else None
        else:
            import matplotlib.image as mpimg
            try:
                img = np.asarray(mpimg.imread(str(path)), dtype=np.float64)
            except Exception as e:  # matplotlib raises several types
                raise MotionPatchError(f"{path}: cannot read layout image: {e}") from None
            if img.dtype.kind in "ui" or img.max() > 1.0:
                img = img / 255.0
            if img.ndim == 2:
                img = img[..., None]
            rgb = img[..., :3] if img.shape[2] >= 3 else np.repeat(img[..., :1], 3, axis=2)
            alpha = img[..., 3] if img.shape[2] == 4 else None
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        lum = 0.2126 * r + 0.7152 * g + 0.0722 * b
        types = np.where(lum < 0.25, EMPTY, np.where(lum < 0.75, FORBIDDEN, WALKABLE)).astype(np.uint8)
        green = (g > r + 0.2) & (g > b + 0.2)
        types[green] = FORBIDDEN
        if alpha is not None:
            types[alpha < 0.5] = EMPTY
        return cls(types[::-1].copy(), origin=origin, tile=tile)

    # ---- queries ---------------------------------------------------------
    @property
    def width(self) -> int:
        return int(self.types.shape[1])

    @property
    def height(self) -> int:
        return int(self.types.shape[0])

    def cell_type(self, i: int, j: int) -> str:
        return TYPE_NAMES[int(self.types[j, i])]

    def set_cell(self, i: int, j: int, cell_type: Union[str, int], tile: Optional[str] = None) -> None:
        if not (0 <= i < self.width and 0 <= j < self.height):
            raise MotionPatchError(f"cell ({i}, {j}) is outside the {self.width} x {self.height} layout")
        self.types[j, i] = _type_code(cell_type, f"cell ({i}, {j})")
        if tile is not None:
            self.tiles[j][i] = tile

    def to_json(self) -> dict:
        """The JSON form (a dict; json.dumps it to save)."""
        inverse = {"walkable": ".", "forbidden": "x", "empty": " "}
        plain = all(t is None for row in self.tiles for t in row)
        doc: dict = {"format": LAYOUT_FORMAT, "version": LAYOUT_VERSION, "origin": list(self.origin)}
        if self.tile is not None:
            doc["tile"] = self.tile
        if self.cell_size is not None:
            doc["cell_size"] = self.cell_size
        if plain:
            doc["rows"] = ["".join(inverse[TYPE_NAMES[v]] for v in row) for row in self.types[::-1]]
        else:
            doc["cells"] = [[{"type": TYPE_NAMES[v], "tile": t} if t else TYPE_NAMES[v] for v, t in zip(row, trow)]
                            for row, trow in zip(self.types[::-1], self.tiles[::-1])]
        return doc

    def resolve_tiles(self, library) -> np.ndarray:
        """(height, width) int32 patch index per cell (-1 for empty cells)."""
        tiles = [(k, p) for k, p in enumerate(library.patches) if p.kind == "tile"]
        if not tiles:
            raise MotionPatchError("the library has no floor tile")
        names = {p.name: k for k, p in tiles}
        types = {}
        for k, p in tiles:
            types.setdefault(p.motion_type, k)

        def lookup(name: Optional[str], where: str) -> int:
            if name is None:
                return tiles[0][0]
            if name in names:
                return names[name]
            if name in types:
                return types[name]
            raise MotionPatchError(f"{where}: unknown tile {name!r}; the library has tiles "
                                   f"{sorted(names)} (motion types {sorted(types)})")

        default = lookup(self.tile, "layout")
        out = np.full(self.types.shape, -1, np.int32)
        for j in range(self.height):
            for i in range(self.width):
                t = self.tiles[j][i]
                if self.types[j, i] != EMPTY or t is not None:
                    out[j, i] = default if t is None else lookup(t, f"layout cell ({i}, {j})")
        return out

    def __repr__(self) -> str:
        counts = {name: int(np.sum(self.types == code)) for code, name in enumerate(TYPE_NAMES)}
        return f"<Layout {self.width} x {self.height} at {self.origin}: {counts}>"
