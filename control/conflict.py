"""Predict which moving obstacles intersect the planned path ahead within a time horizon.

The rule (vectorised over obstacles, prediction times and path points):

- the ego is assumed to follow ``path_ahead`` from its projection onto it at speed
  ``max(|v|, min_speed)`` (so a car that stopped for an obstacle still "claims" the path ahead);
  at time ``t`` its body covers the arc-length window from ``rear_overhang`` behind to
  ``wheelbase + front_overhang`` ahead of the rear axle, widened by ``speed * time_margin`` on
  both sides for timing uncertainty (clipped to the path ahead and its end);
- each obstacle moves at constant velocity; it conflicts if at some prediction time
  ``t = 0, dt, ..., horizon`` it is closer than ``width/2 + margin`` to a path point in the ego's
  window at that time. Its shape: its body rectangle where ``obstacles_heading`` and
  ``obstacles_size`` are given (kept at its present heading), else its bounding circle (the
  point within ``radius + width/2 + margin``). The circle of a 4.6 x 1.8 m car reaches 2.5 m to
  its side, so it makes a car driving in the other lane of a two-way aisle (3.6 m beside the
  ego's path) a conflict for its whole approach; its rectangle reaches 0.9 m
  (``tests/cosim/test_blockers.py::test_a_car_in_the_other_lane_is_no_conflict``);
- obstacles slower than ``stationary_speed`` (parked or waiting cars) are never conflicts: the
  static planner already routes around them.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.errors import ControlError
from control.types import VehicleParams, VehicleState

__all__ = ["predict_path_conflict"]


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ControlError(f"predict_path_conflict: {name} must be {bound}, got {value!r}")


def _resample(path: NDArray[np.float64], step: float) -> tuple[NDArray, NDArray]:
    """Points every <= ``step`` metres along the polyline, and their arc lengths."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s[-1])
    if length == 0.0:
        return path[:1].copy(), np.zeros(1)
    sq = np.linspace(0.0, length, int(math.ceil(length / step)) + 1)
    keep = np.concatenate([[True], seg > 0])  # np.interp needs increasing arc lengths
    qx = np.interp(sq, s[keep], path[keep, 0])
    qy = np.interp(sq, s[keep], path[keep, 1])
    return np.column_stack([qx, qy]), sq


def _pairs(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ControlError(
            f"predict_path_conflict: {name} must be an (n, 2) array, got {arr.shape}"
        )
    return arr


def predict_path_conflict(
    path_ahead: ArrayLike,
    ego_state: VehicleState,
    params: VehicleParams,
    obstacles_xy: ArrayLike,
    obstacles_vel: ArrayLike,
    obstacles_radius: ArrayLike,
    horizon: float,
    dt: float,
    *,
    margin: float = 0.3,  # [m] extra clearance
    min_speed: float = 1.0,  # [m/s] ego speed assumed when slower
    time_margin: float = 1.0,  # [s] timing uncertainty, widens the ego's window
    stationary_speed: float = 0.2,  # [m/s] obstacles slower than this are not conflicts
    path_step: float = 0.25,  # [m] resampling of the path
    obstacles_heading: ArrayLike | None = None,  # (n,) [rad] body headings: rectangles
    obstacles_size: ArrayLike | None = None,  # (n, 2) [m] body lengths and widths
) -> NDArray[np.bool_]:
    """Boolean (n,): which obstacles come within reach of the ego's path window in the horizon.

    ``path_ahead`` (k, 2) [m] is the planned path (the whole path is fine: the ego is projected
    onto it); ``obstacles_xy``/``obstacles_vel`` (n, 2) [m], [m/s]; ``obstacles_radius`` (n,) [m]
    is each obstacle's bounding-circle radius; ``horizon`` and ``dt`` [s]. With
    ``obstacles_heading`` (n,) [rad] and ``obstacles_size`` (n, 2) [m] (length, width) each
    obstacle is its body rectangle instead, and the radius is not used.
    """
    path = np.asarray(path_ahead, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 1 or not np.isfinite(path).all():
        raise ControlError(
            f"predict_path_conflict: path_ahead must be a finite (k, 2) array with k >= 1, got "
            f"shape {path.shape}"
        )
    xy = _pairs("obstacles_xy", obstacles_xy)
    vel = _pairs("obstacles_vel", obstacles_vel)
    rad = np.asarray(obstacles_radius, dtype=np.float64).ravel()
    if not (xy.shape[0] == vel.shape[0] == rad.shape[0]):
        raise ControlError(
            "predict_path_conflict: obstacles_xy (n, 2), obstacles_vel (n, 2) and obstacles_radius "
            f"(n,) must describe the same n obstacles, got {xy.shape}, {vel.shape}, {rad.shape}"
        )
    if not (np.isfinite(xy).all() and np.isfinite(vel).all() and np.isfinite(rad).all()):
        raise ControlError(
            "predict_path_conflict: obstacle positions/velocities/radii must be finite"
        )
    if (rad < 0).any():
        raise ControlError("predict_path_conflict: obstacles_radius must be >= 0 [m]")
    boxes = _boxes(obstacles_heading, obstacles_size, xy.shape[0])
    _positive("horizon", horizon)
    _positive("dt", dt)
    if dt > horizon:
        raise ControlError(
            f"predict_path_conflict: dt ({dt} s) must not exceed horizon ({horizon} s)"
        )
    _positive("margin", margin, allow_zero=True)
    _positive("min_speed", min_speed, allow_zero=True)
    _positive("time_margin", time_margin, allow_zero=True)
    _positive("stationary_speed", stationary_speed, allow_zero=True)
    _positive("path_step", path_step)
    n = xy.shape[0]
    if n == 0:
        return np.zeros(0, dtype=bool)

    q, sq = _resample(path, path_step)  # (K, 2), (K,)
    length = float(sq[-1])
    s0 = float(sq[np.argmin(np.sum((q - [ego_state.x, ego_state.y]) ** 2, axis=1))])
    speed = max(abs(ego_state.v), min_speed)  # [m/s]
    t = np.arange(0.0, horizon + 1e-9, dt)  # (m,)
    s_ego = np.minimum(s0 + speed * t, length)
    slack = speed * time_margin  # [m]
    lo = np.maximum(s_ego - params.rear_overhang - slack, s0)
    hi = s_ego + params.rear_to_front + slack
    window = (sq[None, :] >= lo[:, None]) & (sq[None, :] <= hi[:, None])  # (m, K)

    moving = np.hypot(vel[:, 0], vel[:, 1]) >= max(stationary_speed, 1e-12)
    pos = xy[:, None, :] + vel[:, None, :] * t[None, :, None]  # (n, m, 2)
    rel = q[None, None, :, :] - pos[:, :, None, :]  # (n, m, K, 2)
    if boxes is None:
        d2 = np.sum(rel**2, axis=-1)  # (n, m, K)
        reach = rad + 0.5 * params.width + margin  # (n,)
    else:  # squared distance to each rectangle, in its own frame
        heading, half = boxes
        c, s = np.cos(heading)[:, None, None], np.sin(heading)[:, None, None]
        along = np.abs(rel[..., 0] * c + rel[..., 1] * s) - half[:, 0, None, None]
        across = np.abs(rel[..., 1] * c - rel[..., 0] * s) - half[:, 1, None, None]
        d2 = np.maximum(along, 0.0) ** 2 + np.maximum(across, 0.0) ** 2
        reach = np.full(n, 0.5 * params.width + margin)
    close = (d2 < (reach**2)[:, None, None]) & window[None]
    return moving & close.any(axis=(1, 2))


def _boxes(heading: ArrayLike | None, size: ArrayLike | None, n: int) -> tuple | None:
    """(headings (n,), half sizes (n, 2)) of the obstacles' rectangles, or None (circles)."""
    if heading is None and size is None:
        return None
    if heading is None or size is None:
        raise ControlError(
            "predict_path_conflict: give obstacles_heading and obstacles_size together (or "
            "neither, for bounding circles)"
        )
    h = np.asarray(heading, dtype=np.float64).ravel()
    wl = np.asarray(size, dtype=np.float64).reshape(-1, 2) if np.size(size) else np.zeros((0, 2))
    if h.shape[0] != n or wl.shape[0] != n:
        raise ControlError(
            f"predict_path_conflict: obstacles_heading (n,) and obstacles_size (n, 2) must "
            f"describe the {n} obstacles, got {h.shape} and {np.shape(size)}"
        )
    if not (np.isfinite(h).all() and np.isfinite(wl).all()) or (wl < 0).any():
        raise ControlError(
            "predict_path_conflict: obstacles_heading must be finite and obstacles_size finite "
            "and >= 0 [m]"
        )
    return h, 0.5 * wl
