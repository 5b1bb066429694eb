"""solve_window: a band round the coarse route, boundary values from a coarse solve."""

from __future__ import annotations

import numpy as np
import pytest

from planner import NoPathError, PlannerError, descent_success, solve_field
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
    # the module docstring's bounds for a 0.5 m coarse raster and a 6 m band
    assert err["route_max_dw"] < 0.1
    assert err["max_rel_dw"] < 0.1
    assert err["path_m"] <= 1.0
    assert win.field.converged
    # far fewer cells than the full field
    assert win.field.reachable.sum() < 0.3 * full.reachable.sum()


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
