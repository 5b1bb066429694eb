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

Gears and cusps. Marks may be ``(m, 3)`` (all forward: exactly the behaviour above) or ``(m, 4)``
``[x, y, heading, gear]`` with gear +1 (forward) or -1 (reverse). The heading of a mark is where
the car FACES (a reversing car travels along ``heading + pi``); ``gear[i]`` is the gear in which
the car drives from mark ``i - 1`` to mark ``i``, so the last mark of a run of equal gears is the
cusp. The marks are split into single-gear segments: a segment is its run of marks with the
previous run's cusp mark in front (the car stands there when the segment starts). A segment is
tracked like a whole path of its own - its end is approached with the stop profile - and the car
must stand (``|v| <= stop_speed``) within ``manoeuvre_stop_tol`` of the cusp before the tracker
switches to the next segment and its gear (:attr:`MarkTracker.gear`); standing there, it first
turns the wheels to the new segment's angle (within ``cusp_steer_tol``, braking meanwhile: a
manoeuvre's arcs are at the minimum turning radius, where a car that rolls off with straight wheels
cannot get back onto them), then drives on; ``done`` comes at the end of the last one. The vehicle
must then be stepped in that gear (``step_vehicle(..., gear=tracker.gear)``: speed in
``[-max_reverse_speed, 0]`` in reverse, and ``accel`` counts along the direction of travel, so a
negative ``accel`` brakes in either gear).

Reverse is tracked by mirroring: with rear-axle reference, a car reversing at speed ``-u`` with
wheel angle ``delta`` moves exactly like a car facing ``heading + pi`` driving forward at ``u``
with wheel angle ``-delta`` (the curvature of the path of the rear axle flips sign with the
direction of travel). So a reverse segment is tracked in this *travel frame*: the marks' headings
and the car's heading turn by pi, speed and wheel angle change sign, the forward geometry and
features apply unchanged - pure pursuit then aims at a look-ahead point *behind* the car on the
path, steering the rear axle round it - and the wheel angle command changes sign back. The reverse
speed profile cruises at ``TrackerConfig.reverse_speed``.

Marks with gears are tracked as a manoeuvre (``(m, 3)`` marks never are): each segment's path goes
on past its end along the curvature of its last metre (a cusp often lies on an arc at full lock,
and a straight extension would make the look-ahead under-steer into it), the look-ahead starts at
``manoeuvre_lookahead_min``, cusps and the end count as reached within ``manoeuvre_stop_tol`` (a
correction may be a few decimetres long), and the speed drops where the wheel angle the path needs
jumps (:func:`steer_jump_speed`: manoeuvre arcs switch from full lock one way to the other at a
point, the wheels turn at ``max_steer_rate``). A path planned at exactly the minimum turning radius
leaves no steering in reserve: an error of heading at a cusp then cannot be corrected on the
following full-lock arc, so planners should keep a margin (e.g. plan with ``max_steer`` 0.55 of the
car's 0.6 rad).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.errors import ControlError
from control.types import Command, VehicleParams, VehicleState

__all__ = ["MarkTracker", "PathBatch", "PurePursuit", "Segment", "TrackerConfig", "split_segments"]
__all__ += ["to_travel_frame", "wrap_angle"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

EXTENSION = 30.0  # [m] virtual straight past the last mark, along its heading
APPROACH = 5.0  # [m] virtual straight before the first mark, along its heading
ARC_FIT = 1.0  # [m] segments of gear marks: the end curvature is fitted over this last stretch
ARC_EXTENSION = 4.0  # [m] ... and the path goes on along that arc for this long, then straight
ARC_STEP = 0.25  # [m] point spacing of that arc
WINDOW = 6  # segments searched ahead of the current one when projecting
LOOKAHEAD_OFFSETS = (1.0, 2.0, 3.0, 4.5, 6.0)  # [m] path points given to the NN, ahead of s
CURVATURE_OFFSETS = (0.0, 2.0, 4.0)  # [m] curvature samples given to the NN, ahead of s
SPEED_OFFSETS = (0.0, 1.0, 2.0, 3.0, 4.5, 6.0, 8.0)  # [m] curvature look-ahead of the speed profile
JUMP_OFFSETS = np.arange(0.0, 6.01, 0.25)  # [m] wheel-angle samples ahead (manoeuvres)
JUMP_WINDOW = 2  # samples either side (+-0.5 m) in which a wheel-angle change counts as a jump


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
    reverse_speed: float = 0.8  # [m/s] cruise speed in reverse (below max_reverse_speed)
    cusp_steer_tol: float = 0.05  # [rad] after a cusp, steer standing until this close
    # marks with gears are tracked as a manoeuvre (see the module docstring):
    manoeuvre_lookahead_min: float = 1.0  # [m] shorter look-ahead
    manoeuvre_stop_tol: float = 0.05  # [m] stand this close to a cusp / the end (not stop_tol)
    steer_jump_tol: float = 0.2  # [m] a jump of the wheel angle may be spread over this distance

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


@dataclass(frozen=True)
class Segment:
    """One single-gear piece of the marks, in its travel frame.

    ``marks (k, 3)``: positions and the heading of travel (the car's heading + pi in reverse);
    ``index (k,)``: each mark's index in the caller's marks array (``None`` for ``(m, 3)`` marks,
    whose indices are those of the de-duplicated marks, as always); ``gear``: +1 or -1.
    """

    marks: FloatArray
    index: IntArray | None
    gear: int


def split_segments(marks: ArrayLike) -> list[Segment]:
    """Split marks ``(m, 3)`` (one forward segment) or ``(m, 4)`` (with gear) at the cusps.

    See the module docstring for the gear convention. Raises :class:`ControlError` for a bad
    shape, non-finite values or a gear other than +-1.
    """
    arr = np.asarray(marks, dtype=float)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4) or arr.shape[0] < 1:
        raise ControlError(
            "marks must be an array of shape (m, 3) [x, y, heading] or (m, 4) [x, y, heading, "
            f"gear] with m >= 1, got {arr.shape}"
        )
    if arr.shape[1] == 3:
        return [Segment(marks=arr, index=None, gear=1)]
    if not np.all(np.isfinite(arr)):
        raise ControlError("marks contain non-finite values; check the planner output")
    gear = arr[:, 3]
    if not np.all((gear == 1.0) | (gear == -1.0)):
        raise ControlError(
            f"marks' gear column must hold +1 (forward) or -1 (reverse), got {np.unique(gear)}"
        )
    starts = np.concatenate([[0], np.nonzero(gear[1:] != gear[:-1])[0] + 1])
    ends = np.append(starts[1:], len(arr))
    out = []
    for a, b in zip(starts, ends, strict=True):
        idx = np.arange(max(a - 1, 0), b)  # the previous run's cusp in front
        pts = arr[idx, :3].copy()
        keep = np.ones(len(idx), dtype=bool)
        keep[1:] = np.hypot(*(pts[1:, :2] - pts[:-1, :2]).T) > 1e-6
        idx, pts = idx[keep], pts[keep]
        g = int(gear[a])
        if g < 0:
            pts[:, 2] = wrap_angle(pts[:, 2] + np.pi)
        out.append(Segment(marks=pts, index=idx, gear=g))
    return out


def to_travel_frame(
    psi: ArrayLike, v: ArrayLike, steer: ArrayLike, gear: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Heading, speed and wheel angle in the frame of the direction of travel of ``gear``.

    Forward rows come back unchanged (bit for bit); reverse rows as ``(psi + pi, -v, -steer)``.
    The same map turns a travel-frame wheel angle back into the car's (``steer = gear * s``).
    """
    psi_a = np.asarray(psi, dtype=float)
    rev = np.asarray(gear) < 0
    return (
        np.where(rev, wrap_angle(psi_a + np.pi), psi_a),
        np.where(rev, -np.asarray(v, dtype=float), v),
        np.where(rev, -np.asarray(steer, dtype=float), steer),
    )


def _end_arc(m: FloatArray, n_arc: int) -> tuple[FloatArray, FloatArray]:
    """Points ``(n_arc, 2)`` and headings of the arc continuing marks ``m`` past their end, with
    the curvature of their last ``ARC_FIT`` metres (heading change over distance, at most
    ``1 / 2 m``); a single mark gives a straight."""
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(m[::-1, :2], axis=0).T))])
    j = int(np.searchsorted(d, ARC_FIT))  # marks from the end, first one >= ARC_FIT back
    j = min(j, len(m) - 1)
    kappa = 0.0
    if j > 0 and d[j] > 1e-6:
        kappa = float(wrap_angle(m[-1, 2] - m[-1 - j, 2])) / d[j]
        kappa = max(-0.5, min(0.5, kappa))  # [1/m]
    s = ARC_STEP * np.arange(1, n_arc + 1)
    th = m[-1, 2] + kappa * s
    # exact arc: chord of length s * sinc(kappa s / 2) at the mean heading
    chord = s * np.sinc(kappa * s / (2 * np.pi))
    mid = m[-1, 2] + 0.5 * kappa * s
    pts = m[-1, :2] + np.stack([chord * np.cos(mid), chord * np.sin(mid)], axis=1)
    return pts, th


class PathBatch:
    """``N`` mark polylines, padded to one length, with arc length and segment directions."""

    def __init__(
        self, marks_list: list[FloatArray], arc_end: bool | Sequence[bool] | NDArray[Any] = False
    ) -> None:
        """Build from a list of validated mark arrays ``(m_i, 3)``.

        ``arc_end`` (used for marks with gears, whose segments often end on an arc at a cusp):
        past the last mark the path first goes on along the curvature of its last ``ARC_FIT``
        metres for ``ARC_EXTENSION`` metres, then straight, so that the look-ahead near a cusp
        does not fall onto a straight the car cannot follow. Without it (``(m, 3)`` marks, as
        always), the extension is straight along the last heading.
        """
        n = len(marks_list)
        if n == 0:
            raise ControlError("PathBatch needs at least one path")
        prepared = [check_marks(marks) for marks in marks_list]
        arcs = np.broadcast_to(np.asarray(arc_end, dtype=bool), (n,))
        n_arc = round(ARC_EXTENSION / ARC_STEP) if arcs.any() else 0
        n_pts = max(len(m) for m in prepared) + 2 + n_arc  # + approach, arc and extension
        pts = np.empty((n, n_pts, 2))
        hd = np.empty((n, n_pts))
        n_marks = np.empty(n, dtype=np.int64)
        for i, m in enumerate(prepared):
            k = len(m)
            first = np.array([math.cos(m[0, 2]), math.sin(m[0, 2])])
            pts[i, 0] = m[0, :2] - APPROACH * first
            pts[i, 1 : k + 1] = m[:, :2]
            hd[i, 0] = m[0, 2]
            hd[i, 1 : k + 1] = m[:, 2]
            end, h_end = m[-1, :2], m[-1, 2]
            if arcs[i]:
                arc_pts, arc_hd = _end_arc(m, n_arc)
                pts[i, k + 1 : k + 1 + n_arc] = arc_pts
                hd[i, k + 1 : k + 1 + n_arc] = arc_hd
                end, h_end = arc_pts[-1], arc_hd[-1]
            last = np.array([math.cos(h_end), math.sin(h_end)])
            e = k + 1 + (n_arc if arcs[i] else 0)
            pts[i, e:] = end + EXTENSION * last
            hd[i, e:] = h_end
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


def speed_reference(
    paths: PathBatch, ts: TrackState, cfg: TrackerConfig, gear: FloatArray | None = None
) -> FloatArray:
    """Cruise speed limited by the curvature ahead (with comfortable deceleration) [m/s].

    ``gear`` (N,) picks the cruise speed per row (``reverse_speed`` where -1); ``None``: forward.
    """
    cruise: Any = cfg.cruise_speed
    if gear is not None:
        cruise = np.where(gear > 0, cfg.cruise_speed, cfg.reverse_speed)
    off = np.array(SPEED_OFFSETS)
    kappa = np.abs(paths.curvature_at(ts.s[:, None] + off[None, :]))
    v_curve = np.sqrt(cfg.lat_accel / np.maximum(kappa, 1e-6))
    v_allowed = np.sqrt(v_curve**2 + 2 * cfg.comfort_decel * off[None, :])
    return np.minimum(cruise, v_allowed.min(axis=1))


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


def steer_jump_speed(
    paths: PathBatch, ts: TrackState, cfg: TrackerConfig, params: VehicleParams
) -> FloatArray:
    """Speed [m/s] at which the wheels keep up with the path's jumps of wheel angle ahead.

    A manoeuvre's arcs change from full lock one way to the other (or to straight) at a point,
    but the wheels turn at ``max_steer_rate``. At each sample ahead the wheel angle the path
    needs, ``atan(wheelbase * curvature)`` (within the steering limit), may jump by ``J`` within
    +-0.5 m; crossing it at ``max_steer_rate * steer_jump_tol / J`` spreads the jump over
    ``steer_jump_tol`` metres. Approaching it, the limit rises with the comfortable deceleration.
    """
    q = ts.s[:, None] + JUMP_OFFSETS[None, :]
    need = _clip(
        np.arctan(params.wheelbase * paths.curvature_at(q)), -params.max_steer, params.max_steer
    )
    w = JUMP_WINDOW
    pad = np.pad(need, ((0, 0), (w, w)), mode="edge")
    k = need.shape[1]
    win = np.stack([pad[:, i : i + k] for i in range(2 * w + 1)])
    jump = win.max(axis=0) - win.min(axis=0)  # [rad]
    v_at = params.max_steer_rate * cfg.steer_jump_tol / np.maximum(jump, 1e-6)
    return np.sqrt(v_at**2 + 2 * cfg.comfort_decel * JUMP_OFFSETS[None, :]).min(axis=1)


def expert_command(
    paths: PathBatch,
    ts: TrackState,
    x: FloatArray,
    y: FloatArray,
    psi: FloatArray,
    v: FloatArray,
    cfg: TrackerConfig,
    params: VehicleParams,
    gear: FloatArray | None = None,
    manoeuvre: NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Pure pursuit on the rear axle with the speed profile: ``(steer [rad], accel [m/s^2])``.

    Everything in the travel frame (see :func:`to_travel_frame`); ``gear`` only picks the cruise
    speed. In reverse the look-ahead point lies behind the car and the returned wheel angle is
    the travel frame's (the car's is ``gear * steer``). Rows with ``manoeuvre`` (marks with
    gears) look ahead from ``manoeuvre_lookahead_min`` and slow down for wheel-angle jumps
    (:func:`steer_jump_speed`); ``None`` (``(m, 3)`` marks): neither.
    """
    ld_min: Any = cfg.lookahead_min
    if manoeuvre is not None:
        ld_min = np.where(manoeuvre, cfg.manoeuvre_lookahead_min, cfg.lookahead_min)
    ld = _clip(ld_min + cfg.lookahead_gain * v, ld_min, cfg.lookahead_max)
    gx, gy = paths.points_at((ts.s + ld)[:, None])
    lx, ly = to_car_frame(gx, gy, x, y, psi)
    lx, ly = lx[:, 0], ly[:, 0]
    dist2 = np.maximum(lx * lx + ly * ly, 1e-6)
    steer = np.arctan(2.0 * params.wheelbase * ly / dist2)
    steer = _clip(steer, -params.max_steer, params.max_steer)
    v_ref = speed_reference(paths, ts, cfg, gear)
    if manoeuvre is not None and manoeuvre.any():
        v_ref = np.where(
            manoeuvre, np.minimum(v_ref, steer_jump_speed(paths, ts, cfg, params)), v_ref
        )
    accel = limit_for_stop(cfg.speed_gain * (v_ref - v), v, ts.d_left, cfg)
    accel = _clip(accel, -params.max_decel, params.max_accel)
    return steer, accel


class MarkTracker:
    """Scalar mark-following skeleton: segments and gears, mark index, stops at cusps and at the
    end; subclasses give the policy (in the travel frame, see the module docstring)."""

    def __init__(self, config: TrackerConfig | None = None, params: VehicleParams | None = None):
        """``config``/``params`` default to :class:`TrackerConfig()`/:class:`VehicleParams()`."""
        self.config = config if config is not None else TrackerConfig()
        self.params = params if params is not None else VehicleParams()
        self.reset()

    def reset(self) -> None:
        """Forget the path, the mark index, the segment and the done flag (before a new run)."""
        self._marks_key: FloatArray | None = None
        self._marks_obj: object = None
        self._segments: list[Segment] = []
        self._paths_list: list[PathBatch] = []
        self._k = 0  # current segment
        self._seg = np.zeros(1, dtype=np.int64)
        self._mark = 0
        self._done = False
        self._stopping = False
        self._settling = False  # standing after a cusp, turning the wheels first
        self._gear_marks = False  # marks (m, 4): tracked as a manoeuvre
        self.last_state: TrackState | None = None

    def _prepare(self, marks: ArrayLike) -> None:
        if marks is self._marks_obj and self._paths_list:
            return  # the same array object as last step: nothing to rebuild
        self._marks_obj = marks
        arr = np.asarray(marks, dtype=float)
        key = self._marks_key
        if (
            not self._paths_list
            or key is None
            or key.shape != arr.shape
            or not np.array_equal(key, arr)
        ):
            fresh = not self._paths_list
            self._segments = split_segments(arr)
            self._gear_marks = arr.ndim == 2 and arr.shape[1] == 4
            self._paths_list = [
                PathBatch([seg.marks], arc_end=self._gear_marks) for seg in self._segments
            ]
            self._marks_key = arr.copy()
            if not fresh:  # new marks mid-run: search from the start of the new path
                self._seg = np.zeros(1, dtype=np.int64)
                self._mark = 0
                self._k = 0
                self._stopping = self._settling = False

    def _policy(
        self, paths: PathBatch, ts: TrackState, x: FloatArray, y: FloatArray, psi: FloatArray,
        v: FloatArray, steer: FloatArray, gear: FloatArray, manoeuvre: NDArray[np.bool_] | None,
    ) -> tuple[float, float]:  # fmt: skip
        raise NotImplementedError

    def _track(self, state: VehicleState) -> tuple[TrackState, float, float, float]:
        """Project the car on the current segment: ``(ts, psi, v, steer)`` in its travel frame."""
        seg = self._segments[self._k]
        if seg.gear > 0:
            psi_t, v_t, steer_t = state.psi, state.v, state.steer
        else:
            psi_t = float(wrap_angle(state.psi + math.pi))
            v_t, steer_t = -state.v, -state.steer
        ts = track_state(
            self._paths_list[self._k],
            self._seg,
            np.array([state.x]),
            np.array([state.y]),
            np.array([psi_t]),
            self.config.reach_tol,
        )
        self._seg = ts.seg
        local = int(ts.mark[0])
        self._mark = max(self._mark, local if seg.index is None else int(seg.index[local]))
        self.last_state = ts
        return ts, psi_t, v_t, steer_t

    def command(self, state: VehicleState, marks: ArrayLike) -> tuple[Command, int, bool]:
        """One control step: ``(Command, index of the next mark, done)``.

        Step the car afterwards in :attr:`gear` (it may have changed in this call, at a cusp).
        """
        self._prepare(marks)
        cfg = self.config
        brake = -self.params.max_decel
        tol = cfg.manoeuvre_stop_tol if self._gear_marks else cfg.stop_tol  # [m]
        while True:
            ts, psi_t, v_t, steer_t = self._track(state)
            d_left = float(ts.d_left[0])
            if self._k == len(self._segments) - 1:  # the last segment: stop and done
                self._stopping = False
                if self._done or (v_t <= cfg.stop_speed and d_left <= tol):
                    self._done = True
                    return Command(state.steer, brake), self._mark, True
                if d_left <= 0.0:
                    return Command(state.steer, brake), self._mark, False
                break
            if abs(v_t) <= cfg.stop_speed and d_left <= tol:  # standing at the cusp
                self._k += 1
                self._seg = np.zeros(1, dtype=np.int64)
                self._settling = True
                continue
            self._stopping = d_left <= max(tol, v_t * v_t / (2 * cfg.comfort_decel))
            if d_left <= 0.0:
                return Command(state.steer, brake), self._mark, False
            break
        gear = self._segments[self._k].gear
        steer_cmd, accel_cmd = self._policy(
            self._paths_list[self._k], ts, np.array([state.x]), np.array([state.y]),
            np.array([psi_t]), np.array([v_t]), np.array([steer_t]), np.array([float(gear)]),
            np.array([True]) if self._gear_marks else None,
        )  # fmt: skip
        steer_out = gear * steer_cmd if gear < 0 else steer_cmd
        if self._settling:  # a manoeuvre's tight arc needs the wheels turned before it starts
            if abs(state.v) <= cfg.stop_speed and abs(steer_out - state.steer) > cfg.cusp_steer_tol:
                return Command(steer_out, brake), self._mark, False
            self._settling = False
        return Command(steer_out, accel_cmd), self._mark, False

    @property
    def mark_index(self) -> int:
        """Index of the next mark to pass."""
        return self._mark

    @property
    def done(self) -> bool:
        """True once the car stands at the last mark."""
        return self._done

    @property
    def gear(self) -> int:
        """Gear of the segment being tracked: +1 forward, -1 reverse (+1 before any marks)."""
        return self._segments[self._k].gear if self._segments else 1

    def follows(self, marks: object) -> bool:
        """Whether the segments (:attr:`segment_index`) are those of ``marks``: the array
        object last tracked."""
        return bool(self._segments) and marks is self._marks_obj

    @property
    def segment_count(self) -> int:
        """Number of single-gear segments in the marks (0 before any marks)."""
        return len(self._segments)

    @property
    def segment_index(self) -> int:
        """Index of the single-gear segment being tracked (0 for ``(m, 3)`` marks)."""
        return self._k

    @property
    def n_segments(self) -> int:
        """Number of single-gear segments of the current marks (cusps + 1; 0 before any)."""
        return len(self._segments)

    @property
    def stopping_for_cusp(self) -> bool:
        """True while the car brakes for, or stands at, the cusp that ends its segment (within
        ``manoeuvre_stop_tol`` or its comfortable braking distance of it); False on the last
        segment."""
        return self._stopping


class PurePursuit(MarkTracker):
    """Geometric baseline: pure pursuit on the rear axle plus the curvature/stop speed profile
    (forward, and in reverse in the travel frame with the look-ahead point behind the car)."""

    def _policy(
        self, paths: PathBatch, ts: TrackState, x: FloatArray, y: FloatArray, psi: FloatArray,
        v: FloatArray, steer: FloatArray, gear: FloatArray, manoeuvre: NDArray[np.bool_] | None,
    ) -> tuple[float, float]:  # fmt: skip
        st, ac = expert_command(paths, ts, x, y, psi, v, self.config, self.params, gear, manoeuvre)
        return float(st[0]), float(ac[0])
