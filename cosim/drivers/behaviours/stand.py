"""Stand: the stopping check has stood the car on its route, because the tracker's error has
eaten the planned clearance to a car or a wall (``tests/cosim/test_stopping_check.py``). The
paper's stack still computes every period (its state goes on as it would), but the car brakes
until the route is replaced: the standstill watch plans a new one from where the car stands."""

from __future__ import annotations

import numpy as np

from cosim.drivers.behaviours.base import Behaviour, Step, Watch
from cosim.drivers.behaviours.drive import drive, events_of
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.watch import watch_road
from cosim.drivers.behaviours.yield_to_person import people_in_way
from cosim.world.observation import Observation


class Stand(Behaviour):
    """Brake on the route the stopping check stopped the car on (:attr:`DriverState.guarded`).
    Hands over to ``wait`` when a car is across the route ahead, and to ``follow`` once the
    route is another (``new_route``)."""

    name = "stand"

    def watch(self, state: DriverState, obs: Observation) -> Watch:
        """The road monitors; ``person``, ``blocked`` or ``new_route`` hand over now."""
        seen = watch_road(state, obs)
        later = (seen.standstill,) if seen.standstill else ()
        if people_in_way(state, obs):
            return Watch("person", later)
        if seen.blocked:
            return Watch("blocked", later)
        if state.guarded is not state.plan.current:
            return Watch("new_route", later)
        return Watch(None, later)

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """The paper's stack on the guarded route: the stopping check brakes."""
        d = drive(state, obs, point, cte)
        return Step(d.action, events_of(d))
