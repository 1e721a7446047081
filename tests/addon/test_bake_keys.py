"""bake_keys (no bpy): kept keys reproduce the curve within the tolerance, and
hermite_evaluate is what the Bezier keys of hermite_handles draw (oracle: the
cubic Bezier of each key pair's points and handles, solved for time)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location(
    "bake_keys", Path(__file__).resolve().parents[2] / "blender_addon" / "bake_keys.py")
bake_keys = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bake_keys)


def _curves():
    rng = np.random.default_rng(7)
    t = np.arange(240)
    smooth = np.sin(t / 9.0)[None] * np.array([[1.0], [0.2]])
    steps = np.where(t < 100, 0.0, 0.3)[None] * np.exp(-np.maximum(t - 100, 0) / 6.0)[None]
    walk = np.cumsum(rng.normal(size=(2, t.size)), axis=1) * 0.01
    return np.concatenate((smooth, steps, walk))


def _bezier_oracle(values, slope, keep):
    """Evaluate each key pair's cubic Bezier (points + hermite_handles) at
    every whole frame, solving x(u) = frame by bisection (independent of the
    Hermite form hermite_evaluate uses)."""
    rows, t, left, right = bake_keys.hermite_handles(values, slope, keep)
    out = np.full(values.shape, np.nan)
    for i in range(len(rows) - 1):
        if rows[i + 1] != rows[i]:
            continue
        p0 = np.array([t[i], values[rows[i], t[i]]])
        p1, p2 = right[i], left[i + 1]
        p3 = np.array([t[i + 1], values[rows[i], t[i + 1]]])
        for f in range(t[i], t[i + 1] + 1):
            lo, hi = 0.0, 1.0
            for _ in range(60):
                u = (lo + hi) / 2
                x = (1 - u) ** 3 * p0[0] + 3 * (1 - u) ** 2 * u * p1[0] + 3 * (1 - u) * u * u * p2[0] + u ** 3 * p3[0]
                lo, hi = (u, hi) if x < f else (lo, u)
            u = (lo + hi) / 2
            out[rows[i], f] = ((1 - u) ** 3 * p0[1] + 3 * (1 - u) ** 2 * u * p1[1] + 3 * (1 - u) * u * u * p2[1]
                               + u ** 3 * p3[1])
    return out


def test_hermite_evaluate_is_what_the_bezier_keys_draw():
    values = _curves()
    tol = np.array([0.01, 0.001, 0.005, 0.02, 0.0])
    slope = bake_keys.slopes(values)
    keep = bake_keys.cubic_keys(values, slope, tol)
    played = bake_keys.hermite_evaluate(values, slope, keep)
    assert np.array_equal(played[keep], values[keep])
    assert np.all(np.abs(played - values).max(axis=1) <= tol + 1e-12)
    assert keep[:4].sum() < 0.6 * keep[:4].size and keep[4].all()  # thinned, except tolerance 0
    oracle = _bezier_oracle(values, slope, keep)
    assert np.allclose(played, oracle, atol=1e-9), np.abs(played - oracle).max()


def test_flat_stretches_between_must_keys_get_no_keys():
    """A junction-correction-like curve: two decaying bumps on a flat line.
    With the flat stretches' edges as `must` keys nothing is keyed inside
    them, and the curve still stays within the tolerance."""
    v = np.zeros(300)
    for t0 in (40, 200):
        v[t0:t0 + 12] = 0.08 * np.exp(-np.arange(12) / 3.0)
    values = v[None]
    flat = np.abs(values) == 0
    must = np.zeros_like(flat)
    edge = flat[:, 1:] != flat[:, :-1]
    must[:, 1:] |= edge
    must[:, :-1] |= edge
    slope = bake_keys.slopes(values)
    keep = bake_keys.cubic_keys(values, slope, 0.002, must)
    assert np.all(keep[must])
    inside = flat & ~must
    inside[:, [0, -1]] = False  # the ends are always keys
    assert not keep[inside].any()
    assert np.abs(bake_keys.hermite_evaluate(values, slope, keep) - values).max() <= 0.002
    assert keep.sum() < 30, keep.sum()


def _halving_keys(v, s, tol):
    """Reference: the bisection that splits every failing interval at its
    middle frame (plain Python, one curve)."""
    keep = {0, len(v) - 1}
    todo = [(0, len(v) - 1)]
    while todo:
        a, b = todo.pop()
        if b - a < 2:
            continue
        h = b - a
        u = (np.arange(a + 1, b) - a) / h
        cubic = ((2 * u ** 3 - 3 * u ** 2 + 1) * v[a] + (u ** 3 - 2 * u ** 2 + u) * h * s[a]
                 + (-2 * u ** 3 + 3 * u ** 2) * v[b] + (u ** 3 - u ** 2) * h * s[b])
        if np.abs(v[a + 1:b] - cubic).max() > tol:
            m = (a + b) // 2
            keep.add(m)
            todo += [(a, m), (m, b)]
    return len(keep)


def test_intervals_split_where_the_cubic_strays_most():
    """Junction-like decays at frames that are not an interval's middle:
    splitting at the worst frame needs fewer keys than halving (the old
    rule), and every sample stays within the tolerance."""
    t = np.arange(400)
    values = np.stack([np.where(t < t0, 0.0, 0.05) * np.exp(-np.maximum(t - t0, 0) / 7.0)
                       + 0.02 * np.sin(t / 23.0) for t0 in (37, 113, 251, 290)])
    slope = bake_keys.slopes(values)
    keep = bake_keys.cubic_keys(values, slope, 0.001)
    assert np.abs(bake_keys.hermite_evaluate(values, slope, keep) - values).max() <= 0.001
    halving = sum(_halving_keys(v, s, 0.001) for v, s in zip(values, slope))
    assert keep.sum() < 0.95 * halving, (keep.sum(), halving)
