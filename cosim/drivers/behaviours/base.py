"""What a behaviour is: a named state of the driver with ``enter`` / ``watch`` / ``act`` /
``exit``, and the events it reports.

Each controller period the machine (:mod:`cosim.drivers.behaviours.machine`) asks the acting
behaviour to ``watch`` (the monitors that run before anything acts); an event it names there
hands over at once, and the behaviour the table names acts in this period. Then the acting
behaviour ``act``\\ s; the events of its :class:`Step` (and those the watch reported for later)
move it along the table, and the new behaviour acts from the next period on. Behaviours keep
their own state to themselves; what several share is the :class:`DriverState` they are handed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cosim.drivers.base import Action
from cosim.drivers.behaviours.state import DriverState
from cosim.world.observation import Observation


@dataclass(frozen=True)
class Watch:
    """What a behaviour's watch saw: an event that hands over now (``now``), and events that
    take effect once this period's behaviour has acted (``later``)."""

    now: str | None = None
    later: tuple[str, ...] = ()


@dataclass(frozen=True)
class Step:
    """A behaviour's action for this controller period, and the events it reports."""

    action: Action
    events: tuple[str, ...] = ()


class Behaviour:
    """A named state of the driver (see the module docstring). Subclasses set ``name`` and
    override what they need; the defaults do nothing."""

    name: ClassVar[str] = ""
    final: ClassVar[bool] = False  # the run ends in it: the machine applies no more events

    def enter(self, state: DriverState, obs: Observation) -> None:
        """Called when the table moves the driver into this behaviour."""

    def exit(self, state: DriverState) -> None:
        """Called when the table moves the driver out of this behaviour."""

    def watch(self, state: DriverState, obs: Observation) -> Watch:
        """The monitors of this behaviour, before anything acts in this controller period."""
        return Watch()

    def act(self, state: DriverState, obs: Observation, point: np.ndarray, cte: float) -> Step:
        """The action for this controller period, with the ego's rear axle ``point`` (2,) [m] and
        its cross-track error ``cte`` [m] to the route."""
        raise NotImplementedError
