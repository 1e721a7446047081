"""build-transition on capture unlike the Bandai 30 fps walk it was made on
(issue 15 follow-up): a library retargeted onto a CMU skeleton (31 joints,
another scale and rest pose; the walk and the run lanes retargeted the same
way, as tests/retarget does) and a library resampled to 60 fps. Each must
give complete transitions both ways and a layout walk | transition | run
lane | transition | walk that a random walk of the runtime's moves crosses
without dead ends and a goal crowd crosses to its goal. Marked slow (two
walk tiles, two run lanes and two transition builds: a minute or two)."""
from __future__ import annotations

from pathlib import Path

import pytest

import motionpatch as mp
from motionpatch import retargeting as rt
from motionpatch.props import merge_into
from motionpatch.transitions import build_transition
from transition_fixtures import assert_crowd_crosses_walk_run_walk

pytestmark = pytest.mark.slow

WALK_FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")
CMU = "cmu_motionbuilder_fairmotion/01_01.bvh"


def takes(mocap_dir: Path):
    """The sample's normal walk and turn takes (enough for an omni tile) and the full set's normal runs."""
    base = Path(mp.sample_mocap_dir()) / "bandai_namco" / "dataset-2"
    walks = [str(p) for f in WALK_FOLDERS for p in mp.take_files(base / f, "*_normal_*.bvh")]
    runs = [str(p) for p in mp.take_files(Path(mocap_dir) / "bandai_namco/dataset-2/run", "*_normal_*.bvh")]
    if len(runs) < 40 or not (Path(mocap_dir) / CMU).exists():
        pytest.skip("needs the full set's Bandai Namco normal run takes and CMU 01_01")
    return walks, runs


@pytest.fixture(scope="module", params=["cmu", "fps60"])
def unseen(request, mocap_dir):
    """(kind, library with walk, run and walk>run@*, transition report, build keywords)."""
    walks, runs = takes(mocap_dir)
    kw = {"to": rt.target_from_bvh(Path(mocap_dir) / CMU)} if request.param == "cmu" else {"fps": 60.0}
    walk = mp.build_tile(walks, 1.6, **kw)
    run = mp.build_tile(runs, 1.6, name="run", motion_type="run", allow_unusable=True, **kw)
    lib, report = build_transition(merge_into(walk, run), "walk", "run")
    return request.param, lib, report, kw


def test_the_library_is_the_unseen_one(unseen):
    kind, lib, _, kw = unseen
    if kind == "cmu":
        assert list(lib.motion.joint_names) == list(kw["to"].joint_names) and len(lib.motion.joint_names) == 31
    else:
        assert lib.motion.fps == pytest.approx(60.0)
    assert [lib.patch(k).name for k in range(lib.patch_count)] == \
        ["walk", "run"] + [f"walk>run@{s}" for s in ("south", "east", "north", "west")]


def test_transitions_are_complete_both_ways(unseen):
    _, lib, report, _ = unseen
    for o in report["orientations"]:
        there, back = o["walk_to_run"], o["run_to_walk"]
        assert there["connections"] > 0 and there["entries_kept"] > 0
        assert back["connections"] > 0 and back["entries_kept"] == back["entries_available"]
        t = next(lib.patch(k) for k in range(lib.patch_count) if lib.patch(k).name == o["name"])
        # Every entry kept has a way out, through the opposite side.
        conns, entries, exits = t.connections, t.entries, t.exits
        assert set(conns["entry"].tolist()) == set(range(len(entries)))
        assert ((exits["side"][conns["exit"]] + 2) % 4 == entries["side"][conns["entry"]]).all()


def test_a_crowd_crosses_walk_run_walk(unseen):
    _, lib, _, _ = unseen
    assert_crowd_crosses_walk_run_walk(lib)
