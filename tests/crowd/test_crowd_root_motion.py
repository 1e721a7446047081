"""A floor-reference root (Bandai's joint_Root: joint 0 above the pelvis,
near the floor) follows the character in the crowd output: under the pelvis,
turned with the heading, without jumps; textures carry the same joint 0 and
the plot draws the pelvis path (issue 11 B, item 8). Oracle: NumPy forward
kinematics of `motionpatch simulate --out`."""
from __future__ import annotations

import json

import numpy as np
import pytest

from crowd_fixtures import walk_tile_library  # noqa: F401  (fixture)
from motionpatch.cli import main
from test_crowd_export import read_exr_channels
from test_crowd_runtime import pelvis_chain, pelvis_pose, quat_rotate


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def simulated(walk_tile_library, tmp_path_factory, monkeypatch_module):
    lib = walk_tile_library
    if lib.motion.skeleton.pelvis == 0:
        pytest.skip("the walk tile's skeleton has no root above the pelvis")
    d = tmp_path_factory.mktemp("root")
    lib_path, layout = d / "walk.mpl", d / "layout.json"
    lib.save(str(lib_path))
    layout.write_text(json.dumps({"rows": ["......"] * 5}))
    plotted = {}
    import motionpatch.crowd_plot as crowd_plot

    def capture(layout_, cell, paths, path, **kw):
        plotted["paths"] = np.array(paths)
    monkeypatch_module.setattr(crowd_plot, "plot_paths", capture)
    assert main(["simulate", "--library", str(lib_path), "--layout", str(layout), "--characters", "6",
                 "--seconds", "12", "--seed", "3", "--out", str(d / "crowd.npz"), "--exr", str(d / "tex"),
                 "--plot", str(d / "paths.png")]) == 0
    z = np.load(d / "crowd.npz")
    rot, root = z["rotations"].astype(np.float64), z["root_positions"].astype(np.float64)
    chain = pelvis_chain(lib)
    pel_rot, pel_pos = pelvis_pose(rot[:, :, 0], root, np.moveaxis(rot, 2, 0), z["offsets"].astype(np.float64), chain)
    return {"lib": lib, "rot": rot, "root": root, "pelvis": pel_pos, "pelvis_rot": pel_rot, "dir": d,
            "plotted": plotted}


@pytest.fixture(scope="module")
def monkeypatch_module():
    m = pytest.MonkeyPatch()
    yield m
    m.undo()


def test_root_stands_under_the_pelvis_without_jumps(simulated):
    root, pelvis = simulated["root"], simulated["pelvis"]
    ground_gap = np.linalg.norm(root[..., :2] - pelvis[..., :2], axis=-1)
    assert ground_gap.max() < 0.03, f"joint 0 is up to {ground_gap.max():.2f} m from the pelvis ground projection"
    assert np.abs(root[..., 2]).max() < 0.2, "joint 0 leaves the floor"
    step = np.linalg.norm(np.diff(root, axis=1), axis=-1)
    assert step.max() < 0.15, f"joint 0 jumps {step.max():.2f} m between frames"


def test_root_turns_with_the_heading(simulated):
    rot, pelvis = simulated["rot"], simulated["pelvis"]
    # The reference joint's forward (file +Z, which the Bandai takes walk along)
    forward = quat_rotate(rot[:, :, 0], np.broadcast_to([0.0, 0.0, 1.0], rot.shape[:2] + (3,)))
    yaw = np.arctan2(forward[..., 1], forward[..., 0])
    travel = pelvis[:, 10:, :2] - pelvis[:, :-10, :2]
    moving = np.linalg.norm(travel, axis=-1) * 3.0 > 0.5  # 10 frames at 30 fps
    travel_yaw = np.arctan2(travel[..., 1], travel[..., 0])
    gap = np.abs(wrap(yaw[:, 5:-5] - travel_yaw))[moving]
    assert moving.sum() > 100
    assert np.degrees(np.median(gap)) < 25, "joint 0 does not face the way the character walks"
    assert np.degrees(np.abs(wrap(np.diff(yaw, axis=1))).max()) < 25, "joint 0's heading jumps"


def test_textures_and_plot_use_the_same_paths(simulated):
    _, ch = read_exr_channels(simulated["dir"] / "tex" / "positions.exr")
    root = simulated["root"]
    tex = np.stack([ch["R"], ch["G"], ch["B"]], -1)  # frames x characters x 3
    np.testing.assert_allclose(tex.transpose(1, 0, 2), root, atol=1e-6)
    np.testing.assert_allclose(simulated["plotted"]["paths"], simulated["pelvis"], atol=1e-4)


def heading_figures(simulated, half: int = 5):
    """Joint 0's heading vs the travel direction (chord of 2 * half frames,
    centred) and its frame-to-frame yaw steps, in degrees. Joint 0's forward
    axis is found from the output itself: the mean travel direction seen in
    joint 0's frame while moving."""
    rot, pelvis = simulated["rot"], simulated["pelvis"]
    r0 = rot[:, half:-half, 0]
    travel = pelvis[:, 2 * half:, :2] - pelvis[:, :-2 * half, :2]
    fps = float(simulated["lib"].motion.fps)
    moving = np.linalg.norm(travel, axis=-1) * fps / (2 * half) > 0.5
    t3 = np.concatenate([travel, np.zeros(travel.shape[:-1] + (1,))], -1)
    t3 /= np.maximum(np.linalg.norm(t3, axis=-1, keepdims=True), 1e-9)
    axis = quat_rotate(r0 * np.array([1, -1, -1, -1]), t3)[moving].mean(0)
    axis /= np.linalg.norm(axis)
    forward = quat_rotate(rot[:, :, 0], np.broadcast_to(axis, rot.shape[:2] + (3,)))
    yaw = np.arctan2(forward[..., 1], forward[..., 0])
    gap = np.degrees(np.abs(wrap(yaw[:, half:-half] - np.arctan2(travel[..., 1], travel[..., 0]))))[moving]
    step = np.degrees(np.abs(wrap(np.diff(yaw, axis=1))))
    bend = np.degrees(np.abs(np.diff(np.unwrap(yaw, axis=1), 2, axis=1)))
    return {"moving": int(moving.sum()), "median": float(np.median(gap)), "p95": float(np.percentile(gap, 95)),
            "step_max": float(step.max()), "bend_p95": float(np.percentile(bend, 95))}


def test_root_heading_follows_the_travel_without_the_pelvis_sway(simulated):
    # Played from the pelvis heading, joint 0 swayed with every stride
    # (docs/runtime.md). Smoothed in source time, the sway is gone: measured
    # against the pelvis's own heading in the same output (the raw heading the
    # smoothing replaces), so the bounds hold for any library, not one take set.
    # Full Bandai set, seed 3: joint 0 8 deg median gap, bend p95 0.32 deg/f^2,
    # steps up to 5-9 deg; the pelvis 10-12 deg, 1.1-1.2 deg/f^2, 11 deg.
    h = heading_figures(simulated)
    raw = dict(simulated, rot=simulated["rot"].copy())
    raw["rot"][:, :, 0] = simulated["pelvis_rot"]
    p = heading_figures(raw)
    print("joint 0", h, "pelvis", p)
    assert h["moving"] > 1000
    assert h["median"] < p["median"], (h, p)
    assert h["p95"] < 50, h
    assert h["bend_p95"] < 0.5 * p["bend_p95"], (h, p)
    assert h["step_max"] < 0.9 * p["step_max"], (h, p)
