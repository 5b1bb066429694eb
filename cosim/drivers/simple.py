"""Two small drivers that prove the seam: pure pursuit on the field's path with no avoider, and a
scripted sequence of commands (for tests and for replaying a recorded run).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from control import Command, PurePursuit
from cosim.drivers.base import Action, DriverRecord
from cosim.drivers.plan import Plan, make_plan
from cosim.world.observation import Context, Observation

SCRIPT = "script"  # the behaviour column of a scripted run


class PursuitDriver:
    """The field's path followed by pure pursuit; moving cars are ignored (no avoider).

    A baseline for the avoider's worth, and the shortest example of a planning driver.
    """

    def __init__(self) -> None:
        self.plan: Plan | None = None
        self.timers = {"planner": 0.0, "controllers": 0.0}

    def reset(self, context: Context) -> None:
        """Plan on the parked cars; reset the tracker."""
        self.plan = make_plan(context.geometry, context.scenario, context.parked, context.config)
        self.timers = {"planner": self.plan.seconds, "controllers": 0.0}
        self.tracker = PurePursuit(params=context.vehicle)
        self._action = Action(
            Command(0.0, 0.0), DriverRecord(mode="NN", reason="clear", behaviour="pursuit")
        )

    def act(self, obs: Observation) -> Action:
        """Pure pursuit at every controller tick, the last command in between."""
        if obs.control_tick and self.plan is not None:
            t_c = time.perf_counter()
            cmd, mark, _done = self.tracker.command(obs.ego, self.plan.marks)
            record = DriverRecord(
                mark_index=mark, nn_steer=cmd.steer, nn_accel=cmd.accel, behaviour="pursuit"
            )
            self._action = Action(cmd, record, gear=self.tracker.gear)
            self.timers["controllers"] += time.perf_counter() - t_c
        return self._action

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the planned path [m]."""
        return self.plan.path if self.plan is not None else np.zeros((0, 2))

    @property
    def marks(self) -> np.ndarray:
        """(m, 3) its orientation marks."""
        return self.plan.marks if self.plan is not None else np.zeros((0, 3))

    def summary(self) -> dict[str, Any]:
        """Planner time and path length."""
        return {
            "planner_seconds": self.timers["planner"],
            "path_length_m": float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum()),
        }


class ScriptedDriver:
    """Plays ``commands`` (one per SUMO step, each ``(steer [rad], accel [m/s^2])`` or an
    :class:`Action`), then brakes; needs no plan at all."""

    def __init__(self, commands: Sequence[tuple[float, float] | Action], brake: float = 3.0):
        self.commands = list(commands)
        self.brake = brake  # [m/s^2] once the script has run out
        self._i = 0

    def reset(self, context: Context) -> None:
        """Start the script from its first command."""
        self._i = 0

    def act(self, obs: Observation) -> Action:
        """The next scripted command."""
        if self._i >= len(self.commands):
            brake = Command(obs.ego.steer, -self.brake)
            return Action(brake, DriverRecord(reason="clear", behaviour=SCRIPT))
        item = self.commands[self._i]
        self._i += 1
        if isinstance(item, Action):
            return item
        return Action(Command(float(item[0]), float(item[1])), DriverRecord(behaviour=SCRIPT))
