"""The world of one co-simulation: SUMO, the parked and moving cars, the ego's body, its sensors and
the end conditions, behind ``reset()`` / ``step(command)``.

A driver never touches SUMO. It gets a :class:`Context` once (``sim.context``) and an
:class:`Observation` every step, and answers with a :class:`control.Command`; the world moves the
ego with the kinematic model, places it in SUMO with ``moveToXY``, makes traffic yield to it, steps
SUMO, reads every car, checks collisions with our own geometry, scans the sonar (every controller
period) and says whether the run has ended (:class:`Events`).

Order inside one step (it fixes the step logs): kinematic step → yielding → ``moveToXY`` →
pedestrians walked (``cosim.world.pedestrians``) → ``simulationStep`` → pull-outs and arrivals
(:class:`cosim.world.users.RoadUsers`) → read SUMO → velocities → collision check and clearances →
sonar (on controller ticks) → goal, collision and stall checks.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from types import TracebackType

import numpy as np

from control import Command, VehicleState, footprint, sonar_scan, step_vehicle
from cosim.config import RunConfig
from cosim.errors import SimulationError
from cosim.world.adapter import SumoAdapter
from cosim.world.ending import EndCheck
from cosim.world.geometry import (
    ego_checks,
    points_in_polygon,
    polygon_segments_distance,
)
from cosim.world.observation import Context, Events, Observation, OtherCars
from cosim.world.pedestrians import Walkers, join, vehicles_only
from cosim.world.traffic import VelocityEstimator
from cosim.world.users import RoadUsers
from sumo_net import BuiltScenario, LotGeometry, Scenario, build

EGO_BODY = (4.5, 1.8)  # [m] length, width the pull-out script keeps clear of (a parked car)


def wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi] [rad]."""
    return math.atan2(math.sin(angle), math.cos(angle))


class ParkingSim:
    """One scenario in SUMO with an externally driven ego (a context manager).

    ``sim = ParkingSim(scenario, config)``; ``obs = sim.reset(seed=...)``;
    ``obs, events = sim.step(command)`` until ``events.done``; ``sim.close()`` (or ``with``).
    ``reset`` builds the SUMO files once (into ``work_dir``, a temporary folder if None) and
    restarts SUMO on every call, so one object serves many episodes of the same scenario.
    """

    def __init__(
        self, scenario: Scenario, config: RunConfig | None = None, work_dir: Path | None = None
    ) -> None:
        self.scenario = scenario
        self.config = with_scenario_vehicle(config or RunConfig(), scenario)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if work_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="parkcosim-")
            work_dir = Path(self._tmp.name)
        self.work_dir = Path(work_dir)
        self.built: BuiltScenario | None = None
        self._adapter: SumoAdapter | None = None
        # wall time [s] of the world's parts; drivers keep their own
        self.timers = {"build": 0.0, "sumo": 0.0, "checks": 0.0, "sensors": 0.0, "kinematics": 0.0}
        self.events = Events()
        self._context: Context | None = None

    # -- lifecycle ---------------------------------------------------------------------------
    def __enter__(self) -> ParkingSim:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close SUMO and remove the temporary files (harmless when already closed)."""
        if self._adapter is not None:
            try:
                self._adapter.close()
            finally:
                self._adapter = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    @property
    def context(self) -> Context:
        """What a driver gets once per run (valid after :meth:`reset`)."""
        if self._context is None:
            raise SimulationError("the simulation has not been reset: call sim.reset() first")
        return self._context

    @property
    def built_scenario(self) -> BuiltScenario:
        """The SUMO files and lot geometry (valid after :meth:`reset`)."""
        if self.built is None:
            raise SimulationError("the scenario has not been built: call sim.reset() first")
        return self.built

    @property
    def adapter(self) -> SumoAdapter:
        """The running SUMO (valid after :meth:`reset`)."""
        if self._adapter is None:
            raise SimulationError("SUMO is not running: call sim.reset() first")
        return self._adapter

    def reset(self, seed: int | None = None) -> Observation:
        """Start (or restart) SUMO, settle the parked cars, insert the ego; the first observation.

        ``seed`` (default: ``config.seed``) goes to SUMO's ``--seed`` and the sonar's generator.
        SUMO is closed again if anything here fails.
        """
        seed = self.config.seed if seed is None else seed
        if not isinstance(seed, int) or seed < 0:
            raise SimulationError(f"seed must be an integer >= 0, got {seed!r}")
        if self.built is None:
            t0 = time.perf_counter()
            self.built = build(self.scenario, self.work_dir)
            self.timers["build"] += time.perf_counter() - t0
        if self._adapter is not None:
            self._adapter.close()
        try:
            return self._start(self.built, seed)
        except BaseException:
            self.close()
            raise

    def _start(self, built: BuiltScenario, seed: int) -> Observation:
        cfg, scenario = self.config, self.scenario
        t_s = time.perf_counter()
        self._adapter = SumoAdapter(
            built.sumocfg_file,
            seed=seed,
            step_length=cfg.step_length,
            gui=cfg.gui,
            vehicle=cfg.vehicle,
        )
        self._adapter.start()
        self._rng = np.random.default_rng(seed)
        self._adapter.warm_up({f"parked_{b}" for b in scenario.occupied}, cfg.warmup_max)
        traffic = self._adapter.traffic()
        geometry = built.geometry
        goals = scenario.goal_poses()
        start = scenario.ego_start
        self.state = VehicleState(start.x, start.y, start.psi, 0.0, 0.0)
        self._context = Context(
            scenario=scenario,
            geometry=geometry,
            config=cfg,
            vehicle=cfg.vehicle,
            sonar=cfg.sonar,
            parked=traffic.rects[traffic.parked],
            start=self.state,
            goal=goals[0],
            goals=goals,
        )
        self._adapter.add_ego(self.state, nearest_edge(geometry.lanes, (start.x, start.y)))
        self._users = RoadUsers(scenario, geometry, EGO_BODY)
        self._cars: OtherCars | None = None
        self._walkers = Walkers(scenario, cfg.vehicle)
        self._person_clear: float | None = None
        self._t0 = self._adapter.time
        self._k = 0
        self._end = EndCheck(cfg, scenario, goals)
        self._velocities = VelocityEstimator(cfg.step_length)
        self._boundary = np.asarray(geometry.boundary, dtype=float)
        self._boundary_segments = np.asarray(geometry.boundary_segments(), dtype=float)
        # static obstacle polygons (a free area's, a lot's kerbed islands): walls to the sonar and
        # to our collision check, like the outline
        self._obstacles = [np.asarray(o, dtype=float) for o in geometry.obstacles]
        self._obstacle_segments = polygon_edges(self._obstacles)
        self._wall_segments = wall_segments(geometry)
        n = cfg.sonar.n_beams
        self._ranges = (np.full(n, cfg.sonar.max_range), np.full(n, cfg.sonar.max_range))
        self.timers["sumo"] += time.perf_counter() - t_s
        return self._sense(no_path=None)

    # -- one step ------------------------------------------------------------------------------
    def step(
        self, command: Command, gear: int | None = 1, give_up: str | None = None
    ) -> tuple[Observation, Events]:
        """Apply ``command`` for one SUMO step; the new observation and what ended, if anything.

        ``gear``: +1 forward, -1 reverse (``command.accel`` is along the direction of travel, the
        speed stays on the gear's side of 0), None: the signed acceleration decides (an agent's
        Box action). ``give_up`` is a driver's word that
        no drivable path exists (its reason): the run ends as ``no_path`` once the ego stands still.
        """
        if self.events.done:
            raise SimulationError(
                f"the run has ended ({self.events.outcome}): call sim.reset() for a new one"
            )
        sim, cfg = self.adapter, self.config
        t_c = time.perf_counter()
        if gear is None:  # signed acceleration: v in [-max_reverse_speed, max_speed]
            self.state = step_vehicle(
                self.state, command, cfg.step_length, cfg.vehicle, allow_reverse=True
            )
        elif gear == 1:
            self.state = step_vehicle(self.state, command, cfg.step_length, cfg.vehicle)
        else:  # accel along the gear's direction of travel (see control.vehicle)
            self.state = step_vehicle(self.state, command, cfg.step_length, cfg.vehicle, gear=gear)
        self.timers["kinematics"] += time.perf_counter() - t_c
        t_s = time.perf_counter()
        ego_rect = footprint(self.state, cfg.vehicle)
        if self._cars is not None:  # background traffic yields to the ego, not to people
            vehicles = vehicles_only(self._cars)
            self._users.yield_to(sim, vehicles, ego_rect, cfg)
            still = abs(self.state.v) <= cfg.goal_speed_tol
            self._users.grant(vehicles, ego_rect, still, cfg.step_length)
        sim.place_ego(self.state)
        if self._walkers:  # placed for the time the coming step ends at
            t_next = sim.time - self._t0 + cfg.step_length
            self._walkers.advance(sim.api, t_next, cfg.step_length, self.state)
        sim.step()
        self.timers["sumo"] += time.perf_counter() - t_s
        self._k += 1
        obs = self._sense(no_path=give_up, ego_rect=ego_rect)
        return obs, self.events

    def _sense(self, no_path: str | None, ego_rect: np.ndarray | None = None) -> Observation:
        """Read SUMO and the ego's surroundings at the current step; set ``self.events``.
        ``ego_rect``: the ego's footprint at its current state, where the caller has it."""
        cfg, sim, params = self.config, self.adapter, self.config.vehicle
        t_s = time.perf_counter()
        t = sim.time - self._t0
        if ego_rect is None:
            ego_rect = footprint(self.state, params)
        users = self._users
        users.update(sim, t, ego_rect, self._cars)
        traffic = users.add_parked(sim.traffic(skip=users.hidden()))
        kinds = None
        if self._walkers:  # persons after the cars, kind "person"
            traffic, kinds = join(traffic, self._walkers.read(sim.api))
        self.timers["sumo"] += time.perf_counter() - t_s

        t_c = time.perf_counter()
        self._cars = cars = self._velocities(traffic)
        if kinds is not None:
            self._cars = cars = replace(cars, kinds=kinds)
        clearance, boundary_clearance, collided = self._collisions(ego_rect, cars)
        waiting = users.waiting_for_ego()
        users.book.update(set(waiting), round(t, 6), cfg.step_length)
        self.timers["checks"] += time.perf_counter() - t_c
        tick = self._k % cfg.steps_per_control == 0
        if tick:
            self._scan(cars)
        s = self.state
        centre = np.array([s.x, s.y]) + params.rear_to_centre * np.array(
            [math.cos(s.psi), math.sin(s.psi)]
        )
        pos_err, head_err = self._end.goal_errors(centre, s.psi)
        self.events = self._end.events(
            self._k, s.v, collided, (pos_err, head_err), no_path, users.goal_taken(), cars, centre
        )
        return Observation(
            step=self._k,
            t=round(t, 6),
            ego=s,
            goal=self.context.goal,
            others=cars,
            sonar=np.minimum(*self._ranges),
            sonar_cars=self._ranges[0],
            sonar_walls=self._ranges[1],
            control_tick=tick,
            clearance=clearance,
            boundary_clearance=boundary_clearance,
            position_error=pos_err,
            heading_error=head_err,
            yielding=waiting,
            waiting_since=dict(users.book.since),
            person_clearance=self._person_clear,
        )

    def summary(self) -> dict[str, object]:
        """The world's entries of the run summary: what the ego hit (its kind), who took its
        goal, and the waits of world cars for the ego."""
        return {
            "collided_with_kind": self.events.collision_kind,
            "goal_taken_by": self.events.goal_taken,
            **self._users.summary(),
        }

    def _collisions(
        self, ego_rect: np.ndarray, cars: OtherCars
    ) -> tuple[float, float, tuple[str, str] | None]:
        """Clearance [m] to the nearest car and to the walls (outline and obstacle polygons), and
        what the ego's body ``ego_rect`` (4, 2) overlaps, if anything (a car's id first), with
        its kind (``car``, ``person`` or ``wall``)."""
        clear, boundary_clearance, outside = ego_checks(
            ego_rect, cars.rects, self._boundary, self._boundary_segments
        )
        clearance = float(clear.min()) if len(clear) else float("inf")
        persons = np.zeros(len(clear), dtype=bool) if cars.kinds is None else cars.kinds == "person"
        self._person_clear = float(clear[persons].min()) if persons.any() else None
        hit = np.nonzero(clear <= 0.0)[0]
        struck = None
        if self._obstacles:
            to_obstacle, struck = obstacle_check(ego_rect, self._obstacles, self._obstacle_segments)
            boundary_clearance = min(boundary_clearance, to_obstacle)
        if len(hit):
            i = int(hit[0])
            return clearance, boundary_clearance, (cars.ids[i], "person" if persons[i] else "car")
        if outside:
            return clearance, boundary_clearance, ("lot boundary", "wall")
        if struck is not None:
            return clearance, boundary_clearance, (f"obstacle {struck}", "wall")
        return clearance, boundary_clearance, None

    def _scan(self, cars: OtherCars) -> None:
        """Both sonar scans of a controller tick. Cars and walls are scanned apart: the
        supervisor's "too close" looks at cars only (the lot boundary is mapped, and a parked
        ego's nose is 0.25 m from it); every car is given, the compiled scan itself skips those
        beyond the sonar's reach."""
        t_c = time.perf_counter()
        cfg, params = self.config, self.config.vehicle
        car_ranges = sonar_scan(self.state, params, cars.rects, None, cfg.sonar, self._rng)
        segs = self._wall_segments
        wall_ranges = sonar_scan(self.state, params, None, segs, cfg.sonar, self._rng)
        self._ranges = (car_ranges, wall_ranges)
        self.timers["sensors"] += time.perf_counter() - t_c


def wall_segments(geometry: LotGeometry) -> np.ndarray:
    """The walls (s, 2, 2) of a lot: its outline's edges, then its obstacle polygons' (what the
    sonar scans and the collision check tests besides the cars)."""
    obstacles = [np.asarray(o, dtype=float) for o in geometry.obstacles]
    boundary = np.asarray(geometry.boundary_segments(), dtype=float)
    return np.concatenate([boundary, polygon_edges(obstacles)])


def polygon_edges(polygons: list[np.ndarray]) -> np.ndarray:
    """Edges (s, 2, 2) of closed polygons (each (k, 2))."""
    if not polygons:
        return np.zeros((0, 2, 2))
    return np.concatenate([np.stack([p, np.roll(p, -1, axis=0)], axis=1) for p in polygons])


def obstacle_check(
    ego: np.ndarray, obstacles: list[np.ndarray], edges: np.ndarray
) -> tuple[float, int | None]:
    """Distance [m] from the ego's body (4, 2) to static obstacle polygons (convex or not),
    and the index of one it overlaps (an edge crossing, or a corner of either inside the other)."""
    dist = polygon_segments_distance(ego, edges)
    for i, poly in enumerate(obstacles):
        if dist <= 0.0 and (
            points_in_polygon(ego, poly).any()
            or points_in_polygon(poly, ego).any()
            or polygon_segments_distance(ego, polygon_edges([poly])) <= 0.0
        ):
            return 0.0, i
    return dist, None


def with_scenario_vehicle(config: RunConfig, scenario: Scenario) -> RunConfig:
    """``config`` driving the scenario's own vehicle (its ``[vehicle]`` table; the default car
    otherwise), keeping the limits (speeds, accelerations, steering rate) of ``config``."""
    v = scenario.vehicle
    params = replace(
        config.vehicle,
        wheelbase=v.wheelbase,
        front_overhang=v.front_overhang,
        rear_overhang=v.rear_overhang,
        width=v.width,
        max_steer=v.max_steer,
    )
    return config if params == config.vehicle else replace(config, vehicle=params)


def nearest_edge(lanes: dict[str, np.ndarray], point: tuple[float, float]) -> str:
    """The edge whose centre line passes closest to ``point`` (where the ego is inserted)."""
    best, best_d = None, math.inf
    p = np.asarray(point, dtype=float)
    for edge, line in lanes.items():  # keyed by edge id (one lane per edge)
        d = float(np.min(np.linalg.norm(np.asarray(line) - p, axis=1)))
        if d < best_d:
            best, best_d = edge, d
    if best is None:
        raise SimulationError("the lot geometry has no lanes to insert the ego on")
    return best
