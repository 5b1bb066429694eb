"""Wait for a car across the route: brake and stand behind a car that is not parked and stands
or drives across the route ahead. Once the ego and the cars that block it have stood still
``BLOCK_WAIT``, make room for them where they wait for the ego in turn (a car held for the ego
would otherwise never move), or plan round them."""

from __future__ import annotations

import numpy as np

from cosim.drivers.behaviours.base import Behaviour, Step, Watch
from cosim.drivers.behaviours.drive import STOP_SPEED, braking
from cosim.drivers.behaviours.routes import make_way, replan_around
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.watch import watch_road
from cosim.drivers.behaviours.yield_to_person import people_in_way
from cosim.world.observation import Observation

BLOCK_WAIT = 3.0  # [s] standing behind a car that blocks the route, all still, before planning
# round it
BLOCKER_MOVING = 0.3  # [m/s] a blocker creeping slower than this counts as standing


class Wait(Behaviour):
    """Brake and wait for the blockers (:attr:`DriverState.blockers`). Hands over to
    ``follow`` when the route ahead is free; reports ``room`` when it plans a manoeuvre that
    makes room for them."""

    name = "wait"

    def __init__(self) -> None:
        self.still_since: float | None = None  # [s] the ego and its blockers stand since

    def enter(self, state: DriverState, obs: Observation) -> None:
        """The wait's clock starts when everything stands."""
        self.still_since = None

    def watch(self, state: DriverState, obs: Observation) -> Watch:
        """The road monitors; ``person`` (someone in the ego's way) or ``free`` hand over now."""
        seen = watch_road(state, obs)
        later = (seen.standstill,) if seen.standstill else ()
        if people_in_way(state, obs):
            return Watch("person", later)
        return Watch(None if seen.blocked else "free", later)

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """Brake; after ``BLOCK_WAIT`` of everything standing, make room or plan round."""
        cars = obs.others
        speeds = np.linalg.norm(cars.velocities, axis=1)
        blockers_move = any(
            v > BLOCKER_MOVING for c, v in zip(cars.ids, speeds, strict=True) if c in state.blockers
        )
        events: tuple[str, ...] = ()
        if abs(obs.ego.v) > STOP_SPEED or blockers_move:
            self.still_since = None  # still braking, or a blocker moves
        elif self.still_since is None:
            self.still_since = obs.t
        elif obs.t - self.still_since >= BLOCK_WAIT:  # everything stands
            self.still_since = None
            if state.blockers & obs.yielding.keys() and make_way(state, obs):
                events = ("room",)
            else:
                replan_around(state, obs)  # the monitors see next period whether it is free
        return Step(braking(state, obs, cte), events)
