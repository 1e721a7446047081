"""Tiny synthetic cases with known answers: straight-line walking (entries only
on the two sides the walkers cross, and the omni rule removes everything),
Tarjan against networkx on random graphs, bad parameters."""
from __future__ import annotations

import json

import numpy as np
import pytest

import motionpatch
from motionpatch import _core
from tiles_fixtures import straight_walk_database


def test_straight_walking_gives_entries_on_two_opposite_sides_only(tmp_path):
    db = straight_walk_database(tmp_path)
    g = _core.ground_path(db)
    # The learned forward axis makes the heading the walking direction (+X or -X).
    first = db.takes[0][1]
    assert abs(np.cos(g["yaw"][first]) - 1) < 1e-3
    lib = motionpatch.build_tile(db, 1.6, scale=1.0, symmetry=False, grid_offsets=1, require_omni=False,
                                 keep_largest_scc=False, allow_unusable=True)
    t = lib.patch(0)
    sides = set(t.entries["side"].tolist())
    assert sides == {1, 3}  # east and west: the walkers only cross x = const lines
    # Walkers going +X enter through the west side heading 0; -X enter through the east heading pi.
    west = t.entries["side"] == 3
    np.testing.assert_allclose(np.cos(t.entries["heading"][west]), 1.0, atol=1e-3)
    np.testing.assert_allclose(np.cos(t.entries["heading"][~west]), -1.0, atol=1e-3)
    # Every connection goes straight across: west entries exit east and vice versa.
    c = t.connections
    assert len(c) > 0
    assert ((t.entries["side"][c["entry"]] + 2) % 4 == t.exits["side"][c["exit"]]).all()


def test_straight_walking_is_pruned_away_by_the_omni_rule(tmp_path):
    db = straight_walk_database(tmp_path)
    for symmetry in (False, True):
        lib = motionpatch.build_tile(db, 1.6, scale=1.0, symmetry=symmetry, grid_offsets=1, allow_unusable=True,
                                     family="omni")
        counts = motionpatch.build_report(lib)["counts"]
        assert counts["entries"] == 0 and counts["connections"] == 0
        assert counts["removed_by_omni"] == counts["entries_before_pruning"] > 0
        assert lib.patch(0).complete_masks == 0


def test_straight_walking_makes_straight_lanes_by_default(tmp_path):
    """The default family falls back to lanes when the omni rule keeps
    nothing: straight walkers make straight lanes (no U-turns: one network
    per direction), along one axis, or both with the rotated copies."""
    db = straight_walk_database(tmp_path)
    for symmetry, sides in ((False, {1, 3}), (True, {0, 1, 2, 3})):
        lib = motionpatch.build_tile(db, 1.6, scale=1.0, symmetry=symmetry, grid_offsets=1, allow_unusable=True)
        t = lib.patch(0)
        assert motionpatch.build_report(lib)["counts"]["family"] == "straight lanes"
        assert set(t.entries["side"].tolist()) == sides
        assert ((t.entries["side"][t.connections["entry"]] + 2) % 4 == t.exits["side"][t.connections["exit"]]).all()
        check = motionpatch._core.check_tile(lib, 0, 0.1)
        assert check["ok"] and check["lanes"] and check["components"] == len(sides)


def test_tarjan_matches_networkx_on_random_graphs():
    import networkx as nx

    rng = np.random.default_rng(5)
    for trial in range(30):
        n = int(rng.integers(1, 60))
        m = int(rng.integers(0, 3 * n))
        edges = rng.integers(0, n, size=(m, 2))
        g = nx.DiGraph()
        g.add_nodes_from(range(n))
        g.add_edges_from(map(tuple, edges))
        offsets, targets = [0], []
        for v in range(n):
            targets += list(g.successors(v))
            offsets.append(len(targets))
        comp, count = _core.strong_components(offsets, targets)
        groups = {}
        for v, c in enumerate(comp):
            groups.setdefault(int(c), set()).add(v)
        theirs = list(nx.strongly_connected_components(g))
        assert count == len(theirs)
        assert sorted(map(sorted, groups.values())) == sorted(map(sorted, theirs))


def test_a_long_chain_does_not_overflow_the_stack():
    n = 200_000
    offsets = list(range(n)) + [n]  # v -> v + 1, and the last back to 0
    targets = [(v + 1) % n for v in range(n)]
    comp, count = _core.strong_components(offsets, targets)
    assert count == 1


def test_bad_parameters_are_refused(tmp_path):
    db = straight_walk_database(tmp_path)
    with pytest.raises(motionpatch.MotionPatchError, match="size"):
        motionpatch.build_tile(db, -1.0, scale=1.0)
    with pytest.raises(motionpatch.MotionPatchError, match="grid_offsets"):
        motionpatch.build_tile(db, 1.6, scale=1.0, grid_offsets=0)
    with pytest.raises(motionpatch.MotionPatchError, match="metres"):
        _core.build_tile(db.scaled(100.0))


def test_check_rejects_a_library_without_tiles(tmp_path):
    lib = motionpatch.Library()
    with pytest.raises(motionpatch.MotionPatchError):
        _core.random_walk(lib, 10)
