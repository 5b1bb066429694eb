"""The paper driver's plan: occupancy grid, harmonic field, the field's path, the drivable path and
its orientation marks; replanning descends the same field again.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from control import VehicleParams
from cosim.config import RunConfig
from cosim.drivers.pathing import PathRefiner
from cosim.world.adapter import rectangles
from planner import Field, OccupancyGrid, PlannerError, orientation_marks, solve_field
from sumo_net import Bay, LotGeometry, Scenario, occupancy_grid

BACK_WALL = 0.2  # [m] thickness of the planner-only wall across the back of the goal bay


class Plan:
    """The field of one run and the current path and marks descended from it."""

    def __init__(
        self,
        grid: OccupancyGrid,
        field: Field,
        goal: np.ndarray,
        heading: float,
        refiner: PathRefiner,
        mark_spacing: float,
    ) -> None:
        self.grid = grid  # inflated by the ego's half-width and the safety margin
        self.field = field  # planner field, solved once per run
        self.goal = goal  # (2,) rear-axle target [m]
        self.heading = heading  # [rad] goal heading (bay axis)
        self.refiner = refiner
        self.mark_spacing = mark_spacing  # [m]
        self.seconds = 0.0  # [s] planner wall time, replans included
        self.replans = 0
        self.field_path = np.zeros((0, 2))  # (j, 2) the field's steepest-descent path [m]
        self.path = np.zeros((0, 2))  # (k, 2) drivable path [m]
        self.marks = np.zeros((0, 3))  # (m, 3) x, y [m], heading [rad]
        self.info: dict[str, Any] = {}
        self.history: list[np.ndarray] = []  # every path this plan had, the first one first

    def set_start(self, start: tuple[float, float]) -> None:
        """Descend the field from ``start`` [m] and make the drivable path and marks from it."""
        self.field_path = self.field.descend(start)
        self.path, self.info = self.refiner(self.field_path)
        self.marks = orientation_marks(self.path, spacing=self.mark_spacing)
        self.marks[-1, 2] = self.heading
        self.history.append(self.path)

    def replan(self, start: tuple[float, float]) -> bool:
        """New path from ``start`` on the same field; False (path kept) where none descends, or
        where the new one lost the drivable bay entry the current one has (too close to the bay
        to turn in forward from there)."""
        t0 = time.perf_counter()
        try:
            field_path = self.field.descend(start)
            path, info = self.refiner(field_path)
        except PlannerError:
            return False
        finally:
            self.seconds += time.perf_counter() - t0
        if self.info.get("entry_manoeuvre") and not info.get("entry_manoeuvre"):
            return False
        self.field_path, self.path, self.info = field_path, path, info
        self.marks = orientation_marks(path, spacing=self.mark_spacing)
        self.marks[-1, 2] = self.heading
        self.history.append(path)
        self.replans += 1
        return True


def goal_pose(bay: Bay, params: VehicleParams) -> tuple[np.ndarray, float]:
    """Rear-axle target [m] and heading [rad] of the ego standing centred, nose-in, in ``bay``."""
    pose = bay.parked_pose(params.length, params.rear_overhang)
    return np.array([pose.x, pose.y]), pose.psi


def make_plan(
    geometry: LotGeometry, scenario: Scenario, parked: np.ndarray, config: RunConfig
) -> Plan:
    """Occupancy grid from the lot and the parked cars' rectangles, field, path and marks."""
    t0 = time.perf_counter()
    params = config.vehicle
    bay = geometry.bay(scenario.goal_bay)
    # the goal is entered nose-in from its own aisle: its back edge is closed for the planner, or
    # the field may lead through an empty bay behind it and "park" the car facing the wrong way
    back = 2.0 * np.asarray(bay.centre, dtype=float) - np.asarray(bay.entry, dtype=float)
    back += (BACK_WALL / 2) * np.array([math.cos(bay.heading), math.sin(bay.heading)])
    width = 2.0 * float(
        np.max(np.abs((bay.polygon - bay.centre) @ [-math.sin(bay.heading), math.cos(bay.heading)]))
    )
    wall = rectangles(back[None], np.array([bay.heading]), np.array([BACK_WALL]), np.array([width]))
    grid = occupancy_grid(
        geometry,
        config.resolution,
        obstacles=np.concatenate([parked, wall]) if len(parked) else wall,
        inflation=params.width / 2 + config.safety_margin,
    )
    goal, heading = goal_pose(bay, params)
    fld = solve_field(grid, goal=(float(goal[0]), float(goal[1])), method=config.planner_method)
    refiner = PathRefiner(
        geometry, parked, ~grid.occupied, scenario.goal_bay, params, config.resolution
    )
    plan = Plan(grid, fld, goal, heading, refiner, config.mark_spacing)
    plan.set_start((scenario.ego_start.x, scenario.ego_start.y))
    plan.seconds = time.perf_counter() - t0
    return plan
