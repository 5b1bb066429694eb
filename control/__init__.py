"""Vehicle model, sonar, NN tracker, Mamdani fuzzy avoider and switching supervisors.

No SUMO and no pandas here: everything is testable on plain arrays.
"""

from control.conflict import predict_path_conflict
from control.errors import ControlError
from control.fuzzy import FuzzyAvoider
from control.mamdani import MamdaniEngine
from control.nn import NNTracker
from control.pursuit import PurePursuit, TrackerConfig
from control.sonar import SonarConfig, rear_range, sonar_scan
from control.supervisor import Decision, Situation, Supervisor, SupervisorConfig
from control.types import Command, VehicleParams, VehicleState
from control.vehicle import footprint, front_point, step_vehicle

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
__all__ += [
    "NNTracker",
    "PurePursuit",
    "SonarConfig",
    "rear_range",
    "TrackerConfig",
    "footprint",
    "front_point",
    "sonar_scan",
    "step_vehicle",
]
