"""Fixtures of the crowd room: a synthetic library (straight lines, quarter
turns and U-turns on a 10-joint stick figure; mirrors
native/tests/runtime_synthetic.h) and a real walking tile built from the
Bandai Namco walk and turn takes (session-scoped; built once)."""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import motionpatch as mp
from mocap_fixtures import mocap_root

JOINTS = [("root", -1, (0, 0, 0)), ("pelvis", 0, (0, 0, 0)), ("hip_l", 1, (0, 0.1, -0.05)),
          ("knee_l", 2, (0, 0, -0.42)), ("toe_l", 3, (0.1, 0, -0.42)), ("hip_r", 1, (0, -0.1, -0.05)),
          ("knee_r", 5, (0, 0, -0.42)), ("toe_r", 6, (0.1, 0, -0.42)), ("spine", 1, (0, 0, 0.25)),
          ("head", 8, (0, 0, 0.45))]


def _qy(a):
    return (math.cos(a / 2), 0.0, math.sin(a / 2), 0.0)


def synthetic_library(size: float = 1.6, pops: bool = True):
    F, period = 64, 32
    J = len(JOINTS)
    rot = np.zeros((F, J, 4), np.float32)
    rot[..., 0] = 1
    root = np.zeros((F, 3), np.float32)
    for f in range(F):
        ph = 2 * math.pi * f / period
        rot[f, 0] = _qy(0.05 * math.sin(2 * ph))
        rot[f, 2] = _qy(0.4 * math.sin(ph))
        rot[f, 3] = _qy(0.3 + 0.3 * math.cos(ph))
        rot[f, 5] = _qy(-0.4 * math.sin(ph))
        rot[f, 6] = _qy(0.3 - 0.3 * math.cos(ph))
        rot[f, 8] = _qy(0.1 * math.sin(ph))
        root[f, 2] = 0.9 + 0.02 * math.cos(2 * ph)
    pts = [size * 0.25, size * 0.5, size * 0.75]

    def place(s, a):
        return [(a, 0.0), (size, a), (size - a, size), (0.0, size - a)][s]

    inward = [math.pi / 2, math.pi, -math.pi / 2, 0.0]
    entries, exits = [], []
    for s in range(4):
        for a in range(3):
            x, y = place(s, pts[a])
            entries.append((s, -1, x, y, inward[s], 0, -1))
    for s in range(4):
        for a in range(3):
            x, y = place(s, pts[a])
            exits.append((s, -1, x, y, inward[s] + math.pi, 0, ((s + 2) % 4) * 3 + (2 - a)))
    h = [12345]

    def rnd():
        h[0] = (h[0] * 1664525 + 1013904223) % 2**32
        return h[0] >> 8

    step = 1.25 / 30
    samples, conns = [], []
    for e, en in enumerate(entries):
        for xi, ex in enumerate(exits):
            dx, dy = ex[2] - en[2], ex[3] - en[3]
            c, s = math.cos(en[4]), math.sin(en[4])
            fwd, left = dx * c + dy * s, -dx * s + dy * c
            turn = math.remainder(ex[4] - en[4], 2 * math.pi)
            line = abs(turn) < 1e-4
            if line:
                if abs(left) > 1e-4 or fwd <= 0:
                    continue
                length = fwd
            else:
                if abs(abs(turn) - math.pi) < 1e-4:
                    turn = math.pi if left > 0 else -math.pi
                sign = 1 if turn > 0 else -1
                R = sign * left / (1 - math.cos(turn))
                if R <= 0.05 or abs(R * math.sin(abs(turn)) - fwd) > 1e-3:
                    continue
                length = R * abs(turn)
            n = max(2, round(length / step))
            first = len(samples)
            frame = rnd() % period if pops else 0
            jumps = 0
            for i in range(n):
                u = length * i / n
                if line:
                    x, y, yaw = en[2] + c * u, en[3] + s * u, en[4]
                else:
                    a = u / R * sign
                    lf, ll = R * math.sin(abs(a)), sign * R * (1 - math.cos(a))
                    x, y, yaw = en[2] + c * lf - s * ll, en[3] + s * lf + c * ll, en[4] + a
                if line and pops and i == n // 2:
                    frame = rnd() % period
                    jumps += 1
                samples.append((frame, x, y, yaw))
                frame = (frame + 1) % F
            conns.append((e, xi, first, n, jumps, 0, 0, 0, 0xFFFF))

    def structured(rows, dtype):
        a = np.zeros(len(rows), dtype)
        for k, name in enumerate(dtype.names):
            a[name] = [r[k] for r in rows]
        return a

    patch = mp.Patch(name="synthetic_walk", kind="tile", motion_type="walk", size=[size, size, 2.0],
                     complete_masks=0xFFFE, entries=structured(entries, mp.PORTAL_DTYPE),
                     exits=structured(exits, mp.PORTAL_DTYPE), connections=structured(conns, mp.CONNECTION_DTYPE),
                     samples=structured(samples, mp.SAMPLE_DTYPE))
    names = [j[0] for j in JOINTS]
    parents = [j[1] for j in JOINTS]
    offsets = np.array([j[2] for j in JOINTS], float)
    return mp.Library.from_arrays(names, parents, offsets, 30.0, rot, root, [patch], "synthetic crowd test library")


@pytest.fixture(scope="session")
def synthetic_lib():
    return synthetic_library()


WALK_FOLDERS = ("walk", "walk-turn-left", "walk-turn-right")


@pytest.fixture(scope="session")
def walk_tile_library(tmp_path_factory):
    """A real 1.6 m walking tile from the Bandai Namco walk and turn takes."""
    root = mocap_root() / "bandai_namco" / "dataset-2"  # the full set, else the embedded sample
    cached = os.environ.get("MOTIONPATCH_CROWD_TEST_LIBRARY")
    if cached and Path(cached).is_file():
        return mp.load_library(cached)
    files = [str(p) for sub in WALK_FOLDERS for p in mp.take_files(root / sub, "*_normal_*.bvh")]
    db = mp.load_bvh(files, scale=0.01)
    lib = mp.build_tile(db, threads=2)
    tile = lib.patch(0)
    if not len(tile.entries) or not (tile.complete_masks >> 15) & 1:
        pytest.fail(f"the tile builder made no usable walking tile from {len(files)} Bandai takes ({tile}); "
                    "the crowd tests need a real omni tile")
    return lib
