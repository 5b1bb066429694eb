"""Car parks for SUMO: lot layout, free areas, scenarios (TOML, built-ins, random, TPCAP
import), SUMO files, grids.

Imports numpy, scipy, sumolib and ``planner`` (for OccupancyGrid); never libsumo.
"""

from sumo_net.area import PARK_MODES, RoadPlan, VehicleSpec, plan_road
from sumo_net.arrivals import ArrivingCar, Demand
from sumo_net.build import WARMUP, BuiltScenario, build, find_binary, warmup_time
from sumo_net.demand import apply_demand, busy_scenario
from sumo_net.errors import NetBuildError, ScenarioError
from sumo_net.geometry import (
    LotGeometry,
    analytic_geometry,
    occupancy_grid,
    occupancy_mask,
    parked_footprints,
)
from sumo_net.lot import EGO_LENGTH, EGO_WIDTH, ISLAND_WIDTH, Bay, LotSpec, Pose
from sumo_net.pedestrians import Pedestrian, draw_pedestrians
from sumo_net.random_gen import is_solvable, random_scenario
from sumo_net.resolve import resolve_scenario
from sumo_net.scenario import (
    AisleStop,
    LeavingCar,
    Scenario,
    TrafficCar,
    builtin_scenario,
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_geometry,
    scenario_to_toml,
)
from sumo_net.tpcap import TPCAP_VEHICLE, TpcapCase, import_tpcap, parse_tpcap

__all__ = [
    "EGO_LENGTH",
    "EGO_WIDTH",
    "ISLAND_WIDTH",
    "PARK_MODES",
    "TPCAP_VEHICLE",
    "WARMUP",
    "Bay",
    "BuiltScenario",
    "LeavingCar",
    "LotGeometry",
    "LotSpec",
    "NetBuildError",
    "Pedestrian",
    "Pose",
    "RoadPlan",
    "Scenario",
    "ScenarioError",
    "TpcapCase",
    "TrafficCar",
    "AisleStop",
    "ArrivingCar",
    "Demand",
    "apply_demand",
    "busy_scenario",
    "VehicleSpec",
    "analytic_geometry",
    "build",
    "draw_pedestrians",
    "builtin_scenario",
    "find_binary",
    "import_tpcap",
    "is_solvable",
    "load_scenario",
    "occupancy_grid",
    "occupancy_mask",
    "parked_footprints",
    "parse_tpcap",
    "plan_road",
    "random_scenario",
    "resolve_scenario",
    "save_scenario",
    "scenario_from_dict",
    "scenario_geometry",
    "scenario_to_toml",
    "warmup_time",
]
