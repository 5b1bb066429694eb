"""The footprint check against brute force: cell by cell, and against the true rectangles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import CarShape, FootprintChecker, OccupancyGrid, PlannerError


def _random_grid(seed: int, res: float = 0.1) -> OccupancyGrid:
    """A 30 x 20 m grid with random boxes and single cells (small obstacles inside the car too)."""
    rng = np.random.default_rng(seed)
    ny, nx = int(20 / res), int(30 / res)
    occ = np.zeros((ny, nx), dtype=bool)
    for _ in range(25):
        i, j = rng.integers(0, nx), rng.integers(0, ny)
        w, h = rng.integers(1, 25), rng.integers(1, 25)
        occ[j : j + h, i : i + w] = True
    occ[rng.integers(0, ny, 60), rng.integers(0, nx, 60)] = True
    return OccupancyGrid(occupied=occ, resolution=res, origin=(-3.0, 2.0))


def _brute_collides(grid: OccupancyGrid, car: CarShape, margin: float, pose) -> bool:
    """Any occupied cell centre (or any cell beyond the grid) in the grown rectangle?"""
    grow = margin + grid.resolution * math.sqrt(0.5)
    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    cx, cy = x + car.centre_offset * c, y + car.centre_offset * s
    corners = car.rectangle(pose, grow)
    xmin, xmax, ymin, ymax = grid.extent
    ny, nx = grid.shape
    occ = np.pad(grid.occupied, 1, constant_values=True)
    ii, jj = np.meshgrid(np.arange(nx + 2), np.arange(ny + 2))
    px = grid.origin[0] + (ii - 0.5) * grid.resolution
    py = grid.origin[1] + (jj - 0.5) * grid.resolution
    u = (px - cx) * c + (py - cy) * s
    v = -(px - cx) * s + (py - cy) * c
    inside = (np.abs(u) <= car.length / 2 + grow) & (np.abs(v) <= car.width / 2 + grow)
    # beyond the ring of occupied cells round the grid counts as a collision too
    if corners[:, 0].min() < xmin - grid.resolution or corners[:, 1].min() < ymin - grid.resolution:
        return True
    if corners[:, 0].max() > xmax + grid.resolution or corners[:, 1].max() > ymax + grid.resolution:
        return True
    return bool((inside & occ).any())


@pytest.mark.parametrize("margin", [0.0, 0.2])
def test_collides_equals_brute_force(margin: float) -> None:
    """3000 random poses over a cluttered grid: the fast check equals the cell-by-cell test."""
    car = CarShape()
    grid = _random_grid(seed=4)
    checker = FootprintChecker(grid, car, margin)
    rng = np.random.default_rng(5)
    poses = np.column_stack(
        [rng.uniform(-4, 28, 3000), rng.uniform(1, 23, 3000), rng.uniform(-7, 7, 3000)]
    )
    fast = checker.collides(poses)
    slow = np.array([_brute_collides(grid, car, margin, p) for p in poses])
    assert 0.05 < fast.mean() < 0.95  # both outcomes well represented
    np.testing.assert_array_equal(fast, slow)


def test_free_pose_keeps_margin_from_true_rectangle() -> None:
    """A true rectangle rasterised at 0.1 m: every pose the checker accepts clears it by the margin
    less one cell, checked exactly (separating axes on the two rectangles)."""
    car = CarShape()
    res, margin = 0.1, 0.2
    obstacle = car.rectangle((10.0, 10.0, 0.7))  # a parked car, rotated
    ny, nx = 200, 200
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny))
    px, py = (ii + 0.5) * res, (jj + 0.5) * res
    occ = _in_convex(np.column_stack([px.ravel(), py.ravel()]), obstacle).reshape(ny, nx)
    checker = FootprintChecker(OccupancyGrid(occupied=occ, resolution=res), car, margin)
    rng = np.random.default_rng(9)
    poses = np.column_stack(
        [rng.uniform(4, 16, 4000), rng.uniform(4, 16, 4000), rng.uniform(-4, 4, 4000)]
    )
    free = ~checker.collides(poses)
    assert free.sum() > 500
    for p in poses[free]:
        assert not _sat_overlap(car.rectangle(p, margin - res), obstacle)


def _in_convex(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Points inside a counter-clockwise convex polygon."""
    ok = np.ones(len(pts), dtype=bool)
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        ok &= (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0]) >= 0
    return ok


def _sat_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Do two convex polygons overlap (separating axis theorem)?"""
    for poly in (p, q):
        for k in range(len(poly)):
            e = poly[(k + 1) % len(poly)] - poly[k]
            axis = np.array([-e[1], e[0]])
            a, b = p @ axis, q @ axis
            if a.max() < b.min() or b.max() < a.min():
                return False
    return True


def test_clearance_is_distance_to_obstacle() -> None:
    """A wall 3 m beside a car parallel to it: clearance ~ 3 m (to a cell); 0 when touching."""
    car = CarShape()
    occ = np.zeros((100, 200), dtype=bool)
    occ[70:, :] = True  # wall from y = 7.0 m
    checker = FootprintChecker(OccupancyGrid(occupied=occ, resolution=0.1), car, 0.2)
    top = 4.0 + car.width / 2  # body's upper side at y = 4.9 m
    clear = checker.clearance([(5.0, 4.0, 0.0), (5.0, 6.5, 0.0)])
    assert clear[0] == pytest.approx(7.0 - top, abs=0.1)
    assert clear[1] == 0.0
    assert checker.collides([(5.0, 4.0, 0.0)])[0] == (7.0 - top < 0.2)


def test_car_shape_and_bad_input() -> None:
    """Derived values of the default car, and our own errors for nonsense."""
    car = CarShape()
    assert car.length == pytest.approx(4.5)
    assert car.min_radius == pytest.approx(2.7 / math.tan(0.6))
    with pytest.raises(PlannerError, match="max_steer"):
        CarShape(max_steer=2.0)
    grid = _random_grid(1)
    with pytest.raises(PlannerError, match="margin"):
        FootprintChecker(grid, car, -0.1)
    with pytest.raises(PlannerError, match="poses"):
        FootprintChecker(grid, car).collides(np.zeros((3, 2)))
