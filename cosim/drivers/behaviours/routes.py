"""The operations that give the car a new route: on the same field from where it stands, round
the cars that stand near it, a correction near the goal, a manoeuvre that makes room for the cars
waiting for it, and the policy ``replan`` refresh while it drives. Each returns whether a route
was found, and leaves the old one where none was.
"""

from __future__ import annotations

import numpy as np

from control import footprint
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.plan import make_plan
from cosim.world.adapter import rectangles
from cosim.world.geometry import polygon_distances
from cosim.world.observation import Observation

UNPLANNED_REACH = 15.0  # [m] standing cars this close that are not parked join a trap's new plan
UNPLANNED_GROW = 0.6  # [m] such a car's rectangle is grown by this on every side
CORRECT_NEAR = 2.0  # [m] out of marks this close to the goal: a correction out and in again
MAX_MAKE_WAYS = 4  # manoeuvres making room for cars that wait for the ego, per run


def replan(state: DriverState, obs: Observation) -> bool:
    """A new car route from the ego's pose on the same field; False where none was found."""
    s = obs.ego
    with state.planning():
        ok = state.plan.replan((s.x, s.y, s.psi))
        if ok:
            state.planned_around = frozenset()
            state.new_route()
    return ok


def standing_near(state: DriverState, obs: Observation) -> np.ndarray:
    """Which cars (bool (n,)) stand within ``UNPLANNED_REACH`` of the ego, or across the route
    ahead (the blockers), and are not parked (so not in the plan): a car that pulled out and
    waits in the aisle, a van stopped in it."""
    cars, s = obs.others, obs.ego
    near = np.hypot(*(cars.centres - [s.x, s.y]).T) < UNPLANNED_REACH
    near |= np.array([c in state.blockers for c in cars.ids], dtype=bool)
    return np.asarray(~cars.parked & ~cars.moving & near)


def grown(state: DriverState, obs: Observation, which: np.ndarray) -> np.ndarray:
    """Rectangles (k, 4, 2) of the cars ``which`` (bool (n,)), grown by ``UNPLANNED_GROW``: they
    may move on (less where the ego already stands closer: it must be free to drive away)."""
    cars = obs.others
    gap = polygon_distances(footprint(obs.ego, state.params), cars.rects[which])
    grow = np.clip(gap - 0.1, 0.0, UNPLANNED_GROW)
    return rectangles(
        cars.centres[which],
        cars.headings[which],
        cars.lengths[which] + 2 * grow,
        cars.widths[which] + 2 * grow,
    )


def ids(obs: Observation, which: np.ndarray) -> frozenset[str]:
    """The ids of the other cars ``which`` (bool (n,)) picks."""
    return frozenset(c for c, w in zip(obs.others.ids, which, strict=True) if w)


def replan_around(state: DriverState, obs: Observation) -> bool:
    """From a standstill: a new plan that also knows the cars standing near the ego that are not
    parked (a car that pulled out and waits in the aisle), or the same field again."""
    s = obs.ego
    standing = standing_near(state, obs)
    if not standing.any():
        return replan(state, obs)
    ctx = state.context
    with state.planning():
        solid = np.concatenate([ctx.parked, grown(state, obs, standing)])
        plan = make_plan(ctx.geometry, ctx.scenario, solid, state.config, start=(s.x, s.y, s.psi))
    if plan.route is None:
        return False
    plan.seconds += state.plan.seconds
    plan.replans = state.plan.replans + 1
    state.plan = plan
    state.base_field = plan.field
    state.planned_around = ids(obs, standing)
    state.new_route()
    return True


def correct(state: DriverState, obs: Observation) -> bool:
    """Near the goal, out of marks: out and in again; elsewhere (trapped): a new plan round the
    cars standing near."""
    s = obs.ego
    if state.tracker.done and obs.position_error < CORRECT_NEAR:
        with state.planning():
            ok = state.plan.correct((s.x, s.y, s.psi))
        if ok:
            state.new_route()
            return True
    return replan_around(state, obs)


def make_way(state: DriverState, obs: Observation) -> bool:
    """A manoeuvre that makes room for the cars waiting for the ego (see
    :mod:`cosim.drivers.makeway`): to a pose out of their way, clear of the cars standing near;
    False where the world says none waits, ``MAX_MAKE_WAYS`` were made, or no such pose is
    reached. On success :attr:`DriverState.room_for` names the cars it makes room for.

    Where no pose is out of every waiting car's way, room is made for the waiting cars that stand
    across the route ahead alone: they drive off, and the route is free
    (``test_the_ego_makes_room_for_the_waiting_cars_ahead_when_it_cannot_for_all``)."""
    if not obs.yielding or state.make_ways >= MAX_MAKE_WAYS:
        return False
    s = obs.ego
    with state.planning():
        near = standing_near(state, obs)
        solid = grown(state, obs, near)
        ahead = [c for c in obs.yielding if c in state.blockers]
        choices = [list(obs.yielding)] + ([ahead] if 0 < len(ahead) < len(obs.yielding) else [])
        ok, cars = False, choices[0]
        for cars in choices:
            keep_out = np.concatenate([obs.yielding[c] for c in cars])
            ok = state.plan.make_way((s.x, s.y, s.psi), keep_out, solid)
            if ok:
                break
    if ok:
        state.planned_around = ids(obs, near)
        state.make_ways += 1
        state.room_for = frozenset(cars)
        state.new_route()
        state.supervisor.reset()
    return ok
