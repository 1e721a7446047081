"""The walk tile built from real Bandai Namco walk and turn takes: the
completeness properties (docs/technique.md, tiles step 4), checked from the library
arrays alone with NumPy and networkx, plus the canonical library motion."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import motionpatch
from motionpatch import _core
from tiles_fixtures import entry_exit_graph, real_db, real_tile, unpruned_tile  # noqa: F401 (fixtures)
from bvh_reference import quat_mul as _np_qmul, quat_rotate as _np_qrot  # NumPy oracle


def tile_of(lib):
    assert lib.patch_count == 1
    t = lib.patch(0)
    assert t.kind == "tile"
    return t


def test_tile_is_not_empty_and_every_entry_reaches_every_side(real_tile):
    lib, _ = real_tile
    t = tile_of(lib)
    assert len(t.entries) > 0 and len(t.entries) == len(t.exits)
    conns = t.connections
    side_of_exit = t.exits["side"][conns["exit"]]
    for e in range(len(t.entries)):
        sides = set(side_of_exit[conns["entry"] == e].tolist())
        assert sides == {0, 1, 2, 3}, f"entry {e} reaches only sides {sorted(sides)}"
    # Entries come from both sides of every grid line and the symmetric copies: all four sides hold some.
    assert set(t.entries["side"].tolist()) == {0, 1, 2, 3}


def test_portals_lie_on_their_side_and_partners_match(real_tile):
    lib, _ = real_tile
    t = tile_of(lib)
    size = t.size[0]
    for portals in (t.entries, t.exits):
        x, y, s = portals["x"], portals["y"], portals["side"]
        on = np.where(s == 0, np.abs(y), np.where(s == 1, np.abs(x - size), np.where(s == 2, np.abs(y - size), np.abs(x))))
        assert on.max() < 1e-5
    p = t.exits["partner"]
    assert (p >= 0).all()
    entries = t.entries[p]
    assert ((t.exits["side"] + 2) % 4 == entries["side"]).all()
    # Same boundary point seen from the neighbouring tile, same heading.
    shift = np.array([[0, size], [-size, 0], [0, -size], [size, 0]])[t.exits["side"]]
    np.testing.assert_allclose(t.exits["x"] + shift[:, 0], entries["x"], atol=1e-5)
    np.testing.assert_allclose(t.exits["y"] + shift[:, 1], entries["y"], atol=1e-5)
    np.testing.assert_allclose(np.cos(t.exits["heading"] - entries["heading"]), 1.0, atol=1e-6)


def test_samples_start_at_the_entry_end_at_the_exit_and_stay_inside(real_tile):
    lib, _ = real_tile
    t = tile_of(lib)
    size = t.size[0]
    s = t.samples
    report = motionpatch.build_report(lib)["params"]
    tol = report["inside_tolerance"] + 1e-4
    for c in t.connections:
        run = s[c["first_sample"]:c["first_sample"] + c["sample_count"]]
        assert len(run) >= 2
        e, x = t.entries[c["entry"]], t.exits[c["exit"]]
        assert np.hypot(run["x"][0] - e["x"], run["y"][0] - e["y"]) < 1e-4
        assert abs(np.cos(run["yaw"][0] - e["heading"]) - 1) < 1e-6
        # The exit crossing is one step past the last sample.
        step = np.hypot(run["x"][-1] - run["x"][-2], run["y"][-1] - run["y"][-2])
        assert np.hypot(run["x"][-1] - x["x"], run["y"][-1] - x["y"]) <= step + 0.1
        assert run["x"].min() >= -tol and run["x"].max() <= size + tol
        assert run["y"].min() >= -tol and run["y"].max() <= size + tol
        # Played frames are library frames; jumps are where frames are not consecutive.
        assert run["frame"].min() >= 0 and run["frame"].max() < lib.motion.frame_count
        assert c["jumps"] <= report["max_jumps"]


def test_edit_is_within_the_linear_model(real_tile):
    lib, _ = real_tile
    t = tile_of(lib)
    p = motionpatch.build_report(lib)["params"]
    c = t.connections
    assert np.hypot(c["edit_dx"], c["edit_dy"]).max() <= p["max_position_edit"] + 1e-5
    assert np.abs(c["edit_dyaw"]).max() <= p["max_heading_edit"] + 1e-5


def test_final_graph_is_strongly_connected_per_networkx(real_tile):
    import networkx as nx

    lib, _ = real_tile
    g = entry_exit_graph(tile_of(lib))
    assert nx.is_strongly_connected(g)
    assert motionpatch.check_library(lib)["check"]["components"] == 1


def test_tarjan_matches_networkx_on_the_unpruned_graph(unpruned_tile):
    import networkx as nx

    t = tile_of(unpruned_tile)
    g = entry_exit_graph(t)
    n = len(t.entries)
    index = {("n", i): i for i in range(n)} | {("x", j): n + j for j in range(len(t.exits))}
    offsets = [0]
    targets = []
    for v in range(len(index)):
        node = ("n", v) if v < n else ("x", v - n)
        targets += [index[w] for w in g.successors(node)]
        offsets.append(len(targets))
    comp, count = _core.strong_components(offsets, targets)
    ours = {}
    for v, c in enumerate(comp):
        ours.setdefault(int(c), set()).add(v)
    theirs = [{index[v] for v in s} for s in nx.strongly_connected_components(g)]
    assert count == len(theirs)
    assert sorted(map(sorted, ours.values())) == sorted(map(sorted, theirs))


def networkx_pruning(n, exit_side, conn_entry, conn_exit):
    """Alternate the omni rule and the largest-SCC rule in Python (networkx);
    exit i's partner is entry i. Returns the alive pairs."""
    import networkx as nx

    alive = np.ones(n, bool)
    while True:
        changed = False
        live_c = alive[conn_entry] & alive[conn_exit]
        sides = np.zeros(n, int)
        np.bitwise_or.at(sides, conn_entry[live_c], 1 << exit_side[conn_exit[live_c]].astype(int))
        bad = alive & (sides != 15)
        if bad.any():
            alive &= ~bad
            changed = True
        live_c = alive[conn_entry] & alive[conn_exit]
        g = nx.DiGraph()
        g.add_nodes_from(("n", int(i)) for i in np.flatnonzero(alive))
        g.add_nodes_from(("x", int(i)) for i in np.flatnonzero(alive))
        g.add_edges_from((("n", int(a)), ("x", int(b))) for a, b in zip(conn_entry[live_c], conn_exit[live_c]))
        g.add_edges_from((("x", int(i)), ("n", int(i))) for i in np.flatnonzero(alive))
        if g.number_of_nodes():
            biggest = max(nx.strongly_connected_components(g), key=len)
            keep = np.array([("n", i) in biggest and ("x", i) in biggest for i in range(n)])
            if (alive & ~keep).any():
                alive &= keep
                changed = True
        if not changed:
            return alive


def test_pruning_matches_an_independent_networkx_pruning(real_tile):
    """The final tile with random connections deleted (so pruning has work to
    do): the builder's pruning and a networkx one keep the same pairs."""
    lib, _ = real_tile
    t = tile_of(lib)
    n = len(t.entries)
    assert len(t.exits["partner"]) == n and sorted(t.exits["partner"].tolist()) == list(range(n))
    # Re-index so exit i's partner is entry i, as the builder's graph has it.
    exit_of_pair = np.argsort(t.exits["partner"])
    pair_of_exit = np.empty(n, int)
    pair_of_exit[exit_of_pair] = np.arange(n)
    exit_side = t.exits["side"][exit_of_pair].astype(int)
    rng = np.random.default_rng(11)
    outcomes = set()
    for keep_fraction in (0.9, 0.6, 0.4, 0.25):
        mask = rng.random(len(t.connections)) < keep_fraction
        ce = t.connections["entry"][mask].astype(int)
        cx = pair_of_exit[t.connections["exit"][mask]]
        ours = _core.prune_for_completeness(n, exit_side.tolist(), ce.tolist(), cx.tolist())
        theirs = networkx_pruning(n, exit_side, ce, cx)
        assert (ours["pair_alive"] == theirs).all(), keep_fraction
        outcomes.add(int(theirs.sum()))
    assert len(outcomes) > 1  # the cases differ: some prune a little, some a lot


def test_unpruned_partners_are_index_aligned(unpruned_tile):
    t = tile_of(unpruned_tile)
    assert (t.exits["partner"] == np.arange(len(t.exits))).all()


def test_random_walk_has_no_dead_ends(real_tile):
    lib, _ = real_tile
    w = _core.random_walk(lib, 200_000, seed=7)
    assert w["transitions"] == 200_000 and w["dead_ends"] == 0
    assert w["distinct_tiles"] > 100  # it roams, it does not circle one cell
    for mask in (5, 10):  # planes of straight tiles
        if (tile_of(lib).complete_masks >> mask) & 1:
            assert _core.random_walk(lib, 20_000, seed=3, mask=mask)["dead_ends"] == 0


def test_tile_kinds_are_complete_for_their_open_sides(real_tile):
    lib, _ = real_tile
    t = tile_of(lib)
    e_side = t.entries["side"][t.connections["entry"]]
    x_side = t.exits["side"][t.connections["exit"]]
    for m in range(1, 16):
        valid = (((1 << e_side) & m) > 0) & (((1 << x_side) & m) > 0)
        assert (((t.connections["valid_masks"] >> m) & 1) == valid).all()
        open_entries = [e for e in range(len(t.entries)) if (1 << int(t.entries["side"][e])) & m]
        complete = all(valid[t.connections["entry"] == e].any() for e in open_entries)
        assert bool((t.complete_masks >> m) & 1) == complete, m
    # Omni completeness implies every kind with two or more open sides.
    for m in range(1, 16):
        if bin(m).count("1") >= 2:
            assert (t.complete_masks >> m) & 1


def test_library_round_trip(real_tile, tmp_path):
    lib, _ = real_tile
    path = tmp_path / "walk.mpl"
    lib.save(str(path))
    back = motionpatch.load_library(str(path))
    a, b = tile_of(lib), tile_of(back)
    for name in ("entries", "exits", "connections", "samples"):
        assert (getattr(a, name) == getattr(b, name)).all(), name
    assert a.complete_masks == b.complete_masks and a.name == b.name
    np.testing.assert_array_equal(lib.motion.rotations, back.motion.rotations)
    np.testing.assert_array_equal(lib.motion.root_offsets, back.motion.root_offsets)
    assert json.loads(back.build_info) == json.loads(lib.build_info)
    # The CLI check passes on the file.
    r = subprocess.run([sys.executable, "-m", "motionpatch", "check", str(path), "--random-walk", "10000", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["ok"] and out["tiles"][0]["random_walk"]["dead_ends"] == 0


def test_library_motion_is_canonical(real_tile):
    """Joint 0 + root offset + rest offsets put the pelvis over the ground
    origin with heading 0; the fold loses nothing on Bandai."""
    lib, db = real_tile
    m = lib.motion
    skel = m.skeleton
    pelvis = skel.pelvis
    chain = []
    j = pelvis
    while j >= 0:
        chain.insert(0, j)
        j = int(skel.parents[j])

    def qrot(q, v):
        w, x, y, z = q
        u = np.array([x, y, z])
        return v + 2 * np.cross(u, np.cross(u, v) + w * v)

    def qmul(a, b):
        w1, x1, y1, z1 = a
        w2, x2, y2, z2 = b
        return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])

    rot = np.asarray(m.rotations, float)
    off = np.asarray(m.root_offsets, float)
    rest = skel.offsets
    for f in range(0, m.frame_count, max(1, m.frame_count // 200)):
        q = rot[f, 0]
        p = off[f].copy()
        for j in chain[1:]:
            p = p + qrot(q, rest[j])
            q = qmul(q, rot[f, j])
        assert abs(p[0]) < 1e-4 and abs(p[1]) < 1e-4, (f, p)
        assert 0.6 < p[2] < 1.2
    # 0.1 mm: the sample's takes are rounded to 1e-3 degrees (fold error 18 um there, < 10 um on the full set)
    assert _core.fold_error(db) < 1e-4
    assert motionpatch.build_report(lib)["motion"]["fold_error_m"] < 1e-4


def _np_fk(parents, root_rot, root_pos, rot, offsets):
    """World positions (frames x joints x 3) from joint 0's world pose, local
    rotations (frames x joints x 4) and per-joint offsets (joints x 3, or
    frames x joints x 3)."""
    F, J = rot.shape[:2]
    offsets = np.broadcast_to(offsets, (F, J, 3))
    pos, wrot = np.zeros((F, J, 3)), np.zeros((F, J, 4))
    pos[:, 0], wrot[:, 0] = root_pos, root_rot
    for j in range(1, J):
        p = parents[j]
        pos[:, j] = pos[:, p] + _np_qrot(wrot[:, p], offsets[:, j])
        wrot[:, j] = _np_qmul(wrot[:, p], rot[:, j])
    return pos


def test_library_motion_keeps_every_world_pose_from_the_pelvis_down(real_tile):
    """Bandai's Hips OFFSET is the take's first capture position (metres from
    joint_Root in some takes, 2 cm off vertical in these); the library replaces it by a standing one (straight up, median pelvis height)
    and refolds joint 0's translation, so every joint from the pelvis down
    keeps its world position in every frame. Oracle: NumPy forward kinematics
    of the source frames (per-frame translations, Y-up to Z-up) against the
    library frames placed back on the ground path."""
    lib, db = real_tile
    m, skel = lib.motion, lib.motion.skeleton
    parents, pelvis = np.asarray(skel.parents), skel.pelvis
    assert pelvis > 0 and len(np.asarray(db.skeleton.offsets)) == len(parents)
    new_off = np.asarray(skel.offsets, float)[pelvis]
    assert 0.6 < np.linalg.norm(new_off) < 1.2 and np.hypot(new_off[0], new_off[2]) < 1e-3, new_off  # file Y up
    # Library frames are source frames in ascending order; match them by the
    # local rotations below joint 0 (stored bit for bit as float32; repeated
    # poses take the next unused frame).
    lrot = np.asarray(m.rotations, float)
    src_rot = np.asarray(db.local_rotations, float)
    key = {}
    for f in range(db.frame_count):
        key.setdefault(src_rot[f, 1:].astype(np.float32).tobytes(), []).append(f)
    frames, last = [], -1
    for i in range(m.frame_count):
        last = next(f for f in key[lrot[i, 1:].astype(np.float32).tobytes()] if f > last)
        frames.append(last)
    frames = np.array(frames)
    base = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0])  # +90 degrees about X: Y up to Z up
    src_t = np.asarray(db.local_translations, float)[frames]
    src_r = src_rot[frames]
    source = _np_fk(parents, _np_qmul(base, src_r[:, 0]), _np_qrot(base, src_t[:, 0]), src_r, src_t)
    g = _core.ground_path(db)
    yaw = np.asarray(g["yaw"], float)[frames]
    to_world = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)
    origin = np.stack([np.asarray(g["x"], float)[frames], np.asarray(g["y"], float)[frames], 0 * yaw], -1)
    root = np.asarray(m.root_offsets, float)
    library = _np_fk(parents, _np_qmul(to_world, lrot[:, 0]), _np_qrot(to_world, root) + origin, lrot,
                     np.asarray(skel.offsets, float))
    below = np.zeros(len(parents), bool)
    for j in range(len(parents)):
        below[j] = j == pelvis or (parents[j] >= 0 and below[parents[j]])
    err = np.linalg.norm(source[:, below] - library[:, below], axis=-1)
    assert err.max() < 1e-4, f"library world positions differ from the source by up to {err.max():.2e} m"
    # Joint 0 itself moved: it now stands near the floor under the pelvis.
    assert np.median(np.abs(library[:, 0, 2])) < 0.1


def test_heading_follows_the_walking_direction(real_db):
    """Pelvis heading (a body axis found from the data) against the travel
    direction over 1 s windows of the straight walk takes: within 15 degrees."""
    g = _core.ground_path(real_db)
    for source, first, count in real_db.takes:
        if "_walk_" not in source:
            continue
        x, y, yaw = g["x"][first:first + count], g["y"][first:first + count], g["yaw"][first:first + count]
        travel = np.arctan2(y[30:] - y[:-30], x[30:] - x[:-30])
        mean_yaw = np.angle(np.exp(1j * yaw[:-30]) + np.exp(1j * yaw[30:]))
        diff = np.degrees(np.abs(np.angle(np.exp(1j * (travel - mean_yaw)))))
        assert np.median(diff) < 15, source
