"""Harmonic potential field planner: occupancy grid, field solvers, descent, orientation marks."""

from planner.band import Band, centre_path, resample
from planner.errors import DescentError, GridError, NoPathError, PlannerError
from planner.field import DEFAULT_METHOD, METHODS, Field, descent_success, solve_field
from planner.footprint import CarShape, FootprintChecker
from planner.grid import OccupancyGrid
from planner.heuristic import field_cost_to_go
from planner.manoeuvre import Manoeuvre, SearchConfig, approach_start, plan_manoeuvre
from planner.marks import orientation_marks
from planner.route import CarRoute, RouteConfig, RoutePlanner, manoeuvre_marks, path_poses
from planner.window import WindowField, solve_window

__all__ = [
    "Band",
    "CarRoute",
    "RouteConfig",
    "RoutePlanner",
    "centre_path",
    "manoeuvre_marks",
    "path_poses",
    "resample",
    "WindowField",
    "solve_window",
    "CarShape",
    "FootprintChecker",
    "Manoeuvre",
    "SearchConfig",
    "approach_start",
    "field_cost_to_go",
    "plan_manoeuvre",
    "DEFAULT_METHOD",
    "METHODS",
    "DescentError",
    "Field",
    "GridError",
    "NoPathError",
    "OccupancyGrid",
    "PlannerError",
    "descent_success",
    "orientation_marks",
    "solve_field",
]
