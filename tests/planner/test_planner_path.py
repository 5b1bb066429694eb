"""Descent paths, vector field, NoPathError and orientation marks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import (
    DescentError,
    NoPathError,
    OccupancyGrid,
    PlannerError,
    descent_success,
    orientation_marks,
    solve_field,
)


def _cells_free(grid: OccupancyGrid, pts: np.ndarray) -> bool:
    i = np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution).astype(int)
    j = np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution).astype(int)
    return bool((~grid.occupied[j, i]).all())


@pytest.mark.parametrize("smooth", [False, True])
def test_descend_goes_from_start_to_goal_through_free_cells(small_lot, smooth):
    field = solve_field(small_lot.grid, small_lot.goal)
    path = field.descend(small_lot.start, smooth=smooth)
    assert np.allclose(path[0], small_lot.start) and np.allclose(path[-1], small_lot.goal)
    assert _cells_free(small_lot.grid, path)
    length = np.hypot(*np.diff(path, axis=0).T).sum()
    assert length >= math.dist(small_lot.start, small_lot.goal)
    cells = field.descend_cells(small_lot.start)
    pot = field.potential[cells[:, 1], cells[:, 0]]
    assert (np.diff(pot) < 0).all()  # strictly decreasing
    assert (np.abs(np.diff(cells, axis=0)) <= 1).all()  # 8-neighbour steps


def test_smoothing_shortens_the_staircase(small_lot):
    field = solve_field(small_lot.grid, small_lot.goal)
    raw = field.descend(small_lot.start, smooth=False)
    smooth = field.descend(small_lot.start, smooth=True)

    def length(p: np.ndarray) -> float:
        return float(np.hypot(*np.diff(p, axis=0).T).sum())

    assert length(smooth) < length(raw)


def test_vector_field_points_towards_the_goal_in_open_space():
    grid = OccupancyGrid(occupied=np.zeros((21, 31), dtype=bool), resolution=0.5)
    goal = grid.cell_to_world(15, 10)
    field = solve_field(grid, goal, method="direct")
    fx, fy = field.vector_field()
    assert fx.shape == fy.shape == grid.shape
    x, y = grid.cell_to_world(np.arange(31)[None, :], np.arange(21)[:, None])
    dx, dy = goal[0] - x, goal[1] - y
    dot = fx * dx + fy * dy
    mask = (np.hypot(dx, dy) > 0.1) & (np.hypot(dx, dy) < 4.0)
    assert (dot[mask] > 0).all()
    assert fx[10, 20] < 0 and fy[15, 15] < 0  # east of goal points west, north points south


def test_vector_field_is_zero_on_obstacles(small_lot):
    field = solve_field(small_lot.grid, small_lot.goal)
    fx, fy = field.vector_field()
    occ = small_lot.grid.occupied
    assert (fx[occ] == 0).all() and (fy[occ] == 0).all()
    assert np.isfinite(fx).all() and np.isfinite(fy).all()


def _split_grid() -> OccupancyGrid:
    occ = np.zeros((10, 12), dtype=bool)
    occ[:, 6] = True  # a wall splits the grid
    return OccupancyGrid(occupied=occ, resolution=1.0)


def test_no_path_cases_say_which():
    grid = _split_grid()
    field = solve_field(grid, (1.5, 1.5))
    with pytest.raises(NoPathError, match="not connected"):
        field.descend((9.5, 1.5))
    with pytest.raises(NoPathError, match="start .* occupied"):
        field.descend((6.5, 1.5))
    with pytest.raises(NoPathError, match="outside"):
        field.descend((20.0, 1.5))
    with pytest.raises(NoPathError, match="goal .* occupied"):
        solve_field(grid, (6.5, 3.5))
    assert not field.reachable[1, 9] and field.reachable[1, 1]
    # the disconnected side holds the highest value, like obstacles
    assert field.potential[1, 9] == field.potential.max()


def test_flat_paper_field_raises_descent_error(small_lot):
    paper = solve_field(small_lot.grid, small_lot.goal, method="gauss-seidel", tol=1e-6)
    fails = np.argwhere(paper.reachable & ~descent_success(paper))
    assert len(fails) > 0  # U is flat (rounded to 1.0 or unconverged) far from the goal
    j, i = fails[len(fails) // 2]
    with pytest.raises(DescentError, match="stalled"):
        paper.descend(small_lot.grid.cell_to_world(i, j))


def test_marks_on_a_straight_path():
    path = np.column_stack([np.linspace(0.0, 10.0, 51), np.full(51, 3.0)])
    marks = orientation_marks(path, spacing=2.0)
    assert marks.shape == (5, 3)
    np.testing.assert_allclose(marks[:, 0], [2.0, 4.0, 6.0, 8.0, 10.0])
    np.testing.assert_allclose(marks[:, 1], 3.0)
    np.testing.assert_allclose(marks[:, 2], 0.0, atol=1e-12)


def test_marks_spacing_and_final_heading_on_an_l_path():
    a = np.column_stack([np.linspace(0, 7, 71), np.zeros(71)])
    b = np.column_stack([np.full(50, 7.0), np.linspace(0.1, 5.0, 50)])
    path = np.vstack([a, b])  # 7 m east, then 5 m north
    marks = orientation_marks(path, spacing=1.5)
    gaps = np.hypot(*np.diff(marks[:, :2], axis=0).T)
    assert np.allclose(marks[-1, :2], (7.0, 5.0))
    assert marks[-1, 2] == pytest.approx(math.pi / 2)
    assert marks[0, 2] == pytest.approx(0.0)
    assert (gaps <= 1.5 + 1e-9).all() and (gaps[:-1] > 1.0).all()
    assert len(marks) == math.floor(12.0 / 1.5)  # the mark at 12.0 is the goal itself


def test_marks_follow_the_planned_path(small_lot):
    field = solve_field(small_lot.grid, small_lot.goal)
    path = field.descend(small_lot.start)
    marks = orientation_marks(path, spacing=2.0)
    assert np.allclose(marks[-1, :2], small_lot.goal)
    step = np.diff(marks[:, :2], axis=0)
    travel = np.arctan2(step[:, 1], step[:, 0])
    diff = np.angle(np.exp(1j * (travel - marks[1:, 2])))
    assert np.median(np.abs(diff)) < 0.5


@pytest.mark.parametrize(
    ("path", "spacing", "match"),
    [
        (np.zeros((1, 2)), 1.0, "k >= 2"),
        (np.zeros((3, 3)), 1.0, r"\(k, 2\)"),
        (np.zeros((3, 2)), 1.0, "zero length"),
        (np.array([[0.0, 0.0], [np.nan, 1.0]]), 1.0, "NaN"),
        (np.array([[0.0, 0.0], [1.0, 1.0]]), 0.0, "spacing"),
        (np.array([[0.0, 0.0], [1.0, 1.0]]), float("inf"), "spacing"),
    ],
)
def test_marks_validation(path, spacing, match):
    with pytest.raises(PlannerError, match=match):
        orientation_marks(path, spacing=spacing)
