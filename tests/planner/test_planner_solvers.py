"""Field solvers: eq. (10), agreement with a direct solve, the annulus, precision."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import (
    METHODS,
    NoPathError,
    OccupancyGrid,
    PlannerError,
    descent_success,
    solve_field,
)


def _paper_sweeps(occupied: np.ndarray, goal: tuple[int, int], sweeps: int) -> np.ndarray:
    """Eq. (10) written out: U^k(i,j) = (U^{k-1}(i+1,j) + U^k(i-1,j) + U^{k-1}(i,j+1)
    + U^k(i,j-1)) / 4 in lexicographic order; obstacles and outside 1, goal 0, others 0."""
    ny, nx = occupied.shape
    u = [[1.0 if occupied[j][i] else 0.0 for i in range(nx)] for j in range(ny)]

    def at(i: int, j: int) -> float:
        return u[j][i] if 0 <= i < nx and 0 <= j < ny else 1.0

    for _ in range(sweeps):
        for j in range(ny):
            for i in range(nx):
                if occupied[j][i] or (i, j) == goal:
                    continue
                u[j][i] = 0.25 * (at(i + 1, j) + at(i - 1, j) + at(i, j + 1) + at(i, j - 1))
    return np.array(u)


def test_gauss_seidel_is_eq_10_sweep_by_sweep():
    occ = np.zeros((4, 4), dtype=bool)
    occ[2, 1] = True
    grid = OccupancyGrid(occupied=occ, resolution=1.0)
    # first sweep by hand: row 0: (0,0) goal; (1,0) = (0 + 0 + 0 + 1)/4 = 1/4 (outside below = 1)
    one = solve_field(grid, (0.5, 0.5), method="gauss-seidel", tol=1e-30, max_iter=1)
    assert one.potential[0, 1] == pytest.approx(0.25, abs=0)
    assert one.potential[0, 2] == pytest.approx((0.25 + 1.0) / 4, abs=0)
    assert one.iterations == 1 and not one.converged
    for sweeps in (1, 2, 5):
        f = solve_field(grid, (0.5, 0.5), method="gauss-seidel", tol=1e-30, max_iter=sweeps)
        np.testing.assert_array_equal(f.potential, _paper_sweeps(occ, (0, 0), sweeps))


def test_gauss_seidel_stops_on_largest_change():
    grid = OccupancyGrid(occupied=np.zeros((6, 6), dtype=bool), resolution=1.0)
    loose = solve_field(grid, (0.5, 0.5), method="gauss-seidel", tol=1e-3)
    tight = solve_field(grid, (0.5, 0.5), method="gauss-seidel", tol=1e-9)
    assert loose.converged and tight.converged
    assert loose.iterations < tight.iterations
    # one more sweep from the stopped state changes nothing by more than tol
    ref = _paper_sweeps(np.zeros((6, 6), dtype=bool), (0, 0), tight.iterations - 1)
    assert np.abs(ref - tight.potential).max() < 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_every_method_agrees_with_scipy_direct(method, random_grid, helpers):
    reference_v, field_v = helpers
    goal = random_grid.cell_to_world(11, 8)
    tol = {"gauss-seidel": 1e-13, "log-gauss-seidel": 1e-13}.get(method)
    field = solve_field(random_grid, goal, method=method, tol=tol)
    goal_cells = np.zeros(random_grid.shape, dtype=bool)
    goal_cells[8, 11] = True
    occ = np.asarray(random_grid.occupied) | ~field.reachable
    ref = reference_v(occ, goal_cells)
    assert field.method == method and field.converged
    assert np.abs(field_v(field) - ref).max() < 1e-8
    np.testing.assert_allclose(field.v(), field_v(field), rtol=0, atol=1e-15)
    np.testing.assert_allclose(field.u(), 1.0 - field.v(), rtol=0, atol=0)
    # potential lowest at the goal, highest at obstacles
    assert field.potential[8, 11] == field.potential[field.reachable].min()
    assert (field.potential[random_grid.occupied] >= field.potential.max()).all()


def test_annulus_matches_log_profile_and_error_shrinks(helpers):
    _, field_v = helpers
    r1, r2 = 0.25, 1.0  # [m] goal disc radius, obstacle ring radius
    max_err, rms_err = [], []
    for h in (0.1, 0.05, 0.025, 0.0125):  # [m]
        n = 2 * int(math.ceil(1.1 / h))
        origin = (-n * h / 2, -n * h / 2)
        c = (np.arange(n) + 0.5) * h + origin[0]
        r = np.hypot(c[None, :], c[:, None])
        grid = OccupancyGrid(occupied=r >= r2, resolution=h, origin=origin)
        field = solve_field(grid, (0.0, 0.0), goal_radius=r1)
        u = 1.0 - field_v(field)
        inside = (r > r1) & (r < r2)
        exact = np.log(r[inside] / r1) / np.log(r2 / r1)
        err = np.abs(u[inside] - exact)
        max_err.append(float(err.max()))
        rms_err.append(float(np.sqrt(np.mean(err**2))))
    assert all(a > b for a, b in zip(max_err, max_err[1:], strict=False)), max_err
    assert all(a > b for a, b in zip(rms_err, rms_err[1:], strict=False)), rms_err
    assert rms_err[-1] < 0.005 and max_err[-1] < 0.03


def test_paper_u_goes_flat_but_default_descends_everywhere(small_lot):
    paper = solve_field(small_lot.grid, small_lot.goal, method="gauss-seidel", tol=1e-6)
    default = solve_field(small_lot.grid, small_lot.goal)
    assert default.method == "multigrid-log" and default.transform == "-log V"
    assert descent_success(default)[default.reachable].all()
    assert descent_success(paper)[paper.reachable].mean() < 1.0


def test_log_methods_survive_underflow_on_a_maze(helpers):
    _, field_v = helpers
    from planner.synthetic import maze

    grid, start, goal, steps = maze(24, 2, 1, np.random.default_rng(1))
    direct = solve_field(grid, goal, method="direct")
    assert steps > 800
    assert (field_v(direct)[direct.reachable] == 0.0).any()  # V underflowed to exactly 0
    for method in ("log-newton", "multigrid-log", "multigrid-log-fast"):
        f = solve_field(grid, goal, method=method)
        assert np.isfinite(f.potential).all()
        assert f.potential[f.reachable].max() > 745.0  # -log of the smallest float64
        assert descent_success(f)[f.reachable].all(), method
        path = f.descend(start)
        assert np.allclose(path[-1], goal)
    newton, peeled = (solve_field(grid, goal, method=m) for m in ("log-newton", "multigrid-log"))
    assert np.abs(newton.potential - peeled.potential)[newton.reachable].max() < 1e-3


@pytest.mark.parametrize("occupancy", [0.35, 0.7, 0.9])
def test_fast_method_equals_the_default_and_descends_everywhere(occupancy):
    from planner.synthetic import car_park

    lot = car_park(0.5, np.random.default_rng(7), occupancy=occupancy)
    fast = solve_field(lot.grid, lot.goal, method="multigrid-log-fast")
    default = solve_field(lot.grid, lot.goal)
    direct = solve_field(lot.grid, lot.goal, method="direct")
    assert fast.converged and fast.transform == "-log V"
    assert np.abs(fast.v() - default.v()).max() < 1e-11
    assert np.abs(fast.v() - direct.v()).max() < 1e-11
    resolved = direct.v() > 1e-8
    assert np.abs(fast.potential - direct.w())[resolved].max() < 1e-4
    assert descent_success(fast)[fast.reachable].all()


def test_descent_reaches_goal_from_every_cell_of_small_lot_and_maze(small_lot, small_maze):
    f = solve_field(small_lot.grid, small_lot.goal)
    assert descent_success(f)[f.reachable].all()
    grid, start, goal, _ = small_maze
    f = solve_field(grid, goal, method="log-newton")
    assert descent_success(f)[f.reachable].all()


def test_goal_errors_and_validation(random_grid):
    occ_cell = np.argwhere(random_grid.occupied)[0]
    bad_goal = random_grid.cell_to_world(occ_cell[1], occ_cell[0])
    with pytest.raises(NoPathError, match="goal .* occupied"):
        solve_field(random_grid, bad_goal)
    with pytest.raises(NoPathError, match="outside"):
        solve_field(random_grid, (100.0, 100.0))
    goal = random_grid.cell_to_world(11, 8)
    with pytest.raises(PlannerError, match="unknown method"):
        solve_field(random_grid, goal, method="jacobi")
    with pytest.raises(PlannerError, match="tol"):
        solve_field(random_grid, goal, tol=-1.0)
    with pytest.raises(PlannerError, match="tol > 0"):
        solve_field(random_grid, goal, method="gauss-seidel", tol=0.0)
    with pytest.raises(PlannerError, match="goal must be"):
        solve_field(random_grid, (1.0,))
    with pytest.raises(PlannerError, match="max_iter"):
        solve_field(random_grid, goal, max_iter=0)
    with pytest.raises(PlannerError, match="OccupancyGrid"):
        solve_field(np.zeros((3, 3)), goal)  # type: ignore[arg-type]
