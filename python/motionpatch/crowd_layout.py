"""Crowd layouts: a grid of square cells, each walkable, forbidden or empty,
each holding one library tile. See docs/runtime.md for the JSON schema and the
image-map rules.

Indexing: ``types[j, i]`` is cell (i, j): i = column along +X, j = row along +Y
(j = 0 is the southmost row). Cell (i, j) covers
[x0 + i*size, x0 + (i+1)*size] x [y0 + j*size, y0 + (j+1)*size] (Blender axes,
metres), size = the tile's size. JSON ``rows`` and image maps are drawn as
seen from above: their first row is the northmost one (j = height - 1).

Props (seats, boxes, rows of obstacles) sit on the floor at any position and
yaw: ``layout.props`` is a list of LayoutProp (JSON ``"props"``, see
docs/runtime.md). Their patch is named; the library resolves it.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._core import MotionPatchError

EMPTY, WALKABLE, FORBIDDEN = 0, 1, 2
TYPE_NAMES = ("empty", "walkable", "forbidden")
TYPE_CODES = {name: code for code, name in enumerate(TYPE_NAMES)}
DEFAULT_LEGEND = {".": "walkable", "#": "walkable", "x": "forbidden", "g": "forbidden", " ": "empty", "-": "empty"}
LAYOUT_FORMAT = "motionpatch-layout"
LAYOUT_VERSION = 1


PROP_KEYS = ("name", "patch", "x", "y", "yaw", "periods", "capacity", "use_probability")


@dataclass
class LayoutProp:
    """One prop on the floor. (x, y): centre of the prop (of a row's lower
    end) [m]; yaw: direction of the patch's +X axis [rad, CCW from +X];
    periods: middle parts of a row [0..1000]; capacity: characters inside at
    once (0 = unlimited; default 1 for a seat/box/obstacle, 0 for a row);
    use_probability: chance to take the prop when passing it free [0, 1]."""
    name: str
    patch: str
    x: float
    y: float
    yaw: float = 0.0
    periods: int = 0
    capacity: Optional[int] = None
    use_probability: float = 0.5

    def to_json(self) -> dict:
        d = {"name": self.name, "patch": self.patch, "x": self.x, "y": self.y, "yaw": self.yaw}
        if self.periods:
            d["periods"] = self.periods
        if self.capacity is not None:
            d["capacity"] = self.capacity
        d["use_probability"] = self.use_probability
        return d


def _number(value: Any, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value):
        raise MotionPatchError(f"{where}: '{key}' must be a finite number, not {value!r}")
    return float(value)


def _integer(value: Any, where: str, key: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= int(value) <= hi:
        raise MotionPatchError(f"{where}: '{key}' must be an integer in [{lo}, {hi}], not {value!r}")
    return int(value)


def parse_prop(item: Any, where: str) -> LayoutProp:
    """A LayoutProp from its JSON object; MotionPatchError naming `where` and the key."""
    if isinstance(item, LayoutProp):
        item = item.to_json()
    if not isinstance(item, Mapping):
        raise MotionPatchError(f"{where}: a prop is an object with {', '.join(PROP_KEYS)}, got {_kind(item)}")
    unknown = sorted(str(k) for k in item if k not in PROP_KEYS)
    if unknown:
        raise MotionPatchError(f"{where}: unknown key(s) {unknown} (a prop has {', '.join(PROP_KEYS)}; yaw is in radians)")
    name = item.get("name")
    if not isinstance(name, str) or not name:
        raise MotionPatchError(f"{where}: 'name' must be a non-empty string")
    where = f"{where} '{name}'"
    patch = item.get("patch")
    if not isinstance(patch, str) or not patch:
        raise MotionPatchError(f"{where}: 'patch' must be the name of a prop patch in the library")
    for key in ("x", "y"):
        if key not in item:
            raise MotionPatchError(f"{where}: '{key}' is missing (prop centre in metres)")
    capacity = item.get("capacity")
    prob = _number(item.get("use_probability", 0.5), where, "use_probability")
    if not 0.0 <= prob <= 1.0:
        raise MotionPatchError(f"{where}: 'use_probability' must be in [0, 1], not {prob}")
    return LayoutProp(name=name, patch=patch, x=_number(item["x"], where, "x"), y=_number(item["y"], where, "y"),
                      yaw=_number(item.get("yaw", 0.0), where, "yaw"),
                      periods=_integer(item.get("periods", 0), where, "periods", 0, 1000),
                      capacity=None if capacity is None else _integer(capacity, where, "capacity", 0, 1 << 30),
                      use_probability=prob)


def parse_props(items: Any, where: str) -> list:
    """A list of LayoutProp from a JSON list (or {"props": [...]}); names must be unique."""
    if isinstance(items, Mapping) and "props" in items:
        items = items["props"]
    if not isinstance(items, list):
        raise MotionPatchError(f"{where}: 'props' must be a list of prop objects, got {_kind(items)}")
    if len(items) > MAX_PROPS:
        raise MotionPatchError(f"{where}: {len(items)} props is more than a layout may hold ({MAX_PROPS})")
    out = [parse_prop(item, f"{where}: props[{k}]") for k, item in enumerate(items)]
    names = [p.name for p in out]
    for n in names:
        if names.count(n) > 1:
            raise MotionPatchError(f"{where}: two props are named {n!r}")
    return out


def load_props(path: Union[str, os.PathLike]) -> list:
    """Props from a side JSON file: {"props": [...]} or a bare list (for image layouts)."""
    text = _read_json_file(path, "props", "a props file")
    return parse_props(_parse_json_text(text, str(path)), str(path))


def _type_code(value: Any, where: str) -> int:
    if isinstance(value, str):
        if value not in TYPE_CODES:
            raise MotionPatchError(f"{where}: cell type must be 'walkable', 'forbidden' or 'empty', not {value!r}")
        return TYPE_CODES[value]
    if isinstance(value, (int, np.integer)) and 0 <= int(value) <= 2:
        return int(value)
    raise MotionPatchError(f"{where}: cell type must be 'walkable', 'forbidden', 'empty' or 0/1/2, not {value!r}")


# ---- JSON layouts: a schema walk naming the key path of every error ---------

MAX_LAYOUT_BYTES = 64 << 20  # a JSON layout file
MAX_CELLS = 1 << 22          # width x height (2048 x 2048)
MAX_PROPS = 10000
LAYOUT_KEYS = ("format", "version", "origin", "tile", "cell_size", "legend", "rows", "cells", "props")
CELL_KEYS = ("type", "tile")


def _kind(value: Any) -> str:
    """The JSON name of a value's type, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"a number ({value!r})"
    if isinstance(value, str):
        return f"a string ({value[:40]!r})"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, Mapping):
        return "an object"
    return type(value).__name__


def _expected(where: str, path: str, what: str, value: Any) -> MotionPatchError:
    return MotionPatchError(f"{where}: {path}: expected {what}, got {_kind(value)}")


def _number_at(value: Any, where: str, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(value):
        raise _expected(where, path, "a finite number", value)
    return float(value)


def _read_json_file(path: Union[str, os.PathLike], what: str, holder: str) -> str:
    """The UTF-8 text of a layout or props file, bounded before it is read."""
    try:
        size = os.stat(path).st_size
        if size > MAX_LAYOUT_BYTES:
            raise MotionPatchError(f"{path}: {size} bytes is more than {holder} may hold ({MAX_LAYOUT_BYTES})")
        return Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise MotionPatchError(f"{path}: cannot read {what}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise MotionPatchError(f"{path}: cannot read {what}: not UTF-8 text") from None


def _parse_json_text(text: str, where: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionPatchError(f"{where}:{e.lineno}: not valid JSON: {e.msg}") from None
    except RecursionError:
        raise MotionPatchError(f"{where}: not a layout: lists or objects nested too deeply") from None


def _read_layout_document(source: Any) -> tuple:
    """(document, name for messages) from a path, a JSON string or a dict."""
    if isinstance(source, Mapping):
        return dict(source), "layout"
    text = str(source) if isinstance(source, (str, os.PathLike)) else None
    if text is None:
        raise MotionPatchError(f"layout: expected a file path, a JSON string or a dict, got {_kind(source)}")
    if text.lstrip().startswith("{"):
        where = "layout JSON"
    else:
        where = text
        text = _read_json_file(text, "layout", "a layout")
    if len(text) > MAX_LAYOUT_BYTES:
        raise MotionPatchError(f"{where}: more than {MAX_LAYOUT_BYTES} bytes of layout JSON")
    return _parse_json_text(text, where), where


def _check_header(doc: Any, where: str) -> None:
    if not isinstance(doc, Mapping):
        raise MotionPatchError(f"{where}: a layout is a JSON object, got {_kind(doc)}")
    unknown = sorted(str(k) for k in doc if k not in LAYOUT_KEYS)
    if unknown:
        raise MotionPatchError(f"{where}: unknown key(s) {unknown} (a layout has {', '.join(LAYOUT_KEYS)})")
    if doc.get("format", LAYOUT_FORMAT) != LAYOUT_FORMAT:
        raise MotionPatchError(f"{where}: format: expected {LAYOUT_FORMAT!r}, got {_kind(doc['format'])}")
    version = doc.get("version", LAYOUT_VERSION)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _expected(where, "version", "a whole number >= 1", version)
    if version > LAYOUT_VERSION:
        raise MotionPatchError(f"{where}: layout version {version} is newer than this reader ({LAYOUT_VERSION})")


def _cell(item: Any, where: str, path: str) -> tuple:
    """(type code, tile name or None) of one cell: a type name/code or {"type", "tile"}."""
    tile = None
    if isinstance(item, Mapping):
        unknown = sorted(str(k) for k in item if k not in CELL_KEYS)
        if unknown:
            raise MotionPatchError(f"{where}: {path}: unknown key(s) {unknown} (a cell has 'type' and 'tile')")
        tile = item.get("tile")
        if tile is not None and (not isinstance(tile, str) or not tile):
            raise _expected(where, f"{path}.tile", "a tile name (a non-empty string)", tile)
        path, item = f"{path}.type", item.get("type", "walkable")
    if isinstance(item, bool) or not isinstance(item, (str, int)):
        raise _expected(where, path, "a cell type ('walkable', 'forbidden', 'empty' or 0/1/2)", item)
    return _type_code(item, f"{where}: {path}"), tile


def _legend(value: Any, where: str) -> dict:
    if value is None:
        return dict(DEFAULT_LEGEND)
    if not isinstance(value, Mapping):
        raise _expected(where, "legend", "an object of character: cell type", value)
    legend = dict(DEFAULT_LEGEND)
    for key, item in value.items():
        if not isinstance(key, str) or len(key) != 1:
            raise MotionPatchError(f"{where}: legend: keys are single characters, not {key!r}")
        _cell(item, where, f"legend[{key!r}]")
        legend[key] = item
    return legend


def _grid(doc: Mapping, where: str, legend: dict) -> tuple:
    """(types south row first, tiles) from "rows" (strings) or "cells" (lists), north row first."""
    rows, cells = doc.get("rows"), doc.get("cells")
    if (rows is None) == (cells is None):
        raise MotionPatchError(f"{where}: give either 'rows' (strings) or 'cells' (lists), north row first")
    key, grid = ("rows", rows) if rows is not None else ("cells", cells)
    if not isinstance(grid, list) or not grid:
        raise _expected(where, key, "a non-empty list of rows", grid)
    want = "a string of legend characters" if key == "rows" else "a list of cells"
    row_type = str if key == "rows" else list
    types, tiles = [], []
    for r, row in enumerate(grid):
        if not isinstance(row, row_type):
            raise _expected(where, f"{key}[{r}]", want, row)
        if len(row) != len(grid[0]):
            raise MotionPatchError(f"{where}: {key}[{r}] has {len(row)} cells but {key}[0] has {len(grid[0])}: "
                                   "the grid must be rectangular")
        if len(grid) * len(row) > MAX_CELLS:
            raise MotionPatchError(f"{where}: {len(grid)} x {len(row)} cells is more than a layout may hold "
                                   f"({MAX_CELLS})")
        parsed = [_grid_cell(item, where, f"{key}[{r}][{i}]", legend if key == "rows" else None)
                  for i, item in enumerate(row)]
        types.append([t for t, _ in parsed])
        tiles.append([t for _, t in parsed])
    types.reverse()  # rows are listed north first; store south first
    tiles.reverse()
    return np.array(types, np.uint8), tiles


def _grid_cell(item: Any, where: str, path: str, legend: Optional[dict]) -> tuple:
    if legend is not None:
        if item not in legend:
            raise MotionPatchError(f"{where}: {path}: character {item!r} is not in the legend {sorted(legend)}")
        item = legend[item]
    return _cell(item, where, path)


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
        self.props: list = []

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
        """From a JSON file path, a JSON string, or an already-parsed dict.
        Every shape error is a MotionPatchError naming the key path
        ("layout.json: rows[2]: expected a string, got a number")."""
        doc, where = _read_layout_document(source)
        _check_header(doc, where)
        legend = _legend(doc.get("legend"), where)
        types, tiles = _grid(doc, where, legend)
        origin = doc.get("origin", [0.0, 0.0])
        if not isinstance(origin, (list, tuple)) or len(origin) != 2:
            raise _expected(where, "origin", "a list of two numbers [x0, y0]", origin)
        origin = [_number_at(v, where, f"origin[{k}]") for k, v in enumerate(origin)]
        tile = doc.get("tile")
        if tile is not None and (not isinstance(tile, str) or not tile):
            raise _expected(where, "tile", "a tile name (a non-empty string)", tile)
        cell_size = doc.get("cell_size")
        if cell_size is not None and not _number_at(cell_size, where, "cell_size") > 0:
            raise MotionPatchError(f"{where}: cell_size: expected a size > 0 [m], got {cell_size!r}")
        layout = cls(types, origin=origin, tile=tile, tiles=tiles, cell_size=cell_size)
        if doc.get("props") is not None:
            layout.props = parse_props(doc["props"], where)
        return layout

    @classmethod
    def from_image(cls, path: Union[str, os.PathLike], origin: Sequence[float] = (0.0, 0.0),
                   tile: Optional[str] = None) -> "Layout":
        """One pixel per cell, the image's top row = the north row. PNG (via
        matplotlib) or EXR (motionpatch.exr_image, via the OpenEXR wheel). Pixel values in
        [0, 1]: a green pixel (G exceeds R and B by 0.2) is forbidden ("grass");
        otherwise luminance < 0.25 empty, < 0.75 forbidden, else walkable. A
        fully transparent pixel (alpha < 0.5) is empty."""
        path = Path(path)
        if not path.is_file():
            raise MotionPatchError(f"{path}: no such layout image")
        if path.suffix.lower() == ".exr":
            from .exr_image import read_exr
            pixels, names = read_exr(path)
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

    def add_prop(self, name: str, patch: str, x: float, y: float, yaw: float = 0.0, periods: int = 0,
                 capacity: Optional[int] = None, use_probability: float = 0.5) -> LayoutProp:
        """Place a prop (validated; patch names are resolved against the library later)."""
        prop = parse_prop({"name": name, "patch": patch, "x": x, "y": y, "yaw": yaw, "periods": periods,
                           "capacity": capacity, "use_probability": use_probability}, "layout prop")
        if any(p.name == prop.name for p in self.props):
            raise MotionPatchError(f"layout: two props are named {prop.name!r}")
        self.props.append(prop)
        return prop

    def resolve_props(self, library) -> list:
        """Props as the core takes them: (name, patch index, x, y, yaw, periods,
        capacity, use_probability). A prop's patch is a Patch.name of a prop
        patch (kind "prop") or of a row's lower end; a row may also be named
        by its base name ("hurdles" for "hurdles.lower")."""
        patches = library.patches
        by_name = {p.name: k for k, p in enumerate(patches)}
        placeable = set(_core.prop_patch_indices(library))  # the core's row rule (runtime/layout.h)
        usable = sorted(patches[k].name for k in placeable)
        out = []
        for prop in self.props:
            where = f"layout prop '{prop.name}'"
            k = by_name.get(prop.patch)
            if k is None and prop.patch + ".lower" in by_name:
                k = by_name[prop.patch + ".lower"]
            if k is None:
                raise MotionPatchError(f"{where}: unknown patch {prop.patch!r}; the library's prop patches are {usable}")
            kind = patches[k].kind
            if k not in placeable:
                raise MotionPatchError(f"{where}: patch {prop.patch!r} is a {kind} patch, not a prop patch "
                                       f"(the library's prop patches are {usable})")
            row = kind != "prop"
            if not row and prop.periods:
                raise MotionPatchError(f"{where}: periods is for rows; {prop.patch!r} is a single prop, use 0")
            capacity = prop.capacity if prop.capacity is not None else (0 if row else 1)
            out.append((prop.name, k, prop.x, prop.y, prop.yaw, prop.periods, capacity, prop.use_probability))
        return out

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
        if self.props:
            doc["props"] = [p.to_json() for p in self.props]
        return doc

    def resolve_tiles(self, library) -> np.ndarray:
        """(height, width) int32 patch index per cell (-1 for empty cells);
        transition cells named by pair are oriented from their neighbours
        (layout_tiles.py)."""
        from .layout_tiles import resolve_cells
        return resolve_cells(self, library)

    def __repr__(self) -> str:
        counts = {name: int(np.sum(self.types == code)) for code, name in enumerate(TYPE_NAMES)}
        extra = f", {len(self.props)} props" if self.props else ""
        return f"<Layout {self.width} x {self.height} at {self.origin}: {counts}{extra}>"
