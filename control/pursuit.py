"""Mark following shared by both trackers, and the pure-pursuit baseline (also the NN's expert).

Orientation marks ``(m, 3)`` (x [m], y [m], heading [rad]) are joined into a polyline for the
rear-axle centre, extended past the last mark along its heading and before the first mark
against its heading (the planner's first mark lies ``spacing`` ahead of the start). Each step
the car's rear axle is projected onto the polyline near its previous position (a local window,
so a path that comes back close to itself is not short-cut); that gives the arc-length
progress ``s``, the signed cross-track error, the heading error, the distance left to the last
mark and the index of the next mark (a mark counts as passed once the projection is within
``reach_tol`` of it or beyond).

Everything is batched over ``N`` paths (padded to a common length) so that training can roll out
many paths at once; the scalar trackers use the same functions with ``N = 1``.

Both trackers share the terminal logic: once the last mark is reached (``d_left <= 0``) they
brake with ``max_decel``; they report ``done`` once standing (``v <= stop_speed``) within
``stop_tol`` of the last mark, and hold the brake from then on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.errors import ControlError
from control.types import Command, VehicleParams, VehicleState

__all__ = ["PathBatch", "PurePursuit", "TrackerConfig", "wrap_angle"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

EXTENSION = 30.0  # [m] virtual straight past the last mark, along its heading
APPROACH = 5.0  # [m] virtual straight before the first mark, along its heading
WINDOW = 6  # segments searched ahead of the current one when projecting
LOOKAHEAD_OFFSETS = (1.0, 2.0, 3.0, 4.5, 6.0)  # [m] path points given to the NN, ahead of s
CURVATURE_OFFSETS = (0.0, 2.0, 4.0)  # [m] curvature samples given to the NN, ahead of s
SPEED_OFFSETS = (0.0, 1.0, 2.0, 3.0, 4.5, 6.0, 8.0)  # [m] curvature look-ahead of the speed profile


def _clip(a: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> NDArray[Any]:
    """``np.clip`` without its per-call overhead (several microseconds on small arrays)."""
    return np.minimum(np.maximum(a, lo), hi)


def wrap_angle(a: ArrayLike) -> FloatArray:
    """Angle(s) wrapped to ``[-pi, pi)`` [rad]."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class TrackerConfig:
    """Speed profile, pure-pursuit geometry and terminal logic shared by both trackers."""

    cruise_speed: float = 2.5  # [m/s] on straight runs
    lat_accel: float = 0.8  # [m/s^2] lateral acceleration allowed in curves
    comfort_decel: float = 1.0  # [m/s^2] used to slow for curves and to stop at the last mark
    speed_gain: float = 1.5  # [1/s] speed error -> acceleration
    lookahead_min: float = 1.5  # [m]
    lookahead_gain: float = 0.5  # [s] lookahead grows with speed
    lookahead_max: float = 3.5  # [m]
    reach_tol: float = 0.3  # [m] a mark this close ahead (along the path) counts as passed
    stop_tol: float = 0.3  # [m] done when standing this close to the last mark
    stop_speed: float = 0.02  # [m/s] "standing"
    accel_scale: float = 4.0  # [m/s^2] NN output scale for acceleration

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ControlError(
                    f"TrackerConfig.{f.name} must be a positive number, got {value!r}"
                )
        if self.lookahead_max < self.lookahead_min:
            raise ControlError("TrackerConfig.lookahead_max must be >= lookahead_min")

    def to_dict(self) -> dict[str, float]:
        """Plain dict (for the weights' JSON file)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrackerConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise :class:`ControlError`."""
        known = {f.name for f in fields(cls)}
        extra = set(data) - known
        if extra:
            raise ControlError(
                f"unknown TrackerConfig keys {sorted(extra)}; known: {sorted(known)}"
            )
        return cls(**data)


def check_marks(marks: ArrayLike) -> FloatArray:
    """Validate marks ``(m, 3)``; drop marks that repeat the previous position; at least one."""
    arr = np.asarray(marks, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ControlError(
            f"marks must be an array of shape (m, 3) with x, y, heading and m >= 1, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ControlError("marks contain non-finite values; check the planner output")
    keep = np.ones(len(arr), dtype=bool)
    keep[1:] = np.hypot(*(arr[1:, :2] - arr[:-1, :2]).T) > 1e-6
    return arr[keep]


class PathBatch:
    """``N`` mark polylines, padded to one length, with arc length and segment directions."""

    def __init__(self, marks_list: list[FloatArray]) -> None:
        """Build from a list of validated mark arrays ``(m_i, 3)``."""
        n = len(marks_list)
        if n == 0:
            raise ControlError("PathBatch needs at least one path")
        prepared = [check_marks(marks) for marks in marks_list]
        n_pts = max(len(m) for m in prepared) + 2  # + the approach and the extension point
        pts = np.empty((n, n_pts, 2))
        hd = np.empty((n, n_pts))
        n_marks = np.empty(n, dtype=np.int64)
        for i, m in enumerate(prepared):
            k = len(m)
            first = np.array([math.cos(m[0, 2]), math.sin(m[0, 2])])
            last = np.array([math.cos(m[-1, 2]), math.sin(m[-1, 2])])
            pts[i, 0] = m[0, :2] - APPROACH * first
            pts[i, 1 : k + 1] = m[:, :2]
            pts[i, k + 1 :] = m[-1, :2] + EXTENSION * last
            hd[i, 0] = m[0, 2]
            hd[i, 1 : k + 1] = m[:, 2]
            hd[i, k + 1 :] = m[-1, 2]
            n_marks[i] = k
        seg = pts[:, 1:] - pts[:, :-1]  # (N, M, 2)
        seg_len = np.hypot(seg[..., 0], seg[..., 1])
        # zero-length (padding) segments take the direction of the mark heading
        fallback = np.stack([np.cos(hd[:, :-1]), np.sin(hd[:, :-1])], axis=-1)
        safe = np.where(seg_len > 1e-9, seg_len, 1.0)
        direc = np.where(seg_len[..., None] > 1e-9, seg / safe[..., None], fallback)
        self.n = n
        self.marks = prepared
        self.pts = pts
        self.seg_len = seg_len
        self.seg_dir = direc
        self.seg_psi = np.arctan2(direc[..., 1], direc[..., 0])
        self.s = np.concatenate([np.zeros((n, 1)), np.cumsum(seg_len, axis=1)], axis=1)
        self.n_marks = n_marks
        self.total = self.s[np.arange(n), n_marks]  # arc length of the last mark
        self.n_seg = seg_len.shape[1]
        self._rows = np.arange(n)
        self._window = np.arange(-1, WINDOW + 1)[None, :]
        self._segdata = np.concatenate(
            [pts[:, :-1], direc, seg_len[..., None], self.s[:, :-1, None]], axis=2
        )

    # --- geometry --------------------------------------------------------------------------------
    def project(
        self, seg_idx: IntArray, x: FloatArray, y: FloatArray
    ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
        """Project points onto the polyline near ``seg_idx``: ``(seg, s, cross_track, tangent)``.

        ``cross_track`` is positive when the point is left of the path [m].
        """
        cand = _clip(seg_idx[:, None] + self._window, 0, self.n_seg - 1)
        g = self._segdata[self._rows[:, None], cand]  # (N, C, 6): ax, ay, dx, dy, len, s
        px = x[:, None] - g[..., 0]
        py = y[:, None] - g[..., 1]
        t = _clip(px * g[..., 2] + py * g[..., 3], 0.0, g[..., 4])
        ex = px - t * g[..., 2]
        ey = py - t * g[..., 3]
        j = np.argmin(ex * ex + ey * ey, axis=1)
        r = self._rows
        best = g[r, j]
        seg = cand[r, j]
        tj = t[r, j]
        cross = best[:, 2] * ey[r, j] - best[:, 3] * ex[r, j]
        return seg, best[:, 5] + tj, cross, self.seg_psi[r, seg]

    def _locate(self, q: FloatArray) -> IntArray:
        """Segment index containing arc length ``q`` (N, K) (clipped to the valid range)."""
        cnt = (self.s[:, None, :] <= q[:, :, None]).sum(axis=2) - 1
        return _clip(cnt, 0, self.n_seg - 1)

    def points_at(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World points ``(x, y)`` at arc lengths ``q`` (N, K) (extrapolated along segments)."""
        idx = self._locate(q)
        rows = self._rows[:, None]
        off = q - self.s[rows, idx]
        base = self.pts[rows, idx]
        d = self.seg_dir[rows, idx]
        return base[..., 0] + off * d[..., 0], base[..., 1] + off * d[..., 1]

    def sample(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Points ``(x, y)`` and segment heading [rad] at arc lengths ``q`` (N, K), one lookup."""
        idx = self._locate(q)
        g = self._segdata[self._rows[:, None], idx]
        off = q - g[..., 5]
        return (
            g[..., 0] + off * g[..., 2],
            g[..., 1] + off * g[..., 3],
            self.seg_psi[self._rows[:, None], idx],
        )

    def curvature_at(self, q: FloatArray, half: float = 1.0) -> FloatArray:
        """Signed path curvature [1/m] at ``q`` (N, K), from the tangent change over ``2*half``."""
        k = q.shape[1]
        psi = self.seg_psi[
            self._rows[:, None], self._locate(np.concatenate([q + half, q - half], 1))
        ]
        return wrap_angle(psi[:, :k] - psi[:, k:]) / (2 * half)

    def next_mark(self, s: FloatArray, reach_tol: float) -> IntArray:
        """Index of the next mark not yet passed, at most the last one."""
        s_marks = self.s[:, 1:]  # real mark j is point j + 1
        valid = np.arange(s_marks.shape[1])[None, :] < self.n_marks[:, None]
        passed = ((s_marks <= (s + reach_tol)[:, None]) & valid).sum(axis=1)
        return np.minimum(passed, self.n_marks - 1)


@dataclass
class TrackState:
    """Per-path quantities of one step, computed by :func:`track_state`."""

    seg: IntArray
    s: FloatArray
    cross: FloatArray
    heading_err: FloatArray
    d_left: FloatArray
    mark: IntArray


def track_state(
    paths: PathBatch, seg: IntArray, x: FloatArray, y: FloatArray, psi: FloatArray, reach_tol: float
) -> TrackState:
    """Project the rear axles and derive progress, errors, distance left and next mark."""
    seg_new, s, cross, tangent = paths.project(seg, x, y)
    return TrackState(
        seg=seg_new,
        s=s,
        cross=cross,
        heading_err=wrap_angle(psi - tangent),
        d_left=paths.total - s,
        mark=paths.next_mark(s, reach_tol),
    )


def to_car_frame(
    px: FloatArray, py: FloatArray, x: FloatArray, y: FloatArray, psi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """World points (N, K) to the frame of each car (rear axle, x forward, y left)."""
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    dx, dy = px - x[:, None], py - y[:, None]
    return c * dx + s * dy, -s * dx + c * dy


def speed_reference(paths: PathBatch, ts: TrackState, cfg: TrackerConfig) -> FloatArray:
    """Cruise speed limited by the curvature ahead (with comfortable deceleration) [m/s]."""
    off = np.array(SPEED_OFFSETS)
    kappa = np.abs(paths.curvature_at(ts.s[:, None] + off[None, :]))
    v_curve = np.sqrt(cfg.lat_accel / np.maximum(kappa, 1e-6))
    v_allowed = np.sqrt(v_curve**2 + 2 * cfg.comfort_decel * off[None, :])
    return np.minimum(cfg.cruise_speed, v_allowed.min(axis=1))


def limit_for_stop(
    a_cruise: FloatArray, v: FloatArray, d_left: FloatArray, cfg: TrackerConfig
) -> FloatArray:
    """Blend the cruise acceleration into the stop at the last mark [m/s^2].

    ``need = v^2 / (2 d)`` is the constant deceleration that stops exactly at the mark and
    ``ratio = need / comfort_decel``. Below ratio 0.8 the cruise value stands; above 1 the command
    is ``min(a_cruise, -need)`` (the car rides the constant-deceleration curve to the mark); in
    between a smoothstep blends the two, so the command is continuous.
    """
    d = np.maximum(d_left, 1e-3)
    need = v * v / (2 * d)  # [m/s^2]
    z = _clip((need / cfg.comfort_decel - 0.8) / 0.2, 0.0, 1.0)
    w = z * z * (3 - 2 * z)
    return a_cruise + w * (np.minimum(a_cruise, -need) - a_cruise)


def expert_command(
    paths: PathBatch,
    ts: TrackState,
    x: FloatArray,
    y: FloatArray,
    psi: FloatArray,
    v: FloatArray,
    cfg: TrackerConfig,
    params: VehicleParams,
) -> tuple[FloatArray, FloatArray]:
    """Pure pursuit on the rear axle with the speed profile: ``(steer [rad], accel [m/s^2])``."""
    ld = _clip(cfg.lookahead_min + cfg.lookahead_gain * v, cfg.lookahead_min, cfg.lookahead_max)
    gx, gy = paths.points_at((ts.s + ld)[:, None])
    lx, ly = to_car_frame(gx, gy, x, y, psi)
    lx, ly = lx[:, 0], ly[:, 0]
    dist2 = np.maximum(lx * lx + ly * ly, 1e-6)
    steer = np.arctan(2.0 * params.wheelbase * ly / dist2)
    steer = _clip(steer, -params.max_steer, params.max_steer)
    v_ref = speed_reference(paths, ts, cfg)
    accel = limit_for_stop(cfg.speed_gain * (v_ref - v), v, ts.d_left, cfg)
    accel = _clip(accel, -params.max_decel, params.max_accel)
    return steer, accel


class MarkTracker:
    """Scalar mark-following skeleton: mark index, terminal logic; subclasses give the policy."""

    def __init__(self, config: TrackerConfig | None = None, params: VehicleParams | None = None):
        """``config``/``params`` default to :class:`TrackerConfig()`/:class:`VehicleParams()`."""
        self.config = config if config is not None else TrackerConfig()
        self.params = params if params is not None else VehicleParams()
        self.reset()

    def reset(self) -> None:
        """Forget the path, the mark index and the done flag (call before a new run)."""
        self._marks_key: FloatArray | None = None
        self._marks_obj: object = None
        self._paths: PathBatch | None = None
        self._seg = np.zeros(1, dtype=np.int64)
        self._mark = 0
        self._done = False
        self.last_state: TrackState | None = None

    def _prepare(self, marks: ArrayLike) -> PathBatch:
        if marks is self._marks_obj and self._paths is not None:
            return self._paths  # the same array object as last step: nothing to rebuild
        self._marks_obj = marks
        arr = np.asarray(marks, dtype=float)
        key = self._marks_key
        if (
            self._paths is None
            or key is None
            or key.shape != arr.shape
            or not np.array_equal(key, arr)
        ):
            fresh = self._paths is None
            self._paths = PathBatch([arr])
            self._marks_key = arr.copy()
            if not fresh:  # new marks mid-run: search from the start of the new path
                self._seg = np.zeros(1, dtype=np.int64)
                self._mark = 0
        return self._paths

    def _policy(
        self, paths: PathBatch, ts: TrackState, x: FloatArray, y: FloatArray, psi: FloatArray,
        v: FloatArray, steer: FloatArray,
    ) -> tuple[float, float]:  # fmt: skip
        raise NotImplementedError

    def command(self, state: VehicleState, marks: ArrayLike) -> tuple[Command, int, bool]:
        """One control step: ``(Command, index of the next mark, done)``."""
        paths = self._prepare(marks)
        x = np.array([state.x])
        y = np.array([state.y])
        psi = np.array([state.psi])
        v = np.array([state.v])
        ts = track_state(paths, self._seg, x, y, psi, self.config.reach_tol)
        self._seg = ts.seg
        self._mark = max(self._mark, int(ts.mark[0]))
        self.last_state = ts
        d_left = float(ts.d_left[0])
        brake = -self.params.max_decel
        if self._done or (state.v <= self.config.stop_speed and d_left <= self.config.stop_tol):
            self._done = True
            return Command(state.steer, brake), self._mark, True
        if d_left <= 0.0:
            return Command(state.steer, brake), self._mark, False
        steer_cmd, accel_cmd = self._policy(paths, ts, x, y, psi, v, np.array([state.steer]))
        return Command(steer_cmd, accel_cmd), self._mark, False

    @property
    def mark_index(self) -> int:
        """Index of the next mark to pass."""
        return self._mark

    @property
    def done(self) -> bool:
        """True once the car stands at the last mark."""
        return self._done


class PurePursuit(MarkTracker):
    """Geometric baseline: pure pursuit on the rear axle plus the curvature/stop speed profile."""

    def _policy(
        self, paths: PathBatch, ts: TrackState, x: FloatArray, y: FloatArray, psi: FloatArray,
        v: FloatArray, steer: FloatArray,
    ) -> tuple[float, float]:  # fmt: skip
        st, ac = expert_command(paths, ts, x, y, psi, v, self.config, self.params)
        return float(st[0]), float(ac[0])
