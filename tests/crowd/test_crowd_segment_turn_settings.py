"""The named settings of turns inside a segment (off, default, wide;
docs/runtime.md "Turns inside a segment") through the Python API and
`motionpatch simulate --segment-turns`: each reaches the crowd (the CLI's run
is the API's run with the same keywords), they differ where they should, and
bad settings or parameters fail before anything runs, naming the flag."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import motionpatch as mp
from motionpatch.cli import main
from motionpatch.crowd import SEGMENT_TURN_PRESETS, segment_turn_preset

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample" / "bandai_namco" / "dataset-2"
WIDE = {"position_tolerance": 0.15, "heading_tolerance": 0.3, "threshold": 0.3, "stride": 2, "min_tail": 4}


@pytest.fixture(scope="module")
def sample_tile_file(tmp_path_factory):
    files = [str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right") for p in mp.take_files(SAMPLE / sub, "*_normal_*.bvh")]
    path = tmp_path_factory.mktemp("turn_settings") / "walk.mpl"
    mp.build_tile(mp.load_bvh(files, scale=0.01), threads=2).save(str(path))
    return path


def test_presets_are_the_documented_settings():
    assert segment_turn_preset("off") == {"segment_turns": False, "segment_turn_params": None}
    assert segment_turn_preset("default") == {"segment_turns": True, "segment_turn_params": {}}
    assert segment_turn_preset("wide") == {"segment_turns": True, "segment_turn_params": WIDE}
    assert segment_turn_preset("wide", {"stride": 4})["segment_turn_params"] == dict(WIDE, stride=4)
    assert SEGMENT_TURN_PRESETS["wide"] == WIDE  # the preset is not changed by an override
    with pytest.raises(mp.MotionPatchError, match="unknown setting 'fast'.*off, default, wide"):
        segment_turn_preset("fast")
    with pytest.raises(mp.MotionPatchError, match="unknown name 'strid'"):
        segment_turn_preset("wide", {"strid": 2})
    with pytest.raises(mp.MotionPatchError, match="with the setting 'off'"):
        segment_turn_preset("off", {"stride": 2})


def goal_run(argv_extra, lib_path, layout_path, capsys):
    argv = ["simulate", "--library", str(lib_path), "--layout", str(layout_path), "--characters", "30",
            "--seconds", "4", "--seed", "3", "--behaviour", "goal", "--goal", "5", "5", "--json"] + argv_extra
    assert main(argv) == 0
    stats = json.loads(capsys.readouterr().out)["stats"]
    # What the run did, not how long it took.
    return {k: v for k, v in stats.items() if not (k.endswith("seconds") or k.endswith("per_second") or k == "ms_per_frame")}


def test_cli_setting_reaches_the_crowd(sample_tile_file, tmp_path, capsys):
    layout = tmp_path / "layout.json"
    layout.write_text(json.dumps(mp.Layout.grid(7, 7, "walkable").to_json()))
    runs = {name: goal_run(["--segment-turns", name], sample_tile_file, layout, capsys)
            for name in ("off", "default", "wide")}
    runs["bare"] = goal_run(["--segment-turns"], sample_tile_file, layout, capsys)
    runs["none"] = goal_run([], sample_tile_file, layout, capsys)
    runs["no points"] = goal_run(["--segment-turns", "wide", "--segment-turn-param", "stride=1000000"],
                                 sample_tile_file, layout, capsys)
    assert runs["off"]["segment_turns"] == 0 and runs["none"] == runs["off"]
    assert runs["default"]["segment_turns"] > 0 and runs["bare"] == runs["default"]
    assert runs["wide"]["segment_turns"] > 0 and runs["wide"] != runs["default"]
    assert runs["no points"]["segment_turns"] == 0
    # The CLI's wide run is the API's crowd with the wide parameters.
    lib = mp.load_library(str(sample_tile_file))
    crowd = mp.Crowd(lib, mp.Layout.grid(7, 7, "walkable"), characters=30, seed=3, behaviour="goal", goal=(5, 5),
                     segment_turns=True, segment_turn_params=WIDE)
    crowd.step(int(round(4 * crowd.fps)))
    s = crowd.stats
    assert (s["segment_turns"], s["junctions"], s["close_encounters"]) == (
        runs["wide"]["segment_turns"], runs["wide"]["junctions"], runs["wide"]["close_encounters"])


@pytest.mark.parametrize("extra, message", [
    (["--segment-turns", "fast"], "unknown setting 'fast'"),
    (["--segment-turns", "wide", "--segment-turn-param", "strid=2"], "unknown name 'strid'"),
    (["--segment-turns", "wide", "--segment-turn-param", "stride"], "expected NAME=VALUE"),
    (["--segment-turns", "wide", "--segment-turn-param", "threshold=lots"], "expected a number"),
    (["--segment-turns", "wide", "--segment-turn-param", "stride=2.5"], "stride'] must be an integer"),
    (["--segment-turns", "off", "--segment-turn-param", "stride=2"], "with the setting 'off'"),
])
def test_cli_bad_settings_fail_naming_the_flag(tmp_path, capsys, extra, message):
    # Checked before the library is read: a missing library does not matter.
    out = tmp_path / "crowd.npz"
    argv = ["simulate", "--library", str(tmp_path / "missing.mpl"), "--layout", str(tmp_path / "missing.json"),
            "--out", str(out)] + extra
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "--segment-turn" in err and message in err, err
    assert not out.exists()
