"""Collision and clearance geometry on hand-checked cases."""

import math

import numpy as np
import pytest

from control import VehicleParams, VehicleState
from cosim.world.adapter import from_sumo_pose, rectangles, to_sumo_pose
from cosim.world.geometry import (
    overlaps,
    path_progress,
    points_in_polygon,
    polygon_distances,
    polygon_segments_distance,
)

UNIT = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def square(x: float, y: float, size: float = 1.0, angle: float = 0.0) -> np.ndarray:
    return rectangles(np.array([[x, y]]), np.array([angle]), np.array([size]), np.array([size]))[0]


def test_rectangles_corners_of_a_rotated_car():
    r = rectangles(
        np.array([[0.0, 0.0]]), np.array([math.pi / 2]), np.array([4.0]), np.array([2.0])
    )
    # heading north: length along y, width along x; rear-right corner is at (+1, -2)
    np.testing.assert_allclose(r[0], [[1, -2], [1, 2], [-1, 2], [-1, -2]], atol=1e-12)


def test_overlaps_separates_touching_and_detects_rotated_overlap():
    polys = np.stack(
        [square(0.5, 0.5), square(1.5, 0.5), square(3.0, 3.0), square(1.2, 1.2, 1.0, 0.7)]
    )
    np.testing.assert_array_equal(overlaps(UNIT, polys), [True, False, False, True])


def test_overlaps_needs_the_other_polygons_axes():
    # a diamond whose corner region misses the square although both projections on the
    # square's axes overlap: only the diamond's own axes separate them
    diamond = square(1.0 + 0.75, 1.0 + 0.75, 1.0, math.pi / 4)
    assert not overlaps(UNIT, diamond[None])[0]


def test_polygon_distances_axis_aligned_and_corner_to_corner():
    polys = np.stack([square(3.5, 0.5), square(2.5, 2.5), square(0.5, 0.5)])
    np.testing.assert_allclose(polygon_distances(UNIT, polys), [2.0, math.sqrt(2.0), 0.0])


def test_polygon_segments_distance_and_crossing():
    segs = np.array([[[0.0, 3.0], [5.0, 3.0]], [[-2.0, -1.0], [-2.0, 4.0]]])
    assert polygon_segments_distance(UNIT, segs) == pytest.approx(2.0)
    crossing = np.array([[[0.5, -1.0], [0.5, 2.0]]])
    assert polygon_segments_distance(UNIT, crossing) == 0.0


def test_points_in_polygon():
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [0.99, 0.01], [-0.1, 0.5]])
    np.testing.assert_array_equal(points_in_polygon(pts, UNIT), [True, False, True, False])


def test_path_progress_finds_nearest_vertex_ahead_and_cross_track():
    path = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])
    idx, cte = path_progress(path, np.array([4.2, 0.3]), start=0, window=20)
    assert idx == 4
    assert cte == pytest.approx(0.3)
    idx, _ = path_progress(path, np.array([4.2, 0.3]), start=6, window=20)
    assert idx == 6  # never goes back


@pytest.mark.parametrize("psi", [0.0, 0.3, math.pi / 2, -2.5, math.pi])
def test_sumo_pose_round_trip_and_formula(psi):
    p = VehicleParams()
    state = VehicleState(10.0, 5.0, psi, 0.0, 0.0)
    fx, fy, angle = to_sumo_pose(state, p)
    reach = p.wheelbase + p.front_overhang
    assert fx == pytest.approx(10.0 + reach * math.cos(psi))
    assert fy == pytest.approx(5.0 + reach * math.sin(psi))
    assert angle == pytest.approx((90.0 - math.degrees(psi)) % 360.0)
    x, y, back = from_sumo_pose(fx, fy, angle, p)
    assert (x, y) == pytest.approx((10.0, 5.0))
    assert math.cos(back - psi) == pytest.approx(1.0)
