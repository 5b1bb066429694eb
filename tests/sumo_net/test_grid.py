"""Occupancy grids and parked-car footprints."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from sumo_net import (
    LotSpec,
    ScenarioError,
    analytic_geometry,
    builtin_scenario,
    occupancy_grid,
    parked_footprints,
)


def _cell(grid, x: float, y: float) -> bool:
    i = int(math.floor((x - grid.origin[0]) / grid.resolution))
    j = int(math.floor((y - grid.origin[1]) / grid.resolution))
    return bool(grid.occupied[j, i])


@pytest.fixture(scope="module")
def e1_geom():
    s = builtin_scenario("e1")
    return s, analytic_geometry(s.lot)


def test_grid_covers_bounds_and_marks_outside(e1_geom) -> None:
    s, geom = e1_geom
    grid = occupancy_grid(geom, 0.1)
    xmin, ymin, xmax, ymax = geom.bounds
    ny, nx = grid.occupied.shape
    assert grid.origin == (xmin, ymin)
    assert nx * 0.1 == pytest.approx(xmax - xmin, abs=0.1) and ny * 0.1 >= ymax - ymin - 1e-9
    lay = s.lot.layout
    # the south-west block beside the entrance road is not drivable; aisles and bays are
    assert _cell(grid, 1.0, 1.0)
    assert not _cell(grid, 30.0, lay.aisle_y[0])
    assert not _cell(grid, *geom.bay("r3b7").centre)
    assert not _cell(grid, s.ego_start.x, s.ego_start.y)
    # the gap between the west road and the first bay is a kerb
    assert _cell(grid, lay.x_west + s.lot.aisle_width / 2 + 0.7, geom.bay("r1b0").centre[1])
    free_share = 1.0 - grid.occupied.mean()
    drivable_area = sum(  # roads + bays (roads overlap at junction squares)
        0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1]))
        for p in geom.drivable
    )
    assert 0.5 < free_share * (xmax - xmin) * (ymax - ymin) / drivable_area <= 1.0


def test_grid_marks_parked_cars_and_inflation(e1_geom) -> None:
    s, geom = e1_geom
    rects = parked_footprints(geom, s.occupied)
    assert rects.shape == (len(s.occupied), 4, 2)
    grid = occupancy_grid(geom, 0.05, rects)
    for bid in s.occupied:
        assert _cell(grid, *geom.bay(bid).centre), bid
    free_bay = geom.bay(s.goal_bay)
    assert not _cell(grid, *free_bay.centre)
    # a parked car's area, in cells, matches 4.5 x 1.8 m
    bare = occupancy_grid(geom, 0.05)
    one = occupancy_grid(geom, 0.05, rects[:1])
    assert (one.occupied & ~bare.occupied).sum() * 0.05**2 == pytest.approx(4.5 * 1.8, rel=0.02)
    # inflation: 0.6 m beside a car is free without, occupied with 1.0 m inflation
    bay = geom.bay(s.occupied[0])
    side = np.array([-math.sin(bay.heading), math.cos(bay.heading)])
    p = bay.centre + side * (0.9 + 0.6)
    inflated = occupancy_grid(geom, 0.05, rects, inflation=1.0)
    assert not _cell(grid, *p) and _cell(inflated, *p)
    assert inflated.occupied.sum() > grid.occupied.sum()
    # an aisle centre stays free with 1 m inflation
    assert not _cell(inflated, 30.0, s.lot.layout.aisle_y[1])


def test_fine_grid_is_fast(e1_geom) -> None:
    s, geom = e1_geom
    rects = parked_footprints(geom, s.occupied)
    occupancy_grid(geom, 0.05, rects, inflation=1.0)  # warm imports
    t = time.perf_counter()
    grid = occupancy_grid(geom, 0.05, rects, inflation=1.0)
    elapsed = time.perf_counter() - t
    assert grid.occupied.shape[1] > 1000
    assert elapsed < 2.0  # measured ~0.11 s on a 2-core machine


def test_footprints_follow_sumo_front_bumper_convention() -> None:
    geom = analytic_geometry(LotSpec(rows=2, bays_per_row=4, bay_angle=math.pi / 4))
    for bay in geom.bays:
        fp = parked_footprints(geom, [bay.id])[0]
        front_mid = 0.5 * (fp[1] + fp[2])
        assert np.allclose(front_mid, bay.space[:2], atol=1e-5)
        assert np.allclose(fp.mean(axis=0), bay.centre, atol=1e-5)
    assert parked_footprints(geom, []).shape == (0, 4, 2)


def test_grid_rejects_bad_arguments(e1_geom) -> None:
    _, geom = e1_geom
    with pytest.raises(ScenarioError, match="resolution"):
        occupancy_grid(geom, 0.0)
    with pytest.raises(ScenarioError, match="inflation"):
        occupancy_grid(geom, 0.1, inflation=-1.0)
    with pytest.raises(ScenarioError, match=r"obstacles has shape \(3, 2\)"):
        occupancy_grid(geom, 0.1, np.zeros((3, 2)))
