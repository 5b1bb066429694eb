"""Banded peeling (the default on large grids): equals the unbanded solve and the direct solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from planner import OccupancyGrid, descent_success, solve_field
from planner import _kernels as K
from planner import bandpeel as B
from planner import solvers as S
from planner.synthetic import car_park, maze

TOL = 1e-13  # the default's tolerance


def _problem(grid, goal) -> S.Problem:
    """The padded problem solve_field builds (reachable cells, one goal cell)."""
    gi, gj = grid.world_to_cell(*goal)
    labels, _ = ndimage.label(~grid.occupied)
    reach = labels == labels[gj, gi]
    g = np.zeros(grid.shape, dtype=bool)
    g[gj, gi] = True
    return S.Problem(np.pad(reach & ~g, 1), np.pad(g, 1), gi + 1, gj + 1)


def _banded(problem, **kw):
    """solve_banded forced to band (any size) with its rounds, to check that it did cut."""
    w = np.full(problem.unknown.shape, np.inf)
    w[problem.goal] = 0.0
    est = kw.pop("w_est", None)
    if est is None:
        est = B.coarse_estimate(problem, kw.pop("factor", 4), TOL)
    rounds = B._Rounds(w, est, TOL, 200, 1e-8, B.MARGIN)
    rounds.run(problem.unknown.copy())
    sol = B.solve_banded(problem, TOL, 200, w_est=est, min_cells=0, deep=0.0, **kw)
    return sol, rounds, w


@pytest.mark.parametrize("occupancy", [0.7, 0.9])  # at 35 % W stays below one band here
def test_banded_equals_log_newton_and_direct_on_lots(occupancy):
    lot = car_park(0.5, np.random.default_rng(4), occupancy=occupancy)
    problem = _problem(lot.grid, lot.goal)
    sol, rounds, w = _banded(problem, factor=2)
    assert rounds.cuts, "no round was cut: the test would not test banding"
    assert rounds.min_gap(w) >= B.VERIFY
    np.testing.assert_array_equal(sol.values, w)  # verified: the banded result is returned
    assert sol.converged and sol.variable == "W"
    u = problem.unknown
    v = np.exp(-sol.values[u])
    assert np.abs(v - S.solve_direct(problem).values[u]).max() < 1e-11
    assert np.abs(v - np.exp(-S.solve_peeled(problem, TOL, 200).values[u])).max() < 1e-11
    # W everywhere, the deep cells too: log-space Newton is exact there
    newton = S.solve_log_newton(problem, 1e-10, 50)
    assert newton.converged
    assert np.abs(sol.values[u] - newton.values[u]).max() < 1e-4
    assert not K.descent_defects(sol.values, u).any()


@pytest.mark.usefixtures("f64_levels")
def test_a_wrong_estimate_fails_verification_and_falls_back_to_the_unbanded_solve():
    lot = car_park(0.25, np.random.default_rng(4), occupancy=0.7)
    problem = _problem(lot.grid, lot.goal)
    est = B.coarse_estimate(problem, 4, TOL)
    wrong = np.where(np.isfinite(est), 3.0 * est, est)  # claims the far cells are much deeper
    sol, rounds, w = _banded(problem, w_est=wrong)
    assert rounds.min_gap(w) < B.VERIFY  # the cut was too close: caught
    ref = S.solve_peeled(problem, TOL, 200)
    np.testing.assert_array_equal(sol.values, ref.values)
    assert sol.iterations > ref.iterations  # the wasted banded rounds are counted


@pytest.mark.usefixtures("f64_levels")
def test_small_problems_are_solved_unbanded():
    lot = car_park(0.5, np.random.default_rng(3), occupancy=0.7)
    problem = _problem(lot.grid, lot.goal)
    assert int(problem.unknown.sum()) < B.MIN_CELLS
    a = B.solve_banded(problem, TOL, 200)
    b = S.solve_peeled(problem, TOL, 200)
    np.testing.assert_array_equal(a.values, b.values)


def test_banded_on_a_maze_where_v_underflows():
    grid, start, goal, steps = maze(24, 2, 1, np.random.default_rng(1))
    problem = _problem(grid, goal)
    sol, rounds, w = _banded(problem, factor=2)
    assert sol.converged and np.isfinite(sol.values[problem.unknown]).all()
    assert sol.values[problem.unknown].max() > 745.0  # V < the smallest float64
    newton = solve_field(grid, goal, method="log-newton")
    pot = sol.values[1:-1, 1:-1]
    assert np.abs(pot - newton.potential)[newton.reachable].max() < 1e-3
    assert not K.descent_defects(sol.values, problem.unknown).any()


def test_banded_equals_log_newton_in_the_deep_cells_the_unbanded_solve_leaves_coarse():
    lot = car_park(0.25, np.random.default_rng(2), occupancy=0.7)
    problem = _problem(lot.grid, lot.goal)
    sol, rounds, _ = _banded(problem)
    old = S.solve_peeled(problem, TOL, 200)
    u = problem.unknown
    assert rounds.cuts and sol.converged
    assert np.abs(np.exp(-sol.values[u]) - np.exp(-old.values[u])).max() < 1e-11
    resolved = u & (old.values < -np.log(1e-8))
    assert np.abs(sol.values[resolved] - old.values[resolved]).max() < 1e-4
    # below V = 1e-8 the unbanded solve is only as good as an absolute V error of tol allows
    # (0.75 off in W here, it needed no peeling); the banded one resolves every cell
    newton = S.solve_log_newton(problem, 1e-10, 50).values
    assert np.abs(sol.values[u] - newton[u]).max() < 1e-4
    assert np.abs(old.values[u] - newton[u]).max() > 0.1


def test_default_bands_a_dense_lot_at_0_1_m_and_equals_the_unbanded_default():
    lot = car_park(0.1, np.random.default_rng(2), occupancy=0.9)
    problem = _problem(lot.grid, lot.goal)
    assert int(problem.unknown.sum()) >= B.MIN_CELLS
    new = solve_field(lot.grid, lot.goal)
    np.testing.assert_array_equal(
        np.pad(new.potential, 1, constant_values=np.inf)[problem.unknown],
        B.solve_banded(problem, TOL, 200).values[problem.unknown],
    )
    old = solve_field(lot.grid, lot.goal, method="multigrid-log-peeled")
    assert new.method == "multigrid-log" and new.converged and new.transform == "-log V"
    assert new.iterations != old.iterations  # banded: not the unbanded solve it falls back to
    assert np.abs(new.v() - old.v()).max() < 1e-11
    resolved = new.reachable & (old.v() > 1e-8)
    assert np.abs(new.potential - old.potential)[resolved].max() < 1e-4
    assert descent_success(new)[new.reachable].all()


@pytest.mark.usefixtures("f64_levels")
def test_shallow_or_small_fields_stay_unbanded_bit_for_bit():
    """The default solves them unbanded with its V solves compiled (``fastsolve.mg_pcg_fast``):
    the field of ``multigrid-log-peeled`` (Python-level CG) bit for bit, peeling included (the
    90 % lot at 0.2 m, below MIN_CELLS, peels)."""
    for res, occ in ((0.25, 0.35), (0.2, 0.9)):
        lot = car_park(res, np.random.default_rng(2), occupancy=occ)
        new = solve_field(lot.grid, lot.goal)
        old = solve_field(lot.grid, lot.goal, method="multigrid-log-peeled")
        np.testing.assert_array_equal(new.potential, old.potential)
        assert new.iterations == old.iterations
    lot = car_park(0.25, np.random.default_rng(2), occupancy=0.35)
    problem = _problem(lot.grid, lot.goal)
    deep_enough = B.solve_banded(problem, TOL, 200, min_cells=0, deep=1e9)
    np.testing.assert_array_equal(deep_enough.values, S.solve_peeled(problem, TOL, 200).values)


car = st.tuples(st.integers(2, 70), st.integers(2, 36), st.integers(2, 12), st.integers(1, 6))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(cars=st.lists(car, min_size=4, max_size=14), factor=st.sampled_from([2, 4]))
def test_banded_equals_direct_on_random_car_grids(cars, factor):
    occ = np.zeros((44, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for i0, j0, w, h in cars:
        occ[j0 : j0 + h, i0 : i0 + w] = True
    occ[20:24, 3:7] = False  # the goal's corner stays free
    grid = OccupancyGrid(occupied=occ, resolution=0.5)
    goal = grid.cell_to_world(4, 21)
    problem = _problem(grid, goal)
    sol, _, _ = _banded(problem, factor=factor)
    u = problem.unknown
    direct = S.solve_direct(problem).values[u]
    assert sol.converged
    assert np.abs(np.exp(-sol.values[u]) - direct).max() < 1e-11
    resolved = direct > 1e-6
    assert np.abs(sol.values[u] + np.log(np.where(resolved, direct, 1.0)))[resolved].max() < 1e-5
    assert not K.descent_defects(sol.values, u).any()


def test_update_on_a_dense_lot_solves_banded_and_equals_a_fresh_solve():
    lot = car_park(0.1, np.random.default_rng(2), occupancy=0.9)
    old = solve_field(lot.grid, lot.goal)
    occ = np.array(lot.grid.occupied)
    free = np.argwhere(~occ)
    j, i = free[len(free) // 3]  # a 1 x 1.5 m block dropped into free space
    occ[j : j + 10, i : i + 15] = True
    grid = OccupancyGrid(occupied=occ, resolution=lot.grid.resolution)
    new = old.update(grid)
    fresh = solve_field(grid, lot.goal)
    unbanded = solve_field(grid, lot.goal, method="multigrid-log-peeled")
    assert new.method == "multigrid-log" and new.converged
    np.testing.assert_array_equal(new.potential, fresh.potential)  # the banded fresh solve
    assert np.abs(new.v() - unbanded.v()).max() < 1e-11
    resolved = new.reachable & (unbanded.v() > 1e-8)
    assert np.abs(new.potential - unbanded.potential)[resolved].max() < 1e-4
    assert descent_success(new)[new.reachable].all()


def test_the_estimate_grid_is_about_0_8_m_whatever_the_resolution():
    assert [B.factor_for(h) for h in (0.05, 0.1, 0.2, 0.25, 0.5, 1.0)] == [16, 8, 4, 3, 2, 2]
