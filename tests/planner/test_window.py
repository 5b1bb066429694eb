"""solve_window: a band round the coarse route, boundary values from a coarse solve."""

from __future__ import annotations

import numpy as np
import pytest

from planner import NoPathError, OccupancyGrid, PlannerError, descent_success, solve_field
from planner.synthetic import car_park
from planner.window import coarsen_grid, solve_window, window_error


@pytest.fixture(scope="module")
def lot_and_full():
    """The 100 x 60 m car park at 0.25 m, 70 % of bays taken, and its full solve."""
    lot = car_park(0.25, np.random.default_rng(3), occupancy=0.7)
    return lot, solve_field(lot.grid, lot.goal)


def test_window_error_is_bounded_as_stated(lot_and_full):
    lot, full = lot_and_full
    win = solve_window(lot.grid, lot.goal, lot.start, band=6.0, factor=2)
    err = window_error(win, full)
    slack = 1e-3  # the solves' own precision in W
    # the module docstring's bound: never lower than the lowest boundary value allows ...
    assert err["under_dw"] <= err["ring_under"] + slack
    # ... and what a 0.5 m coarse raster with a 6 m band gave on this lot
    assert err["route_max_dw"] < 0.1
    assert err["path_m"] <= 1.0
    assert win.field.converged
    assert win.field.reachable.sum() < 0.3 * full.reachable.sum()  # far fewer cells


def test_window_error_bounds_on_both_sides_when_no_boundary_cell_is_blocked():
    occ = np.zeros((80, 160), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    for i0 in range(20, 140, 24):  # blocks on the coarse cells' edges: coarsening is exact
        occ[16:64, i0 : i0 + 8] = True
    grid = OccupancyGrid(occupied=occ, resolution=0.25)
    goal, start = grid.cell_to_world(150, 40), grid.cell_to_world(6, 70)
    full = solve_field(grid, goal)
    for band in (2.0, 3.0):
        err = window_error(solve_window(grid, goal, start, band=band, factor=2), full)
        assert err["ring_blocked"] == 0.0
        assert err["under_dw"] <= err["ring_under"] + 1e-3
        assert err["over_dw"] <= err["ring_over"] + 1e-3
        assert err["path_m"] <= 1.0


def test_window_descends_from_every_cell_it_keeps(lot_and_full):
    lot, _ = lot_and_full
    win = solve_window(lot.grid, lot.goal, lot.start, band=4.0, factor=2)
    f = win.field
    assert f.reachable[win.window].mean() > 0.9  # only cells at the edge are dropped
    assert descent_success(f)[f.reachable].all()
    path = f.descend(lot.start)
    assert np.allclose(path[0], lot.start) and np.allclose(path[-1], lot.goal)
    assert not lot.grid.occupied[
        np.floor(path[:, 1] / lot.grid.resolution).astype(int),
        np.floor(path[:, 0] / lot.grid.resolution).astype(int),
    ].any()


def test_coarsen_grid_rule(lot_and_full):
    lot, _ = lot_and_full
    strict = coarsen_grid(lot.grid, 4, free_share=1.0)
    loose = coarsen_grid(lot.grid, 4, free_share=0.25)
    assert strict.resolution == pytest.approx(1.0)
    assert strict.shape == (60, 100)
    assert (~strict.occupied).sum() < (~loose.occupied).sum()
    # a coarse cell free under the strict rule has only free fine cells
    j, i = np.argwhere(~strict.occupied)[0]
    assert not lot.grid.occupied[4 * j : 4 * j + 4, 4 * i : 4 * i + 4].any()


def test_window_validation(lot_and_full):
    lot, _ = lot_and_full
    with pytest.raises(PlannerError, match="band"):
        solve_window(lot.grid, lot.goal, lot.start, band=0.0)
    with pytest.raises(PlannerError, match="factor"):
        solve_window(lot.grid, lot.goal, lot.start, factor=1)
    with pytest.raises(NoPathError, match="outside"):
        solve_window(lot.grid, lot.goal, (500.0, 1.0))
    with pytest.raises(NoPathError, match="leaves the window"):  # a loose coarse raster
        solve_window(lot.grid, lot.goal, lot.start, band=6.0, factor=2, free_share=0.5)
