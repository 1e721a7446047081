"""Placement geometry of a prop patch on a tiled floor, against a NumPy oracle
of which tile connections pass through the placed patch box."""
from __future__ import annotations

import math

import numpy as np
import pytest

import motionpatch as mp


def tile_patch(size=1.6, n=12, seed=3):
    rng = np.random.default_rng(seed)
    ent, ext = [], []
    for side in range(4):
        for t in rng.uniform(0.1, size - 0.1, n):
            x, y, h = [(t, 0.0, math.pi / 2), (size, t, math.pi), (size - t, size, -math.pi / 2), (0.0, size - t, 0.0)][side]
            ent.append((side, -1, x, y, h, 0, -1))
            ext.append((side, -1, x, y, h + math.pi, 0, len(ent) - 1))
    ent = np.array(ent, dtype=mp.PORTAL_DTYPE)
    ext = np.array(ext, dtype=mp.PORTAL_DTYPE)
    conns, samples = [], []
    for e in range(len(ent)):
        for x in rng.choice(len(ext), 6, replace=False):
            a, b = np.array([ent[e]["x"], ent[e]["y"]]), np.array([ext[x]["x"], ext[x]["y"]])
            k = max(2, int(np.linalg.norm(b - a) / 0.05))
            first = len(samples)
            samples += [(0, *(a + u * (b - a)), 0.0) for u in np.linspace(0, 1, k, endpoint=False)]
            conns.append((e, x, first, k, 0, 0, 0, 0, 0xFFFF))
    return mp.Patch("t", "tile", "walk", [size, size, 0], 0xF, 0x8000, ent, ext,
                    np.array(conns, dtype=mp.CONNECTION_DTYPE), np.array(samples, dtype=mp.SAMPLE_DTYPE))


def prop_patch(sx=1.0, sy=0.6):
    e = np.array([(4, 3, 0.0, 0.3, 0.0, 0, -1)], dtype=mp.PORTAL_DTYPE)
    x = np.array([(4, 1, sx, 0.3, 0.0, 0, -1)], dtype=mp.PORTAL_DTYPE)
    return mp.Patch("p", "prop", "box", [sx, sy, 0.5], 0xA, 0, e, x, np.zeros(0, mp.CONNECTION_DTYPE),
                    np.zeros(0, mp.SAMPLE_DTYPE))


@pytest.mark.parametrize("x, y, yaw", [(3.3, 2.9, 0.0), (4.0, 4.1, 0.7), (2.2, 5.0, -2.0)])
def test_blocked_connections_match_numpy(x, y, yaw):
    tile, prop = tile_patch(), prop_patch()
    r = mp._core.props.place_prop(tile, prop, x, y, yaw, 1.6, cols=6, rows=6)
    got = set(zip(*r["blocked"]))
    c, s = math.cos(yaw), math.sin(yaw)
    samples, conns = tile.samples, tile.connections
    want = set()
    for row in range(6):
        for col in range(6):
            X = col * 1.6 + samples["x"] - x
            Y = row * 1.6 + samples["y"] - y
            u, v = c * X + s * Y, -s * X + c * Y
            inside = (u >= 0) & (u <= 1.0) & (v >= 0) & (v <= 0.6)
            for k, cn in enumerate(conns):
                if inside[cn["first_sample"]:cn["first_sample"] + cn["sample_count"]].any():
                    want.add((row * 6 + col, k))
    assert got == want
    assert len(want) > 0


def test_far_away_placement_blocks_nothing():
    r = mp._core.props.place_prop(tile_patch(), prop_patch(), 50.0, 50.0, 0.3, 1.6, cols=6, rows=6)
    assert r["blocked"] == ([], []) and r["pairs"] == [] and r["cells_touched"] == 0


def test_facing_pairs_point_at_each_other():
    tile, prop = tile_patch(), prop_patch()
    r = mp._core.props.place_prop(tile, prop, 3.3, 2.9, 0.0, 1.6, cols=6, rows=6, reach=1.0)
    assert r["pairs"]
    for cell, into, tp, pp, dist, turn in r["pairs"]:
        assert dist <= 1.0 + 1e-6 and turn <= math.pi / 2 + 1e-6
