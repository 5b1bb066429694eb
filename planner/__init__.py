"""Harmonic potential field planner: occupancy grid, field solvers, descent, orientation marks."""

from planner.errors import DescentError, GridError, NoPathError, PlannerError
from planner.field import DEFAULT_METHOD, METHODS, Field, descent_success, solve_field
from planner.grid import OccupancyGrid
from planner.marks import orientation_marks

__all__ = [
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
