"""Vehicle model, sonar, NN tracker, Mamdani fuzzy avoider and switching supervisors.

No SUMO and no pandas here: everything is testable on plain arrays.
"""

from control.errors import ControlError
from control.types import Command, VehicleParams, VehicleState

__all__ = ["Command", "ControlError", "VehicleParams", "VehicleState"]
