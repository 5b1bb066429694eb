"""Make room for the cars waiting for the ego: drive the manoeuvre to a pose out of their way
(:mod:`cosim.drivers.makeway` picks it), wait there until they have gone, then a new route to
the goal round the cars that stand near. Where the car stands still ``TRAP_TIME`` on the way
(a car that was moving when the pose was chosen may stand across the way there now, waiting for
the ego in turn: ``test_a_make_room_manoeuvre_blocked_by_a_car_that_came_since_is_given_up``),
it makes room again from there, or plans round the cars that stand near. On the way it stands
while a person is in its way, by the rule of :mod:`~cosim.drivers.behaviours.yield_to_person`."""

from __future__ import annotations

import numpy as np

from cosim.drivers.behaviours.base import Behaviour, Step
from cosim.drivers.behaviours.drive import STOP_SPEED, braking, drive, events_of
from cosim.drivers.behaviours.routes import ids, make_way, replan_around, standing_near
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.watch import TRAP_TIME
from cosim.drivers.behaviours.yield_to_person import people_in_way
from cosim.drivers.makeway import MakingWay
from cosim.world.observation import Observation


class MakeRoom(Behaviour):
    """Drive to the pose, then wait (see the module docstring). Reports ``room_made`` once the
    cars have gone (or ``makeway.WAIT_MAX`` has passed) and a route to the goal is found,
    ``stuck`` where it gives the pose up for a route to the goal, ``room`` where it makes room
    again from where it stands, ``no_route`` where no route is left; while it drives, those of
    :func:`~cosim.drivers.behaviours.drive.events_of` too."""

    name = "make_room"

    def __init__(self) -> None:
        self.way = MakingWay(frozenset())
        self.number = 0  # the count of make-room manoeuvres when ``way`` started

    def enter(self, state: DriverState, obs: Observation) -> None:
        """Start making room for :attr:`DriverState.room_for`."""
        self._start(state)

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """On the way: drive (or give the pose up); at the pose: wait, then a route on."""
        if self.number != state.make_ways:  # a new manoeuvre making room from here
            self._start(state)
        if not state.tracker.done:
            # trapped as in the standstill watch: still, and not waiting for a car in conflict
            still = abs(obs.ego.v) <= STOP_SPEED and not state.action.record.conflict
            if self.way.stuck(obs.t, still, TRAP_TIME):
                return self._give_pose_up(state, obs, point, cte)
            if people_in_way(state, obs):  # on the way to the pose, as yield_to_person stands
                return Step(braking(state, obs, cte))
            d = drive(state, obs, point, cte)
            return Step(d.action, events_of(d))
        standing = set(ids(obs, standing_near(state, obs)))
        if not self.way.done_waiting(obs.t, set(obs.yielding), standing):
            return Step(braking(state, obs, cte))
        event = "room_made"
        if not replan_around(state, obs):
            state.give_up = "no drivable route from where the car made room"
            event = "no_route"
        state.supervisor.reset()
        d = drive(state, obs, point, cte)
        return Step(d.action, (event, *events_of(d)))

    def _give_pose_up(
        self, state: DriverState, obs: Observation, point: np.ndarray, cte: float
    ) -> Step:
        """Make room again from here, now with the cars that stand near, or plan round them."""
        if make_way(state, obs):
            event = "room"
        elif replan_around(state, obs):
            event = "stuck"
        else:
            state.give_up = "no drivable route from where the car stopped making room"
            event = "no_route"
        state.supervisor.reset()
        d = drive(state, obs, point, cte)
        return Step(d.action, (event, *events_of(d)))

    def _start(self, state: DriverState) -> None:
        self.way = MakingWay(state.room_for)
        self.number = state.make_ways
