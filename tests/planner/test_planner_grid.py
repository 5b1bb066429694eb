"""OccupancyGrid: validation and coordinate conversions."""

from __future__ import annotations

import numpy as np
import pytest

from planner import GridError, OccupancyGrid, PlannerError


def test_coordinates_round_trip_and_extent():
    grid = OccupancyGrid(occupied=np.zeros((4, 6), dtype=bool), resolution=0.5, origin=(1.0, -2.0))
    assert grid.shape == (4, 6)
    assert grid.extent == (1.0, 4.0, -2.0, 0.0)
    assert grid.cell_to_world(0, 0) == (1.25, -1.75)
    assert grid.world_to_cell(1.25, -1.75) == (0, 0)
    assert grid.world_to_cell(3.99, -0.01) == (5, 3)
    for i in range(6):
        for j in range(4):
            assert grid.world_to_cell(*grid.cell_to_world(i, j)) == (i, j)


def test_outside_point_raises_with_bounds():
    grid = OccupancyGrid(occupied=np.zeros((4, 6), dtype=bool), resolution=1.0)
    with pytest.raises(GridError, match="outside the grid"):
        grid.world_to_cell(6.0, 1.0)
    with pytest.raises(GridError):
        grid.world_to_cell(-0.01, 1.0)


def test_mask_is_copied_and_read_only():
    mask = np.zeros((3, 3), dtype=bool)
    grid = OccupancyGrid(occupied=mask, resolution=1.0)
    mask[1, 1] = True
    assert not grid.occupied[1, 1]
    with pytest.raises(ValueError):
        grid.occupied[0, 0] = True


@pytest.mark.parametrize(
    ("mask", "res", "origin", "match"),
    [
        (np.zeros(5, dtype=bool), 1.0, (0, 0), "2-D"),
        (np.zeros((2, 5), dtype=bool), 1.0, (0, 0), "at least 3 x 3"),
        (np.full((3, 3), 0.5), 1.0, (0, 0), "boolean"),
        (np.zeros((3, 3), dtype=bool), 0.0, (0, 0), "resolution"),
        (np.zeros((3, 3), dtype=bool), float("nan"), (0, 0), "resolution"),
        (np.zeros((3, 3), dtype=bool), 1.0, (0,), "origin"),
        (np.zeros((3, 3), dtype=bool), 1.0, (0, float("inf")), "origin"),
    ],
)
def test_invalid_grids(mask, res, origin, match):
    with pytest.raises(GridError, match=match):
        OccupancyGrid(occupied=mask, resolution=res, origin=origin)


def test_integer_mask_accepted_and_error_is_planner_error():
    grid = OccupancyGrid(occupied=np.eye(3, dtype=int), resolution=1.0)
    assert grid.occupied.dtype == bool and grid.occupied[0, 0]
    assert issubclass(GridError, PlannerError) and issubclass(PlannerError, ValueError)


def test_sample_reads_the_cells_holding_points_and_zero_outside():
    occupied = np.zeros((3, 4), dtype=bool)
    occupied[1, 2] = True  # row 1, column 2: x in [2.0, 2.5), y in [1.5, 2.0) with origin (1, 1)
    grid = OccupancyGrid(occupied, 0.5, (1.0, 1.0))
    values = np.arange(12.0).reshape(3, 4)
    pts = [(2.2, 1.7), (1.0, 1.0), (2.99, 2.49), (0.99, 1.2), (3.0, 1.2), (1.2, 2.5)]
    assert grid.sample(occupied, pts).tolist() == [True, False, False, False, False, False]
    assert grid.sample(values, pts).tolist() == [6.0, 0.0, 11.0, 0.0, 0.0, 0.0]
