"""The paper driver's plan: the lot made into grids, the harmonic field, and the car route on it.

Two grids of the same lot: the *inflated* one (obstacles grown by the ego's half-width and the
safety margin: the paper's safety range) carries the harmonic field, and the *true* one (no
inflation) is what the car's rectangle is checked against. The route is the field's path where
the car fits along it plus manoeuvres, forward and reverse, where it does not (see
:mod:`planner.route`); the marks carry the gear.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from cosim.config import RunConfig
from cosim.drivers.makeway import BATCH, candidate_poses
from cosim.world.adapter import rectangles
from planner import (
    Band,
    CarRoute,
    CarShape,
    Field,
    FootprintChecker,
    NoPathError,
    OccupancyGrid,
    PlannerError,
    RouteConfig,
    RoutePlanner,
    SearchConfig,
    solve_field,
)
from sumo_net import Bay, LotGeometry, Scenario, occupancy_grid
from sumo_net.geometry import rasterise

BACK_WALL = 0.2  # [m] thickness of the planner-only wall across the back of the goal bay
GAP_BLOCK = 0.6  # [m] half-side of the squares closed where the route was too tight for the car
PARK_MODES = {"forward": ("nose-in",), "reverse": ("back-in",), "any": ("nose-in", "back-in")}


# (clearance margin [m], share of the steering lock) the route is planned with, in turn, after
# the run's own (RunConfig.manoeuvre_margin, plan_steer_share) found nothing: closer to the
# obstacles and nearer full lock, as a driver squeezes into a tight space
FALLBACK_RUNGS = ((0.1, 0.9), (0.05, 0.95))


def plan_rungs(config: RunConfig) -> tuple[tuple[float, float], ...]:
    """The (margin, steer share) pairs tried in turn: the run's own, then the tighter ones."""
    own = (config.manoeuvre_margin, config.plan_steer_share)
    return (own, *(r for r in FALLBACK_RUNGS if r[0] < own[0] or r[1] > own[1]))


def car_shape(config: RunConfig, steer_share: float | None = None) -> CarShape:
    """The planner's view of the run's vehicle: its rectangle, and a steering limit of
    ``steer_share`` (default ``plan_steer_share``) of the wheel's lock (the rest is the
    tracker's to correct with)."""
    p = config.vehicle
    share = config.plan_steer_share if steer_share is None else steer_share
    steer = share * p.max_steer  # [rad]
    return CarShape(p.wheelbase, p.front_overhang, p.rear_overhang, p.width, steer)


class Plan:
    """The field of one run, the current car route on it, and what replanning did."""

    def __init__(
        self,
        grid: OccupancyGrid,
        obstacles: OccupancyGrid,
        routers: Callable[[int, tuple[float, float, float]], RoutePlanner],
        start: tuple[float, float, float],
        rungs: int,
        goals: np.ndarray,
        goal_names: tuple[str, ...],
        wheel_lock: float,
    ) -> None:
        self.grid = grid  # inflated by the ego's half-width and the safety margin
        self.obstacles = obstacles  # true obstacles: the car's rectangle is checked on it
        # (rung, start) -> the route planner of that (margin, steer share), its footprint check
        # made for that start (see route_checker)
        self._routers = routers
        self.rungs = rungs
        self.rung = 0  # the rung the current route was planned on (never goes back up)
        self._start = start
        self.router = routers(0, start)
        self.wheel_lock = wheel_lock  # [rad] the car's own steering limit
        self.goals = goals  # (n, 3) rear-axle goal poses
        self.goal_names = goal_names  # "nose-in" / "back-in", one per goal
        self.failure: str | None = None  # why no route was found, if none was
        self.seconds = 0.0  # [s] planner wall time, replans included
        self.replans = 0
        self.route: CarRoute | None = None

    @property
    def field(self) -> Field:
        """The harmonic field the route currently follows."""
        return self.router.field

    @property
    def current(self) -> CarRoute:
        """The current route (NoPathError where none was found)."""
        if self.route is None:
            raise NoPathError("no drivable route was found for this plan")
        return self.route

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the route's rear-axle positions [m]."""
        return self.current.path if self.route is not None else np.zeros((0, 2))

    @property
    def marks(self) -> np.ndarray:
        """(m, 4) orientation marks x, y [m], heading [rad], gear."""
        return self.current.marks if self.route is not None else np.zeros((0, 4))

    @property
    def field_path(self) -> np.ndarray:
        """(j, 2) the field's own steepest-descent path [m] of the current route."""
        return self.current.field_path if self.route is not None else np.zeros((0, 2))

    def set_start(self, start: tuple[float, float, float]) -> None:
        """Plan the route from ``start`` (x, y, psi); where no drivable one exists, ``route``
        stays None and ``failure`` says why."""
        t0 = time.perf_counter()
        try:
            self.route = self._plan(start)
        except NoPathError as exc:
            self.failure = str(exc)
        finally:
            self.seconds += time.perf_counter() - t0

    def replan(self, start: tuple[float, float, float]) -> bool:
        """A new route from ``start``; False (the route kept) where none is found. Where none
        is found on the route planners in use (``start`` closer to an obstacle than their
        margin, say, where an avoidance left the car), they are made again for ``start`` and
        it is tried once more, as :meth:`correct` does."""
        if self._adopt(lambda: self._plan(start)):
            return True
        route = self._restart(start)
        if route is None:
            return False
        self.route = route
        self.replans += 1
        return True

    def correct(self, start: tuple[float, float, float]) -> bool:
        """A correction from a standstill near the goal: out along the car's axis and in again
        (:meth:`planner.RoutePlanner.plan_out_and_in`); False (the route kept) where none.

        Where that fails (e.g. the car stands closer to something than the plan's margin, so its
        start is in collision), the route planners are made again for this start, from the first
        rung on, as :func:`make_plan` does (:func:`route_checker` frees the cells under the car),
        and the correction is tried once more."""
        if self._adopt(lambda: self.router.plan_out_and_in(start)):
            return True
        self._restart(start)
        return self._adopt(lambda: self.router.plan_out_and_in(start))

    def make_way(
        self, start: tuple[float, float, float], keep_out: np.ndarray, standing: np.ndarray
    ) -> bool:
        """A short manoeuvre from ``start`` to a pose out of ``keep_out`` (m, 4, 2), the way a
        car waiting for the ego will drive (see :mod:`cosim.drivers.makeway`), clear of the
        parked cars and of ``standing`` (n, 4, 2), the cars not parked that stand near; False
        (the route kept) where none is found."""
        cells = rasterise(list(standing), *_raster(self.obstacles))
        router = self.router
        grid = self.obstacles.with_occupied(cells)
        checker = route_checker(grid, router.car, self.goals, start, router.checker.margin)
        goals = candidate_poses(start, keep_out, checker, router.car)
        old = self.route
        for k in range(0, len(goals), BATCH):
            if self._adopt(partial(router.plan_to, start, goals[k : k + BATCH], checker)):
                if old is not None:  # still heading for the same goal, after the wait
                    self.route = replace(self.current, goal_index=old.goal_index)
                return True
        return False

    def _restart(self, start: tuple[float, float, float]) -> CarRoute | None:
        """Route planners made again for ``start``, from the first rung on, settled on the rung
        a route from ``start`` is found on (the last one where none is); that route."""
        self._start = start
        self.rung = 0
        self.router = self._routers(0, start)
        t0 = time.perf_counter()
        try:
            return self._plan(start)
        except NoPathError:
            return None
        finally:
            self.seconds += time.perf_counter() - t0

    def _adopt(self, make: Callable[[], CarRoute]) -> bool:
        """Take the route ``make`` plans (timed as planner time); False where it finds none."""
        t0 = time.perf_counter()
        try:
            route = make()
        except PlannerError:
            return False
        finally:
            self.seconds += time.perf_counter() - t0
        self.route = route
        self.replans += 1
        return True

    def follow(
        self,
        field: Field,
        start: tuple[float, float, float],
        max_length: float = math.inf,
        cars: np.ndarray | None = None,
    ) -> bool:
        """The route again from ``start`` on ``field`` (the field refreshed with moving cars, on
        the same raster); False (the route kept) where none is found or the new one is longer
        than ``max_length`` [m] (a detour the long way round a car that will soon be gone).
        ``cars`` (ny, nx): the cells of those cars (their footprints and sweeps, grown), which
        the band keeps clear and the route's manoeuvres (the bay entry) are checked against."""
        router = self.router
        old, band, checker = router.field, router.band, router.checker
        router.field = field
        if cars is not None:
            grid = self.obstacles.with_occupied(cars)
            router.band = Band(grid, field.grid)
            router.checker = route_checker(grid, router.car, self.goals, start, checker.margin)
        try:
            route = router.plan(start)
        except PlannerError:
            route = None
        finally:
            router.band, router.checker = band, checker
        if route is None or route.length > max_length:
            self.router.field = old
            return False
        self.route = route
        return True

    def _plan(self, start: tuple[float, float, float]) -> CarRoute:
        """A route on the current rung, else on the tighter ones; the last rung's NoPathError."""
        while True:
            try:
                return self.router.plan(start)
            except NoPathError:
                if self.rung + 1 >= self.rungs:
                    raise
                self.rung += 1
                self.router = self._routers(self.rung, self._start)

    def summary(self) -> dict[str, Any]:
        """Planner entries of the run summary."""
        r = self.route
        return {
            "planner_method": self.field.method,
            "planner_seconds": self.seconds,
            "planner_iterations": int(self.field.iterations),
            "replans": self.replans,
            "closed_gaps": self.router.closed_gaps,
            "route_margin_m": self.router.checker.margin,
            "route_steer_share": self.router.car.max_steer / self.wheel_lock,
            "path_length_m": r.length if r is not None else 0.0,
            "planned_cusps": r.cusps if r is not None else 0,
            "planned_reverse_m": r.reverse_length if r is not None else 0.0,
            "parked_as": self.goal_names[r.goal_index] if r is not None else None,
            "marks": len(r.marks) if r is not None else 0,
        }


def back_wall(bay: Bay) -> np.ndarray:
    """(1, 4, 2) a thin planner-only wall across the back of ``bay``: the field may not lead
    through an empty bay behind it."""
    back = 2.0 * np.asarray(bay.centre, dtype=float) - np.asarray(bay.entry, dtype=float)
    back += (BACK_WALL / 2) * np.array([math.cos(bay.heading), math.sin(bay.heading)])
    axis = np.array([-math.sin(bay.heading), math.cos(bay.heading)])
    width = 2.0 * float(np.max(np.abs((bay.polygon - bay.centre) @ axis)))
    return rectangles(back[None], np.array([bay.heading]), np.array([BACK_WALL]), np.array([width]))


def goal_set(scenario: Scenario) -> tuple[np.ndarray, tuple[str, ...]]:
    """The goal poses (n, 3) [m, m, rad] the route may end at, and their names."""
    poses = np.array([[g.x, g.y, g.psi] for g in scenario.goal_poses()])
    names = PARK_MODES[scenario.park] if scenario.goal_bay is not None else ("pose",)
    return poses, names


def make_plan(
    geometry: LotGeometry,
    scenario: Scenario,
    parked: np.ndarray,
    config: RunConfig,
    start: tuple[float, float, float] | None = None,
) -> Plan:
    """Grids from the area and the parked cars' rectangles, field, car route and marks, from
    ``start`` (x, y, psi; default: the scenario's start).

    The field's goal is the goal's body centre (a bay's centre). Where no drivable route exists
    the plan has no route and says why (``Plan.failure``).
    """
    t0 = time.perf_counter()
    goals, names = goal_set(scenario)
    off = config.vehicle.rear_to_centre  # [m]
    goal = (
        float(goals[0, 0] + off * math.cos(goals[0, 2])),
        float(goals[0, 1] + off * math.sin(goals[0, 2])),
    )
    solid = parked
    if scenario.goal_bay is not None:  # a bay is entered from its own aisle
        wall = back_wall(geometry.bay(scenario.goal_bay))
        solid = np.concatenate([parked, wall]) if len(parked) else wall
    inflation = config.vehicle.width / 2 + config.safety_margin
    grid = occupancy_grid(geometry, config.resolution, obstacles=solid, inflation=inflation)
    obstacles = occupancy_grid(geometry, config.resolution, obstacles=parked, inflation=0.0)
    fld = solve_field(grid, goal=goal, method=config.planner_method)

    def resolve(blocked: np.ndarray) -> Field:
        """The field again with the too-tight stretch ``blocked`` (n, 2) [m] closed."""
        return solve_field(close_cells(grid, blocked), goal=goal, method=config.planner_method)

    if start is None:
        start = (scenario.ego_start.x, scenario.ego_start.y, scenario.ego_start.psi)
    band = Band(obstacles, grid)
    rungs = plan_rungs(config)

    def router(rung: int, start: tuple[float, float, float]) -> RoutePlanner:
        """The route planner of one (margin, steer share) rung."""
        margin, share = rungs[rung]
        car = car_shape(config, share)
        checker = route_checker(obstacles, car, goals, start, margin)
        route_config = RouteConfig(
            mark_spacing=config.mark_spacing,
            # bounded by expansions, never by the clock: a search that a loaded machine cut
            # short would make the same scenario and seed drive differently
            search=SearchConfig(margin=checker.margin, max_seconds=None),
        )
        return RoutePlanner(fld, checker, car, goals, band, resolve, route_config)

    plan = Plan(grid, obstacles, router, start, len(rungs), goals, names, config.vehicle.max_steer)
    plan.seconds = time.perf_counter() - t0
    plan.set_start(start)
    return plan


MARGIN_STEPS = (0.15, 0.1, 0.05)  # [m] smaller margins tried where the wanted one does not fit
START_GROW = 0.3  # [m] round the rectangle: cells freed where a car stands on occupied ones


def route_checker(
    obstacles: OccupancyGrid,
    car: CarShape,
    goals: np.ndarray,
    start: tuple[float, float, float],
    wanted: float,
) -> FootprintChecker:
    """The footprint check of the route: with the clearance margin ``wanted`` [m], or a smaller
    one of ``MARGIN_STEPS`` where the goal itself leaves less room (a 4.5 m car in a 4.9 m bay
    has 0.2 m at either end) or the car already stands closer (a new plan from where an
    avoidance left it). With none of them free, the last (the planner then says why)."""
    checker = FootprintChecker(obstacles, car, margin=wanted)
    for margin in (wanted, *(m for m in MARGIN_STEPS if m < wanted)):
        checker = FootprintChecker(obstacles, car, margin=margin)
        if not checker.collides(np.array([start]))[0] and not checker.collides(goals).all():
            return checker
    if checker.collides(np.array([start]))[0]:
        # the car stands on cells the grid calls occupied but our collision check does not (an
        # avoidance left it partly off the paved area, inside the lot's outline): where it stands
        # is free, or it would have collided; free those cells, so that it can drive away
        # Beyond the grid the checker counts everything as occupied, and no cell there can be
        # freed: a car standing nearer the lot's edge than the margin (the stopping check may
        # stand it 0.04 m from it) could never start. So the grid gets a ring of occupied cells
        # first, wide enough for the rectangle grown by START_GROW and the margin (pinned by
        # test_a_car_standing_nearer_the_grids_edge_than_every_margin_can_start).
        ring = int(math.ceil((START_GROW + checker.margin) / obstacles.resolution)) + 1
        res, (ox, oy) = obstacles.resolution, obstacles.origin
        ringed = OccupancyGrid(
            np.pad(obstacles.occupied, ring, constant_values=True),
            res,
            (ox - ring * res, oy - ring * res),
        )
        under = rasterise([car.rectangle(start, grow=START_GROW)], *_raster(ringed))
        freed = OccupancyGrid(ringed.occupied & ~under, res, ringed.origin)
        checker = FootprintChecker(freed, car, margin=checker.margin)
    return checker


def _raster(grid: OccupancyGrid) -> tuple[tuple[int, int], tuple[float, float], float]:
    return grid.occupied.shape, grid.origin, grid.resolution


def close_cells(grid: OccupancyGrid, points: np.ndarray) -> OccupancyGrid:
    """``grid`` with squares of half-side ``GAP_BLOCK`` round ``points`` (n, 2) [m] occupied."""
    closed = grid.occupied.copy()
    reach = int(math.ceil(GAP_BLOCK / grid.resolution))
    xmin, xmax, ymin, ymax = grid.extent
    for x, y in points:
        if not (xmin <= x < xmax and ymin <= y < ymax):
            continue  # the band can push a route's point off the grid's edge: nothing to close
        i, j = grid.world_to_cell(float(x), float(y))  # (column, row)
        closed[max(j - reach, 0) : j + reach + 1, max(i - reach, 0) : i + reach + 1] = True
    return OccupancyGrid(closed, grid.resolution, grid.origin)
