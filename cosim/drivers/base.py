"""The driver seam: what a driver is, and what it reports about each decision.

A driver gets the run's :class:`~cosim.world.observation.Context` once (``reset``) and an
:class:`~cosim.world.observation.Observation` every SUMO step (``act``); it answers with an
:class:`Action`: the command, the gear, and a :class:`DriverRecord` of what it decided, which the
recorder writes into the step log. Drivers never see SUMO.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from control import Command
from cosim.world.observation import Context, Observation


@dataclass(frozen=True)
class DriverRecord:
    """What a driver decided in one step (the driver's columns of the step log)."""

    mode: str = "NN"  # acting controller: "NN", "FC" or "blend" (the paper's control type)
    blend: float = 0.0  # 0 = NN ... 1 = FC
    reason: str = "clear"  # why the supervisor chose the mode (control.supervisor.REASONS)
    mark_index: int = 0  # next orientation mark
    cross_track_error: float = 0.0  # [m] distance from the current path
    conflict: bool = False  # a moving car is predicted on the path ahead
    nn_steer: float = 0.0  # [rad] the tracker's own output
    nn_accel: float = 0.0  # [m/s^2]
    fc_steer: float = 0.0  # [rad] the fuzzy avoider's own output
    fc_accel: float = 0.0  # [m/s^2]
    fc_fired: bool = True  # False: no fuzzy rule fired (the avoider's explicit brake)
    behaviour: str = ""  # the driver's acting behaviour (cosim.drivers.behaviours.table)


@dataclass(frozen=True)
class Action:
    """A driver's answer to one observation."""

    command: Command
    record: DriverRecord = field(default_factory=DriverRecord)
    gear: int = 1  # +1 forward, -1 reverse
    give_up: str | None = None  # no drivable path (the reason): stop, and end the run as no_path


@runtime_checkable
class Driver(Protocol):
    """Anything with ``reset(context)`` and ``act(obs) -> Action`` drives the ego."""

    def reset(self, context: Context) -> None:
        """Prepare for a new run (plan, reset controllers)."""

    def act(self, obs: Observation) -> Action:
        """The command for this step."""
        ...


class DriverInfo(Protocol):
    """Optional extras a driver may offer the recorder (see :class:`PaperDriver`)."""

    def summary(self) -> dict[str, Any]:
        """Driver-specific summary entries (planner time, replans, path length...)."""
        ...

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the driver's final planned path [m] (empty if it plans none)."""
        ...

    @property
    def marks(self) -> np.ndarray:
        """(m, 3+) the driver's final orientation marks (empty if none)."""
        ...
