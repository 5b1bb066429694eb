"""The world's compiled per-step checks give exactly what the numpy geometry functions give
(the step logs depend on it), and the sonar's car filter drops only cars it cannot see."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import SonarConfig, VehicleParams, VehicleState, footprint, sonar_scan
from cosim.world.adapter import rectangles
from cosim.world.geometry import (
    ego_checks,
    near_rects,
    overlaps,
    overlaps_compiled,
    points_in_polygon,
    polygon_distances,
    polygon_segments_distance,
)


def _cars(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    centres = rng.uniform(-spread, spread, (n, 2))
    return rectangles(centres, rng.uniform(-math.pi, math.pi, n), np.full(n, 4.5), np.full(n, 1.8))


BOUNDARY = np.array([[-12.0, -9.0], [12.0, -9.0], [12.0, 9.0], [3.0, 9.0], [-12.0, 4.0]])
SEGMENTS = np.stack([BOUNDARY, np.roll(BOUNDARY, -1, axis=0)], axis=1)


@pytest.mark.parametrize("seed", range(40))
def test_ego_checks_equal_the_numpy_functions_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ego = _cars(rng, 1, 8.0)[0]
    cars = _cars(rng, int(rng.integers(0, 30)), 12.0)
    if seed % 4 == 0 and len(cars):  # a car that shares an edge with the ego (touching)
        cars[0] = ego + np.array([0.0, 0.0])[None] + (ego[3] - ego[0])
    clear, to_boundary, outside = ego_checks(ego, cars, BOUNDARY, SEGMENTS)
    np.testing.assert_array_equal(clear, polygon_distances(ego, cars))
    assert to_boundary == polygon_segments_distance(ego, SEGMENTS)
    assert outside == bool((~points_in_polygon(ego, BOUNDARY)).any())
    np.testing.assert_array_equal(overlaps_compiled(ego, cars), overlaps(ego, cars))


def test_ego_checks_see_overlap_touching_and_leaving_the_lot() -> None:
    ego = rectangles(np.zeros((1, 2)), np.zeros(1), np.array([4.0]), np.array([2.0]))[0]
    cars = rectangles(
        np.array([[1.0, 0.5], [0.0, 2.0], [10.0, 0.0]]),
        np.zeros(3),
        np.full(3, 4.0),
        np.full(3, 2.0),
    )
    clear, _, outside = ego_checks(ego, cars, BOUNDARY, SEGMENTS)
    assert clear[0] == 0.0  # overlapping
    assert clear[1] == 0.0  # sharing an edge: not overlapping, at distance 0
    assert clear[2] == pytest.approx(6.0)
    assert not outside
    moved = ego + np.array([11.0, 0.0])
    assert ego_checks(moved, cars[:0], BOUNDARY, SEGMENTS)[2]  # a corner beyond x = 12


@pytest.mark.parametrize("seed", range(20))
def test_sonar_on_the_near_cars_equals_the_scan_of_all(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    params, sonar = VehicleParams(), SonarConfig(n_beams=24)
    state = VehicleState(*rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi), 0.0, 0.0)
    cars = _cars(rng, 40, 25.0)
    body = footprint(state, params)
    reach = sonar.max_range + math.hypot(params.length, params.width) / 2 + 0.5
    near = near_rects(body.mean(axis=0), cars, reach)
    assert near.sum() < len(cars)  # the filter does drop far cars here
    full = sonar_scan(state, params, cars, None, sonar)
    np.testing.assert_array_equal(sonar_scan(state, params, cars[near], None, sonar), full)
