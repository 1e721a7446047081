"""The foot lock's start speed (FootLockParams::start_speed) as a Crowd
option and a `simulate` option (docs/runtime.md "Foot locking"): checked
with the key's name in the error, passed through to the runtime (the CLI
and the Python API give the same poses), and doing what it says: with no
gate (0) every planted ankle the leg can reach is held from the contact's
first frame, checked by an independent NumPy forward kinematics."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import motionpatch as mp
from motionpatch.cli import main
from motionpatch.crowd_playback import simulate_played
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401  (fixtures)
from test_crowd_foot_lock import contact_runs, world_positions


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf, 101.0, "fast"])
def test_bad_start_speed_is_refused_naming_the_key(synthetic_lib, value):
    with pytest.raises(mp.MotionPatchError, match="foot_lock_start_speed"):
        mp.Crowd(synthetic_lib, mp.Layout.grid(3, 3), characters=2, foot_lock_start_speed=value)


@pytest.mark.parametrize("value", ["-1", "nan", "101"])
def test_bad_start_speed_on_the_command_line_is_a_usage_error(tmp_path, capsys, synthetic_lib, value):
    synthetic_lib.save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["....", "....", "...."]}))
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json"),
              "--foot-lock-start-speed", value])
    assert e.value.code == 2 and "argument --foot-lock-start-speed: must be" in capsys.readouterr().err


def held_from_first_frame(lib, start_speed):
    """Per reachable ankle contact: how far the locked ankle moves from the
    contact's first frame (m), and whether the lock's output differs from
    the default's."""
    layout = mp.Layout.grid(6, 6)
    crowd = mp.Crowd(lib, layout, characters=20, seed=5, foot_lock_start_speed=start_speed)
    result, played = simulate_played(crowd, 8.0)
    offsets = np.asarray(crowd.offsets, np.float64)
    pos = world_positions(result.rotations, result.root_positions, crowd.parents, offsets)
    feet = crowd._core.foot_contacts()
    moved = []
    for leg, (hip, knee, ankle) in enumerate(feet["legs"]):
        length = np.linalg.norm(offsets[knee]) + np.linalg.norm(offsets[ankle])
        for k in range(played.shape[0]):
            for a, b in contact_runs(feet["contact"][played[k], leg]):
                if a == 0 or b - a < 3:
                    continue
                p = pos[k, a:b + 1, ankle]
                # In reach (else the goal is drawn in, docs/runtime.md): the held
                # point within 98 % of the leg from the hip all through the contact.
                if np.all(np.linalg.norm(p[0] - pos[k, a:b + 1, hip], axis=-1) <= 0.98 * length):
                    moved.append(float(np.linalg.norm(p - p[0], axis=-1).max()))
    return np.asarray(moved), result


def test_no_gate_holds_every_reachable_ankle_from_its_first_frame(walk_tile_library):
    moved_now, result_now = held_from_first_frame(walk_tile_library, 0.0)
    moved_gated, result_gated = held_from_first_frame(walk_tile_library, 1.0)
    assert len(moved_now) > 30 and len(moved_gated) > 30
    # No gate: held from the contact's first frame (< 1 mm all through).
    assert moved_now.max() < 0.001, np.sort(moved_now)[-5:]
    # The default gate lets some contacts start moving (their lock waits for
    # the shown ankle to slow), so the option reaches the runtime.
    assert not np.array_equal(result_now.rotations, result_gated.rotations)
    assert moved_gated.max() > 0.002


def test_command_line_passes_the_start_speed_through(tmp_path, walk_tile_library):
    lib_path = tmp_path / "walk.mpl"
    walk_tile_library.save(str(lib_path))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["......"] * 6}))
    out = tmp_path / "crowd.npz"
    assert main(["simulate", "--library", str(lib_path), "--layout", str(tmp_path / "layout.json"), "--characters",
                 "4", "--seconds", "3", "--seed", "2", "--foot-lock-start-speed", "0.25", "--out", str(out)]) == 0
    crowd = mp.Crowd(walk_tile_library, mp.Layout.grid(6, 6), characters=4, seed=2, foot_lock_start_speed=0.25)
    result = crowd.simulate(3.0)
    default = mp.Crowd(walk_tile_library, mp.Layout.grid(6, 6), characters=4, seed=2).simulate(3.0)
    with np.load(out) as data:
        assert np.array_equal(data["rotations"], result.rotations)
        assert not np.array_equal(data["rotations"], default.rotations)
