"""JSON layouts of the wrong shape: every error a MotionPatchError naming the
file and the key path (no TypeError / ValueError / AttributeError /
RecursionError), depth and size bounded."""
from __future__ import annotations

import json
import re

import pytest

import motionpatch as mp
from motionpatch.crowd_layout import MAX_CELLS, MAX_PROPS, load_props

Error = mp.MotionPatchError


@pytest.mark.parametrize("doc, message", [
    ([1, 2], "a layout is a JSON object, got a list of 2"),
    ({"rows": 5}, "rows: expected a non-empty list of rows, got a number"),
    ({"rows": "....."}, "rows: expected a non-empty list of rows, got a string"),
    ({"rows": []}, "rows: expected a non-empty list of rows, got a list of 0"),
    ({"rows": ["...", 7]}, r"rows\[1\]: expected a string of legend characters, got a number \(7\)"),
    ({"rows": [["."]]}, r"rows\[0\]: expected a string of legend characters, got a list of 1"),
    ({"rows": ["..", ".q"]}, r"rows\[1\]\[1\]: character 'q' is not in the legend"),
    ({"cells": [[1, {"type": 1, "tile": 3}]]}, r"cells\[0\]\[1\].tile: expected a tile name"),
    ({"cells": [[1, {"kind": "x"}]]}, r"cells\[0\]\[1\]: unknown key\(s\) \['kind'\]"),
    ({"cells": [[1, [1]]]}, r"cells\[0\]\[1\]: expected a cell type .*, got a list of 1"),
    ({"cells": [[1, True]]}, r"cells\[0\]\[1\]: expected a cell type .*, got a boolean \(true\)"),
    ({"cells": [[1, None]]}, r"cells\[0\]\[1\]: expected a cell type .*, got null"),
    ({"cells": ["..."]}, r"cells\[0\]: expected a list of cells, got a string"),
    ({"rows": ["..."], "legend": ["a"]}, "legend: expected an object of character: cell type, got a list"),
    ({"rows": ["..."], "legend": {"ab": "walkable"}}, "legend: keys are single characters"),
    ({"rows": ["..."], "legend": {"a": 4.5}}, r"legend\['a'\]: expected a cell type"),
    ({"rows": ["..."], "origin": "0,0"}, "origin: expected a list of two numbers"),
    ({"rows": ["..."], "origin": [0, "1"]}, r"origin\[1\]: expected a finite number, got a string"),
    ({"rows": ["..."], "origin": [0, None]}, r"origin\[1\]: expected a finite number, got null"),
    ({"rows": ["..."], "version": "one"}, "version: expected a whole number >= 1, got a string"),
    ({"rows": ["..."], "version": 2}, "layout version 2 is newer"),
    ({"rows": ["..."], "format": 3}, "format: expected 'motionpatch-layout', got a number"),
    ({"rows": ["..."], "tile": ["walk"]}, "tile: expected a tile name"),
    ({"rows": ["..."], "cell_size": "big"}, "cell_size: expected a finite number, got a string"),
    ({"rows": ["..."], "cell_size": -1}, "cell_size: expected a size > 0"),
    ({"rows": ["..."], "prop": []}, r"unknown key\(s\) \['prop'\]"),
    ({"rows": ["..."], "props": {"a": 1}}, "'props' must be a list of prop objects, got an object"),
    ({"rows": ["..."], "props": [{"name": "a", "patch": "p", "x": "1", "y": 0}]},
     r"props\[0\] 'a': 'x' must be a finite number"),
    ({"rows": ["..."], "props": [5]}, r"props\[0\]: a prop is an object .*, got a number"),
    ({"rows": ["..."], "props": [{"name": "a", "patch": "p", "x": 1, "y": 0, 3: 4}]},
     r"props\[0\]: unknown key\(s\) \['3'\]"),
])
def test_wrong_shapes_name_the_key_path(tmp_path, doc, message):
    path = tmp_path / "layout.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(Error, match=f"^{re.escape(str(path))}: {message}"):
        mp.Layout.from_json(path)
    if isinstance(doc, dict):  # the same walk for an already-parsed dict
        with pytest.raises(Error, match=f"^layout: {message}"):
            mp.Layout.from_json(doc)


def test_nesting_and_size_are_bounded(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text('{"rows": ' + "[" * 200000 + "]" * 200000 + "}")
    with pytest.raises(Error, match="deep.json: not a layout: lists or objects nested too deeply"):
        mp.Layout.from_json(deep)
    with pytest.raises(Error, match="nested too deeply"):
        load_props(deep)
    side = int(MAX_CELLS ** 0.5) + 1
    with pytest.raises(Error, match=rf"{side} x {side} cells is more than a layout may hold \({MAX_CELLS}\)"):
        mp.Layout.from_json({"rows": ["." * side] * side})
    with pytest.raises(Error, match=f"{MAX_PROPS + 1} props is more than"):
        mp.Layout.from_json({"rows": ["."], "props": [{}] * (MAX_PROPS + 1)})
    with pytest.raises(Error, match=r"layout JSON:1: not valid JSON"):
        mp.Layout.from_json('{"rows": ')
    with pytest.raises(Error, match="expected a file path, a JSON string or a dict, got a number"):
        mp.Layout.from_json(5)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(Error, match="binary.json: cannot read layout: not UTF-8 text"):
        mp.Layout.from_json(binary)


def test_good_layouts_still_read():
    lay = mp.Layout.from_json({"format": "motionpatch-layout", "version": 1, "origin": [1, 2.5], "tile": "walk",
                               "cell_size": 1.6, "legend": {"o": {"type": "forbidden", "tile": "run"}},
                               "rows": ["..o", ". ."]})
    assert (lay.width, lay.height, lay.origin) == (3, 2, (1.0, 2.5))
    assert lay.cell_type(2, 1) == "forbidden" and lay.tiles[1][2] == "run" and lay.cell_type(1, 0) == "empty"
    again = mp.Layout.from_json(json.dumps(lay.to_json()))
    assert again.to_json() == lay.to_json()
