"""Compiled (numba) inner loop of :func:`control.sonar.sonar_scan`.

It computes what the numpy reference (:func:`control.sonar.sonar_scan_reference`) computes, with
the same formulas in the same order for every beam and obstacle edge (numba adds no fast-math and
no fused multiply-adds), so the ranges are the same bit for bit; it only skips the numpy
temporaries, the ``(beams, edges)`` matrices and the per-call dispatch of a dozen ufuncs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

DEN_EPS = 1e-12  # |cross(beam, edge)| at or below this counts as parallel (no hit)
REACH_MARGIN = 1e-3  # [m] slack on the distance beyond which a rectangle cannot show


@njit(cache=True)
def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is a finite number."""
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _nearest_hit(
    best: float,
    cx: float,
    cy: float,
    dx: float,
    dy: float,
    px: float,
    py: float,
    ex: float,
    ey: float,
) -> float:
    """``min(best, t)`` for the ray ``c + t d`` meeting the edge ``p + u e`` (t >= 0, u in [0, 1]).

    ``t = cross(w, e) / cross(d, e)``, ``u = cross(w, d) / cross(d, e)`` with ``w = p - c``,
    written as the reference writes them."""
    wx, wy = px - cx, py - cy
    den = dx * ey - dy * ex
    if abs(den) > DEN_EPS:
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
        if t >= 0 and u >= 0 and u <= 1 and t < best:
            return t
    return best


@njit(cache=True)
def _out_of_reach(rect: np.ndarray, cx: float, cy: float, reach: float) -> bool:
    """Whether every point of the rectangle (4, 2) is farther than ``reach`` [m] from (cx, cy)
    (by its circumcircle about the corners' mean)."""
    mx = (rect[0, 0] + rect[1, 0] + rect[2, 0] + rect[3, 0]) / 4.0
    my = (rect[0, 1] + rect[1, 1] + rect[2, 1] + rect[3, 1]) / 4.0
    radius = 0.0
    for j in range(4):
        radius = max(radius, math.hypot(rect[j, 0] - mx, rect[j, 1] - my))
    return math.hypot(mx - cx, my - cy) - radius > reach


@njit(cache=True)
def scan_ranges(
    cx: float,
    cy: float,
    cos_b: np.ndarray,
    sin_b: np.ndarray,
    t_body: np.ndarray,
    rects: np.ndarray,
    segments: np.ndarray,
    max_range: float,
) -> np.ndarray:
    """Ranges (B,) [m] from the body outline: the nearest hit along each beam (direction
    ``(cos_b, sin_b)`` from the body centre ``(cx, cy)``) on the edges of ``rects`` (n, 4, 2)
    (corner j to corner j+1, the last back to the first) and on ``segments`` (m, 2, 2), less the
    beam's own body distance ``t_body``, clipped to ``[0, max_range]``.

    A rectangle farther than ``max_range + max(t_body)`` (plus a millimetre for rounding) from the
    centre is skipped: any hit on it would be clipped to ``max_range`` anyway, so the ranges are
    those of the full scan."""
    n_beams = cos_b.shape[0]
    best = np.full(n_beams, math.inf)
    reach = max_range + t_body.max() + REACH_MARGIN
    for i in range(rects.shape[0]):
        if _out_of_reach(rects[i], cx, cy, reach):
            continue
        for j in range(4):
            k = (j + 1) % 4
            px, py = rects[i, j, 0], rects[i, j, 1]
            ex, ey = rects[i, k, 0] - px, rects[i, k, 1] - py
            for b in range(n_beams):
                best[b] = _nearest_hit(best[b], cx, cy, cos_b[b], sin_b[b], px, py, ex, ey)
    for s in range(segments.shape[0]):
        px, py = segments[s, 0, 0], segments[s, 0, 1]
        ex, ey = segments[s, 1, 0] - px, segments[s, 1, 1] - py
        for b in range(n_beams):
            best[b] = _nearest_hit(best[b], cx, cy, cos_b[b], sin_b[b], px, py, ex, ey)
    out = np.empty(n_beams)
    for b in range(n_beams):
        out[b] = min(max(best[b] - t_body[b], 0.0), max_range)
    return out
