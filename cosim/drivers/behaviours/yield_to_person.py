"""Yield to people on foot: stand while a person is in the ego's way, keeping a clearance from
them, and creep round one who stands there.

A person is *in the way* when their body, grown by the clearance, touches the ego's body on
the route over the distance the ego needs to stop (its reaction distance and braking distance)
plus ``PERSON_LOOK``. The clearance is ``PERSON_CLEAR`` with the ego standing and grows with the
ego's speed by what a person walks in the ego's reaction time, ``min(|v|, PERSON_SPEED) *
REACTION``: a person beside the route can step that far towards it before the ego has begun to
brake, so at walking speed and above the ego keeps ``PERSON_CLEAR + PERSON_SPEED * REACTION``
(1.0 m). A person the route was planned round (:attr:`DriverState.planned_around`) and who
stands keeps ``PERSON_CLEAR`` alone: the creeping route passes them at ``UNPLANNED_GROW``.

The world's walkers stand for a moving ego and walk on once it stands
(:mod:`cosim.world.pedestrians`): the ego standing lets them go. A person who stands in the way
(by a car, talking) does not go: once the ego and every person in its way have stood
``PERSON_WAIT``, the ego plans a route round the cars and people standing near
(:func:`~cosim.drivers.behaviours.routes.replan_around`) and creeps past them at that clearance
(``test_the_ego_creeps_round_a_person_standing_in_the_aisle``).
"""

from __future__ import annotations

import numpy as np

from cosim.drivers.behaviours.base import Behaviour, Step, Watch
from cosim.drivers.behaviours.drive import STOP_SPEED, braking
from cosim.drivers.behaviours.routes import replan_around
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.watch import people, route_bodies, watch_road
from cosim.world.adapter import rectangles
from cosim.world.geometry import overlaps
from cosim.world.observation import Observation

PERSON_CLEAR = 0.5  # [m] kept from a person's body with the ego standing
PERSON_SPEED = 1.25  # [m/s] a person's step towards the route (a brisk walk)
REACTION = 0.4  # [s] the ego's time to react: sensing, one control period, braking build-up
PERSON_LOOK = 2.0  # [m] of route beyond the stopping distance checked for people
PERSON_GONE = 0.5  # [s] no person in the way this long before driving on
PERSON_WAIT = 3.0  # [s] the ego and the people in its way all still: creep round them
PERSON_STILL = 0.1  # [m/s] a person slower than this stands


def person_clearance(v: float) -> float:
    """The clearance [m] kept from a person with the ego at speed ``v`` [m/s] (module
    docstring)."""
    return PERSON_CLEAR + min(abs(v), PERSON_SPEED) * REACTION


def people_in_way(
    state: DriverState, obs: Observation, speed: float | None = None
) -> frozenset[str]:
    """The ids of the people in the ego's way (module docstring) at ``speed`` [m/s] (default:
    the ego's); they join :attr:`DriverState.avoided`."""
    cars = obs.others
    v = obs.ego.v if speed is None else speed
    who = people(cars)
    if not who.any():
        return frozenset()
    decel = state.params.max_decel  # [m/s^2]
    look = abs(v) * REACTION + v * v / (2.0 * decel) + PERSON_LOOK  # [m]
    _, _, bodies = route_bodies(state, look)
    if not len(bodies):
        return frozenset()
    idx = np.flatnonzero(who)
    around = np.array([cars.ids[i] in state.planned_around for i in idx], dtype=bool)
    standing = cars.speeds[idx] < PERSON_STILL
    grow = np.where(around & standing, PERSON_CLEAR, person_clearance(v))
    grown = rectangles(
        cars.centres[idx],
        cars.headings[idx],
        cars.lengths[idx] + 2 * grow,
        cars.widths[idx] + 2 * grow,
    )
    hit = np.zeros(len(idx), dtype=bool)
    for body in bodies:
        hit |= overlaps(body, grown)
    state.note_avoided(cars, idx[hit])
    return frozenset(cars.ids[i] for i in idx[hit])


class YieldToPerson(Behaviour):
    """Stand for the people in the ego's way (module docstring). Hands over to ``follow`` once
    no one has been in the way ``PERSON_GONE`` (``person_gone``); reports ``creep`` when it
    plans a route round the people standing in the way."""

    name = "yield_to_person"

    def __init__(self) -> None:
        self.clear_since: float | None = None  # [s] no one in the way since
        self.still_since: float | None = None  # [s] the ego and those people stand since
        self.zone_speed = PERSON_SPEED  # [m/s] the speed the way is checked at

    def enter(self, state: DriverState, obs: Observation) -> None:
        """Both clocks start afresh; the way is checked at the speed the ego came in with,
        walking speed at least."""
        self.clear_since = None
        self.still_since = None
        self.zone_speed = max(abs(obs.ego.v), PERSON_SPEED)

    def watch(self, state: DriverState, obs: Observation) -> Watch:
        """The road monitors, and whether anyone is still in the way: ``person_gone`` hands
        over now once no one has been for ``PERSON_GONE``. The way is that of the ego at the
        speed it came in with (``zone_speed``): standing, it is smaller, and the ego would stop
        and go at its edge."""
        seen = watch_road(state, obs)
        later = (seen.standstill,) if seen.standstill else ()
        if people_in_way(state, obs, self.zone_speed):
            self.clear_since = None
            return Watch(None, later)
        if self.clear_since is None:
            self.clear_since = obs.t
        gone = obs.t - self.clear_since >= PERSON_GONE
        return Watch("person_gone" if gone else None, later)

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """Brake; after ``PERSON_WAIT`` of the ego and the people in its way standing, a route
        round them (``creep``)."""
        cars = obs.others
        in_way = people_in_way(state, obs, self.zone_speed)
        moving = any(
            s >= PERSON_STILL for c, s in zip(cars.ids, cars.speeds, strict=True) if c in in_way
        )
        events: tuple[str, ...] = ()
        if abs(obs.ego.v) > STOP_SPEED or moving or not in_way:
            self.still_since = None
        elif self.still_since is None:
            self.still_since = obs.t
        elif obs.t - self.still_since >= PERSON_WAIT:
            self.still_since = None
            if replan_around(state, obs):
                events = ("creep",)
        return Step(braking(state, obs, cte), events)
