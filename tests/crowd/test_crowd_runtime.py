"""Crowd runtime: output contract, determinism, planning guarantees
(dead ends, forbidden cells, goals, repainting), avoidance and motion quality,
on the synthetic library and on a real walking tile built from Bandai Namco."""
from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

import motionpatch as mp
from crowd_fixtures import synthetic_lib, walk_tile_library  # noqa: F401  (fixtures)
from bvh_reference import quat_mul, quat_rotate  # NumPy oracle

Error = mp.MotionPatchError


def pelvis_chain(lib):
    """Joints below joint 0 down to the pelvis, top-down (empty when joint 0 is the pelvis)."""
    parents, chain = lib.motion.skeleton.parents, []
    j = lib.motion.skeleton.pelvis
    while j > 0:
        chain.insert(0, j)
        j = parents[j]
    return chain


def pelvis_pose(rot0, pos0, rotations, offsets, chain):
    """World (or library-frame) pelvis rotation and position from joint 0's pose and the chain's locals."""
    r, p = rot0, pos0
    for j in chain:
        p = p + quat_rotate(r, offsets[j])
        r = quat_mul(r, rotations[j])
    return r, p


def check_contract(lib, result, layout, cell_size):
    """Unsmoothed output (blend_halflife=0, foot locking off: it rewrites the
    legs, tests/test_crowd_foot_lock.py) must be the library motion placed
    by a tile instance and a root sample: local joints equal some library
    frame exactly (a floor-reference root's first chain joint excepted: it
    takes up joint 0's turn, docs/runtime.md), the pelvis differs from that
    frame's pelvis by a yaw only, and the pelvis height equals the frame's."""
    rot = np.asarray(lib.motion.rotations, np.float64)
    offs = np.asarray(lib.motion.root_offsets, np.float64)
    rest = np.asarray(result.offsets, np.float64)
    chain = pelvis_chain(lib)
    n, F, J, _ = result.rotations.shape
    assert result.rotations.dtype == np.float32 and result.root_positions.dtype == np.float32
    assert result.root_positions.shape == (n, F, 3)
    np.testing.assert_allclose(np.linalg.norm(result.rotations, axis=-1), 1.0, atol=1e-5)
    # Floor-reference root (joint 0 above the pelvis, near the floor): joint 0
    # follows the pelvis and the first chain joint takes up its turn.
    lib_p_all = pelvis_pose(rot[:, 0], offs, np.moveaxis(rot, 1, 0), rest, chain)[1]
    floor_root = bool(chain) and np.median(offs[:, 2]) < 0.25 * np.median(lib_p_all[:, 2])
    compared = [j for j in range(1, J) if not (floor_root and j == chain[0])]
    checked = 0
    for k in range(n):
        for f in range(0, F, 7):
            out = result.rotations[k, f].astype(np.float64)
            d = np.abs(np.abs(np.einsum("fjc,jc->fj", rot[:, compared], out[compared])) - 1).max(axis=1)
            frame = int(np.argmin(d))
            assert d[frame] < 1e-5, "local joint rotations are not a library frame"
            out_r, out_p = pelvis_pose(out[0], result.root_positions[k, f].astype(np.float64), out, rest, chain)
            lib_r, lib_p = pelvis_pose(rot[frame, 0], offs[frame], rot[frame], rest, chain)
            rel = quat_mul(out_r, lib_r * np.array([1, -1, -1, -1]))
            assert abs(rel[1]) < 1e-4 and abs(rel[2]) < 1e-4, "the pelvis differs from the library by more than a yaw"
            if not floor_root:  # joint 0 = yaw * library joint 0, at the library's height
                rel0 = quat_mul(out[0], rot[frame, 0] * np.array([1, -1, -1, -1]))
                assert abs(rel0[1]) < 1e-4 and abs(rel0[2]) < 1e-4, "joint 0 differs from the library by more than a yaw"
                assert abs(result.root_positions[k, f, 2] - offs[frame, 2]) < 1e-4
            assert abs(out_p[2] - lib_p[2]) < 1e-4
            checked += 1
    x0, y0 = layout.origin
    pos = result.root_positions.reshape(-1, 3)
    pelvis_free = np.abs(offs[:, :2]).max() < 1.0  # joint 0 near the body: it stays over the layout
    if pelvis_free:
        assert pos[:, 0].min() > x0 - 0.5 and pos[:, 0].max() < x0 + layout.width * cell_size + 0.5
    assert checked > 0


def test_output_contract_synthetic(synthetic_lib):
    layout = mp.Layout.grid(5, 4, origin=(2.0, -1.0))
    crowd = mp.Crowd(synthetic_lib, layout, characters=6, seed=3, blend_halflife=0.0, foot_lock=False)
    res = crowd.simulate(5.0)
    assert res.rotations.shape == (6, 150, 10, 4)
    assert res.fps == 30.0 and res.joint_names[0] == "root" and list(res.parents[:3]) == [-1, 0, 1]
    assert res.offsets.shape == (10, 3)
    check_contract(synthetic_lib, res, layout, 1.6)
    # continuing: frames follow on, root moves at walking speed
    res2 = crowd.step(30)
    assert res2.start_frame == 150
    step = np.linalg.norm(np.diff(res2.root_positions[:, :, :2], axis=1), axis=-1)
    assert step.max() < 0.08


def test_output_contract_real_tile(walk_tile_library):
    layout = mp.Layout.grid(6, 6)
    crowd = mp.Crowd(walk_tile_library, layout, characters=5, seed=2, blend_halflife=0.0, foot_lock=False)
    check_contract(walk_tile_library, crowd.simulate(4.0), layout, walk_tile_library.patch(0).size[0])


def test_caller_buffers_and_stats_only(synthetic_lib):
    crowd = mp.Crowd(synthetic_lib, mp.Layout.grid(4, 4), characters=3, seed=1)
    rot = np.zeros((3, 20, 10, 4), np.float32)
    root = np.zeros((3, 20, 3), np.float32)
    res = crowd.step(20, rotations=rot, root_positions=root)
    assert res.rotations is rot and np.abs(rot).sum() > 0
    with pytest.raises(Error, match="wrong shape"):
        crowd.step(10, rotations=rot, root_positions=root)
    with pytest.raises(Error, match="float32"):
        crowd.step(20, rotations=rot.astype(np.float64), root_positions=root)
    res = crowd.step(30, poses=False)
    assert res.rotations is None and res.stats["frames"] == 50


def test_determinism(walk_tile_library):
    layout = mp.Layout.grid(5, 5)

    def run(seed, threads=1):
        c = mp.Crowd(walk_tile_library, layout, characters=8, seed=seed, threads=threads)
        return c.simulate(6.0)

    a, b, c2, d = run(5), run(5), run(5, threads=2), run(6)
    assert a.rotations.tobytes() == b.rotations.tobytes()
    assert a.root_positions.tobytes() == b.root_positions.tobytes()
    assert a.rotations.tobytes() == c2.rotations.tobytes()
    assert a.stats["motion"] == c2.stats["motion"]
    assert a.root_positions.tobytes() != d.root_positions.tobytes()


def test_long_run_with_repainting_has_no_dead_ends(walk_tile_library):
    rng = np.random.default_rng(0)
    layout = mp.Layout.grid(7, 6)
    crowd = mp.Crowd(walk_tile_library, layout, characters=25, seed=9, measure=False)
    refused = 0
    for _ in range(24):
        crowd.step(150, poses=False)
        i, j = int(rng.integers(7)), int(rng.integers(6))
        kind = ["walkable", "forbidden", "empty"][int(rng.integers(3))]
        try:
            crowd.repaint(i, j, kind)
        except Error:
            refused += 1  # a layout the tile cannot serve: nothing changed
    s = crowd.stats
    assert s["dead_ends"] == 0
    assert s["frames"] == 24 * 150 and s["decisions"] > 25 * 24 * 150 / 300
    assert s["repaints"] + refused == 24


def test_forbidden_cells_never_planned_and_left_after_repaint(walk_tile_library):
    layout = mp.Layout.from_json({"rows": ["......",
                                           ".xx...",
                                           ".xx.x.",
                                           "......",
                                           "...x.."]})
    crowd = mp.Crowd(walk_tile_library, layout, characters=20, seed=4, measure=False)
    crowd.step(600, poses=False)
    s = crowd.stats
    assert s["forbidden_entries"] == 0 and s["forbidden_character_frames"] == 0
    # paint the row most characters are on as forbidden: they walk off it
    cells = crowd.character_cells()
    row = int(np.bincount(cells[:, 1]).argmax())
    on_row = int(np.sum(cells[:, 1] == row))
    for i in range(6):
        if layout.cell_type(i, row) == "walkable":
            crowd.repaint(i, row, "forbidden")
    crowd.step(30 * 15, poses=False)
    cells = crowd.character_cells()
    assert on_row > 0
    eff = crowd.cell_state()[:, :, 1]
    assert all(eff[j, i] == 1 for i, j in cells), "characters still on forbidden cells after 15 s"
    before = crowd.stats["forbidden_character_frames"]
    crowd.step(300, poses=False)
    assert crowd.stats["forbidden_character_frames"] == before


def tile_graph(layout):
    g = nx.Graph()
    for j in range(layout.height):
        for i in range(layout.width):
            if layout.cell_type(i, j) != "walkable":
                continue
            g.add_node((i, j))
            for di, dj in ((1, 0), (0, 1)):
                a, b = i + di, j + dj
                if a < layout.width and b < layout.height and layout.cell_type(a, b) == "walkable":
                    g.add_edge((i, j), (a, b))
    return g


def test_goal_behaviour_reaches_goal(walk_tile_library):
    layout = mp.Layout.from_json({"rows": [".......",
                                           ".xxxxx.",
                                           ".....x.",
                                           "xxxx.x.",
                                           "......."]})
    goal = (4, 2)
    start = (0, 4)
    # networkx oracle: the goal is reachable and how far it is at tile resolution
    hops = nx.shortest_path_length(tile_graph(layout), start, goal)
    crowd = mp.Crowd(walk_tile_library, layout, characters=6, seed=1, behaviour="goal", goal=goal,
                     spawn_cells=[start], measure=False)
    crowd.step(30 * 40, poses=False)
    s = crowd.stats
    assert s["goal_reached"] == 6
    assert s["forbidden_entries"] == 0
    # characters stay around the goal once there
    cells = crowd.character_cells()
    dist = [abs(i - goal[0]) + abs(j - goal[1]) for i, j in cells]
    assert max(dist) <= 3, (hops, cells)


def test_avoidance_reduces_close_encounters(synthetic_lib, walk_tile_library):
    for lib, size, n, factor in ((synthetic_lib, 5, 30, 0.3), (walk_tile_library, 5, 24, 0.9)):
        layout = mp.Layout.grid(size, size)
        on = mp.Crowd(lib, layout, characters=n, seed=11, measure=False).simulate(30, poses=False).stats
        off = mp.Crowd(lib, layout, characters=n, seed=11, avoidance_radius=0.0,
                       measure=False).simulate(30, poses=False).stats
        assert on["encounter_radius"] == off["encounter_radius"] == 0.4
        assert on["close_encounters"] < factor * off["close_encounters"], (on, off)
        assert on["min_distance"] >= off["min_distance"]


def test_motion_quality_on_real_tile(walk_tile_library):
    layout = mp.Layout.grid(8, 8)
    smooth = mp.Crowd(walk_tile_library, layout, characters=20, seed=2).simulate(20, poses=False).stats["motion"]
    raw = mp.Crowd(walk_tile_library, layout, characters=20, seed=2,
                   blend_halflife=0.0).simulate(20, poses=False).stats["motion"]
    assert smooth["junction_step"]["count"] > 100
    # goals of the crowd issue: junction pops and foot sliding within 1.5x the source
    assert smooth["junction_step_p95_ratio"] <= 1.5, smooth
    assert smooth["foot_sliding_ratio"] <= 1.5, smooth
    # and the smoothing is what gets there
    assert smooth["junction_accel"]["p95"] < raw["junction_accel"]["p95"]
    assert smooth["feet"] == ["Toes_L", "Toes_R"]


def test_bad_layouts_give_clear_errors(synthetic_lib):
    with pytest.raises(Error, match="unknown tile 'run'"):
        mp.Crowd(synthetic_lib, mp.Layout.grid(3, 3, tile="run"))
    with pytest.raises(Error, match="rectangular"):
        mp.Layout.from_json({"rows": ["...", ".."]})
    with pytest.raises(Error, match="no walkable cell"):
        mp.Layout.grid(3, 3, "forbidden")
    with pytest.raises(Error, match="no walkable cell"):
        mp.Layout.from_json({"rows": ["   ", "   "]})
    # goal cut off by forbidden cells all round
    ring = mp.Layout.from_json({"rows": [".....", ".xxx.", ".x.x.", ".xxx.", "....."]})
    with pytest.raises(Error, match="unreachable"):
        mp.Crowd(synthetic_lib, ring, behaviour="goal", goal=(2, 2))
    with pytest.raises(Error, match="goal unreachable"):
        mp.Crowd(synthetic_lib, ring, behaviour="goal", goal=(1, 1))
    with pytest.raises(Error, match="outside"):
        mp.Crowd(synthetic_lib, ring, behaviour="goal", goal=(9, 9))
    with pytest.raises(Error, match="needs goal"):
        mp.Crowd(synthetic_lib, ring, behaviour="goal")
    with pytest.raises(Error, match="no present neighbour"):
        mp.Crowd(synthetic_lib, mp.Layout.from_json({"rows": [". ."]}))
    with pytest.raises(Error, match="behaviour"):
        mp.Crowd(synthetic_lib, ring, behaviour="run")


def test_repaint_errors_change_nothing(synthetic_lib):
    layout = mp.Layout.grid(3, 1)
    crowd = mp.Crowd(synthetic_lib, layout, characters=1, seed=0)
    crowd.step(10)
    before = crowd.cell_state().copy()
    with pytest.raises(Error, match="no present neighbour|no walkable region"):
        crowd.repaint(1, 0, "empty")  # isolates cells 0 and 2 (or, if occupied, leaves no walkable route)
    assert np.array_equal(crowd.cell_state(), before)
    with pytest.raises(Error, match="outside"):
        crowd.repaint(5, 0, "walkable")
    with pytest.raises(Error, match="cell type"):
        crowd.repaint(0, 0, "lava")
