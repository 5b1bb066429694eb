"""Sonar-like range sensor: beams from the car body outline against rectangles and segments.

Every beam is a ray from the body centre in the beam's direction (``psi + beam_angle``); its range
is measured from the point where the ray leaves the car's own body rectangle, so a reading is the
free distance between the body outline and the nearest obstacle edge along the beam. Obstacles
are oriented rectangles ``(n, 4, 2)`` (other cars) and line segments ``(m, 2, 2)`` (lot boundary).
An obstacle edge inside the own body gives range 0. Noise and dropout come from the caller's
:class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control._sonar_kernel import all_finite, scan_ranges
from control.errors import ControlError
from control.types import VehicleParams, VehicleState

__all__ = ["REAR_HALF_WIDTH", "SonarConfig", "rear_range", "sonar_scan", "sonar_scan_reference"]

REAR_HALF_WIDTH = math.pi / 4  # [rad] beams this close to straight back count as rear beams

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SonarConfig:
    """Beam layout and sensor imperfections.

    ``fov`` is the angular spread of the beams around the heading: ``2*pi`` (the default) spaces
    ``n_beams`` evenly around the car with one beam straight ahead; a smaller value spreads them
    evenly over ``[-fov/2, +fov/2]`` (ends included).
    """

    n_beams: int = 12
    max_range: float = 8.0  # [m]
    noise_std: float = 0.0  # [m] standard deviation of additive Gaussian noise
    dropout: float = 0.0  # probability that a beam returns max_range (no echo)
    fov: float = 2 * math.pi  # [rad]

    def __post_init__(self) -> None:
        if not (isinstance(self.n_beams, int) and 1 <= self.n_beams <= 360):
            raise ControlError(
                f"SonarConfig.n_beams must be an int in 1..360, got {self.n_beams!r}"
            )
        if not (math.isfinite(self.max_range) and self.max_range > 0):
            raise ControlError(
                f"SonarConfig.max_range must be a positive number of metres, got {self.max_range!r}"
            )
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ControlError(f"SonarConfig.noise_std must be >= 0 [m], got {self.noise_std!r}")
        if not (0.0 <= self.dropout <= 1.0):
            raise ControlError(
                f"SonarConfig.dropout must be a probability in [0, 1], got {self.dropout!r}"
            )
        if not (0.0 < self.fov <= 2 * math.pi):
            raise ControlError(f"SonarConfig.fov must be in (0, 2*pi] rad, got {self.fov!r}")

    @property
    def beam_angles(self) -> FloatArray:
        """Beam directions relative to the heading [rad], ascending, in ``(-pi, pi]``."""
        n = self.n_beams
        if self.fov >= 2 * math.pi - 1e-12:
            ang = 2 * np.pi * np.arange(n) / n
            ang = np.where(ang > np.pi + 1e-12, ang - 2 * np.pi, ang)
            return np.sort(ang)
        if n == 1:
            return np.zeros(1)
        return np.linspace(-self.fov / 2, self.fov / 2, n)


def _as_segments(rects: ArrayLike | None, segments: ArrayLike | None) -> FloatArray:
    parts = [np.zeros((0, 2, 2))]
    if rects is not None:
        r = np.asarray(rects, dtype=float)
        if r.size:
            if r.ndim != 3 or r.shape[1:] != (4, 2):
                raise ControlError(f"rects must have shape (n, 4, 2), got {r.shape}")
            parts.append(np.stack([r, np.roll(r, -1, axis=1)], axis=2).reshape(-1, 2, 2))
    if segments is not None:
        s = np.asarray(segments, dtype=float)
        if s.size:
            if s.ndim != 3 or s.shape[1:] != (2, 2):
                raise ControlError(f"segments must have shape (m, 2, 2), got {s.shape}")
            parts.append(s)
    out = np.concatenate(parts, axis=0)
    if not np.all(np.isfinite(out)):
        raise ControlError("obstacle rectangles/segments contain non-finite coordinates")
    return out


_NO_RECTS = np.zeros((0, 4, 2))
_NO_SEGMENTS = np.zeros((0, 2, 2))
# beam angles and body distances per (config, params), keyed by identity (the objects are kept
# in the value, so an id is not reused while its entry lives)
_LAYOUTS: dict[tuple[int, int], tuple[SonarConfig, VehicleParams, FloatArray, FloatArray]] = {}
_MAX_LAYOUTS = 64


def _beam_layout(config: SonarConfig, params: VehicleParams) -> tuple[FloatArray, FloatArray]:
    """Beam angles relative to the heading [rad] and each beam's distance [m] from the body
    centre to the own outline, computed once per (config, params) as the reference does."""
    key = (id(config), id(params))
    hit = _LAYOUTS.get(key)
    if hit is not None and hit[0] is config and hit[1] is params:
        return hit[2], hit[3]
    rel = config.beam_angles
    half_l, half_w = params.length / 2, params.width / 2
    with np.errstate(divide="ignore"):
        t_body = np.minimum(half_l / np.abs(np.cos(rel)), half_w / np.abs(np.sin(rel)))
    if len(_LAYOUTS) >= _MAX_LAYOUTS:
        _LAYOUTS.clear()
    _LAYOUTS[key] = (config, params, rel, t_body)
    return rel, t_body


def _obstacles(value: ArrayLike | None, shape: tuple[int, int], name: str) -> FloatArray:
    """``rects`` (n, 4, 2) or ``segments`` (m, 2, 2) as a C-contiguous float array (an empty one
    for None or no entries), checked as :func:`_as_segments` checks them."""
    if value is None:
        return _NO_RECTS if shape == (4, 2) else _NO_SEGMENTS
    a = np.ascontiguousarray(value, dtype=float)
    if not a.size:
        return _NO_RECTS if shape == (4, 2) else _NO_SEGMENTS
    if a.ndim != 3 or a.shape[1:] != shape:
        count = "n" if name == "rects" else "m"
        raise ControlError(
            f"{name} must have shape ({count}, {shape[0]}, {shape[1]}), got {a.shape}"
        )
    if not all_finite(a):
        raise ControlError("obstacle rectangles/segments contain non-finite coordinates")
    return a


def sonar_scan(
    state: VehicleState,
    params: VehicleParams,
    rects: ArrayLike | None,
    segments: ArrayLike | None,
    config: SonarConfig,
    rng: np.random.Generator | None = None,
) -> FloatArray:
    """Ranges ``(n_beams,)`` [m] from the body outline, ``config.max_range`` where nothing is hit.

    ``rng`` is required when ``config.noise_std > 0`` or ``config.dropout > 0``. The same ranges,
    bit for bit, and the same draws from ``rng`` as :func:`sonar_scan_reference`; the ray-edge
    intersections run in one compiled loop (:mod:`control._sonar_kernel`).
    """
    _check_rng(config, rng)
    r = _obstacles(rects, (4, 2), "rects")
    s = _obstacles(segments, (2, 2), "segments")
    rel, t_body = _beam_layout(config, params)
    rc = params.rear_to_centre
    cx = state.x + rc * math.cos(state.psi)
    cy = state.y + rc * math.sin(state.psi)
    ang = state.psi + rel
    ranges = scan_ranges(cx, cy, np.cos(ang), np.sin(ang), t_body, r, s, config.max_range)
    return _imperfect(ranges, config, rng)


def _check_rng(config: SonarConfig, rng: np.random.Generator | None) -> None:
    if (config.noise_std > 0 or config.dropout > 0) and rng is None:
        raise ControlError(
            "sonar_scan needs a numpy Generator (rng=...) when noise_std or dropout is set"
        )


def _imperfect(
    ranges: FloatArray, config: SonarConfig, rng: np.random.Generator | None
) -> FloatArray:
    """Gaussian noise on the echoes (not on max_range), then dropout, drawn from ``rng``."""
    if config.noise_std > 0 and rng is not None:
        noisy = ranges + rng.normal(0.0, config.noise_std, ranges.shape)
        ranges = np.where(ranges < config.max_range, np.clip(noisy, 0.0, config.max_range), ranges)
    if config.dropout > 0 and rng is not None:
        ranges = np.where(rng.random(ranges.shape) < config.dropout, config.max_range, ranges)
    return ranges


def sonar_scan_reference(
    state: VehicleState,
    params: VehicleParams,
    rects: ArrayLike | None,
    segments: ArrayLike | None,
    config: SonarConfig,
    rng: np.random.Generator | None = None,
) -> FloatArray:
    """:func:`sonar_scan` in plain numpy, all beams against all edges as matrices: the reference
    the compiled scan is tested against (and the benchmark's baseline)."""
    _check_rng(config, rng)
    segs = _as_segments(rects, segments)
    c, s = math.cos(state.psi), math.sin(state.psi)
    rc = params.rear_to_centre
    centre = np.array([state.x + rc * c, state.y + rc * s])
    rel = config.beam_angles
    ang = state.psi + rel
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # (B, 2)

    # distance from the body centre to the own outline along each beam (body frame)
    half_l, half_w = params.length / 2, params.width / 2
    with np.errstate(divide="ignore"):
        t_body = np.minimum(half_l / np.abs(np.cos(rel)), half_w / np.abs(np.sin(rel)))

    ranges = np.full(rel.shape, config.max_range)
    if len(segs):
        p = segs[:, 0, :]  # (K, 2)
        e = segs[:, 1, :] - p  # (K, 2)
        w = p - centre  # (K, 2)
        # centre + t*d = p + u*e  ->  t = cross(w, e) / cross(d, e), u = cross(w, d) / cross(d, e)
        den = dirs[:, None, 0] * e[None, :, 1] - dirs[:, None, 1] * e[None, :, 0]  # (B, K)
        t_num = w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]  # (1, K)
        u_num = w[None, :, 0] * dirs[:, None, 1] - w[None, :, 1] * dirs[:, None, 0]  # (B, K)
        ok = np.abs(den) > 1e-12
        safe = np.where(ok, den, 1.0)
        t = t_num / safe
        u = u_num / safe
        hit = ok & (t >= 0) & (u >= 0) & (u <= 1)
        t_hit = np.where(hit, t, np.inf).min(axis=1)
        ranges = np.clip(t_hit - t_body, 0.0, config.max_range)
    return _imperfect(ranges, config, rng)


def rear_range(
    ranges: ArrayLike, beam_angles: ArrayLike, half_width: float = REAR_HALF_WIDTH
) -> float:
    """Smallest range [m] of the beams facing backwards (within ``half_width`` [rad] of
    straight back; with the default 12 beams: 150, 180 and -150 degrees); ``inf`` if none.

    What the supervisor watches while reversing (``Situation.rear_range``).
    """
    r = np.asarray(ranges, dtype=float)
    a = np.asarray(beam_angles, dtype=float)
    if r.shape != a.shape or r.ndim != 1:
        raise ControlError(
            f"ranges {r.shape} and beam_angles {a.shape} must be 1-d arrays of the same length"
        )
    off = np.abs((a + 2 * np.pi) % (2 * np.pi) - np.pi)  # angle away from straight back [rad]
    rear = off <= half_width + 1e-9
    return float(r[rear].min()) if rear.any() else math.inf
