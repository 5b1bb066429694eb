"""The co-simulation step loop: SUMO traffic around our planned and controlled ego car.

One run: build the SUMO files → start SUMO → warm up until the parked cars stand in their bays →
occupancy grid from the lot and the parked cars SUMO reports → harmonic field, path and marks →
every step: read SUMO, sonar, conflict prediction, NN and FC, supervisor, kinematic step,
``moveToXY``, ``simulationStep``, our own collision check, one log record → stop at the goal, on a
collision or at the timeout.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from control import (
    Command,
    Decision,
    FuzzyAvoider,
    NNTracker,
    PurePursuit,
    Situation,
    SonarConfig,
    Supervisor,
    SupervisorConfig,
    VehicleParams,
    VehicleState,
    footprint,
    predict_path_conflict,
    sonar_scan,
    step_vehicle,
)
from cosim.adapter import SumoAdapter, Traffic, rectangles
from cosim.errors import CosimError
from cosim.geometry import (
    overlaps,
    path_progress,
    points_in_polygon,
    polygon_distances,
    polygon_segments_distance,
)
from cosim.pathing import PathRefiner
from cosim.pullout import PullOut
from planner import PlannerError, orientation_marks, solve_field
from sumo_net import Bay, BuiltScenario, Scenario, build, occupancy_grid

POLICIES = ("paper", "smooth")
TRACKERS = ("nn", "pure-pursuit")
OUTCOMES = ("reached_goal", "collision", "timeout")
BACK_WALL = 0.2  # [m] thickness of the planner-only wall across the back of the goal bay


@dataclass(frozen=True)
class RunConfig:
    """Everything about one co-simulation except the scenario."""

    seed: int = 0
    policy: str = "smooth"
    tracker: str = "nn"
    step_length: float = 0.1  # [s] SUMO step
    control_period: float = 0.1  # [s] controller period (a multiple of the step length)
    resolution: float = 0.1  # [m] planner grid cell
    planner_method: str | None = None  # None: the planner's default
    safety_margin: float = 0.15  # [m] inflation beyond the ego's half-width (safety range)
    mark_spacing: float = 2.0  # [m] between orientation marks
    horizon: float = 6.0  # [s] conflict prediction horizon
    mark_reach: float = 4.0  # [m] a mark farther than this is "lost" (paper's trigger)
    mark_fov: float = math.radians(75.0)  # [rad] half-angle in which a mark is "seen"
    fc_max_speed: float = 1.5  # [m/s] the avoider's "fast": it creeps round obstacles
    # new path from the same field when FC hands back to NN; None: ours (smooth) does, the
    # paper's policy does not (the paper never recomputes)
    replan_on_handback: bool | None = None
    yield_time_gap: float = 2.0  # [s] background cars keep this far ahead of the ego (at speed)
    goal_position_tol: float = 0.5  # [m] body centre to bay centre
    goal_heading_tol: float = math.radians(10.0)  # [rad]
    goal_speed_tol: float = 0.05  # [m/s]
    warmup_max: float = 30.0  # [s]
    # a run ends early (outcome "timeout", summary "stalled": true) once the ego has stood still
    # (|v| <= goal_speed_tol) this long without reaching the goal; None: never
    stall_time: float | None = 15.0  # [s]
    gui: bool = False
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    # 24 beams (15 degrees apart): with 12, a car dead ahead can fall between two beams until it
    # is too close for the avoider (measured in control's closed-loop tests)
    sonar: SonarConfig = field(default_factory=lambda: SonarConfig(n_beams=24))

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise CosimError(f"unknown policy {self.policy!r}: choose one of {', '.join(POLICIES)}")
        if self.tracker not in TRACKERS:
            raise CosimError(f"unknown tracker {self.tracker!r}: choose one of {TRACKERS}")
        if self.stall_time is not None and not self.stall_time > 0:
            raise CosimError(
                f"RunConfig.stall_time must be > 0 [s] or None (never end early), got "
                f"{self.stall_time!r}"
            )
        for name in ("step_length", "control_period", "resolution", "horizon", "mark_spacing"):
            if not getattr(self, name) > 0:
                raise CosimError(f"RunConfig.{name} must be > 0, got {getattr(self, name)!r}")
        ratio = self.control_period / self.step_length
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise CosimError(
                f"control_period {self.control_period} s must be a whole multiple of the step "
                f"length {self.step_length} s"
            )

    @property
    def replans(self) -> bool:
        """Whether a hand-back from FC to NN replans (see ``replan_on_handback``)."""
        if self.replan_on_handback is None:
            return self.policy == "smooth"
        return self.replan_on_handback

    @property
    def steps_per_control(self) -> int:
        """SUMO steps per controller period."""
        return round(self.control_period / self.step_length)


class Plan:
    """The field of one run and the current path and marks descended from it."""

    def __init__(
        self,
        grid: Any,
        field: Any,
        goal: np.ndarray,
        heading: float,
        refiner: PathRefiner,
        mark_spacing: float,
    ) -> None:
        self.grid = grid  # planner.OccupancyGrid (inflated)
        self.field = field  # planner field, solved once per run
        self.goal = goal  # (2,) rear-axle target [m]
        self.heading = heading  # [rad] goal heading (bay axis)
        self.refiner = refiner
        self.mark_spacing = mark_spacing  # [m]
        self.seconds = 0.0  # [s] planner wall time, replans included
        self.replans = 0
        self.field_path = np.zeros((0, 2))  # (j, 2) the field's steepest-descent path [m]
        self.path = np.zeros((0, 2))  # (k, 2) drivable path [m]
        self.marks = np.zeros((0, 3))  # (m, 3) x, y [m], heading [rad]
        self.info: dict[str, Any] = {}
        self.history: list[np.ndarray] = []  # every path this plan had, the first one first

    def set_start(self, start: tuple[float, float]) -> None:
        """Descend the field from ``start`` [m] and make the drivable path and marks from it."""
        self.field_path = self.field.descend(start)
        self.path, self.info = self.refiner(self.field_path)
        self.marks = orientation_marks(self.path, spacing=self.mark_spacing)
        self.marks[-1, 2] = self.heading
        self.history.append(self.path)

    def replan(self, start: tuple[float, float]) -> bool:
        """New path from ``start`` on the same field; False (path kept) where none descends, or
        where the new one lost the drivable bay entry the current one has (too close to the bay
        to turn in forward from there)."""
        t0 = time.perf_counter()
        try:
            field_path = self.field.descend(start)
            path, info = self.refiner(field_path)
        except PlannerError:
            return False
        finally:
            self.seconds += time.perf_counter() - t0
        if self.info.get("entry_manoeuvre") and not info.get("entry_manoeuvre"):
            return False
        self.field_path, self.path, self.info = field_path, path, info
        self.marks = orientation_marks(path, spacing=self.mark_spacing)
        self.marks[-1, 2] = self.heading
        self.history.append(path)
        self.replans += 1
        return True


@dataclass
class RawRun:
    """Records of one run before they become DataFrames (see :mod:`cosim.result`)."""

    scenario: Scenario
    config: RunConfig
    built: BuiltScenario
    plan: Plan
    steps: list[tuple]
    tracks: list[tuple]
    summary: dict[str, Any]


STEP_COLUMNS = (
    "step",
    "t",
    "x",
    "y",
    "psi",
    "v",
    "steer",
    "accel",
    "steer_actual",
    "mode",
    "blend",
    "reason",
    "mark_index",
    "cross_track_error",
    "nearest_sonar",
    "nearest_wall_sonar",
    "clearance",
    "boundary_clearance",
    "conflict",
    "n_moving",
    "nn_steer",
    "nn_accel",
    "fc_steer",
    "fc_accel",
    "fc_fired",
    "position_error",
    "heading_error",
)
TRACK_COLUMNS = ("step", "t", "id", "x", "y", "psi", "speed", "parked")


def wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi] [rad]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def goal_pose(bay: Bay, params: VehicleParams) -> tuple[np.ndarray, float]:
    """Rear-axle target [m] and heading [rad] of the ego standing centred, nose-in, in ``bay``."""
    pose = bay.parked_pose(params.length, params.rear_overhang)
    return np.array([pose.x, pose.y]), pose.psi


def make_plan(geometry: Any, scenario: Scenario, parked: np.ndarray, config: RunConfig) -> Plan:
    """Occupancy grid from the lot and the parked cars' rectangles, field, path and marks."""
    t0 = time.perf_counter()
    params = config.vehicle
    bay = geometry.bay(scenario.goal_bay)
    # the goal is entered nose-in from its own aisle: its back edge is closed for the planner, or
    # the field may lead through an empty bay behind it and "park" the car facing the wrong way
    back = 2.0 * np.asarray(bay.centre, dtype=float) - np.asarray(bay.entry, dtype=float)
    back += (BACK_WALL / 2) * np.array([math.cos(bay.heading), math.sin(bay.heading)])
    width = 2.0 * float(
        np.max(np.abs((bay.polygon - bay.centre) @ [-math.sin(bay.heading), math.cos(bay.heading)]))
    )
    wall = rectangles(back[None], np.array([bay.heading]), np.array([BACK_WALL]), np.array([width]))
    grid = occupancy_grid(
        geometry,
        config.resolution,
        obstacles=np.concatenate([parked, wall]) if len(parked) else wall,
        inflation=params.width / 2 + config.safety_margin,
    )
    goal, heading = goal_pose(bay, params)
    fld = solve_field(grid, goal=(float(goal[0]), float(goal[1])), method=config.planner_method)
    refiner = PathRefiner(
        geometry, parked, ~grid.occupied, scenario.goal_bay, params, config.resolution
    )
    plan = Plan(grid, fld, goal, heading, refiner, config.mark_spacing)
    plan.set_start((scenario.ego_start.x, scenario.ego_start.y))
    plan.seconds = time.perf_counter() - t0
    return plan


def run_scenario(
    scenario: Scenario, config: RunConfig | None = None, work_dir: Path | None = None
) -> RawRun:
    """Run one co-simulation of ``scenario``; SUMO files go to ``work_dir`` (a temp dir if None)."""
    config = config or RunConfig()
    if work_dir is None:
        with tempfile.TemporaryDirectory(prefix="parkcosim-") as tmp:
            return _run(scenario, config, Path(tmp))
    return _run(scenario, config, Path(work_dir))


def _yield_to_ego(
    sim: SumoAdapter, traffic: Traffic, ego_rect: np.ndarray, held: set[str], config: RunConfig
) -> None:
    """Stop background cars whose forward corridor the ego's footprint blocks (2-D yielding)."""
    moving = np.nonzero(~traffic.parked)[0]
    now_held: set[str] = set()
    if len(moving):
        speed = np.maximum(traffic.speeds[moving], 0.0)
        reach = 2.0 + config.yield_time_gap * speed  # [m] corridor beyond the front bumper
        lengths = traffic.lengths[moving] + reach
        # corridor rectangle: from the car's rear to `reach` beyond its front, 0.6 m wider
        shift = reach / 2.0
        h = traffic.headings[moving]
        centres = traffic.centres[moving] + shift[:, None] * np.stack([np.cos(h), np.sin(h)], 1)
        corridors = rectangles(centres, h, lengths, traffic.widths[moving] + 0.6)
        blocked = overlaps(ego_rect, corridors)
        now_held = {traffic.ids[i] for i, b in zip(moving, blocked, strict=True) if b}
    for vid in now_held - held:
        if not vid.startswith("leave_"):
            sim.hold(vid, True)
    for vid in held - now_held:
        if vid in traffic.ids and not vid.startswith("leave_"):
            sim.hold(vid, False)
    held.clear()
    held.update(now_held)


def _run(scenario: Scenario, config: RunConfig, work_dir: Path) -> RawRun:
    wall0 = time.perf_counter()
    # wall time [s]: netconvert and SUMO files, SUMO (start, warm-up, steps, reads, moveToXY),
    # field + path (+ replans), NN/FC/supervisor/sonar/kinematics, our collision checks
    timers = {"build": 0.0, "sumo": 0.0, "planner": 0.0, "controllers": 0.0, "checks": 0.0}
    params = config.vehicle
    built = build(scenario, work_dir)
    timers["build"] = time.perf_counter() - wall0
    geometry = built.geometry
    rng = np.random.default_rng(config.seed)
    boundary = np.asarray(geometry.boundary, dtype=float)
    boundary_segments = np.asarray(geometry.boundary_segments(), dtype=float)
    bay = geometry.bay(scenario.goal_bay)
    goal_centre = np.asarray(bay.centre, dtype=float)
    goal_heading = float(bay.heading)

    tracker: Any = NNTracker.load_default() if config.tracker == "nn" else PurePursuit()
    tracker.reset()
    avoider = FuzzyAvoider.default(max_speed=config.fc_max_speed)
    supervisor = Supervisor(
        SupervisorConfig(policy="paper" if config.policy == "paper" else "smooth")
    )
    supervisor.reset()
    beam_angles = config.sonar.beam_angles

    steps: list[tuple] = []
    tracks: list[tuple] = []
    outcome = "timeout"
    collided_with: str | None = None
    dt = config.step_length
    n_steps = int(round(scenario.timeout / dt))
    stall_steps = math.inf if config.stall_time is None else round(config.stall_time / dt)
    still = 0  # consecutive steps the ego has stood still
    stalled = False

    t_s = time.perf_counter()
    with SumoAdapter(built.sumocfg_file, seed=config.seed, step_length=dt, gui=config.gui) as sim:
        parked_ids = {f"parked_{b}" for b in scenario.occupied}
        sim.warm_up(parked_ids, config.warmup_max)
        traffic = sim.traffic()
        timers["sumo"] += time.perf_counter() - t_s

        plan = make_plan(geometry, scenario, traffic.rects[traffic.parked], config)
        timers["planner"] += plan.seconds
        path = plan.path

        t_s = time.perf_counter()
        start = scenario.ego_start
        state = VehicleState(start.x, start.y, start.psi, 0.0, 0.0)
        sim.add_ego(state, _nearest_edge(geometry, np.array([start.x, start.y])))
        pullouts = {
            car.bay: PullOut(car, geometry, params_length=4.5, params_width=1.8)
            for car in scenario.leaving
        }
        t0 = sim.time
        timers["sumo"] += time.perf_counter() - t_s

        prev_centres: dict[str, np.ndarray] = {}
        held: set[str] = set()
        progress = 0
        cmd = Command(0.0, 0.0)
        decision = Decision(mode="NN", blend=0.0, reason="clear")  # replaced at k == 0
        nn_cmd = fc_cmd = cmd
        fired = True
        mark_index = 0
        nearest_sonar = nearest_wall = config.sonar.max_range
        for k in range(n_steps):
            t = sim.time - t0
            # -- read SUMO -------------------------------------------------------------------
            t_s = time.perf_counter()
            for po in pullouts.values():
                po.update(sim, t, footprint(state, params))
            traffic = sim.traffic(skip={p.twin_id for p in pullouts.values() if p.hidden})
            timers["sumo"] += time.perf_counter() - t_s

            t_c = time.perf_counter()
            rects = traffic.rects
            vel = np.zeros((len(traffic), 2))
            for i, vid in enumerate(traffic.ids):
                prev = prev_centres.get(vid)
                if prev is not None:
                    vel[i] = (traffic.centres[i] - prev) / dt
            prev_centres = {vid: traffic.centres[i] for i, vid in enumerate(traffic.ids)}
            moving = ~traffic.parked & (np.linalg.norm(vel, axis=1) > 0.05)
            ego_rect = footprint(state, params)

            # -- our own collision check and clearances --------------------------------------
            clear = polygon_distances(ego_rect, rects)
            clearance = float(clear.min()) if len(clear) else float("inf")
            boundary_clearance = polygon_segments_distance(ego_rect, boundary_segments)
            outside = ~points_in_polygon(ego_rect, boundary)
            hit = np.nonzero(clear <= 0.0)[0]
            timers["checks"] += time.perf_counter() - t_c

            # -- controllers (every control period) ------------------------------------------
            t_c = time.perf_counter()
            point = np.array([state.x, state.y])
            progress, cte = path_progress(path, point, progress, window=80)
            conflict = False
            if k % config.steps_per_control == 0:
                # cars and walls scanned apart: the supervisor's "too close" looks at cars only
                # (the lot boundary is mapped, and a parked ego's nose is 0.25 m from it)
                car_ranges = sonar_scan(state, params, rects, None, config.sonar, rng)
                wall_ranges = sonar_scan(state, params, None, boundary_segments, config.sonar, rng)
                ranges = np.minimum(car_ranges, wall_ranges)
                nn_cmd, mark_index, _done = tracker.command(state, plan.marks)
                mark = plan.marks[min(mark_index, len(plan.marks) - 1)]
                rel = mark[:2] - point
                bearing = wrap(math.atan2(rel[1], rel[0]) - state.psi)
                fc_cmd, fired = avoider.command(ranges, beam_angles, bearing, state.v)
                ahead = path[progress : progress + 120]
                # a car behind the ego driving the same way is a follower: it yields to the
                # ego (see _yield_to_ego), the ego does not avoid it
                heading = np.array([math.cos(state.psi), math.sin(state.psi)])
                follower = ((traffic.centres - point) @ heading < 0.0) & (vel @ heading > 0.0)
                watched = moving & ~follower
                if watched.any() and len(ahead) > 1:
                    radius = 0.5 * np.hypot(traffic.lengths[watched], traffic.widths[watched])
                    flags = predict_path_conflict(
                        ahead,
                        state,
                        params,
                        traffic.centres[watched],
                        vel[watched],
                        radius,
                        config.horizon,
                        config.control_period,
                    )
                    conflict = bool(np.any(flags))
                in_reach = bool(
                    np.linalg.norm(rel) <= config.mark_reach and abs(bearing) <= config.mark_fov
                )
                situation = Situation(
                    t=t,
                    conflict=conflict,
                    nearest_range=float(car_ranges.min()),
                    marks_in_reach=in_reach,
                    cross_track_error=cte,
                )
                was = supervisor.target
                cmd, decision = supervisor.step(situation, nn_cmd, fc_cmd, config.control_period)
                if was == "FC" and supervisor.target == "NN" and config.replans:
                    # the avoider left the path: descend the same field again from here
                    t_p = time.perf_counter()
                    if plan.replan((state.x, state.y)):
                        path, progress = plan.path, 0
                    replan_s = time.perf_counter() - t_p
                    timers["planner"] += replan_s
                    t_c += replan_s  # not the controllers' time
                nearest_sonar = float(car_ranges.min())
                nearest_wall = float(wall_ranges.min())
            timers["controllers"] += time.perf_counter() - t_c

            centre = point + params.rear_to_centre * np.array(
                [math.cos(state.psi), math.sin(state.psi)]
            )
            pos_err = float(np.linalg.norm(centre - goal_centre))
            head_err = abs(wrap(state.psi - goal_heading))
            steps.append(
                (
                    k,
                    round(t, 6),
                    state.x,
                    state.y,
                    state.psi,
                    state.v,
                    cmd.steer,
                    cmd.accel,
                    state.steer,
                    decision.mode,
                    decision.blend,
                    decision.reason,
                    mark_index,
                    cte,
                    nearest_sonar,
                    nearest_wall,
                    clearance,
                    boundary_clearance,
                    conflict,
                    int(moving.sum()),
                    nn_cmd.steer,
                    nn_cmd.accel,
                    fc_cmd.steer,
                    fc_cmd.accel,
                    fired,
                    pos_err,
                    head_err,
                )
            )
            for i, vid in enumerate(traffic.ids):
                if not traffic.parked[i] or k == 0:
                    c = traffic.centres[i]
                    tracks.append(
                        (
                            k,
                            round(t, 6),
                            vid,
                            c[0],
                            c[1],
                            traffic.headings[i],
                            traffic.speeds[i],
                            bool(traffic.parked[i]),
                        )
                    )

            if len(hit) or outside.any():
                outcome = "collision"
                collided_with = traffic.ids[int(hit[0])] if len(hit) else "lot boundary"
                break
            if (
                pos_err <= config.goal_position_tol
                and head_err <= config.goal_heading_tol
                and abs(state.v) <= config.goal_speed_tol
            ):
                outcome = "reached_goal"
                break
            still = still + 1 if abs(state.v) <= config.goal_speed_tol else 0
            if still >= stall_steps:
                stalled = True  # outcome stays "timeout": it would never have got there
                break

            # -- move the ego and step SUMO --------------------------------------------------
            t_c = time.perf_counter()
            state = step_vehicle(state, cmd, dt, params)
            timers["controllers"] += time.perf_counter() - t_c
            t_s = time.perf_counter()
            _yield_to_ego(sim, traffic, footprint(state, params), held, config)
            sim.place_ego(state)
            sim.step()
            timers["sumo"] += time.perf_counter() - t_s

    c = {name: i for i, name in enumerate(STEP_COLUMNS)}
    last = steps[-1]
    modes = [s[c["mode"]] for s in steps]
    acting = ["FC" if m != "NN" else "NN" for m in modes]
    switches = sum(1 for a, b in zip(acting, acting[1:], strict=False) if a != b)
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": config.seed,
        "policy": config.policy,
        "tracker": config.tracker,
        "outcome": outcome,
        "collided_with": collided_with,
        "stalled": stalled,
        "steps": len(steps),
        "sim_time_s": round(len(steps) * dt, 6),
        "wall_time_s": time.perf_counter() - wall0,
        "final_position_error_m": last[c["position_error"]],
        "final_heading_error_rad": last[c["heading_error"]],
        "switches": switches,
        "fc_steps": sum(1 for m in modes if m != "NN"),
        "min_clearance_m": min(s[c["clearance"]] for s in steps),
        "min_boundary_clearance_m": min(s[c["boundary_clearance"]] for s in steps),
        "conflict_steps": sum(1 for s in steps if s[c["conflict"]]),
        "fc_fallback_steps": sum(1 for s in steps if not s[c["fc_fired"]]),
        "planner_method": plan.field.method,
        "planner_seconds": plan.seconds,
        "planner_iterations": int(plan.field.iterations),
        "replans": plan.replans,
        "entry_manoeuvre": bool(plan.info.get("entry_manoeuvre", False)),
        "entry_clearance_m": plan.info.get("entry_clearance_m"),
        "path_length_m": float(np.linalg.norm(np.diff(plan.path, axis=0), axis=1).sum()),
        "marks": len(plan.marks),
        "goal_bay": scenario.goal_bay,
        "step_length_s": dt,
        "control_period_s": config.control_period,
        "timing_s": {name: round(v, 4) for name, v in timers.items()},
    }
    # the rest: loading the tracker's weights, building the summary, SUMO's close
    summary["timing_s"]["other"] = round(summary["wall_time_s"] - sum(timers.values()), 4)
    return RawRun(scenario, config, built, plan, steps, tracks, summary)


def _nearest_edge(geometry: Any, point: np.ndarray) -> str:
    """The edge whose centre line passes closest to ``point`` (where the ego is inserted)."""
    best, best_d = None, math.inf
    for edge, line in geometry.lanes.items():  # keyed by edge id (one lane per edge)
        d = float(np.min(np.linalg.norm(np.asarray(line) - point, axis=1)))
        if d < best_d:
            best, best_d = edge, d
    if best is None:
        raise CosimError("the lot geometry has no lanes to insert the ego on")
    return best
