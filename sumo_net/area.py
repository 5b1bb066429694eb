"""Free-form parking areas: the vehicle's size, polygon checks and the road through an area.

A free area is a drivable region (a simple polygon) with polygon obstacles in it. SUMO needs at
least one lane to exist at all, and traffic needs lanes to drive on, so :func:`plan_road` finds
the longest straight stretch of the area that is clear of obstacles and walls, and netconvert
builds a road there (edges ``in`` and ``out``, its two directions).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from sumo_net.errors import ScenarioError
from sumo_net.geometry import points_in_polygon
from sumo_net.lot import EGO_REAR_OVERHANG, EGO_WIDTH, Pose

Ring = tuple[tuple[float, float], ...]  # a polygon as vertices (x [m], y [m]), not repeated

LANE_WIDTH = 3.0  # [m] width of one lane of the road through a free area
ROAD_MARGIN = 0.3  # [m] least clearance between a road's edge and a wall or obstacle
MIN_ROAD_LENGTH = 5.0  # [m] a shorter clear stretch cannot hold a car
FIT_TOLERANCE = 0.005  # [m] a car footprint may touch a wall or an obstacle by this much
PARK_MODES = ("forward", "reverse", "any")


def _finite(v: Any, key: str, lo: float, hi: float, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(f"{key} = {v!r} is not a number; allowed {lo}..{hi} {unit}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{key} = {v!r} is out of range; allowed {lo}..{hi} {unit}")
    return float(v)


@dataclass(frozen=True)
class VehicleSpec:
    """The ego's size and steering limit (``[vehicle]``); the defaults are the 4.5 x 1.8 m car.

    ``cosim`` turns it into ``control.VehicleParams`` (same field names).
    """

    wheelbase: float = 2.7  # [m] rear axle to front axle
    front_overhang: float = 0.9  # [m] front axle to front bumper
    rear_overhang: float = EGO_REAR_OVERHANG  # [m] rear bumper to rear axle
    width: float = EGO_WIDTH  # [m]
    max_steer: float = 0.6  # [rad] largest front-wheel angle

    def __post_init__(self) -> None:
        for name, lo, hi, unit in (
            ("wheelbase", 1.0, 6.0, "m"),
            ("front_overhang", 0.0, 3.0, "m"),
            ("rear_overhang", 0.0, 3.0, "m"),
            ("width", 1.0, 3.5, "m"),
            ("max_steer", 0.1, 1.2, "rad"),
        ):
            object.__setattr__(
                self, name, _finite(getattr(self, name), f"vehicle.{name}", lo, hi, unit)
            )

    @property
    def length(self) -> float:
        """Bumper to bumper [m]."""
        return self.rear_overhang + self.wheelbase + self.front_overhang

    @property
    def min_turning_radius(self) -> float:
        """Radius of the rear-axle centre's circle at full steer [m]."""
        return self.wheelbase / math.tan(self.max_steer)

    def footprint(self, pose: Pose) -> np.ndarray:
        """Corners (4, 2), counter-clockwise, of the car at rear-axle ``pose``."""
        c, s = math.cos(pose.psi), math.sin(pose.psi)
        fwd, lat = np.array([c, s]), np.array([-s, c])
        p = np.array([pose.x, pose.y])
        back, front = p - self.rear_overhang * fwd, p + (self.wheelbase + self.front_overhang) * fwd
        half = self.width / 2 * lat
        return np.array([back - half, front - half, front + half, back + half])


# --------------------------------------------------------------------------------------------
# polygons
def signed_area(poly: np.ndarray) -> float:
    """Shoelace area [m^2], positive for counter-clockwise vertices."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray, eps: float) -> bool:
    return (
        min(a[0], b[0]) - eps <= p[0] <= max(a[0], b[0]) + eps
        and min(a[1], b[1]) - eps <= p[1] <= max(a[1], b[1]) + eps
    )


def segments_intersect(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """True if segments ab and cd share a point (touching counts)."""
    scale = max(float(np.abs(np.stack([a, b, c, d])).max()), 1.0)
    eps = 1e-12 * scale * scale
    d1, d2 = _orient(c, d, a), _orient(c, d, b)
    d3, d4 = _orient(a, b, c), _orient(a, b, d)
    if ((d1 > eps and d2 < -eps) or (d1 < -eps and d2 > eps)) and (
        (d3 > eps and d4 < -eps) or (d3 < -eps and d4 > eps)
    ):
        return True
    tol = 1e-9 * scale
    return (
        (abs(d1) <= eps and _on_segment(c, d, a, tol))
        or (abs(d2) <= eps and _on_segment(c, d, b, tol))
        or (abs(d3) <= eps and _on_segment(a, b, c, tol))
        or (abs(d4) <= eps and _on_segment(a, b, d, tol))
    )


def self_intersection(poly: np.ndarray) -> tuple[int, int] | None:
    """Indices (i, j) of two non-adjacent edges that meet (edge i runs from vertex i), or None."""
    n = len(poly)
    nxt = np.roll(poly, -1, axis=0)
    lo, hi = np.minimum(poly, nxt), np.maximum(poly, nxt)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # they share vertex 0
            if (lo[i] > hi[j] + 1e-9).any() or (lo[j] > hi[i] + 1e-9).any():
                continue
            if segments_intersect(poly[i], nxt[i], poly[j], nxt[j]):
                return i, j
    return None


def as_ring(value: Any, key: str) -> Ring:
    """Validate a polygon given as ``[[x, y], ...]`` and return it as a tuple of vertices.

    A last vertex equal to the first is dropped (both closed and implicitly closed lists are
    accepted). ScenarioError if a vertex is not two finite numbers, if fewer than three distinct
    vertices remain or they enclose no area (an open polyline), or if edges cross or touch.
    """
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ScenarioError(f"{key} = {value!r} is not a list of [x, y] vertices")
    pts: list[tuple[float, float]] = []
    for i, v in enumerate(value):
        if isinstance(v, str | bytes) or not isinstance(v, Sequence | np.ndarray) or len(v) != 2:
            raise ScenarioError(f"{key}[{i}] = {v!r} is not a vertex [x, y] in metres")
        xy = []
        for c in v:
            if isinstance(c, bool) or not isinstance(c, int | float | np.floating | np.integer):
                raise ScenarioError(f"{key}[{i}] = {v!r}: coordinates must be numbers [m]")
            if not math.isfinite(float(c)) or abs(float(c)) > 1e7:
                raise ScenarioError(
                    f"{key}[{i}] = {v!r}: coordinates must be finite and within 1e7 m; "
                    "shift huge coordinates to a local origin first"
                )
            xy.append(float(c))
        if not pts or math.dist(pts[-1], xy) > 1e-9:
            pts.append((xy[0], xy[1]))
    if len(pts) > 1 and math.dist(pts[0], pts[-1]) <= 1e-9:
        pts.pop()
    if len(pts) < 3:
        raise ScenarioError(
            f"{key} has {len(pts)} distinct vertices; a closed polygon needs at least 3"
        )
    arr = np.array(pts)
    hit = self_intersection(arr)
    if hit is not None:
        i, j = hit
        raise ScenarioError(
            f"{key} is self-intersecting: edge {i} ({pts[i]} -> {pts[(i + 1) % len(pts)]}) meets "
            f"edge {j} ({pts[j]} -> {pts[(j + 1) % len(pts)]}); give the vertices in order "
            "around the outline"
        )
    span = float(np.ptp(arr, axis=0).max())
    if abs(signed_area(arr)) <= 1e-9 * max(span * span, 1.0):
        raise ScenarioError(f"{key} encloses no area (its vertices are collinear): {pts}")
    return tuple(pts)


def ring_array(ring: Ring) -> np.ndarray:
    """A read-only (k, 2) array of ``ring``, counter-clockwise."""
    a = np.array(ring, dtype=float)
    if signed_area(a) < 0:
        a = a[::-1].copy()
    a.setflags(write=False)
    return a


def point_in_ring(p: tuple[float, float], poly: np.ndarray) -> bool:
    """Point strictly inside (crossing number)."""
    return bool(points_in_polygon(np.array([p], dtype=float), poly)[0])


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """True if polygons ``a`` and ``b`` share interior or boundary points."""
    for i in range(len(a)):
        for j in range(len(b)):
            if segments_intersect(a[i], a[(i + 1) % len(a)], b[j], b[(j + 1) % len(b)]):
                return True
    return point_in_ring(tuple(a[0]), b) or point_in_ring(tuple(b[0]), a)


def shrink_rect(rect: np.ndarray, by: float) -> np.ndarray:
    """The rectangle (4, 2) shrunk by ``by`` [m] towards its centre on every side."""
    c = rect.mean(axis=0)
    u = rect[1] - rect[0]
    v = rect[3] - rect[0]
    u = u / np.linalg.norm(u) * by
    v = v / np.linalg.norm(v) * by
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    out = rect + signs[:, :1] * u + signs[:, 1:] * v
    return out if np.all(np.sign(out - c) == np.sign(rect - c)) else np.array([c] * 4)


def rect_fits(rect: np.ndarray, area: np.ndarray, obstacles: Sequence[np.ndarray]) -> str:
    """'' if the rectangle lies in ``area`` and off every obstacle, else what is wrong."""
    r = shrink_rect(rect, FIT_TOLERANCE)
    for k in range(4):
        for j in range(len(area)):
            if segments_intersect(r[k], r[(k + 1) % 4], area[j], area[(j + 1) % len(area)]):
                return "crosses the area boundary"
    if not point_in_ring(tuple(r[0]), area):
        return "lies outside the area"
    for i, obs in enumerate(obstacles):
        if polygons_overlap(r, obs):
            return f"overlaps obstacle {i}"
    return ""


# --------------------------------------------------------------------------------------------
# the road through a free area
@dataclass(frozen=True, eq=False)
class RoadPlan:
    """The straight road netconvert builds in a free area.

    ``a`` → ``b`` is the centre line (nodes ``a`` and ``b``). Two-way: edge ``in`` (a → b) and
    ``out`` (b → a), each one lane of ``LANE_WIDTH`` on its right of the centre line; one-way:
    edge ``in`` only, one lane centred on the line.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    two_way: bool
    lanes: dict[str, np.ndarray]  # edge id -> analytic lane centre line (2, 2)
    successors: dict[str, tuple[str, ...]]

    @property
    def length(self) -> float:
        """Centre-line length [m]."""
        return math.dist(self.a, self.b)


def _clearance(pts: np.ndarray, area: np.ndarray, obstacles: Sequence[np.ndarray]) -> np.ndarray:
    """Distance [m] from each point to the nearest wall or obstacle; 0 outside the free space."""
    best = np.full(len(pts), np.inf)
    px, py = pts[:, 0], pts[:, 1]
    for poly in (area, *obstacles):
        for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            dx, dy = bx - ax, by - ay
            t = np.clip(((px - ax) * dx + (py - ay) * dy) / max(dx * dx + dy * dy, 1e-18), 0, 1)
            np.minimum(best, (px - ax - t * dx) ** 2 + (py - ay - t * dy) ** 2, out=best)
    out = np.sqrt(best)
    free = points_in_polygon(pts, area)
    for obs in obstacles:
        free &= ~points_in_polygon(pts, obs)
    return np.where(free, out, 0.0)


def _directions(area: np.ndarray, headings: Sequence[float]) -> list[float]:
    cands = [0.0, math.pi / 2, *headings]
    for p, q in zip(area, np.roll(area, -1, axis=0), strict=True):
        cands.append(math.atan2(q[1] - p[1], q[0] - p[0]))
    out: list[float] = []
    for c in cands:
        c = c % math.pi
        if all(abs((c - o + math.pi / 2) % math.pi - math.pi / 2) > math.radians(1) for o in out):
            out.append(c)
    return out


def _longest_run(free: np.ndarray) -> tuple[int, int]:
    """(start, stop) of the longest run of True in a 1-D array (stop exclusive)."""
    best, cur = (0, 0), None
    for i, f in enumerate([*free.tolist(), False]):
        if f and cur is None:
            cur = i
        elif not f and cur is not None:
            if i - cur > best[1] - best[0]:
                best = (cur, i)
            cur = None
    return best


def _clearance_lines(
    area: np.ndarray, obstacles: Sequence[np.ndarray], headings: Sequence[float]
) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Per direction: sample points (n_lines, n_samples, 2), their clearance [m], the spacing.

    The lines of one direction are parallel, ``step`` [m] apart, and sampled every ``step``.
    """
    ctr = (area.min(axis=0) + area.max(axis=0)) / 2
    half = float(np.linalg.norm(area.max(axis=0) - area.min(axis=0))) / 2
    step = max(0.25, half / 80)  # [m]
    ts = np.arange(-half, half + step / 2, step)
    out = []
    for th in _directions(area, headings):
        u, n = np.array([math.cos(th), math.sin(th)]), np.array([-math.sin(th), math.cos(th)])
        pts = ctr + ts[:, None, None] * n + ts[None, :, None] * u
        clear = _clearance(pts.reshape(-1, 2), area, obstacles).reshape(len(ts), len(ts))
        out.append((pts, clear, step))
    return out


def _best_line(
    lines: list[tuple[np.ndarray, np.ndarray, float]], need: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """End points of the longest sampled stretch with clearance >= ``need`` [m], or None."""
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for pts, clear, step in lines:
        for row in range(len(pts)):
            i0, i1 = _longest_run(clear[row] >= need)
            length = (i1 - i0 - 1) * step
            if i1 - i0 >= 2 and (best is None or length > best[0] + 1e-9):
                best = (length, pts[row, i0], pts[row, i1 - 1])
    if best is None or best[0] < MIN_ROAD_LENGTH:
        return None
    return best[1], best[2]


@lru_cache(maxsize=32)
def plan_road(
    area: Ring, obstacles: tuple[Ring, ...], headings: tuple[float, ...] = ()
) -> RoadPlan:
    """The longest straight road clear of walls and obstacles by ``ROAD_MARGIN``.

    Directions tried: x, y, the area's edge directions and ``headings`` (the ego's start and goal
    headings). A two-way road (two lanes) where one fits, else a one-way road (one lane);
    ScenarioError if not even a one-lane road of MIN_ROAD_LENGTH fits.
    """
    poly = ring_array(area)
    lines = _clearance_lines(poly, [ring_array(o) for o in obstacles], headings)
    for two_way in (True, False):
        need = (2 if two_way else 1) * LANE_WIDTH / 2 + ROAD_MARGIN
        line = _best_line(lines, need)
        if line is None:
            continue
        a, b = line
        t = (b - a) / np.linalg.norm(b - a)
        right = np.array([t[1], -t[0]]) * LANE_WIDTH / 2
        succ: dict[str, tuple[str, ...]]
        if two_way:
            lanes = {
                "in": np.array([a + right, b + right]),
                "out": np.array([b - right, a - right]),
            }
            succ = {"in": ("out",), "out": ("in",)}  # U-turn at the dead ends
        else:
            lanes, succ = {"in": np.array([a, b])}, {"in": ()}
        for v in lanes.values():
            v.setflags(write=False)
        return RoadPlan(
            (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), two_way, lanes, succ
        )
    raise ScenarioError(
        f"the area has no straight stretch {MIN_ROAD_LENGTH} m long and "
        f"{LANE_WIDTH + 2 * ROAD_MARGIN} m wide clear of walls and obstacles, so SUMO gets no "
        "lane; enlarge [area] boundary or move obstacles"
    )
