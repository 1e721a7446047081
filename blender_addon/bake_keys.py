"""Which frames of a densely sampled curve need a key (no bpy).

`linear_keys` keeps the fewest keys it finds by bisection such that LINEAR
interpolation between the kept keys reproduces every sample within `tol`:
an interval whose samples stray further than `tol` from the line between
its ends is split at its middle frame, until every interval passes. All
curves are processed together, level by level (about log2(frames) NumPy
passes over the samples), so a crowd's curves cost no Python per key.
"""
from __future__ import annotations

import numpy as np


def _interval_errors(values: np.ndarray, cur, a, b):
    """Largest |sample - line| inside each interval (a, b) of curve cur."""
    inner = b - a - 1
    flat = np.repeat(a + 1, inner) + (np.arange(int(inner.sum())) - np.repeat(np.cumsum(inner) - inner, inner))
    F = values.shape[1]
    flat_values = values.reshape(-1)
    va, vb = flat_values[cur * F + a], flat_values[cur * F + b]
    slope = (vb - va) / (b - a)
    line = np.repeat(va - slope * a, inner) + np.repeat(slope, inner) * flat
    err = np.abs(flat_values[np.repeat(cur * F, inner) + flat] - line)
    return np.maximum.reduceat(err, np.cumsum(inner) - inner)


def linear_keys(values: np.ndarray, tol: float) -> np.ndarray:
    """values (curves, frames) -> (curves, frames) bool: frames to key.
    The first and last frame are always kept; tol <= 0 keeps every frame."""
    values = np.asarray(values, dtype=np.float64)
    n, F = values.shape
    if tol <= 0 or F <= 2:
        return np.ones((n, F), bool)
    keep = np.zeros((n, F), bool)
    keep[:, 0] = keep[:, -1] = True
    cur = np.arange(n)
    a = np.zeros(n, np.int64)
    b = np.full(n, F - 1, np.int64)
    while len(cur):
        open_ = b - a > 1
        cur, a, b = cur[open_], a[open_], b[open_]
        if not len(cur):
            break
        fail = _interval_errors(values, cur, a, b) > tol
        cur, a, b = cur[fail], a[fail], b[fail]
        mid = (a + b) // 2
        keep[cur, mid] = True
        cur = np.concatenate((cur, cur))
        a, b = np.concatenate((a, mid)), np.concatenate((mid, b))
    return keep
