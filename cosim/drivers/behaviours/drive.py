"""Driving the route: the paper's stack for one controller period, and the checks it uses.

The tracker and the avoider both compute, the conflict predictor says whether a moving car gets
onto the path ahead, and the supervisor picks or blends them (``policy="paper"``: the paper's hard
switch; otherwise hysteresis and blending). In a searched manoeuvre the forward speed follows the
planned clearance; the stopping check stands the car where the tracker's error has eaten that
clearance. With a policy that replans, a hand-back from the avoider, or an avoider that holds on
only because the marks are out of reach, joins the route again from where the car stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from control import (
    Command,
    ControlError,
    Decision,
    Situation,
    footprint,
    predict_path_conflict,
    rear_range,
)
from cosim.drivers.base import Action, DriverRecord
from cosim.drivers.behaviours.routes import replan
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.plan import car_shape
from cosim.world.geometry import overlaps, polygon_distances, polygon_segments_distance
from cosim.world.observation import Observation
from cosim.world.sim import wrap
from planner import FootprintChecker
from planner.hybrid_astar import arc
from planner.marks import arc_length

MARK_AT_CAR = 1.5  # [m] a mark this close counts as in reach whatever its bearing
LOOK_AHEAD_POINTS = 120  # path points (0.25 m apart: 30 m) checked for conflicts
TURNING_RATE = 0.05  # [rad/s] a car turning faster than this is a circle for that check
STOP_SPEED = 0.05  # [m/s] "standing still"
SPEED_GAIN = 1.5  # [1/s] speed above the manoeuvre speed -> braking
# A forward manoeuvre's speed cap follows the clearance [m] of the car's rectangle to the parked
# cars and the lot's edges over the next MANOEUVRE_LOOK of marks: RunConfig.manoeuvre_speed at
# MANOEUVRE_TIGHT or less, rising linearly to MANOEUVRE_OPEN_SPEED at MANOEUVRE_OPEN or more
MANOEUVRE_TIGHT = 0.4  # [m]
MANOEUVRE_OPEN = 1.0  # [m]
MANOEUVRE_OPEN_SPEED = 2.0  # [m/s]
MANOEUVRE_LOOK = 4.0  # [m] (braking from 2 m/s to 1 m/s at SPEED_GAIN takes about 1.5 m)
MANOEUVRE_TRAFFIC = 15.0  # [m] a car that is not parked this close (centres): manoeuvre_speed
# (the clearance is planned to parked cars only; traffic ahead may slow down faster than the
# conflict predictor sees it coming)
GUARD_GROW = 0.02  # [m] the stopping check's body is this larger on every side (would_hit)
REJOIN_REASONS = ("marks_lost", "off_path")  # the avoider holds on only for these: join again
REJOIN_PERIOD = 1.0  # [s] between two such joins


@dataclass(frozen=True)
class Drive:
    """One controller period of driving: the action, and what happened on the way."""

    action: Action
    guarded: bool  # the stopping check stood the car
    rejoined: bool  # a new route from here to the goal (the avoider handed back or held on)


def drive(state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Drive:
    """The paper's stack for this controller period on the current route (module docstring)."""
    plan, s, cfg, tracker = state.plan, obs.ego, state.config, state.tracker
    try:
        nn_cmd, mark_index, _done = tracker.command(s, plan.marks)
    except ControlError as exc:  # marks the tracker cannot follow: a planner fault
        raise ControlError(f"the tracker refused the planned marks: {exc}") from exc
    gear = tracker.gear
    mark = plan.marks[min(mark_index, len(plan.marks) - 1)]
    rel = mark[:2] - point
    bearing = wrap(math.atan2(rel[1], rel[0]) - s.psi)
    fc_cmd, fired = state.avoider.command(obs.sonar, state.beam_angles, bearing, s.v)
    conflict = path_conflict(state, obs, point)
    dist = float(np.linalg.norm(rel))
    # a mark the car stands on (the last one, at the goal; manoeuvre marks 0.5 m apart) is in
    # reach whatever its bearing: its bearing is then meaningless, not lost
    in_reach = dist <= MARK_AT_CAR or (dist <= cfg.mark_reach and abs(bearing) <= cfg.mark_fov)
    situation = Situation(
        t=obs.t,
        conflict=conflict,
        nearest_range=nearest_hazard(state, obs, mark_index),
        marks_in_reach=in_reach,
        cross_track_error=cte,
        gear=gear,
        at_cusp=tracker.stopping_for_cusp,
        rear_range=rear_range(obs.sonar_cars, state.beam_angles),
    )
    was = state.supervisor.target
    cmd, decision = state.supervisor.step(situation, nn_cmd, fc_cmd, cfg.control_period)
    flags = plan.current.in_manoeuvre
    if decision.mode == "NN" and gear > 0 and flags[min(mark_index, len(flags) - 1)]:
        # a searched manoeuvre may pass close to parked cars: slowly where it does
        limit = SPEED_GAIN * (manoeuvre_cap(state, obs, mark_index) - s.v)  # [m/s^2]
        cmd = Command(cmd.steer, min(cmd.accel, limit))
    guarded = decision.mode == "NN" and (
        state.guarded is plan.current or would_hit(state, obs, gear, cmd.accel)
    )
    if guarded:
        # the tracker drives the route, but its error has eaten the planned clearance: stand
        # until a new route (the standstill watch plans one from here) rather than drive into it
        state.guarded = plan.current
        cmd = Command(cmd.steer, -state.params.max_decel)
        decision = replace(decision, reason="guard")
    handback = was == "FC" and state.supervisor.target == "NN"
    # the avoider is done but the route is out of its reach: join it again from here
    rejoin = decision.reason in REJOIN_REASONS and obs.t - state.rejoined >= REJOIN_PERIOD
    rejoined = cfg.replans and (handback or rejoin)
    if rejoined:
        state.rejoined = obs.t if rejoin else state.rejoined
        replan(state, obs)
    record = _record(decision, mark_index, cte, conflict, nn_cmd, fc_cmd, fired)
    return Drive(Action(cmd, record, gear=gear), guarded, rejoined)


def braking(state: DriverState, obs: Observation, cte: float) -> Action:
    """Brake hard and wait (the record of a car waiting for another: the avoider's mode)."""
    record = DriverRecord(
        mode="FC", blend=1.0, reason="wait", mark_index=state.tracker.mark_index,
        cross_track_error=cte, conflict=True,
    )  # fmt: skip
    brake = Command(obs.ego.steer, -state.params.max_decel)
    return Action(brake, record, gear=state.tracker.gear)


def would_hit(state: DriverState, obs: Observation, gear: int, accel: float) -> bool:
    """Whether the ego's body, grown by ``GUARD_GROW``, would touch another car's body or a wall
    (the lot's outline, its obstacle polygons) as it brakes hard after one more control period at
    its speed (or, standing, the speed that ``accel`` [m/s^2] gives it in ``gear``) and steering
    angle, checked half-way and at the end of that distance. A car or wall nearer than
    ``GUARD_GROW`` already counts only where the body would come nearer still: the ego may
    always move away from it (``test_a_car_nearer_than_the_growth_blocks_only_a_motion_towards_it``,
    ``test_the_stopping_check_stands_the_car_before_the_lots_edge``)."""
    s, p = obs.ego, state.params
    dt = state.config.control_period
    standing = abs(s.v) <= STOP_SPEED
    speed = max(abs(s.v), abs(accel) * dt) if standing else abs(s.v)  # [m/s]
    sign = float(gear) if standing else math.copysign(1.0, s.v)
    reach = speed * dt + speed * speed / (2.0 * p.max_decel)  # [m]
    curvature = math.tan(s.steer) / p.wheelbase  # [1/m]
    # no point of the body moves farther than reach * (1 + |curvature| * its distance from the
    # rear axle): with everything beyond that (and the growth), nothing to check
    corner = math.hypot(p.rear_to_front + GUARD_GROW, 0.5 * p.width + GUARD_GROW)  # [m]
    limit = reach * (1.0 + abs(curvature) * corner) + math.sqrt(2.0) * GUARD_GROW  # [m]
    cars = len(obs.others) > 0 and obs.clearance <= limit
    walls = len(state.walls) > 0 and obs.boundary_clearance <= limit
    if not (cars or walls):
        return False
    here = footprint(s, p)
    near_cars = polygon_distances(here, obs.others.rects) if cars else np.zeros(0)
    near_wall = polygon_segments_distance(here, state.walls) if walls else math.inf
    for d in (0.5 * reach, reach):
        pose = arc(s.x, s.y, s.psi, curvature, sign * d)
        grown, body = state.car.rectangle(pose, grow=GUARD_GROW), state.car.rectangle(pose)
        if cars:
            touch = overlaps(grown, obs.others.rects)
            if (polygon_distances(body, obs.others.rects[touch]) < near_cars[touch]).any():
                return True
        if walls:
            to_wall = polygon_segments_distance(body, state.walls)
            if to_wall < GUARD_GROW and to_wall < near_wall:
                return True
    return False


def manoeuvre_cap(state: DriverState, obs: Observation, mark_index: int) -> float:
    """The forward speed cap [m/s] at mark ``mark_index`` of a searched manoeuvre, from the
    smallest clearance of the car's rectangle at the marks from the one before it to
    ``MANOEUVRE_LOOK`` ahead (to the parked cars and the lot's edges, as planned); the slowest
    with a car that is not parked within ``MANOEUVRE_TRAFFIC``."""
    cars, s, slow = obs.others, obs.ego, state.config.manoeuvre_speed
    unplanned = cars.centres[~cars.parked]
    if (np.hypot(*(unplanned - [s.x, s.y]).T) < MANOEUVRE_TRAFFIC).any():
        return slow
    clear, s_marks = mark_clearance(state)
    k = min(mark_index, len(s_marks) - 1)
    k1 = int(np.searchsorted(s_marks, s_marks[k] + MANOEUVRE_LOOK, side="right"))
    c = float(clear[max(k - 1, 0) : max(k1, k + 1)].min())
    fast = max(MANOEUVRE_OPEN_SPEED, slow)
    share = min(max((c - MANOEUVRE_TIGHT) / (MANOEUVRE_OPEN - MANOEUVRE_TIGHT), 0.0), 1.0)
    return slow + share * (fast - slow)


def mark_clearance(state: DriverState) -> tuple[np.ndarray, np.ndarray]:
    """Per mark of the current route: the clearance [m] of the car's rectangle to the plan's
    true obstacles, and the arc length [m] along the marks (kept until the route changes)."""
    plan, cache = state.plan, state.clearance
    route = plan.current
    if cache.route is not route:
        checker = cache.checker
        if checker is None or checker.grid is not plan.obstacles:
            checker = FootprintChecker(plan.obstacles, car_shape(state.config), 0.0)
            cache.checker = checker
        cache.clear = checker.clearance(route.marks[:, :3])
        cache.arc = arc_length(route.marks)
        cache.route = route
    return cache.clear, cache.arc


def nearest_hazard(state: DriverState, obs: Observation, mark_index: int) -> float:
    """The supervisor's "nearest obstacle" [m]: the sonar's nearest car on the field's route
    (where the paper's rule applies); in a manoeuvre only cars that are not in the plan count,
    moving or not. The manoeuvre is planned against the parked cars, and against the standing
    cars it was planned round (while they still stand), with the car's rectangle: being close to
    them there is the plan, not a hazard; a car that pulled out and stands in the aisle since is
    not in the plan."""
    flags = state.plan.current.in_manoeuvre
    if not flags[min(mark_index, len(flags) - 1)]:
        return float(obs.sonar_cars.min())
    cars = obs.others
    around = np.array([c in state.planned_around for c in cars.ids], dtype=bool)
    unplanned = ~cars.parked & ~(around & ~cars.moving)
    if not unplanned.any():
        return math.inf
    dist = polygon_distances(footprint(obs.ego, state.params), cars.rects[unplanned])
    return float(max(dist.min(), 0.0))


def path_conflict(state: DriverState, obs: Observation, point: np.ndarray) -> bool:
    """Whether a moving car or person (not one following the ego) gets onto the path ahead;
    the ids of those that do join :attr:`DriverState.avoided`."""
    cars, s = obs.others, obs.ego
    ahead = state.plan.path[state.progress : state.progress + LOOK_AHEAD_POINTS]
    # a car behind the ego driving the same way is a follower: it yields to the ego (see
    # cosim.world.traffic), the ego does not avoid it; the direction of travel is the facing
    # heading, turned round while reversing
    heading = state.tracker.gear * np.array([math.cos(s.psi), math.sin(s.psi)])
    follower = ((cars.centres - point) @ heading < 0.0) & (cars.velocities @ heading > 0.0)
    watched = cars.moving & ~follower
    if not watched.any() or len(ahead) <= 1:
        return False
    # a car driving straight is its rectangle; one turning (pulling out of a bay) its bounding
    # circle, which holds its body at any heading it turns to
    turning = np.abs(cars.yaw_rates) > TURNING_RATE
    hit = False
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
            state.params,
            cars.centres[which],
            cars.velocities[which],
            0.5 * np.hypot(cars.lengths[which], cars.widths[which]),
            state.config.horizon,
            state.config.control_period,
            **shape,
        )
        if flags.any():
            state.note_avoided(cars, np.flatnonzero(which)[flags])
            hit = True
    return hit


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


def events_of(d: Drive) -> tuple[str, ...]:
    """The table's events for what happened in one period of driving, in the order they
    happened: ``guard`` (the stopping check stood the car), then ``rejoin`` (a new route)."""
    return (("guard",) if d.guarded else ()) + (("rejoin",) if d.rejoined else ())
