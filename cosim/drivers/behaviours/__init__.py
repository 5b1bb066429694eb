"""The paper driver's behaviours: named states, each in its own module, joined by one
transition table (:mod:`cosim.drivers.behaviours.table`) and run by
:class:`~cosim.drivers.behaviours.machine.BehaviourMachine` over one shared
:class:`~cosim.drivers.behaviours.state.DriverState`."""

from cosim.drivers.behaviours.base import Behaviour, Step, Watch
from cosim.drivers.behaviours.machine import BehaviourMachine, TransitionError
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.table import BEHAVIOURS, TRANSITIONS

__all__ = [
    "BEHAVIOURS",
    "TRANSITIONS",
    "Behaviour",
    "BehaviourMachine",
    "DriverState",
    "Step",
    "TransitionError",
    "Watch",
]
