"""Orientation marks: the path resampled by arc length with the heading of travel."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError


def arc_length(path: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cumulative arc length [m] at each point of a path (k, 2+): 0 at the first."""
    seg = np.hypot(*np.diff(np.asarray(path)[:, :2], axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


def _at(path: NDArray[np.float64], s_path: NDArray[np.float64], s: NDArray) -> NDArray:
    return np.column_stack([np.interp(s, s_path, path[:, 0]), np.interp(s, s_path, path[:, 1])])


def orientation_marks(path: NDArray[np.float64], spacing: float = 2.0) -> NDArray[np.float64]:
    """Marks (m, 3) of x [m], y [m], heading [rad] every ``spacing`` [m] of arc length.

    Marks lie at s = spacing, 2 spacing, ... (a regular mark closer than spacing / 2 to the end is
    dropped) and the last mark is at the path's end (the goal). Each heading is the direction of
    travel: the chord over +-spacing/4 around the mark; the last uses the final spacing/2 of path.
    """
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise PlannerError(f"path must be an array (k, 2) with k >= 2 points, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise PlannerError("path contains NaN or infinite coordinates")
    if not (isinstance(spacing, int | float) and math.isfinite(spacing) and spacing > 0):
        raise PlannerError(f"spacing must be a positive distance [m], got {spacing!r}")
    keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 0.0])
    p = p[keep]
    if len(p) < 2:
        raise PlannerError("path has zero length (all points equal); nothing to mark")
    s_path = arc_length(p)
    total = float(s_path[-1])
    n_reg = int(math.floor(total / spacing))
    s = spacing * np.arange(1, n_reg + 1, dtype=float)
    s = s[s < total - 0.5 * spacing]
    s = np.concatenate([s, [total]])
    q = 0.25 * spacing
    a = _at(p, s_path, np.clip(s - q, 0.0, total))
    b = _at(p, s_path, np.clip(s + q, 0.0, total))
    a[-1] = _at(p, s_path, np.array([max(total - 2 * q, 0.0)]))[0]
    d = b - a
    heading = np.arctan2(d[:, 1], d[:, 0])
    xy = _at(p, s_path, s)
    return np.column_stack([xy, heading])
