"""Crowd export and layout input: EXR bone-animation textures read back with
OpenEXR's own Python reader, .npz round trip, layouts from JSON, PNG and EXR
maps, and the `motionpatch simulate` command."""
from __future__ import annotations

import json

import numpy as np
import OpenEXR
import pytest

import motionpatch as mp
from motionpatch.cli import main as cli_main
from motionpatch.crowd_export import write_textures
from crowd_fixtures import synthetic_lib  # noqa: F401  (fixture)

Error = mp.MotionPatchError


def read_exr_channels(path):
    """The textures through OpenEXR's reader: {channel: height x width float32}."""
    with OpenEXR.File(str(path)) as f:
        header = dict(f.header())
        channels = {}
        for name, ch in f.channels().items():
            pixels = ch.pixels
            if pixels.ndim == 3:  # an RGB(A) group
                for k, c in enumerate(name):
                    channels[c] = pixels[..., k]
            else:
                channels[name] = pixels
        return header, channels


def test_exr_textures_round_trip(synthetic_lib, tmp_path):
    crowd = mp.Crowd(synthetic_lib, mp.Layout.grid(4, 3), characters=4, seed=8)
    res = crowd.simulate(2.0)
    sidecar = write_textures(res, tmp_path / "tex")
    header, rot = read_exr_channels(tmp_path / "tex" / "rotations.exr")
    assert str(header["compression"]).endswith("NO_COMPRESSION")
    n, F, J = 4, 60, 10
    for c, k in zip("RGBA", range(4)):
        assert rot[c].dtype == np.float32 and rot[c].shape == (F, n * J)
        expect = res.rotations[..., k].transpose(1, 0, 2).reshape(F, n * J)
        assert np.array_equal(rot[c], expect)
    _, pos = read_exr_channels(tmp_path / "tex" / "positions.exr")
    for c, k in zip("RGB", range(3)):
        assert np.array_equal(pos[c], res.root_positions[..., k].T)
    doc = json.loads((tmp_path / "tex" / "crowd.json").read_text())
    assert doc == json.loads(json.dumps(sidecar))
    assert doc["textures"]["rotations"]["width"] == n * J and doc["frames"] == F
    assert doc["skeleton"]["joint_names"] == res.joint_names and doc["fps"] == 30.0
    # column = character * joints + joint
    assert rot["R"][5, 2 * J + 3] == res.rotations[2, 5, 3, 0]


def test_npz_round_trip(synthetic_lib, tmp_path):
    res = mp.Crowd(synthetic_lib, mp.Layout.grid(3, 3), characters=2, seed=1).simulate(1.0)
    res.save_npz(tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert np.array_equal(z["rotations"], res.rotations) and np.array_equal(z["root_positions"], res.root_positions)
    assert list(z["joint_names"]) == res.joint_names and float(z["fps"]) == 30.0
    assert json.loads(str(z["stats"]))["characters"] == 2


def test_layout_json_round_trip_and_schema(tmp_path):
    doc = {"format": "motionpatch-layout", "version": 1, "origin": [1.0, 2.0], "tile": "walk",
           "rows": ["..x", ". .", "..."]}
    lay = mp.Layout.from_json(doc)
    assert (lay.width, lay.height) == (3, 3)
    assert lay.cell_type(2, 2) == "forbidden" and lay.cell_type(1, 1) == "empty" and lay.cell_type(0, 0) == "walkable"
    path = tmp_path / "l.json"
    path.write_text(json.dumps(lay.to_json()))
    again = mp.Layout.from_json(path)
    assert np.array_equal(again.types, lay.types) and again.origin == (1.0, 2.0) and again.tile == "walk"
    with pytest.raises(Error, match="legend"):
        mp.Layout.from_json({"rows": ["..?"]})
    with pytest.raises(Error, match="newer"):
        mp.Layout.from_json({"version": 9, "rows": ["."]})
    bad = tmp_path / "bad.json"
    bad.write_text('{"rows": [".",\n ]}')
    with pytest.raises(Error, match="bad.json:2"):
        mp.Layout.from_json(bad)


def test_layout_from_png_and_exr(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    # top row = north: white walkable, green forbidden, black empty
    img = np.array([[[1, 1, 1], [0.2, 0.8, 0.2], [0, 0, 0]],
                    [[1, 1, 1], [1, 1, 1], [0.5, 0.5, 0.5]]], np.float32)
    mpimg.imsave(tmp_path / "map.png", img)
    lay = mp.Layout.from_image(tmp_path / "map.png")
    assert lay.height == 2 and lay.width == 3
    assert [lay.cell_type(i, 1) for i in range(3)] == ["walkable", "forbidden", "empty"]
    assert [lay.cell_type(i, 0) for i in range(3)] == ["walkable", "walkable", "forbidden"]
    rgb = np.ascontiguousarray(img)
    with OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage}, {"RGB": rgb}) as f:
        f.write(str(tmp_path / "map.exr"))
    lay2 = mp.Layout.from_image(tmp_path / "map.exr")
    assert np.array_equal(lay2.types, lay.types)
    with pytest.raises(Error, match="no such layout image"):
        mp.Layout.from_image(tmp_path / "missing.png")


def test_simulate_command(synthetic_lib, tmp_path, capsys):
    synthetic_lib.save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["....", ".x..", "...."]}))
    argv = ["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json"),
            "--characters", "5", "--seconds", "3", "--seed", "2", "--out", str(tmp_path / "c.npz"),
            "--exr", str(tmp_path / "exr"), "--plot", str(tmp_path / "paths.png"), "--json"]
    assert cli_main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    s = out["stats"]
    assert s["characters"] == 5 and s["frames"] == 90 and s["dead_ends"] == 0
    assert s["character_frames_per_second"] > 0 and "junction_step_p95_ratio" in s["motion"]
    assert (tmp_path / "paths.png").stat().st_size > 1000
    assert (tmp_path / "exr" / "rotations.exr").is_file() and (tmp_path / "exr" / "crowd.json").is_file()
    z = np.load(tmp_path / "c.npz")
    assert z["rotations"].shape == (5, 90, 10, 4)
    # the table form, and a clear error for a bad layout
    assert cli_main(argv[:-1]) == 0
    assert "dead ends" in capsys.readouterr().out
    (tmp_path / "bad.json").write_text(json.dumps({"rows": ["...", "."]}))
    assert cli_main(["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "bad.json")]) == 1
    assert "rectangular" in capsys.readouterr().err
