"""Give up: no drivable route is left (none at the start, none from where the car stands, or
more corrections than allowed). The car brakes in every step and says why; the world ends the
run as ``no_path``."""

from __future__ import annotations

import numpy as np

from control import Command
from cosim.drivers.base import Action, DriverRecord
from cosim.drivers.behaviours.base import Behaviour, Step
from cosim.drivers.behaviours.state import DriverState
from cosim.world.observation import Observation

GIVE_UP_BRAKE = 4.0  # [m/s^2]


class GiveUp(Behaviour):
    """Brake and report :attr:`DriverState.give_up` (final: it acts in every SUMO step)."""

    name = "give_up"
    final = True

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """Brake at ``GIVE_UP_BRAKE`` and say why."""
        cmd = Command(obs.ego.steer, -GIVE_UP_BRAKE)
        return Step(Action(cmd, DriverRecord(reason="clear"), give_up=state.give_up))
