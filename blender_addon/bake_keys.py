"""Which frames of a densely sampled curve need a key (no bpy).

`cubic_keys` keeps the keys it finds by bisection such that Bezier keys
with handles a third of the way to their neighbours along the curve's slope
(cubic Hermite interpolation, which is what Blender draws for such handles)
reproduce every sample within a tolerance: an interval whose samples stray
further from the cubic between its ends is split at the frame that strays
most, until every interval passes. All curves are processed together, level by level
(about log2(frames) NumPy passes over the samples), so a crowd's curves
cost no Python per key.
"""
from __future__ import annotations

import numpy as np


def slopes(values: np.ndarray) -> np.ndarray:
    """Per-frame derivative (value per frame) of (curves, frames) samples:
    the harmonic mean of the differences on either side (van Leer's
    limiter: second order where the curve is smooth, 0 at a turning point,
    and beside a jump the small side, so a junction's step does not bend
    the curve before it); one-sided at the ends."""
    v = np.asarray(values, dtype=np.float64)
    out = np.zeros_like(v)
    if v.shape[1] < 2:
        return out
    d = np.diff(v, axis=1)
    left, right = d[:, :-1], d[:, 1:]
    prod = left * right
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:, 1:-1] = np.where(prod > 0, 2 * prod / (left + right), 0.0)
    out[:, 0], out[:, -1] = d[:, 0], d[:, -1]
    return out


def _hermite_errors(values, slope, cur, a, b):
    """Largest |sample - Hermite cubic| inside each interval (a, b) of curve
    cur (the cubic through the ends with the slopes there) and the first
    frame where it occurs."""
    inner = b - a - 1
    F = values.shape[1]
    fv, fs = values.reshape(-1), slope.reshape(-1)
    ia, ib = cur * F + a, cur * F + b
    flat = np.repeat(a + 1, inner) + (np.arange(int(inner.sum())) - np.repeat(np.cumsum(inner) - inner, inner))
    h = np.repeat((b - a).astype(np.float64), inner)
    s = (flat - np.repeat(a, inner)) / h
    s2, s3 = s * s, s * s * s
    curve = ((2 * s3 - 3 * s2 + 1) * np.repeat(fv[ia], inner) + (s3 - 2 * s2 + s) * h * np.repeat(fs[ia], inner)
             + (-2 * s3 + 3 * s2) * np.repeat(fv[ib], inner) + (s3 - s2) * h * np.repeat(fs[ib], inner))
    err = np.abs(fv[np.repeat(cur * F, inner) + flat] - curve)
    starts = np.cumsum(inner) - inner
    worst = np.maximum.reduceat(err, starts)
    at = np.minimum.reduceat(np.where(err >= np.repeat(worst, inner), flat, F), starts)
    return worst, at


def cubic_keys(values: np.ndarray, slope: np.ndarray, tol, must: np.ndarray | None = None) -> np.ndarray:
    """values, slope (curves, frames) -> (curves, frames) bool: the frames to
    key. `tol`: one tolerance, or one per curve (<= 0: keep every frame).
    The first and last frame are always kept, and those `must` marks (the
    edges of stretches the caller knows are flat: the bisection then starts
    from them and never splits a flat stretch)."""
    values = np.asarray(values, dtype=np.float64)
    slope = np.asarray(slope, dtype=np.float64)
    n, F = values.shape
    tol = np.broadcast_to(np.asarray(tol, dtype=np.float64), (n,))
    if F <= 2:
        return np.ones((n, F), bool)
    keep = np.zeros((n, F), bool) if must is None else np.array(must, dtype=bool)
    keep[:, 0] = keep[:, -1] = True
    keep[tol <= 0] = True
    rows, t = np.nonzero(keep & (tol > 0)[:, None])
    pair = rows[1:] == rows[:-1]
    cur, a, b = rows[:-1][pair], t[:-1][pair], t[1:][pair]
    while len(cur):
        open_ = b - a > 1
        cur, a, b = cur[open_], a[open_], b[open_]
        if not len(cur):
            break
        worst, at = _hermite_errors(values, slope, cur, a, b)
        fail = worst > tol[cur]
        # Split where the cubic strays most (a junction's knee, not the
        # interval's middle): 5 % fewer keys than halving on a crowd's
        # corrections, same passes.
        cur, a, b, mid = cur[fail], a[fail], b[fail], at[fail]
        keep[cur, mid] = True
        cur = np.concatenate((cur, cur))
        a, b = np.concatenate((a, mid)), np.concatenate((mid, b))
    return keep


def hermite_handles(values: np.ndarray, slope: np.ndarray, keep: np.ndarray):
    """Bezier handles of the kept keys, a third of the way to the
    neighbouring kept key along the slope (a key without a neighbour on one
    side: a third of a frame). Returns, in the row-major order of `keep`'s
    True entries, (frames, values, left (n, 2), right (n, 2)): with the
    handles' times evenly spaced Blender draws exactly the Hermite cubic
    cubic_keys checked."""
    rows, t = np.nonzero(keep)
    v = values[rows, t]
    m = slope[rows, t]
    tf = t.astype(np.float64)
    same_prev = np.concatenate(([False], rows[1:] == rows[:-1]))
    same_next = np.concatenate((rows[1:] == rows[:-1], [False]))
    gap_left = np.where(same_prev, np.diff(tf, prepend=0.0), 1.0) / 3.0
    gap_right = np.where(same_next, np.diff(tf, append=0.0), 1.0) / 3.0
    left = np.stack((tf - gap_left, v - m * gap_left), axis=1)
    right = np.stack((tf + gap_right, v + m * gap_right), axis=1)
    return rows, t, left, right


def hermite_evaluate(values: np.ndarray, slope: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """(curves, frames): what the kept keys' Bezier curves (hermite_handles)
    evaluate to at every frame, so a child channel can be keyed against the
    parent Blender really plays rather than the samples it was fitted to."""
    values = np.asarray(values, dtype=np.float64)
    slope = np.asarray(slope, dtype=np.float64)
    n, F = values.shape
    t = np.arange(F)
    # Per frame, the kept key at or before it (a) and the one after it (b).
    a = np.maximum.accumulate(np.where(keep, t, 0), axis=1)
    b = np.flip(np.minimum.accumulate(np.flip(np.where(keep, t, F - 1), axis=1), axis=1), axis=1)
    b = np.where(a == t, np.minimum(t + 1, F - 1), b)  # on a key: the interval it starts
    rows = np.arange(n)[:, None]
    h = np.maximum(b - a, 1).astype(np.float64)
    s = (t - a) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * values[rows, a] + (s3 - 2 * s2 + s) * h * slope[rows, a]
            + (-2 * s3 + 3 * s2) * values[rows, b] + (s3 - s2) * h * slope[rows, b])
