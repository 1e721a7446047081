"""`motionpatch simulate --poses-for`: the .npz and the EXR textures of a pose
subset name each row's character, and each row holds exactly (bit for bit)
the poses the same character has in a run posing everybody."""
from __future__ import annotations

import json

import numpy as np
import pytest

from motionpatch.cli import main as cli_main
from crowd_fixtures import synthetic_lib  # noqa: F401  (fixture)
from test_crowd_export import read_exr_channels

N, SECONDS, JOINTS = 7, 3, 10
SUBSET = [5, 1, 2, 6]  # written "5,1-2,6": rows follow the order given


def _simulate(tmp_path, name, *extra):
    out = tmp_path / name
    argv = ["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json"),
            "--characters", str(N), "--seconds", str(SECONDS), "--seed", "4", "--out", str(out / "c.npz"),
            "--exr", str(out / "tex"), "--json", *extra]
    out.mkdir()
    return cli_main(argv), out


@pytest.fixture
def runs(synthetic_lib, tmp_path, capsys):
    synthetic_lib.save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["....", ".x..", "...."]}))
    code_full, full = _simulate(tmp_path, "full")
    code_part, part = _simulate(tmp_path, "part", "--poses-for", "5,1-2,6")
    capsys.readouterr()
    assert code_full == 0 and code_part == 0
    return full, part


def test_npz_rows_are_the_listed_characters(runs):
    full, part = runs
    a, b = np.load(full / "c.npz"), np.load(part / "c.npz")
    assert "posed" not in a.files and "characters" not in a.files  # an everybody run's file is unchanged
    assert b["posed"].dtype == np.int32 and b["posed"].tolist() == SUBSET and int(b["characters"]) == N
    assert b["rotations"].shape == (len(SUBSET), SECONDS * 30, JOINTS, 4)
    assert b["rotations"].tobytes() == a["rotations"][SUBSET].tobytes()
    assert b["root_positions"].tobytes() == a["root_positions"][SUBSET].tobytes()
    # Everybody was planned: the planning statistics are the full run's.
    sa, sb = json.loads(str(a["stats"])), json.loads(str(b["stats"]))
    assert sb["characters"] == N and sb["decisions"] == sa["decisions"] and sb["junctions"] == sa["junctions"]


def test_textures_name_the_character_of_each_column_group(runs):
    full, part = runs
    doc_full = json.loads((full / "tex" / "crowd.json").read_text())
    doc = json.loads((part / "tex" / "crowd.json").read_text())
    assert doc_full["version"] == 1 and "posed" not in doc_full and doc_full["characters"] == N
    assert doc["version"] == 2 and doc["posed"] == SUBSET and doc["crowd_characters"] == N
    assert doc["characters"] == len(SUBSET) and doc["textures"]["rotations"]["width"] == len(SUBSET) * JOINTS
    _, rot_full = read_exr_channels(full / "tex" / "rotations.exr")
    _, rot = read_exr_channels(part / "tex" / "rotations.exr")
    _, pos_full = read_exr_channels(full / "tex" / "positions.exr")
    _, pos = read_exr_channels(part / "tex" / "positions.exr")
    for r, k in enumerate(SUBSET):
        for c in "RGBA":
            assert np.array_equal(rot[c][:, r * JOINTS:(r + 1) * JOINTS], rot_full[c][:, k * JOINTS:(k + 1) * JOINTS])
        for c in "RGB":
            assert np.array_equal(pos[c][:, r], pos_full[c][:, k])


@pytest.mark.parametrize("spec, said", [("3,3", "more than once"), ("2,9", "poses_for[1] = 9 is not a character"),
                                        ("", None), ("1-x", None), ("4-2", None), ("-1", None)])
def test_bad_lists_fail_before_anything_is_written(synthetic_lib, tmp_path, capsys, spec, said):
    synthetic_lib.save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["...."]}))
    argv = ["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json"),
            "--characters", "5", "--seconds", "1", "--out", str(tmp_path / "c.npz"), "--poses-for", spec]
    if said is None:  # not a list of indices: argparse's usage error naming the option
        with pytest.raises(SystemExit) as e:
            cli_main(argv)
        assert e.value.code == 2 and "--poses-for" in capsys.readouterr().err
    else:
        assert cli_main(argv) == 1
        err = capsys.readouterr().err
        assert "--poses-for" in err and said in err
    assert not (tmp_path / "c.npz").exists()


def test_empty_subset_writes_an_npz_but_no_textures(synthetic_lib, tmp_path):
    import motionpatch as mp
    from motionpatch.crowd_export import write_textures
    res = mp.Crowd(synthetic_lib, mp.Layout.grid(3, 3), characters=3, seed=1).simulate(1.0, poses_for=[])
    res.save_npz(tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert z["rotations"].shape[0] == 0 and z["posed"].size == 0 and int(z["characters"]) == 3
    with pytest.raises(mp.MotionPatchError, match="no characters were posed"):
        write_textures(res, tmp_path / "tex")
