"""Geometry of a closed phase orbit: self-intersections, left and right parts.

The motion modes of Sect. 3.2 are told apart by the number of points where
the steady-state reduced orbit crosses itself in the right part (the
single-pair side, larger twist) and in the left part (the double-pair side)
of the phase plane.  This module counts them from the sampled orbit with an
exact segment-segment test; it is the independent check of the critical
values found from the margins.
"""
from __future__ import annotations

import numpy as np


def self_intersections(x: np.ndarray, y: np.ndarray, closed: bool = True, scale=None) -> np.ndarray:
    """Points where the polyline ``(x, y)`` crosses itself.

    Returns an array of shape ``(m, 2)`` of crossing points.  Adjacent
    segments (sharing a vertex) are not compared; degenerate zero-length
    segments are dropped.  ``scale`` normalises the axes (default: ranges).
    """
    x = np.asarray(x, float); y = np.asarray(y, float)
    if closed:
        x = np.r_[x, x[0]]; y = np.r_[y, y[0]]
    sx = scale[0] if scale else (np.ptp(x) or 1.0)
    sy = scale[1] if scale else (np.ptp(y) or 1.0)
    P = np.column_stack([x / sx, y / sy])
    keep = np.r_[True, np.any(np.abs(np.diff(P, axis=0)) > 1e-12, axis=1)]
    P = P[keep]
    a, b = P[:-1], P[1:]
    n = len(a)
    out = []
    # bounding-box prefilter, then exact orientation tests, block by block
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for i in range(n - 2):
        j = np.arange(i + 2, n)
        if closed and i == 0:
            j = j[j != n - 1]
        if j.size == 0:
            continue
        m = ((lo[j, 0] <= hi[i, 0]) & (hi[j, 0] >= lo[i, 0]) &
             (lo[j, 1] <= hi[i, 1]) & (hi[j, 1] >= lo[i, 1]))
        j = j[m]
        if j.size == 0:
            continue
        p, r = a[i], b[i] - a[i]
        q, s = a[j], b[j] - a[j]
        rxs = r[0] * s[:, 1] - r[1] * s[:, 0]
        qp = q - p
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / rxs
            u = (qp[:, 0] * r[1] - qp[:, 1] * r[0]) / rxs
        hit = (rxs != 0) & (t >= 0) & (t < 1) & (u >= 0) & (u < 1)
        for tt in t[hit]:
            pt = p + tt * r
            out.append((pt[0] * sx, pt[1] * sy))
    return np.array(out).reshape(-1, 2)


def count_by_part(points: np.ndarray, split: float) -> tuple[int, int]:
    """Numbers of crossing points right (x > split) and left of ``split``."""
    if len(points) == 0:
        return 0, 0
    right = int(np.sum(points[:, 0] > split))
    return right, len(points) - right
