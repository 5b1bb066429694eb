"""Follow the route: the paper's stack (tracker, avoider, supervisor) drives the planned route,
the monitors watch for a standstill and for cars across the route ahead."""

from __future__ import annotations

import numpy as np

from cosim.drivers.behaviours.base import Behaviour, Step, Watch
from cosim.drivers.behaviours.drive import drive, events_of
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.watch import watch_road
from cosim.drivers.behaviours.yield_to_person import people_in_way
from cosim.world.observation import Observation


class Follow(Behaviour):
    """Drive the route (see :func:`cosim.drivers.behaviours.drive.drive`). Hands over to
    ``yield_to_person`` when a person is in the ego's way, to ``wait`` when a car is across the
    route ahead; reports ``guard`` when the stopping check
    stands the car, ``rejoin`` when the route is joined again from where the car stands."""

    name = "follow"

    def watch(self, state: DriverState, obs: Observation) -> Watch:
        """The road monitors: ``person`` (someone in the ego's way) or ``blocked`` hand over
        now; the standstill watch's event later."""
        seen = watch_road(state, obs)
        later = (seen.standstill,) if seen.standstill else ()
        if people_in_way(state, obs):
            return Watch("person", later)
        return Watch("blocked" if seen.blocked else None, later)

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """One controller period of the paper's stack on the current route."""
        d = drive(state, obs, point, cte)
        return Step(d.action, events_of(d))
