"""Vehicle model, sonar, NN tracker, Mamdani fuzzy avoider and switching supervisors.

No SUMO and no pandas here: everything is testable on plain arrays.
"""

from control.conflict import predict_path_conflict
from control.errors import ControlError
from control.fuzzy import FuzzyAvoider
from control.mamdani import MamdaniEngine
from control.supervisor import Decision, Situation, Supervisor, SupervisorConfig
from control.types import Command, VehicleParams, VehicleState

__all__ = ["Command", "ControlError", "VehicleParams", "VehicleState"]
__all__ += [
    "Decision",
    "FuzzyAvoider",
    "MamdaniEngine",
    "Situation",
    "Supervisor",
    "SupervisorConfig",
    "predict_path_conflict",
]
