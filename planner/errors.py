"""Exceptions of the planner package; every message says what is wrong and what to do."""

from __future__ import annotations


class PlannerError(ValueError):
    """Base class of all planner errors (bad grid, goal, method or tolerance)."""


class GridError(PlannerError):
    """The occupancy grid (mask, resolution, origin) is invalid."""


class NoPathError(PlannerError):
    """No path: the start or the goal is occupied, or they are not connected."""


class DescentError(PlannerError):
    """Steepest descent stalled on a flat or non-decreasing potential (numerical precision)."""
