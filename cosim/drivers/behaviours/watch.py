"""The monitors that run at the start of each controller period while the car follows its
route, waits for a car across it or stands (the stopping check): the standstill watch, the
policy ``replan`` refresh, and the check for cars across the route ahead.

They report what they saw as events of the transition table
(:mod:`cosim.drivers.behaviours.table`); the route operations they start are those of
:mod:`cosim.drivers.behaviours.routes`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.drivers.behaviours.drive import STOP_SPEED
from cosim.drivers.behaviours.routes import correct, make_way
from cosim.drivers.behaviours.state import DriverState
from cosim.world.adapter import rectangles
from cosim.world.geometry import overlaps
from cosim.world.observation import Observation, OtherCars
from planner.marks import arc_length

TRAP_TIME = 5.0  # [s] standing still this long, not at the goal and not waiting: plan again
MAX_CORRECTIONS = 3  # new routes from a standstill before the driver gives up
BLOCK_LOOK = 12.0  # [m] of route ahead checked for cars that are not in the plan
BLOCK_POSES = 200  # route poses (about 0.1 m apart in manoeuvres) that hold BLOCK_LOOK
BLOCK_GROW = 0.3  # [m] they are grown by this for that check
LEADER_SPEED = 0.5  # [m/s] a car on the route driving on along it this fast is a leader, not a
# blocker: it drives away (the conflict predictor watches it if the ego closes in)
BLOCK_CLEAR = 1.0  # [s] free of blockers before driving on


@dataclass(frozen=True)
class RoadWatch:
    """What the monitors saw in one controller period."""

    blocked: bool  # a car that is not in the plan is across the route ahead (or was just now)
    standstill: str | None  # the standstill watch's event: "standstill", "room", "no_route"


def watch_road(state: DriverState, obs: Observation) -> RoadWatch:
    """The standstill watch, then the policy ``replan`` refresh, then the check for cars across
    the route ahead (skipped where the driver has just given up)."""
    event = watch_standstill(state, obs)
    follow_traffic(state, obs)
    blocked = state.give_up is None and still_blocked(state, obs)
    return RoadWatch(blocked, event)


def watch_standstill(state: DriverState, obs: Observation) -> str | None:
    """Plan again from a standstill: out of marks away from the goal, or trapped (standing still
    ``TRAP_TIME`` with no moving car in conflict, whichever controller acts). The event:
    ``"standstill"`` (a new route), ``"room"`` (a manoeuvre making room for cars waiting for the
    ego), ``"no_route"`` (none, or more than ``MAX_CORRECTIONS``), or None (nothing to do)."""
    s, cfg = obs.ego, state.config
    at_goal = (
        obs.position_error <= cfg.goal_position_tol and obs.heading_error <= cfg.goal_heading_tol
    )
    waiting = state.action.record.conflict
    if abs(s.v) > STOP_SPEED or at_goal or waiting:
        state.still_since = None
        return None
    if state.still_since is None:
        state.still_since = obs.t
    trapped = obs.t - state.still_since >= TRAP_TIME
    if not (state.tracker.done or trapped):
        return None
    state.still_since = None
    state.corrections += 1
    if state.corrections > MAX_CORRECTIONS:
        state.give_up = (
            f"still {obs.position_error:.2f} m and {math.degrees(obs.heading_error):.0f} deg "
            f"off the goal after {MAX_CORRECTIONS} corrections"
        )
        return "no_route"
    if correct(state, obs):
        event = "standstill"
    elif make_way(state, obs):
        event = "room"
    else:
        state.give_up = "no drivable route from where the car stands"
        return "no_route"
    state.supervisor.reset()  # a new route: the tracker drives it from a standstill
    return event


def follow_traffic(state: DriverState, obs: Observation) -> None:
    """Policy ``replan``: the field and route again with the cars that are not parked, while the
    tracker drives (not while the avoider acts). In a manoeuvre (searched without those cars)
    only where one of them is across its next ``BLOCK_LOOK`` metres."""
    refresher, plan = state.refresher, state.plan
    if refresher is None or state.supervisor.target != "NN":
        return
    flags = plan.current.in_manoeuvre
    in_manoeuvre = flags[min(state.tracker.mark_index, len(flags) - 1)]
    if not refresher.due(obs) or (in_manoeuvre and not route_blocked(state, obs)):
        return
    with state.planning():
        ahead = plan.current.poses[state.progress :]
        if refresher.refresh(plan, state.base_field, obs, ahead):
            state.progress = 0


def still_blocked(state: DriverState, obs: Observation) -> bool:
    """The route is blocked (see :func:`route_blocked`), or was so less than ``BLOCK_CLEAR``
    ago (hysteresis: a car creeping across reads blocked and free in turn)."""
    if route_blocked(state, obs):
        state.block_seen = obs.t
        return True
    return obs.t - state.block_seen < BLOCK_CLEAR


def route_blocked(state: DriverState, obs: Observation) -> bool:
    """Whether a car that is not parked (so not in the plan) now stands or drives across the next
    ``BLOCK_LOOK`` metres of the route, checked with the ego's rectangle; sets
    :attr:`DriverState.blockers`. A car driving on along the route where it crosses it (faster
    than ``LEADER_SPEED``) is a leader, not a blocker."""
    cars = obs.others
    unplanned = ~cars.parked & ~people(cars)  # people: the rule of yield_to_person
    if not unplanned.any():
        return False
    ahead, gears, bodies = route_bodies(state, BLOCK_LOOK)
    if not len(ahead):
        return False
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
    state.blockers = frozenset(cars.ids[i] for i in idx[hit])
    state.note_avoided(cars, idx[hit])
    return bool(hit.any())


def people(cars: OtherCars) -> np.ndarray:
    """Which rows of ``cars`` (bool (n,)) are people on foot."""
    if cars.kinds is None:
        return np.zeros(len(cars), dtype=bool)
    return np.asarray(cars.kinds == "person", dtype=bool)


def route_bodies(state: DriverState, look: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every second pose (k, 3) of the next ``look`` metres of the route, their gears (k,) and
    the ego's body rectangles (k, 4, 2) [m] at them."""
    # BLOCK_LOOK of route lies well within the next BLOCK_POSES poses
    window = slice(state.progress, state.progress + BLOCK_POSES)
    poses, gears = state.plan.current.poses[window], state.plan.current.gear[window]
    n = int(np.searchsorted(arc_length(poses), look)) + 1
    ahead, gears = poses[:n:2], gears[:n:2]
    p, off = state.params, state.params.rear_to_centre
    centres = ahead[:, :2] + off * np.column_stack([np.cos(ahead[:, 2]), np.sin(ahead[:, 2])])
    bodies = rectangles(
        centres, ahead[:, 2], np.full(len(ahead), p.length), np.full(len(ahead), p.width)
    )
    return ahead, gears, bodies.reshape(len(ahead), 4, 2)
