"""Bounds before allocation: CLI options checked (range, finite) with the
option's name, the Python API's counts checked before the core allocates, the
pose memory computed (and refused, saying the bytes) before any array exists;
every failure is one `motionpatch: error:` line (exit 1) or argparse's usage
error (exit 2), never a traceback."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

import motionpatch as mp
from motionpatch.cli import main
from motionpatch.crowd import MAX_CHARACTERS, available_memory, check_pose_memory
from crowd_fixtures import synthetic_lib, synthetic_library  # noqa: F401  (fixture)

Error = mp.MotionPatchError


@pytest.fixture
def world(tmp_path):
    synthetic_library().save(str(tmp_path / "lib.mpl"))
    (tmp_path / "layout.json").write_text(json.dumps({"rows": ["....", "....", "...."]}))
    return ["simulate", "--library", str(tmp_path / "lib.mpl"), "--layout", str(tmp_path / "layout.json")]


@pytest.mark.parametrize("option, value", [
    ("--characters", "1000000000"), ("--characters", "3000000000"), ("--characters", "1000000"), ("--characters", "0"),
    ("--characters", "2.5"), ("--seed", str(2 ** 65)), ("--seed", "-1"), ("--seconds", "1e9"),
    ("--seconds", "nan"), ("--seconds", "inf"), ("--seconds", "-1"), ("--threads", "0"),
    ("--threads", "100000000000"), ("--avoidance-radius", "nan"), ("--blend-halflife", "-0.1"),
    ("--stay-seconds", "inf"), ("--goal", "1 99999999999"),
])
def test_simulate_options_out_of_range_are_usage_errors(world, capsys, option, value):
    with pytest.raises(SystemExit) as e:
        main(world + [option, *value.split()])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: must be" in err and repr(value.split()[-1]) in err and "Traceback" not in err


@pytest.mark.parametrize("argv, option", [
    (["check", "x.mpl", "--seed", str(2 ** 64)], "--seed"),
    (["check", "x.mpl", "--random-walk", "-5"], "--random-walk"),
    (["check", "x.mpl", "--tolerance", "0"], "--tolerance"),
    (["build-tile", "x.bvh", "--out", "o.mpl", "--size", "nan"], "--size"),
    (["build-tile", "x.bvh", "--out", "o.mpl", "--grid-offsets", "9"], "--grid-offsets"),
    (["build-tile", "x.bvh", "--out", "o.mpl", "--max-jumps", "1e3"], "--max-jumps"),
    (["build-patch", "x.bvh", "--kind", "box", "--width", "-1"], "--width"),
])
def test_other_commands_check_their_numbers(capsys, argv, option):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and f"argument {option}: must be" in capsys.readouterr().err


def test_pose_memory_is_refused_before_anything_is_allocated(world, capsys):
    # the most characters for 1000 s of 10 joints: 1e5 x 30000 x 172 bytes = 516 GB of poses
    need = MAX_CHARACTERS * 30000 * (10 * 16 + 12)
    if need <= available_memory():
        pytest.skip("this machine has the memory for the poses")
    assert main(world + ["--characters", str(MAX_CHARACTERS), "--seconds", "1000", "--out", "never.npz"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"motionpatch: error: simulate --characters/--seconds: the poses of {MAX_CHARACTERS} characters")
    assert f"need {need} bytes" in err and "Traceback" not in err


def test_memory_check_says_the_bytes():
    need = 7 * 10 ** 15 * (3 * 16 + 12)
    with pytest.raises(Error, match=rf"step: the poses of 7 characters x {10 ** 15} frames x 3 joints need {need} bytes"):
        check_pose_memory(7, 10 ** 15, 3)
    assert check_pose_memory(7, 10, 3) == 7 * 10 * (3 * 16 + 12)


def test_crowd_api_counts_are_bounded_before_the_core(synthetic_lib):
    layout = mp.Layout.grid(3, 3)
    for kwargs, message in [({"characters": 10 ** 9}, rf"characters must be an integer in \[1, {MAX_CHARACTERS}\]"),
                            ({"characters": 3_000_000_000}, "characters must be an integer"),
                            ({"characters": "many"}, "characters must be an integer"),
                            ({"seed": 2 ** 65}, r"seed must be an integer in \[0, 18446744073709551615\]"),
                            ({"seed": -1}, "seed must be an integer"),
                            ({"threads": 0}, "threads must be an integer"),
                            ({"avoidance_radius": float("nan")}, "avoidance_radius must be a finite number"),
                            ({"blend_halflife": "slow"}, "blend_halflife must be a finite number")]:
        with pytest.raises(Error, match=message):
            mp.Crowd(synthetic_lib, layout, **kwargs)
    crowd = mp.Crowd(synthetic_lib, layout, characters=2, seed=2 ** 64 - 1)
    with pytest.raises(Error, match="seconds must be at most"):
        crowd.simulate(1e9)
    with pytest.raises(Error, match="seconds must be a finite number"):
        crowd.simulate(float("inf"))
    with pytest.raises(Error, match=r"frames must be an integer in \[0, 2147483647\]"):
        crowd.step(2 ** 40)
    with pytest.raises(Error, match="need .* bytes"):
        crowd.step(2 ** 31 - 1)  # 2 characters x 2^31 frames of poses: ~370 GB
    assert crowd.step(3).rotations.shape == (2, 3, 10, 4)


def test_cli_errors_are_one_line_and_exit_1(world, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"rows": [".", 5]}))
    argv = [sys.executable, "-m", "motionpatch"] + world[:4] + [str(bad)]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"motionpatch: error: {bad}: rows[1]: expected a string of legend characters, got a number (5)"
