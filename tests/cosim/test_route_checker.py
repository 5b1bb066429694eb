"""The route's footprint check from where the car stands (``cosim.drivers.plan.route_checker``)."""

from __future__ import annotations

import numpy as np

from cosim.drivers.plan import MARGIN_STEPS, route_checker
from planner import CarShape, OccupancyGrid

CAR = CarShape(2.7, 0.9, 0.9, 1.8, 0.5)  # [m], max steer [rad]
RES = 0.1  # [m]


def _lot() -> OccupancyGrid:
    """An empty 20 x 10 m lot whose grid ends at its outline (as the runs' grids do)."""
    return OccupancyGrid(np.zeros((100, 200), dtype=bool), RES, (0.0, 0.0))


def test_a_car_standing_nearer_the_grids_edge_than_every_margin_can_start():
    # the rear axle 1.4 m from the east edge, facing it: the front bumper 0.04 m from it,
    # nearer than the smallest margin (as the stopping check stood random:5026's car)
    start = (20.0 - 0.04 - 0.9 - 2.7, 5.0, 0.0)
    goals = np.array([[5.0, 5.0, 0.0]])
    assert 0.04 < min(MARGIN_STEPS)
    checker = route_checker(_lot(), CAR, goals, start, 0.2)
    assert not checker.collides(np.array([start]))[0]  # it can drive away from there
    # but only there: beyond the edge, and near it elsewhere, is still occupied
    assert checker.collides(np.array([(20.0 - 0.9 - 2.7 + 0.6, 5.0, 0.0)]))[0]
    assert checker.collides(np.array([(20.0 - 0.04 - 0.9 - 2.7, 1.0, 0.0)]))[0]
    assert not checker.collides(np.array([(10.0, 5.0, 0.0)]))[0]


def test_a_car_clear_of_the_edge_keeps_the_wanted_margin():
    start = (8.0, 5.0, 0.0)
    checker = route_checker(_lot(), CAR, np.array([[5.0, 5.0, 0.0]]), start, 0.2)
    assert checker.margin == 0.2
    assert checker.grid.occupied.shape == (100, 200)
