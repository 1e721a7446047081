"""build-transition's phase window is a duration (phase_window, 1/15 s):
round(phase_window * fps / 2) frames each side of a switch, so three frames
at 30 fps (as before it was a parameter), five at 60 fps, one (the switch
pair alone) at 0. Built on the sample's walk | lane library
(tests/transition_fixtures.py)."""
from __future__ import annotations

import json

import pytest

import motionpatch as mp
from motionpatch import _core
from motionpatch.cli import main
from motionpatch.transitions import build_transition
from transition_fixtures import walk_lane_library


def tiles_only():
    """The walk and lane tiles without their transitions (they are rebuilt here)."""
    lib, _ = walk_lane_library()
    return _core.Library.from_bytes(lib.to_bytes(), "copy")


def transition_arrays(lib):
    out = []
    for k in range(lib.patch_count):
        p = lib.patch(k)
        if ">" in p.name:
            out.append((p.name, p.entries.tobytes(), p.exits.tobytes(), p.connections.tobytes(), p.samples.tobytes()))
    return out


def frames_in(report) -> int:
    words = report["phase"].split()
    return int(words[words.index("over") + 1])


def test_the_default_window_is_three_frames_at_30_fps_and_the_same_as_one_fifteenth_of_a_second():
    lib, report = walk_lane_library()
    assert lib.motion.fps == pytest.approx(30.0, rel=1e-6)
    assert report["phase_window"] == pytest.approx(1 / 15) and frames_in(report) == 3
    again, _ = build_transition(tiles_only(), "walk", "lane", phase_window=1 / 15)
    assert transition_arrays(again) == transition_arrays(lib)


def test_the_window_counts_frames_from_seconds_at_the_librarys_rate():
    base = tiles_only()
    _, single = build_transition(base, "walk", "lane", phase_window=0.0)
    assert frames_in(single) == 1
    _, wide = build_transition(base, "walk", "lane", phase_window=0.2)
    assert frames_in(wide) == 7  # 0.2 s x 30 fps / 2 = 3 frames each side
    fast = tiles_only()
    fast.motion.fps = 2 * base.motion.fps  # the same frames read as 60 fps: 1/15 s is two frames each side
    _, at60 = build_transition(fast, "walk", "lane")
    assert frames_in(at60) == 5


@pytest.mark.parametrize("value", [-0.01, 1.5, float("nan")])
def test_a_bad_phase_window_fails_in_words(value):
    with pytest.raises(mp.MotionPatchError, match=r"phase_window must be in \[0, 1\] s"):
        build_transition(tiles_only(), "walk", "lane", phase_window=value)


def test_the_cli_takes_the_window_in_seconds(tmp_path, capsys):
    path = tmp_path / "walk_lane.mpl"
    tiles_only().save(str(path))
    assert main(["build-transition", str(path), "walk", "lane", "--phase-window", "0", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["report"]
    assert report["phase_window"] == 0 and frames_in(report) == 1
    assert [o["name"] for o in report["orientations"]] == [f"walk>lane@{s}" for s in ("south", "east", "north", "west")]
