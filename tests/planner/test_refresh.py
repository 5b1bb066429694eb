"""Field.update: a refreshed field equals a fresh solve within the solver's tolerance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import NoPathError, OccupancyGrid, PlannerError, descent_success, solve_field
from planner.synthetic import car_park

REFRESH_METHODS = ("multigrid-log", "multigrid-log-fast")
V_ATOL = 1e-11  # V is solved to a largest residual of 1e-13; its error on these grids is below


def _cars_grid(shape: tuple[int, int], cars: list[tuple[int, int, int, int]]) -> OccupancyGrid:
    """A walled grid (one-cell rim) with rectangular cars (i0, j0, width, height) in cells."""
    occ = np.zeros(shape, dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for i0, j0, w, h in cars:
        occ[j0 : j0 + h, i0 : i0 + w] = True
    return OccupancyGrid(occupied=occ, resolution=0.5, origin=(0.0, 0.0))


car = st.tuples(
    st.integers(2, 36), st.integers(2, 20), st.integers(2, 9), st.integers(1, 4)
)  # i0, j0, width, height [cells]
move = st.tuples(st.integers(-3, 3), st.integers(-3, 3))  # (di, dj) [cells]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    cars=st.lists(car, min_size=3, max_size=8),
    moves=st.lists(move, min_size=1, max_size=3),
    method=st.sampled_from(REFRESH_METHODS),
)
def test_refresh_equals_fresh_solve_after_random_moves(cars, moves, method):
    shape = (26, 44)
    goal_cell = (40, 13)  # (i, j), kept free by keeping cars off it
    cars = [c for c in cars if not (c[0] <= 40 < c[0] + c[2] and c[1] <= 13 < c[1] + c[3])]
    grid = _cars_grid(shape, cars)
    goal = grid.cell_to_world(*goal_cell)
    old = solve_field(grid, goal, method=method)
    moved = list(cars)
    for k, (di, dj) in enumerate(moves):  # the first cars move by a few cells (up to 1.5 m)
        if k < len(moved):
            i0, j0, w, h = moved[k]
            moved[k] = (max(1, i0 + di), max(1, j0 + dj), w, h)
    moved = [c for c in moved if not (c[0] <= 40 < c[0] + c[2] and c[1] <= 13 < c[1] + c[3])]
    new_grid = _cars_grid(shape, moved)
    fresh = solve_field(new_grid, goal, method=method)
    new = old.update(new_grid)
    assert new.method == method and new.converged
    np.testing.assert_array_equal(new.reachable, fresh.reachable)
    assert np.abs(new.v() - fresh.v()).max() < V_ATOL
    direct = solve_field(new_grid, goal, method="direct")
    assert np.abs(new.v() - direct.v()).max() < V_ATOL
    # W = -log V agrees wherever V is resolved by the tolerance
    m = fresh.reachable & (fresh.v() > 1e-6)
    assert np.abs(new.potential - fresh.potential)[m].max() < 1e-5
    # strict descent from every reachable cell after the refresh
    assert descent_success(new)[new.reachable].all()


@pytest.mark.parametrize("method", REFRESH_METHODS)
def test_one_moved_car_changes_the_far_field_by_large_factors_and_update_follows(method):
    lot = car_park(0.5, np.random.default_rng(3), occupancy=0.7)
    old = solve_field(lot.grid, lot.goal, method=method)
    # a car parks across the aisle next to the goal bay's row: far-field V changes a lot
    occ = np.array(lot.grid.occupied)
    gi, gj = lot.grid.world_to_cell(*lot.goal)
    j_aisle = gj - 8 if gj - 8 >= 0 and not occ[gj - 8, gi] else gj + 8
    occ[j_aisle - 3 : j_aisle + 4, gi + 8 : gi + 12] = True  # a 2 x 3.5 m block, 4 m away
    grid = OccupancyGrid(occupied=occ, resolution=lot.grid.resolution)
    new = old.update(grid)
    fresh = solve_field(grid, lot.goal, method=method)
    both = new.reachable & old.reachable & (fresh.v() > 1e-8)
    far_change = np.abs(fresh.potential - old.potential)[both].max()
    assert far_change > 1.0  # V changed by more than a factor e somewhere
    assert np.abs(new.v() - fresh.v()).max() < V_ATOL
    assert np.abs(new.potential - fresh.potential)[both].max() < 1e-3
    assert descent_success(new)[new.reachable].all()
    path = new.descend(lot.start)
    assert np.allclose(path[-1], lot.goal)


def test_update_of_other_methods_solves_afresh(random_grid):
    goal = random_grid.cell_to_world(11, 8)
    occ = np.array(random_grid.occupied)
    occ[2:4, 2:5] = True
    occ[8, 11] = False
    grid = OccupancyGrid(occupied=occ, resolution=0.5, origin=(-2.0, 1.0))
    for method in ("direct", "sor"):
        new = solve_field(random_grid, goal, method=method).update(grid)
        fresh = solve_field(grid, goal, method=method)
        assert new.method == method
        np.testing.assert_allclose(new.v(), fresh.v(), rtol=0, atol=1e-12)


def test_update_validation(random_grid):
    goal = random_grid.cell_to_world(11, 8)
    field = solve_field(random_grid, goal)
    with pytest.raises(PlannerError, match="same raster"):
        field.update(OccupancyGrid(occupied=np.zeros((5, 5), dtype=bool), resolution=0.5))
    with pytest.raises(PlannerError, match="same raster"):
        field.update(OccupancyGrid(occupied=random_grid.occupied, resolution=0.25))
    with pytest.raises(PlannerError, match="OccupancyGrid"):
        field.update(np.zeros((17, 23), dtype=bool))  # type: ignore[arg-type]
    occ = np.array(random_grid.occupied)
    occ[8, 11] = True
    with pytest.raises(NoPathError, match="goal .* occupied"):
        field.update(OccupancyGrid(occupied=occ, resolution=0.5, origin=(-2.0, 1.0)))


def test_with_occupied_adds_cells_and_update_routes_round_them(small_lot):
    field = solve_field(small_lot.grid, small_lot.goal)
    path = field.descend_cells(small_lot.start)
    # a block on the planned route, 8 cells (4 m) square, half-way along it
    ci, cj = path[len(path) // 2]
    mask = np.zeros(small_lot.grid.shape, dtype=bool)
    mask[cj - 4 : cj + 4, ci - 4 : ci + 4] = True
    grid = small_lot.grid.with_occupied(mask)
    assert grid.occupied[mask].all()
    np.testing.assert_array_equal(grid.occupied & ~mask, small_lot.grid.occupied & ~mask)
    new = field.update(grid)
    cells = new.descend_cells(small_lot.start)
    assert not mask[cells[:, 1], cells[:, 0]].any()  # the new route goes round the block
    with pytest.raises(PlannerError, match="shape"):
        small_lot.grid.with_occupied(np.zeros((3, 3), dtype=bool))
    with pytest.raises(PlannerError, match="boolean"):
        small_lot.grid.with_occupied(mask.astype(int))


def test_chained_updates_stay_exact(small_lot):
    """A driver refreshes from the previous refreshed field each period; no error builds up."""
    grid = small_lot.grid
    field = solve_field(grid, small_lot.goal)
    path = field.descend_cells(small_lot.start)
    ci, cj = path[len(path) // 3]
    for k in range(6):  # a 3 x 3-cell block creeps 1 cell (0.5 m) per period across the route
        mask = np.zeros(grid.shape, dtype=bool)
        mask[cj - 1 : cj + 2, ci - 4 + k : ci - 1 + k] = True
        moved = grid.with_occupied(mask)
        field = field.update(moved)
        fresh = solve_field(moved, small_lot.goal)
        assert np.abs(field.v() - fresh.v()).max() < V_ATOL
        assert descent_success(field)[field.reachable].all()
