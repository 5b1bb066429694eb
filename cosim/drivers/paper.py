"""The paper's driver: harmonic field → path → orientation marks, an NN (or pure-pursuit) tracker,
a Mamdani fuzzy avoider and a supervisor that picks or blends them.

Every controller period it reads the sonar and the other cars from the observation, lets the
tracker and the avoider both compute, predicts whether a moving car gets onto the path ahead, and
lets the supervisor decide (``policy="paper"``: the paper's hard switch; ``"smooth"``: ours, with
hysteresis and blending). With ``smooth`` a hand-back from the avoider to the tracker descends the
same field again from where the avoider left the car. Between controller periods the last command
is held.

The route is a car's (see :mod:`cosim.drivers.plan`): the field's path where the car fits, and
manoeuvres with reverse stretches where it does not; the marks carry the gear, the tracker stops
at each cusp before the gear changes, and while reversing the supervisor stops and waits for
hazards instead of engaging the (forward-looking) avoider. These make the driver plan again
from where the car stands: a hand-back from the avoider (``smooth``), an avoider that holds on
only because the marks are out of reach (``smooth``: join the route again), a car that has run
out of marks away from the goal (a correction: a short manoeuvre back into line), a car that
has stood still for ``TRAP_TIME`` without reaching the goal, and a car that is not parked
standing across the route ahead (wait, then plan round it; where it waits for the ego in turn,
make room first: :mod:`cosim.drivers.makeway`). Where no drivable route exists (at the start, or
after ``MAX_CORRECTIONS``), it brakes and gives up: the run ends as ``no_path``.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from control import (
    Command,
    ControlError,
    Decision,
    FuzzyAvoider,
    NNTracker,
    PurePursuit,
    Situation,
    Supervisor,
    SupervisorConfig,
    VehicleParams,
    footprint,
    predict_path_conflict,
    rear_range,
)
from control.pursuit import MarkTracker
from cosim.config import RunConfig
from cosim.drivers.base import Action, DriverRecord
from cosim.drivers.makeway import MakingWay
from cosim.drivers.plan import Plan, car_shape, make_plan
from cosim.drivers.refresh import FieldRefresher
from cosim.world.adapter import rectangles
from cosim.world.geometry import (
    overlaps,
    path_progress,
    polygon_distances,
    polygon_segments_distance,
)
from cosim.world.observation import Context, Observation
from cosim.world.sim import wall_segments, wrap
from planner import FootprintChecker
from planner.hybrid_astar import arc
from planner.marks import arc_length

MARK_AT_CAR = 1.5  # [m] a mark this close counts as in reach whatever its bearing
LOOK_AHEAD_POINTS = 120  # path points (0.25 m apart: 30 m) checked for conflicts
TURNING_RATE = 0.05  # [rad/s] a car turning faster than this is a circle for that check
PROGRESS_WINDOW = 80  # path points searched for the ego's progress each step
TRAP_TIME = 5.0  # [s] standing still this long, not at the goal and not waiting: plan again
MAX_CORRECTIONS = 3  # new routes from a standstill before the driver gives up
STOP_SPEED = 0.05  # [m/s] "standing still"
GIVE_UP_BRAKE = 4.0  # [m/s^2]
UNPLANNED_REACH = 15.0  # [m] standing cars this close that are not parked join a trap's new plan
UNPLANNED_GROW = 0.6  # [m] such a car's rectangle is grown by this on every side
BLOCK_LOOK = 12.0  # [m] of route ahead checked for cars that are not in the plan
BLOCK_POSES = 200  # route poses (about 0.1 m apart in manoeuvres) that hold BLOCK_LOOK
BLOCK_GROW = 0.3  # [m] they are grown by this for that check
LEADER_SPEED = 0.5  # [m/s] a car on the route driving on along it this fast is a leader, not a
# blocker: it drives away (the conflict predictor watches it if the ego closes in)
CORRECT_NEAR = 2.0  # [m] out of marks this close to the goal: a correction out and in again
BLOCK_CLEAR = 1.0  # [s] free of blockers before driving on
BLOCK_WAIT = 3.0  # [s] standing behind a car that blocks the route, all still, before planning
# round it
BLOCKER_MOVING = 0.3  # [m/s] a blocker creeping slower than this counts as standing
SPEED_GAIN = 1.5  # [1/s] speed above the manoeuvre speed -> braking
# A forward manoeuvre's speed cap follows the clearance [m] of the car's rectangle to the parked
# cars and the lot's edges over the next MANOEUVRE_LOOK of marks: RunConfig.manoeuvre_speed at
# MANOEUVRE_TIGHT or less, rising linearly to MANOEUVRE_OPEN_SPEED at MANOEUVRE_OPEN or more
MANOEUVRE_TIGHT = 0.4  # [m]
MANOEUVRE_OPEN = 1.0  # [m]
MANOEUVRE_OPEN_SPEED = 2.0  # [m/s]
MANOEUVRE_LOOK = 4.0  # [m] (braking from 2 m/s to 1 m/s at SPEED_GAIN takes about 1.5 m)
MANOEUVRE_TRAFFIC = 15.0  # [m] a car that is not parked this close (centres): manoeuvre_speed
# (the clearance is planned to parked cars only; a faster ego closed in on a van slowing down
# ahead of it until the conflict predictor stopped it)
GUARD_GROW = 0.02  # [m] the stopping check's body is this larger on every side (_would_hit)
MAX_MAKE_WAYS = 4  # manoeuvres making room for cars that wait for the ego, per run
REJOIN_REASONS = ("marks_lost", "off_path")  # the avoider holds on only for these: join again
REJOIN_PERIOD = 1.0  # [s] between two such joins


def make_tracker(name: str, params: VehicleParams) -> MarkTracker:
    """The mark tracker by name for the car ``params``: ``"nn"`` (shipped weights) or
    ``"pure-pursuit"``."""
    if name == "nn":
        return NNTracker.load_default(params=params)
    return PurePursuit(params=params)


class PaperDriver:
    """The paper's stack as one driver (see the module docstring).

    ``policy`` and ``tracker`` default to the run's :class:`RunConfig` values.
    """

    def __init__(self, policy: str | None = None, tracker: str | None = None) -> None:
        self.policy = policy
        self.tracker_name = tracker
        self.timers = {"planner": 0.0, "controllers": 0.0}
        self.plan: Plan | None = None

    def reset(self, context: Context) -> None:
        """Solve the field for this run's lot and goal, and reset the controllers."""
        config = context.config
        if self.policy is not None or self.tracker_name is not None:
            config = replace(
                config,
                policy=self.policy or config.policy,
                tracker=self.tracker_name or config.tracker,
            )
        self.config: RunConfig = config
        self.params = context.vehicle
        self.beam_angles = context.sonar.beam_angles
        self.tracker = make_tracker(config.tracker, context.vehicle)
        self.tracker.reset()
        self.avoider = FuzzyAvoider.default(max_speed=config.fc_max_speed)
        self.supervisor = Supervisor(
            SupervisorConfig(policy="paper" if config.policy == "paper" else "smooth")
        )
        self.refresher: FieldRefresher | None = None
        self.supervisor.reset()
        self.timers = {"planner": 0.0, "controllers": 0.0}
        self.context = context
        self.plan = make_plan(context.geometry, context.scenario, context.parked, config)
        self.base_field = self.plan.field  # the field of the parked cars alone
        if config.policy == "replan":
            self.refresher = FieldRefresher(config, self.plan.grid.occupied.size)
        self.timers["planner"] += self.plan.seconds
        self._progress = 0
        self._action = Action(Command(0.0, 0.0))  # replaced at the first controller tick
        self._still_since: float | None = None
        self._blocked_since: float | None = None
        self._block_seen = -math.inf  # [s] when the route was last seen blocked
        self._blockers: frozenset[str] = frozenset()  # ids of the cars across the route ahead
        self.corrections = 0
        self.make_ways = 0  # manoeuvres that made room for a car waiting for the ego
        self._making_way: MakingWay | None = None
        self._planned_around: frozenset[str] = frozenset()  # standing cars the route avoids
        self._rejoined = -math.inf  # [s] when the route was last joined again after avoiding
        self._guarded: object = None  # the route the stopping check stopped the car on
        self._walls = wall_segments(context.geometry)  # those of the stopping check
        self._car = car_shape(config)  # its body
        self.give_up: str | None = self.plan.failure
        self._clear_checker: FootprintChecker | None = None  # see _mark_clearance
        self._clear_for: object = None
        self._clear = self._clear_s = np.zeros(0)

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the current drivable path [m]."""
        return self._plan.path

    @property
    def marks(self) -> np.ndarray:
        """(m, 3) the current orientation marks."""
        return self._plan.marks

    @property
    def _plan(self) -> Plan:
        if self.plan is None:
            raise RuntimeError("PaperDriver.reset(context) must be called before it drives")
        return self.plan

    def act(self, obs: Observation) -> Action:
        """The command for this step: new at a controller tick, else the last one held."""
        t_c = time.perf_counter()
        s = obs.ego
        if self.give_up is not None:  # nothing drivable: stand still and say so
            self._action = Action(
                Command(s.steer, -GIVE_UP_BRAKE), DriverRecord(reason="clear"), give_up=self.give_up
            )
            return self._action
        point = np.array([s.x, s.y])
        start, left = self._leg_window()
        self._progress, cte = path_progress(self.path, point, start, min(PROGRESS_WINDOW, left))
        last = self._action
        if obs.control_tick and self._making_way is not None:
            self._action = self._make_room(obs, point, cte)
        elif obs.control_tick:
            self._watch_standstill(obs)
            self._follow_traffic(obs)
            if self.give_up is None and self._still_blocked(obs):
                self._action = self._wait_for_blocker(obs, cte)
            else:
                self._blocked_since = None
                self._action = self._decide(obs, point, cte)
        else:  # held between controller ticks; no conflict is predicted in these steps
            record = replace(last.record, cross_track_error=cte, conflict=False)
            self._action = replace(last, record=record)
        self.timers["controllers"] += time.perf_counter() - t_c
        return self._action

    def _leg_window(self) -> tuple[int, int]:
        """Where to look for the ego's progress: (the first route pose, the number of poses
        from there to the end of the leg the tracker drives), from :attr:`_progress` on.

        The legs of a multi-point manoeuvre lie over one another (a forward leg, a reverse one
        back along it, a forward one out past both), so the nearest pose ahead can lie on a
        later leg: in ``random:16072`` the progress jumped to the last leg while the car still
        drove the first, and the reverse leg, which ran into a car that had pulled out and
        stood since, was never checked for blockers (the avoider's rear_close stood the car
        0.12 m from it). Each leg of the route's poses is the run of one gear, as the tracker's
        segments are runs of the marks' gear; where the tracker does not track this route's
        marks yet, or their counts differ, the whole route."""
        plan = self._plan
        n = len(plan.path)
        if (
            n == 0
            or not self.tracker.follows(plan.marks)
            or len(plan.current.leg_starts) != self.tracker.segment_count
        ):
            return self._progress, max(n - self._progress, 1)
        starts, k = plan.current.leg_starts, self.tracker.segment_index
        start = max(self._progress, int(starts[k]) - 1)  # from the cusp the leg starts at
        last = int(starts[k + 1]) - 1 if k + 1 < len(starts) else n - 1  # the cusp it ends at
        return start, max(last + 1 - start, 1)

    def _decide(self, obs: Observation, point: np.ndarray, cte: float) -> Action:
        plan, s, cfg = self._plan, obs.ego, self.config
        try:
            nn_cmd, mark_index, _done = self.tracker.command(s, plan.marks)
        except ControlError as exc:  # marks the tracker cannot follow: a planner fault
            raise ControlError(f"the tracker refused the planned marks: {exc}") from exc
        gear = self.tracker.gear
        mark = plan.marks[min(mark_index, len(plan.marks) - 1)]
        rel = mark[:2] - point
        bearing = wrap(math.atan2(rel[1], rel[0]) - s.psi)
        fc_cmd, fired = self.avoider.command(obs.sonar, self.beam_angles, bearing, s.v)
        conflict = self._conflict(obs, point)
        dist = float(np.linalg.norm(rel))
        # a mark the car stands on (the last one, at the goal; manoeuvre marks 0.5 m apart) is in
        # reach whatever its bearing: its bearing is then meaningless, not lost
        in_reach = dist <= MARK_AT_CAR or (dist <= cfg.mark_reach and abs(bearing) <= cfg.mark_fov)
        situation = Situation(
            t=obs.t,
            conflict=conflict,
            nearest_range=self._nearest_hazard(obs, mark_index),
            marks_in_reach=in_reach,
            cross_track_error=cte,
            gear=gear,
            at_cusp=self.tracker.stopping_for_cusp,
            rear_range=rear_range(obs.sonar_cars, self.beam_angles),
        )
        was = self.supervisor.target
        cmd, decision = self.supervisor.step(situation, nn_cmd, fc_cmd, cfg.control_period)
        flags = plan.current.in_manoeuvre
        if decision.mode == "NN" and gear > 0 and flags[min(mark_index, len(flags) - 1)]:
            # a searched manoeuvre may pass close to parked cars: slowly where it does
            limit = SPEED_GAIN * (self._manoeuvre_cap(obs, mark_index) - s.v)  # [m/s^2]
            cmd = Command(cmd.steer, min(cmd.accel, limit))
        if decision.mode == "NN" and (
            self._guarded is plan.current or self._would_hit(obs, gear, cmd.accel)
        ):
            # the tracker drives the route, but its error has eaten the planned clearance: stand
            # until a new route (the trap watch plans one from here) rather than drive into the car
            self._guarded = plan.current
            cmd = Command(cmd.steer, -self.params.max_decel)
            decision = replace(decision, reason="guard")
        handback = was == "FC" and self.supervisor.target == "NN"
        # the avoider is done but the route is out of its reach: join it again from here
        rejoin = decision.reason in REJOIN_REASONS and obs.t - self._rejoined >= REJOIN_PERIOD
        if cfg.replans and (handback or rejoin):
            self._rejoined = obs.t if rejoin else self._rejoined
            self._making_way = None  # the avoider took over: the way to the goal again
            self._replan(s.x, s.y, s.psi)
        record = _record(decision, mark_index, cte, conflict, nn_cmd, fc_cmd, fired)
        return Action(cmd, record, gear=gear)

    def _would_hit(self, obs: Observation, gear: int, accel: float) -> bool:
        """Whether the ego's body, grown by ``GUARD_GROW``, would touch another car's body or a
        wall (the lot's outline, its obstacle polygons) as it brakes hard after one more control
        period at its speed (or, standing, the speed that ``accel`` [m/s^2] gives it in
        ``gear``) and steering angle, checked half-way and at the end of that distance. A car or
        wall nearer than ``GUARD_GROW`` already counts only where the body would come nearer
        still: the ego may always move away from it."""
        s, p = obs.ego, self.params
        dt = self.config.control_period
        standing = abs(s.v) <= STOP_SPEED
        speed = max(abs(s.v), abs(accel) * dt) if standing else abs(s.v)  # [m/s]
        sign = float(gear) if standing else math.copysign(1.0, s.v)
        reach = speed * dt + speed * speed / (2.0 * p.max_decel)  # [m]
        curvature = math.tan(s.steer) / p.wheelbase  # [1/m]
        # no point of the body moves farther than reach * (1 + |curvature| * its distance from
        # the rear axle): with everything beyond that (and the growth), nothing to check
        corner = math.hypot(p.rear_to_front + GUARD_GROW, 0.5 * p.width + GUARD_GROW)  # [m]
        limit = reach * (1.0 + abs(curvature) * corner) + math.sqrt(2.0) * GUARD_GROW  # [m]
        cars = len(obs.others) > 0 and obs.clearance <= limit
        walls = len(self._walls) > 0 and obs.boundary_clearance <= limit
        if not (cars or walls):
            return False
        # what is nearer than the growth (the ego stopped there) blocks only a motion that comes
        # nearer still: without this every route from there was stopped at once (random:5026)
        here = footprint(s, p)
        near_cars = polygon_distances(here, obs.others.rects) if cars else np.zeros(0)
        near_wall = polygon_segments_distance(here, self._walls) if walls else math.inf
        for d in (0.5 * reach, reach):
            pose = arc(s.x, s.y, s.psi, curvature, sign * d)
            grown, body = self._car.rectangle(pose, grow=GUARD_GROW), self._car.rectangle(pose)
            if cars:
                touch = overlaps(grown, obs.others.rects)
                if (polygon_distances(body, obs.others.rects[touch]) < near_cars[touch]).any():
                    return True
            if walls:
                to_wall = polygon_segments_distance(body, self._walls)
                if to_wall < GUARD_GROW and to_wall < near_wall:
                    return True
        return False

    def _manoeuvre_cap(self, obs: Observation, mark_index: int) -> float:
        """The forward speed cap [m/s] at mark ``mark_index`` of a searched manoeuvre, from the
        smallest clearance of the car's rectangle at the marks from the one before it to
        ``MANOEUVRE_LOOK`` ahead (to the parked cars and the lot's edges, as planned); the
        slowest with a car that is not parked within ``MANOEUVRE_TRAFFIC``."""
        cars, s = obs.others, obs.ego
        unplanned = cars.centres[~cars.parked]
        if (np.hypot(*(unplanned - [s.x, s.y]).T) < MANOEUVRE_TRAFFIC).any():
            return self.config.manoeuvre_speed
        clear, s_marks = self._mark_clearance()
        k = min(mark_index, len(s_marks) - 1)
        k1 = int(np.searchsorted(s_marks, s_marks[k] + MANOEUVRE_LOOK, side="right"))
        c = float(clear[max(k - 1, 0) : max(k1, k + 1)].min())
        slow = self.config.manoeuvre_speed
        fast = max(MANOEUVRE_OPEN_SPEED, slow)
        share = min(max((c - MANOEUVRE_TIGHT) / (MANOEUVRE_OPEN - MANOEUVRE_TIGHT), 0.0), 1.0)
        return slow + share * (fast - slow)

    def _mark_clearance(self) -> tuple[np.ndarray, np.ndarray]:
        """Per mark of the current route: the clearance [m] of the car's rectangle to the
        plan's true obstacles, and the arc length [m] along the marks (kept until the route
        changes)."""
        plan = self._plan
        route = plan.current
        if self._clear_for is not route:
            checker = self._clear_checker
            if checker is None or checker.grid is not plan.obstacles:
                checker = FootprintChecker(plan.obstacles, car_shape(self.config), 0.0)
                self._clear_checker = checker
            self._clear = checker.clearance(route.marks[:, :3])
            self._clear_s = arc_length(route.marks)
            self._clear_for = route
        return self._clear, self._clear_s

    def _follow_traffic(self, obs: Observation) -> None:
        """Policy ``replan``: the field and route again with the cars that are not parked, while
        the tracker drives (not while the avoider acts). In a manoeuvre (searched without those
        cars) only where one of them is across its next ``BLOCK_LOOK`` metres."""
        if self.refresher is None or self.supervisor.target != "NN":
            return
        flags = self._plan.current.in_manoeuvre
        in_manoeuvre = flags[min(self.tracker.mark_index, len(flags) - 1)]
        if not self.refresher.due(obs) or (in_manoeuvre and not self._route_blocked(obs)):
            return
        t_p = time.perf_counter()
        ahead = self._plan.current.poses[self._progress :]
        if self.refresher.refresh(self._plan, self.base_field, obs, ahead):
            self._progress = 0
        spent = time.perf_counter() - t_p
        self.timers["planner"] += spent
        self.timers["controllers"] -= spent

    def _still_blocked(self, obs: Observation) -> bool:
        """The route is blocked (see :meth:`_route_blocked`), or was so less than
        ``BLOCK_CLEAR`` ago (hysteresis: a car creeping across reads blocked and free in turn)."""
        if self._route_blocked(obs):
            self._block_seen = obs.t
            return True
        return obs.t - self._block_seen < BLOCK_CLEAR

    def _route_blocked(self, obs: Observation) -> bool:
        """Whether a car that is not parked (so not in the plan) now stands or drives across the
        next ``BLOCK_LOOK`` metres of the route, checked with the ego's rectangle. A car driving
        on along the route where it crosses it (faster than ``LEADER_SPEED``) is a leader, not a
        blocker."""
        cars = obs.others
        unplanned = ~cars.parked
        if not unplanned.any():
            return False
        # BLOCK_LOOK of route lies well within the next BLOCK_POSES poses
        window = slice(self._progress, self._progress + BLOCK_POSES)
        poses, gears = self._plan.current.poses[window], self._plan.current.gear[window]
        n = int(np.searchsorted(arc_length(poses), BLOCK_LOOK)) + 1
        ahead, gears = poses[:n:2], gears[:n:2]
        if not len(ahead):
            return False
        p, off = self.params, self.params.rear_to_centre
        centres = ahead[:, :2] + off * np.column_stack([np.cos(ahead[:, 2]), np.sin(ahead[:, 2])])
        bodies = rectangles(
            centres, ahead[:, 2], np.full(len(ahead), p.length), np.full(len(ahead), p.width)
        )
        idx = np.flatnonzero(unplanned)
        others = rectangles(
            cars.rects[idx].mean(axis=1),
            cars.headings[idx],
            cars.lengths[idx] + 2 * BLOCK_GROW,
            cars.widths[idx] + 2 * BLOCK_GROW,
        )
        hit = np.zeros(len(idx), dtype=bool)
        travel = np.zeros((len(idx), 2))  # the route's direction of travel where each is hit
        for body, pose, gear in zip(bodies, ahead, gears, strict=True):
            first = overlaps(body, others) & ~hit
            travel[first] = gear * np.array([math.cos(pose[2]), math.sin(pose[2])])
            hit |= first
        leader = np.einsum("ij,ij->i", cars.velocities[idx], travel) > LEADER_SPEED
        hit &= ~leader
        self._blockers = frozenset(cars.ids[i] for i in idx[hit])
        return bool(hit.any())

    def _wait_for_blocker(self, obs: Observation, cte: float) -> Action:
        """Brake for a car across the route and wait; once the ego and the cars that block it
        have stood still ``BLOCK_WAIT``, plan round them (a car held for the ego, waiting for it
        in turn, would otherwise never move)."""
        s = obs.ego
        cars = obs.others
        speeds = np.linalg.norm(cars.velocities, axis=1)
        blockers_move = any(
            v > BLOCKER_MOVING for c, v in zip(cars.ids, speeds, strict=True) if c in self._blockers
        )
        if abs(s.v) > STOP_SPEED or blockers_move:
            self._blocked_since = None  # still braking, or a blocker moves
        elif self._blocked_since is None:
            self._blocked_since = obs.t
        elif obs.t - self._blocked_since >= BLOCK_WAIT:  # everything stands: make room for a
            self._blocked_since = None  # car waiting for the ego, or plan round them
            if not (self._blockers & obs.yielding.keys() and self._make_way(obs)):
                self._replan_around(obs)
        record = DriverRecord(
            mode="FC", blend=1.0, reason="wait", mark_index=self.tracker.mark_index,
            cross_track_error=cte, conflict=True,
        )  # fmt: skip
        return Action(Command(s.steer, -self.params.max_decel), record, gear=self.tracker.gear)

    def _nearest_hazard(self, obs: Observation, mark_index: int) -> float:
        """The supervisor's "nearest obstacle" [m]: the sonar's nearest car on the field's route
        (where the paper's rule applies); in a manoeuvre (beyond the paper) only cars that are
        not in the plan count, moving or not. It was planned against the parked ones, and
        against the standing cars it was planned round (while they still stand), with the car's
        rectangle: being close to them there is the plan, not a hazard; a car that pulled out
        and stands in the aisle since is not in the plan."""
        flags = self._plan.current.in_manoeuvre
        if not flags[min(mark_index, len(flags) - 1)]:
            return float(obs.sonar_cars.min())
        cars = obs.others
        # parked cars, and standing ones the route was planned round, are in the plan
        around = np.array([c in self._planned_around for c in cars.ids], dtype=bool)
        unplanned = ~cars.parked & ~(around & ~cars.moving)
        if not unplanned.any():
            return math.inf
        dist = polygon_distances(footprint(obs.ego, self.params), cars.rects[unplanned])
        return float(max(dist.min(), 0.0))

    def _watch_standstill(self, obs: Observation) -> None:
        """Plan again from a standstill: out of marks away from the goal, or trapped (standing
        still ``TRAP_TIME`` with no moving car in conflict, whichever controller acts)."""
        s, cfg = obs.ego, self.config
        at_goal = (
            obs.position_error <= cfg.goal_position_tol
            and obs.heading_error <= cfg.goal_heading_tol
        )
        waiting = self._action.record.conflict
        if abs(s.v) > STOP_SPEED or at_goal or waiting:
            self._still_since = None
            return
        if self._still_since is None:
            self._still_since = obs.t
        trapped = obs.t - self._still_since >= TRAP_TIME
        if not (self.tracker.done or trapped):
            return
        self._still_since = None
        self.corrections += 1
        if self.corrections > MAX_CORRECTIONS:
            self.give_up = (
                f"still {obs.position_error:.2f} m and {math.degrees(obs.heading_error):.0f} deg "
                f"off the goal after {MAX_CORRECTIONS} corrections"
            )
        elif not (self._correct(obs) or self._make_way(obs)):
            self.give_up = "no drivable route from where the car stands"
        else:
            self.supervisor.reset()  # a new route: the tracker drives it from a standstill

    def _conflict(self, obs: Observation, point: np.ndarray) -> bool:
        """Whether a moving car (not one following the ego) gets onto the path ahead."""
        cars, s = obs.others, obs.ego
        ahead = self.path[self._progress : self._progress + LOOK_AHEAD_POINTS]
        # a car behind the ego driving the same way is a follower: it yields to the ego (see
        # cosim.world.traffic), the ego does not avoid it
        # the direction of travel: the facing heading, turned round while reversing
        heading = self.tracker.gear * np.array([math.cos(s.psi), math.sin(s.psi)])
        follower = ((cars.centres - point) @ heading < 0.0) & (cars.velocities @ heading > 0.0)
        watched = cars.moving & ~follower
        if not watched.any() or len(ahead) <= 1:
            return False
        # a car driving straight is its rectangle; one turning (pulling out of a bay) its
        # bounding circle, which holds its body at any heading it turns to
        turning = np.abs(cars.yaw_rates) > TURNING_RATE
        for circles in (False, True):
            which = watched & (turning == circles)
            if not which.any():
                continue
            shape = {} if circles else {
                "obstacles_heading": cars.headings[which],
                "obstacles_size": np.column_stack([cars.lengths[which], cars.widths[which]]),
            }  # fmt: skip
            flags = predict_path_conflict(
                ahead,
                s,
                self.params,
                cars.centres[which],
                cars.velocities[which],
                0.5 * np.hypot(cars.lengths[which], cars.widths[which]),
                self.config.horizon,
                self.config.control_period,
                **shape,
            )
            if flags.any():
                return True
        return False

    def _correct(self, obs: Observation) -> bool:
        """Near the goal, out of marks: out and in again; elsewhere (trapped): a new plan."""
        s = obs.ego
        if self.tracker.done and obs.position_error < CORRECT_NEAR:
            t_p = time.perf_counter()
            pose = (s.x, s.y, s.psi)
            ok = self._plan.correct(pose)
            spent = time.perf_counter() - t_p
            self.timers["planner"] += spent
            self.timers["controllers"] -= spent
            if ok:
                self._progress = 0
                self.tracker.reset()
                return True
        return self._replan_around(obs)

    def _standing_near(self, obs: Observation) -> np.ndarray:
        """Which cars (bool (n,)) stand within ``UNPLANNED_REACH`` of the ego, or across the
        route ahead (the blockers), and are not parked (so not in the plan): a car that pulled
        out and waits in the aisle, a van stopped in it."""
        cars, s = obs.others, obs.ego
        near = np.hypot(*(cars.centres - [s.x, s.y]).T) < UNPLANNED_REACH
        near |= np.array([c in self._blockers for c in cars.ids], dtype=bool)
        return np.asarray(~cars.parked & ~cars.moving & near)

    def _grown(self, obs: Observation, which: np.ndarray) -> np.ndarray:
        """Rectangles (k, 4, 2) of the cars ``which`` (bool (n,)), grown by ``UNPLANNED_GROW``:
        they may move on (less where the ego already stands closer: it must be free to drive
        away)."""
        cars = obs.others
        gap = polygon_distances(footprint(obs.ego, self.params), cars.rects[which])
        grow = np.clip(gap - 0.1, 0.0, UNPLANNED_GROW)
        return rectangles(
            cars.centres[which],
            cars.headings[which],
            cars.lengths[which] + 2 * grow,
            cars.widths[which] + 2 * grow,
        )

    def _make_way(self, obs: Observation) -> bool:
        """Make room for the cars waiting for the ego (see :mod:`cosim.drivers.makeway`): a
        manoeuvre to a pose out of their way, clear of the cars standing near; False where the
        world says none waits, or no such pose is reached.

        Where no pose is out of every waiting car's way, room is made for the waiting cars that
        stand across the route ahead alone: in ``random:13089`` a car held behind the ego needs
        the whole lane the ego stands in, while the two that pulled out ahead of it need only
        the other lane and a metre behind one of them. They drive off, and the route is free."""
        if not obs.yielding or self.make_ways >= MAX_MAKE_WAYS:
            return False
        s = obs.ego
        t_p = time.perf_counter()
        near = self._standing_near(obs)
        grown = self._grown(obs, near)
        ahead = [c for c in obs.yielding if c in self._blockers]
        choices = [list(obs.yielding)] + ([ahead] if 0 < len(ahead) < len(obs.yielding) else [])
        ok, cars = False, choices[0]
        for cars in choices:
            keep_out = np.concatenate([obs.yielding[c] for c in cars])
            ok = self._plan.make_way((s.x, s.y, s.psi), keep_out, grown)
            if ok:
                break
        spent = time.perf_counter() - t_p
        self.timers["planner"] += spent
        self.timers["controllers"] -= spent
        if ok:
            self._planned_around = _ids(obs, near)
            self.make_ways += 1
            self._making_way = MakingWay(frozenset(cars))
            self._progress = 0
            self.tracker.reset()
            self.supervisor.reset()
        return ok

    def _make_room(self, obs: Observation, point: np.ndarray, cte: float) -> Action:
        """Making room: drive to the pose, wait there until the cars have gone, then a new
        route to the goal (see :class:`MakingWay`)."""
        way = self._making_way
        if way is None:
            raise RuntimeError("_make_room is only called while making room")
        if not self.tracker.done:
            # trapped as in _watch_standstill: still, and not waiting for a car in conflict
            still = abs(obs.ego.v) <= STOP_SPEED and not self._action.record.conflict
            if way.stuck(obs.t, still, TRAP_TIME):
                return self._abandon_making_room(obs, point, cte)
            return self._decide(obs, point, cte)
        standing = set(_ids(obs, self._standing_near(obs)))
        if way.done_waiting(obs.t, set(obs.yielding), standing):
            self._making_way = None
            if not self._replan_around(obs):
                self.give_up = "no drivable route from where the car made room"
            self.supervisor.reset()
            return self._decide(obs, point, cte)
        s = obs.ego
        record = DriverRecord(
            mode="FC", blend=1.0, reason="wait", mark_index=self.tracker.mark_index,
            cross_track_error=cte, conflict=True,
        )  # fmt: skip
        return Action(Command(s.steer, -self.params.max_decel), record, gear=self.tracker.gear)

    def _abandon_making_room(self, obs: Observation, point: np.ndarray, cte: float) -> Action:
        """The pose to make room at is out of reach (the car stood still ``TRAP_TIME`` on the
        way: in ``random:164`` a car that was pulling out when the pose was chosen stopped
        behind the reversing ego, waiting for it): make room again from here, now with the
        cars that stand near, or plan round them."""
        self._making_way = None
        if not (self._make_way(obs) or self._replan_around(obs)):
            self.give_up = "no drivable route from where the car stopped making room"
        self.supervisor.reset()
        return self._decide(obs, point, cte)

    def _replan_around(self, obs: Observation) -> bool:
        """From a standstill: a new plan that also knows the cars standing near the ego that are
        not parked (a car that pulled out and waits in the aisle), or the same field again."""
        s = obs.ego
        standing = self._standing_near(obs)
        if not standing.any():
            return self._replan(s.x, s.y, s.psi)
        t_p = time.perf_counter()
        ctx = self.context
        solid = np.concatenate([ctx.parked, self._grown(obs, standing)])
        plan = make_plan(ctx.geometry, ctx.scenario, solid, self.config, start=(s.x, s.y, s.psi))
        spent = time.perf_counter() - t_p
        self.timers["planner"] += spent
        self.timers["controllers"] -= spent
        if plan.route is None:
            return False
        plan.seconds += self._plan.seconds
        plan.replans = self._plan.replans + 1
        self.plan = plan
        self.base_field = plan.field
        self._planned_around = _ids(obs, standing)
        self._progress = 0
        self.tracker.reset()
        return True

    def _replan(self, x: float, y: float, psi: float) -> bool:
        """A new car route from this pose on the same field; False where none was found."""
        t_p = time.perf_counter()
        ok = self._plan.replan((x, y, psi))
        if ok:
            self._planned_around = frozenset()
            self._progress = 0
            self.tracker.reset()
        spent = time.perf_counter() - t_p
        self.timers["planner"] += spent
        self.timers["controllers"] -= spent  # counted once, as planner time
        return ok

    def summary(self) -> dict[str, Any]:
        """Planner entries of the run summary."""
        plan = self._plan
        route = plan.route
        return {
            **plan.summary(),
            "manoeuvre_seconds": route.manoeuvre_seconds if route is not None else 0.0,
            "corrections": self.corrections,
            "made_way": self.make_ways,
            "no_path_detail": self.give_up,
            **(self.refresher.summary() if self.refresher is not None else {}),
        }


def _ids(obs: Observation, which: np.ndarray) -> frozenset[str]:
    """The ids of the other cars ``which`` (bool (n,)) picks."""
    return frozenset(c for c, w in zip(obs.others.ids, which, strict=True) if w)


def _record(
    decision: Decision,
    mark_index: int,
    cte: float,
    conflict: bool,
    nn_cmd: Command,
    fc_cmd: Command,
    fired: bool,
) -> DriverRecord:
    return DriverRecord(
        mode=decision.mode,
        blend=decision.blend,
        reason=decision.reason,
        mark_index=mark_index,
        cross_track_error=cte,
        conflict=conflict,
        nn_steer=nn_cmd.steer,
        nn_accel=nn_cmd.accel,
        fc_steer=fc_cmd.steer,
        fc_accel=fc_cmd.accel,
        fc_fired=fired,
    )
