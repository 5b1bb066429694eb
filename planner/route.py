"""From the harmonic field's route to a route a car can drive: the field's path where the car fits
along it, and manoeuvres (forward and reverse, Reeds-Shepp closed) where it does not.

1. The field is descended from the start and the path centred by the elastic band.
2. The route is cut ``approach_distance`` before its end; from there a manoeuvre search
   (:func:`planner.manoeuvre.plan_manoeuvre`, the field's cost-to-go as heuristic) plans the bay
   entry to the cheapest of the goal poses (nose-in, back-in, or both).
3. The stretch before the cut is checked with the car's rectangle (:class:`FootprintChecker`).
   Where it is too tight (a gap between back-to-back bays a point fits through, a corner), the
   caller's ``resolve`` closes the gap and solves the field again, up to ``max_gap_closures``
   times; after that the whole way is one manoeuvre.
4. A bend sharper than the car's minimum radius (the centred path still turns like a point round
   aisle corners) is replaced by a manoeuvre from ``bend_margin`` before it to as far after it;
   a bend no manoeuvre drives is a gap, closed as in 3.
5. A start heading that does not follow the route (after an avoidance, in a trap) is joined to the
   route by a manoeuvre too.

Marks carry the gear: (m, 4) of x, y [m], heading the car faces [rad], gear (+1/-1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.band import Band, resample
from planner.errors import NoPathError, PlannerError
from planner.field import Field
from planner.footprint import CarShape, FootprintChecker
from planner.heuristic import field_cost_to_go
from planner.manoeuvre import Manoeuvre, SearchConfig, plan_manoeuvre
from planner.marks import arc_length, orientation_marks

FloatArray = NDArray[np.float64]
#: ``resolve(blocked)`` → a field solved with the points ``blocked`` (n, 2) [m] made obstacles.
Resolver = Callable[[FloatArray], Field]
FREE_REACH = 2.0  # [m] a start in the inflated obstacles descends from a free cell this near


@dataclass(frozen=True)
class RouteConfig:
    """How a car route is made from the field; lengths [m], angles [rad]."""

    approach_distance: float = 12.0  # [m] the bay manoeuvre starts this far before the end
    join_heading: float = math.radians(35.0)  # [rad] start heading off the route by more: join
    join_distance: float = 11.0  # [m] along the route to the pose a joining manoeuvre ends at
    max_gap_closures: int = 4
    bend_margin: float = 4.0  # [m] of route either side of a too-sharp bend the manoeuvre spans
    mark_spacing: float = 2.0  # [m] marks along the field's route
    manoeuvre_mark_spacing: float = 0.5  # [m] marks along manoeuvres (tight curves)
    search: SearchConfig = field(default_factory=SearchConfig)

    def __post_init__(self) -> None:
        for name in ("approach_distance", "join_distance", "mark_spacing"):
            if not getattr(self, name) > 0:
                raise PlannerError(f"RouteConfig.{name} must be > 0 [m]")
        if not self.manoeuvre_mark_spacing > 0:
            raise PlannerError("RouteConfig.manoeuvre_mark_spacing must be > 0 [m]")


@dataclass(frozen=True)
class CarRoute:
    """A drivable route: poses (k, 3) [m, m, rad] of the rear axle and the gear (k,) driven into
    each (as :class:`Manoeuvre` and control's marks take it); ``field_path`` the field's own
    path; ``manoeuvres`` the searched pieces in it; ``marks`` (m, 4) with the gear
    (``in_manoeuvre`` flags the marks of searched pieces); ``goal_index`` which goal the route
    ends at."""

    poses: FloatArray
    gear: NDArray[np.int64]
    field_path: FloatArray
    marks: FloatArray
    in_manoeuvre: NDArray[np.bool_]  # (m,) per mark: it belongs to a searched manoeuvre
    manoeuvres: tuple[Manoeuvre, ...]
    goal_index: int
    closed_gaps: int = 0
    whole_manoeuvre: bool = False

    @property
    def path(self) -> FloatArray:
        """(k, 2) rear-axle positions [m]."""
        return self.poses[:, :2]

    @cached_property
    def leg_starts(self) -> NDArray[np.int64]:
        """Index of each leg's first pose (a leg: a run of poses driven into in one gear; a
        tracker's segments are the same runs of the marks' gear)."""
        return np.concatenate([[0], np.flatnonzero(self.gear[1:] != self.gear[:-1]) + 1])

    @property
    def cusps(self) -> int:
        """Number of gear changes."""
        return int(np.count_nonzero(np.diff(self.gear[1:]))) if len(self.gear) > 2 else 0

    @property
    def length(self) -> float:
        """Distance driven along the route [m]."""
        return float(np.hypot(*np.diff(self.poses[:, :2], axis=0).T).sum())

    @property
    def reverse_length(self) -> float:
        """Distance driven in reverse [m]."""
        d = np.hypot(*np.diff(self.poses[:, :2], axis=0).T)
        return float(d[self.gear[1:] < 0].sum())

    @property
    def manoeuvre_seconds(self) -> float:
        """Planning wall time of the manoeuvre searches [s]."""
        return float(sum(m.seconds for m in self.manoeuvres))


class _TooTight(Exception):
    """A stretch of the route (pose indices) that no manoeuvre drives."""

    def __init__(self, indices: NDArray[np.int64]) -> None:
        super().__init__(f"route poses {indices[0]}..{indices[-1]} too tight for the car")
        self.indices = indices


def path_curvature(poses: FloatArray, window: float = 1.0) -> FloatArray:
    """Curvature [1/m] along poses (k, 3): heading change over ``window`` [m] of arc length."""
    s = arc_length(poses)
    psi = np.unwrap(poses[:, 2])
    lo = np.searchsorted(s, s - window / 2)
    hi = np.minimum(np.searchsorted(s, s + window / 2), len(s) - 1)
    ds = s[hi] - s[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(ds > 1e-9, (psi[hi] - psi[lo]) / ds, 0.0)
    return k


def path_poses(path: ArrayLike) -> FloatArray:
    """Poses (k, 3) along a path (k, 2) driven forward: heading along the path [rad]."""
    p = np.asarray(path, dtype=float)
    d = np.gradient(p, axis=0) if len(p) > 2 else np.diff(p, axis=0, append=p[-1:] * 2 - p[-2:-1])
    return np.column_stack([p, np.arctan2(d[:, 1], d[:, 0])])


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _cut(route: FloatArray, before_end: float) -> int:
    """Index of the route point ``before_end`` [m] of arc length before its end (0 if shorter)."""
    s = arc_length(route)
    return int(np.searchsorted(s, s[-1] - before_end))


def _at_distance(route: FloatArray, distance: float) -> int:
    s = arc_length(route)
    return min(int(np.searchsorted(s, distance)), len(route) - 1)


class RoutePlanner:
    """Car routes on one field (and the fields ``resolve`` gives when gaps are closed)."""

    def __init__(
        self,
        field: Field,
        checker: FootprintChecker,
        car: CarShape,
        goals: ArrayLike,
        band: Band | None = None,
        resolve: Resolver | None = None,
        config: RouteConfig | None = None,
    ) -> None:
        self.field = field
        self.checker = checker
        self.car = car
        self.goals = np.atleast_2d(np.asarray(goals, dtype=float))
        self.band = band
        self.resolve = resolve
        self.config = config or RouteConfig()
        self.cost_to_go = field_cost_to_go(field)
        self.closed_gaps = 0

    def plan(self, start: ArrayLike) -> CarRoute:
        """A drivable route from ``start`` (x, y, psi) to the cheapest goal; NoPathError if none."""
        s = np.asarray(start, dtype=float)[:3]
        cfg = self.config
        original = self.field
        while True:
            try:
                field_path = self._descend(s)
            except NoPathError:
                if self.field is original:
                    raise
                # the closed gaps cut the goal off: back to the first field, one manoeuvre
                self.field, self.cost_to_go = original, field_cost_to_go(original)
                field_path = self._descend(s)
                return self._assemble(field_path, [self._search(s)], whole=True)
            route = self.band(field_path) if self.band is not None else resample(field_path)
            cut = _cut(route, cfg.approach_distance)
            if cut < 2:  # close to the goal: one manoeuvre from here
                return self._assemble(field_path, [self._search(s)], whole=True)
            poses = path_poses(route[: cut + 1])
            join = self._join_index(s, poses)
            if join >= len(poses) - 2:  # the route is too short to join: one manoeuvre
                return self._assemble(field_path, [self._search(s)], whole=True)
            bad = join + np.flatnonzero(self.checker.collides(poses[join:]))
            if not len(bad):
                try:
                    return self._along(s, poses, join, field_path)
                except _TooTight as tight:  # a bend no manoeuvre drives: a gap, close it
                    bad = tight.indices
            if self.resolve is None or self.closed_gaps >= cfg.max_gap_closures:
                return self._assemble(field_path, [self._search(s)], whole=True)
            self._close_gap(self.resolve, poses, bad)

    def _descend(self, start: FloatArray) -> FloatArray:
        """The field's path (k, 2) from ``start``. A car can stand where a point may not: closer
        to an obstacle than the field's inflation (an avoidance left it there). The path then
        starts at the nearest cell within ``FREE_REACH`` from which the field descends."""
        x, y = float(start[0]), float(start[1])
        try:
            return self.field.descend((x, y))
        except NoPathError:
            near = nearest_reachable(self.field, (x, y), FREE_REACH)
            if near is None:
                raise
            return np.vstack([[x, y], self.field.descend(near)])

    def plan_out_and_in(
        self, start: ArrayLike, distances: tuple[float, ...] = (3.0, 2.0)
    ) -> CarRoute:
        """A correction: straight out along the car's own axis (backwards first, then forwards)
        by the first of ``distances`` [m] that is free, then a new approach to the goals. For a
        car that stopped short or angled at its goal, where a manoeuvre from the spot itself is
        too short to drive. NoPathError where none of these works."""
        s = np.asarray(start, dtype=float)[:3]
        field_path = np.array([s[:2], s[:2]])
        last: NoPathError | None = None
        for d in distances:
            for sign in (-1.0, 1.0):
                via = s + sign * d * np.array([math.cos(s[2]), math.sin(s[2]), 0.0])
                if self.checker.collides(via[None])[0]:
                    continue
                try:
                    out = self._search(s, goals=via[None], guided=False)
                    back_in = self._search(via)
                except NoPathError as exc:
                    last = exc
                    continue
                return self._assemble(field_path, [out, back_in], whole=True)
        raise last or NoPathError("no free pose to back out to from here: the car is boxed in")

    def plan_to(
        self,
        start: ArrayLike,
        goals: ArrayLike,
        checker: FootprintChecker | None = None,
        max_expansions: int = 20_000,
    ) -> CarRoute:
        """One manoeuvre from ``start`` to the first of ``goals`` (k, 3) it reaches: poses that
        are not the route's goals (a place to wait at, say), unguided by the field, its
        rectangle checked by ``checker`` (default: the route's). NoPathError where none."""
        cfg = replace(
            self.config.search,
            separate_goals=False,
            max_expansions=max_expansions,
            margin=(checker or self.checker).margin,
        )
        s = np.asarray(start, dtype=float)[:3]
        m = plan_manoeuvre(s, goals, checker or self.checker, self.car, cfg)
        return self._assemble(np.array([s[:2], s[:2]]), [m], whole=True)

    def _join_index(self, start: FloatArray, poses: FloatArray) -> int:
        """Where the route is joined: 0 if the car at ``start`` can drive on along it, else the
        pose ``join_distance`` along it (after a tight stretch right at the start, if any)."""
        cfg = self.config
        near = _at_distance(poses[:, :2], cfg.join_distance)
        bad = np.flatnonzero(self.checker.collides(poses[: near + 1]))
        if len(bad):  # tight right at the start (a point turns on the spot, a car cannot)
            beyond = poses[int(bad[-1]) :, :2]
            return int(bad[-1]) + _at_distance(beyond, cfg.join_distance)
        if abs(_wrap(float(start[2]) - float(poses[0, 2]))) > cfg.join_heading:
            return near
        return 0

    def _close_gap(self, resolve: Resolver, poses: FloatArray, bad: NDArray[np.int64]) -> None:
        """Re-solve the field with the first stretch where the car does not fit made an obstacle."""
        breaks = np.flatnonzero(np.diff(bad) > 1)
        end = int(bad[breaks[0]]) if len(breaks) else int(bad[-1])
        self.field = resolve(poses[int(bad[0]) : end + 1, :2])
        self.cost_to_go = field_cost_to_go(self.field)
        self.closed_gaps += 1

    def _along(
        self, start: FloatArray, poses: FloatArray, join: int, field_path: FloatArray
    ) -> CarRoute:
        """A joining manoeuvre (if ``join`` > 0), the route's poses to the cut with its too-sharp
        bends replaced by manoeuvres, the bay entry. Raises _TooTight for a bend none drives."""
        pieces: list[Manoeuvre | FloatArray] = []
        if join > 0:
            pieces.append(self._search(start, goals=poses[join][None]))
        a = join
        for lo, hi in self._sharp_bends(poses, join):
            try:
                bend = self._search(poses[lo], goals=poses[hi][None], guided=False)
            except NoPathError as exc:
                raise _TooTight(np.arange(lo, hi + 1)) from exc
            pieces += [poses[a : lo + 1], bend]
            a = hi
        pieces.append(poses[a:])
        try:
            pieces.append(self._search(poses[-1]))
        except NoPathError:
            # no entry from the cut: one search from the start (a larger window, more freedom)
            return self._assemble(field_path, [self._search(start)], whole=True)
        return self._assemble(field_path, pieces)

    def _sharp_bends(self, poses: FloatArray, join: int) -> list[tuple[int, int]]:
        """(first, last) pose indices round each stretch after ``join`` bending more sharply
        than the car's minimum radius, ``bend_margin`` of route added on either side."""
        cfg = self.config
        kappa = np.abs(path_curvature(poses))
        sharp = np.flatnonzero(kappa * self.car.min_radius > 1.0)
        sharp = sharp[sharp > join]
        if not len(sharp):
            return []
        s = arc_length(poses)
        out: list[tuple[int, int]] = []
        for i in sharp:
            lo = int(np.searchsorted(s, s[i] - cfg.bend_margin))
            hi = min(int(np.searchsorted(s, s[i] + cfg.bend_margin)), len(poses) - 1)
            lo = max(lo, join, out[-1][1] if out else 0)
            if out and lo <= out[-1][1] + 1:  # overlaps the previous stretch: widen it
                out[-1] = (out[-1][0], max(hi, out[-1][1]))
            elif hi > lo:
                out.append((lo, hi))
        return [(lo, hi) for lo, hi in out if hi < len(poses) - 1]

    def _search(
        self, start: ArrayLike, goals: FloatArray | None = None, guided: bool = True
    ) -> Manoeuvre:
        """A manoeuvre to ``goals`` (default: the route's goals); ``guided``: with the field's
        cost-to-go as heuristic (it leads to the route's goal, so not for pieces on the way)."""
        goals_ = self.goals if goals is None else goals
        use_field = guided and goals is None
        return plan_manoeuvre(
            start,
            goals_,
            self.checker,
            self.car,
            self.config.search,
            self.field if use_field else None,
            cost_to_go=self.cost_to_go if use_field else None,
        )

    def _assemble(
        self, field_path: FloatArray, pieces: list[Manoeuvre | FloatArray], whole: bool = False
    ) -> CarRoute:
        cfg = self.config
        poses, gears, marks, searched = [], [], [], []
        manoeuvres = tuple(p for p in pieces if isinstance(p, Manoeuvre))
        for p in pieces:
            if isinstance(p, Manoeuvre):
                poses.append(p.poses)
                gears.append(p.gear)
                marks.append(manoeuvre_marks(p, cfg.manoeuvre_mark_spacing))
                searched.append(np.ones(len(marks[-1]), dtype=bool))
            elif len(p) >= 2:  # a stretch of the field's route (a single pose joins two searches)
                poses.append(p)
                gears.append(np.ones(len(p), dtype=np.int64))
                m = orientation_marks(p[:, :2], spacing=cfg.mark_spacing)
                marks.append(np.column_stack([m, np.ones(len(m))]))
                searched.append(np.zeros(len(m), dtype=bool))
        goal_index = manoeuvres[-1].goal_index if manoeuvres else 0
        return CarRoute(
            poses=np.vstack(poses),
            gear=np.concatenate(gears),
            field_path=field_path,
            marks=np.vstack(marks),
            in_manoeuvre=np.concatenate(searched),
            manoeuvres=manoeuvres,
            goal_index=goal_index,
            closed_gaps=self.closed_gaps,
            whole_manoeuvre=whole,
        )


def nearest_reachable(
    field: Field, point: tuple[float, float], reach: float
) -> tuple[float, float] | None:
    """Centre [m] of the cell nearest to ``point`` within ``reach`` [m] that is free and
    connected to the goal in ``field`` (None where there is none)."""
    grid = field.grid
    res = grid.resolution
    n = int(math.ceil(reach / res))
    ny, nx = field.reachable.shape
    i0 = int(math.floor((point[0] - grid.origin[0]) / res))
    j0 = int(math.floor((point[1] - grid.origin[1]) / res))
    ia, ib = max(i0 - n, 0), min(i0 + n + 1, nx)
    ja, jb = max(j0 - n, 0), min(j0 + n + 1, ny)
    if ia >= ib or ja >= jb:
        return None
    jj, ii = np.nonzero(field.reachable[ja:jb, ia:ib])
    if not len(ii):
        return None
    cx = grid.origin[0] + (ii + ia + 0.5) * res
    cy = grid.origin[1] + (jj + ja + 0.5) * res
    d = np.hypot(cx - point[0], cy - point[1])
    k = int(np.argmin(d))
    return (float(cx[k]), float(cy[k])) if d[k] <= reach else None


def manoeuvre_marks(m: Manoeuvre, spacing: float) -> FloatArray:
    """Marks (n, 4) along a manoeuvre: every ``spacing`` [m] of each single-gear piece and at its
    end (the cusps), heading the car faces [rad], gear; one mark at its end if it has no length
    (it starts at a goal pose)."""
    out = []
    for poses, gear in m.segments():
        s = arc_length(poses)
        if s[-1] <= 1e-9:
            continue
        n = max(int(math.floor(s[-1] / spacing)), 1)
        at = np.concatenate([spacing * np.arange(1, n), [s[-1]]])
        at = at[(at > 0.25 * spacing) | (at == s[-1])]
        idx = np.minimum(np.searchsorted(s, at), len(poses) - 1)
        out.append(np.column_stack([poses[idx], np.full(len(idx), float(gear))]))
    if not out:  # the search started at a goal pose (a replan where the car already stands)
        last = float(m.gear[-1]) if len(m.gear) and m.gear[-1] != 0 else 1.0
        return np.append(m.poses[-1, :3], last)[None, :]
    return np.vstack(out)
