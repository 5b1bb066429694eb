"""Car parks for SUMO: lot layout, scenarios (TOML, built-ins, random), SUMO files, grids.

Imports numpy, scipy, sumolib and ``planner`` (for OccupancyGrid); never libsumo.
"""

from sumo_net.build import WARMUP, BuiltScenario, build, find_binary, warmup_time
from sumo_net.errors import NetBuildError, ScenarioError
from sumo_net.geometry import (
    LotGeometry,
    analytic_geometry,
    entry_manoeuvre,
    occupancy_grid,
    occupancy_mask,
    parked_footprints,
)
from sumo_net.lot import EGO_LENGTH, EGO_WIDTH, Bay, LotSpec, Pose
from sumo_net.random_gen import is_solvable, random_scenario
from sumo_net.scenario import (
    LeavingCar,
    Scenario,
    TrafficCar,
    builtin_scenario,
    load_scenario,
    resolve_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_toml,
)

__all__ = [
    "EGO_LENGTH",
    "EGO_WIDTH",
    "WARMUP",
    "Bay",
    "BuiltScenario",
    "LeavingCar",
    "LotGeometry",
    "LotSpec",
    "NetBuildError",
    "Pose",
    "Scenario",
    "ScenarioError",
    "TrafficCar",
    "analytic_geometry",
    "build",
    "builtin_scenario",
    "entry_manoeuvre",
    "find_binary",
    "is_solvable",
    "load_scenario",
    "occupancy_grid",
    "occupancy_mask",
    "parked_footprints",
    "random_scenario",
    "resolve_scenario",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_toml",
    "warmup_time",
]
