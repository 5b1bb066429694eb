"""The driver's stopping check (``cosim.drivers.behaviours.drive.would_hit``) on e1's real lot:
a car or a wall the body would touch within one control period plus a full stop, and the way out
that stays open when the car already stands nearer than the check's growth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from control import VehicleState, footprint
from cosim.drivers.behaviours import drive as P
from cosim.world.geometry import polygon_distances, polygon_segments_distance
from tests.cosim.test_refresh_policy import _with_car

pytestmark = pytest.mark.sumo


def _at(driver, obs, ego: VehicleState, car_at: tuple[float, float, float] | None):  # type: ignore[no-untyped-def]
    """``obs`` with the ego at ``ego`` and (optionally) one more standing car there, its
    clearances to cars and walls measured as the world measures them."""
    o = dataclasses.replace(obs, ego=ego)
    if car_at is not None:
        o = _with_car(o, *car_at)
    body = footprint(ego, driver.state.params)
    return dataclasses.replace(
        o,
        clearance=float(polygon_distances(body, o.others.rects).min()),
        boundary_clearance=polygon_segments_distance(body, driver.state.walls),
    )


def _ahead(driver, ego: VehicleState, gap: float) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    """A 4.5 m car in line ``gap`` [m] beyond the ego's front bumper, facing the same way."""
    d = driver.state.params.rear_to_front + gap + 2.25
    return (ego.x + d * math.cos(ego.psi), ego.y + d * math.sin(ego.psi), ego.psi)


def test_a_car_just_ahead_stops_the_ego_and_one_farther_away_does_not(e1_driver):
    _, driver, obs = e1_driver
    s = obs.ego
    ego = VehicleState(s.x, s.y, s.psi, v=1.0, steer=0.0)  # 1 m/s: 0.27 m to stand still
    assert P.would_hit(driver.state, _at(driver, obs, ego, _ahead(driver, ego, 0.15)), 1, 0.0)
    assert not P.would_hit(driver.state, _at(driver, obs, ego, _ahead(driver, ego, 1.0)), 1, 0.0)
    # reversing away from it at the same speed
    back = dataclasses.replace(ego, v=-1.0)
    assert not P.would_hit(driver.state, _at(driver, obs, back, _ahead(driver, ego, 0.15)), -1, 0.0)


def test_a_car_nearer_than_the_growth_blocks_only_a_motion_towards_it(e1_driver):
    _, driver, obs = e1_driver
    s = obs.ego
    ego = VehicleState(s.x, s.y, s.psi, v=0.0, steer=0.0)
    gap = 0.5 * P.GUARD_GROW  # it stopped there
    near = _at(driver, obs, ego, _ahead(driver, ego, gap))
    assert near.clearance < P.GUARD_GROW
    assert P.would_hit(driver.state, near, 1, 0.5)  # starting off towards it
    assert not P.would_hit(driver.state, near, -1, -0.5)  # backing away from it


def test_a_wall_ahead_stops_the_ego_and_it_may_back_away(e1_driver):
    _, driver, obs = e1_driver
    walls = driver.state.walls
    # the ego facing the outline's longest edge, square to it, its front bumper 0.1 m from it
    k = int(np.argmax(np.hypot(*(walls[:, 1] - walls[:, 0]).T)))
    a, b = walls[k]
    mid = 0.5 * (a + b)
    along = (b - a) / np.linalg.norm(b - a)
    normal = np.array([-along[1], along[0]])  # one side of the edge; the lot's side is checked
    inside = driver.state.context.geometry.contains((mid + 3.0 * normal)[None])[0]
    normal = normal if inside else -normal
    psi = math.atan2(-normal[1], -normal[0])  # facing the wall
    rear = mid + (driver.state.params.rear_to_front + 0.1) * normal
    ego = VehicleState(float(rear[0]), float(rear[1]), psi, v=1.0, steer=0.0)
    o = _at(driver, obs, ego, None)
    assert 0.05 < o.boundary_clearance < 0.15
    assert P.would_hit(driver.state, o, 1, 0.0)
    assert not P.would_hit(
        driver.state, dataclasses.replace(o, ego=dataclasses.replace(ego, v=-1.0)), -1, 0.0
    )
    # 2 m from the wall at the same speed: nothing to stop for
    far = mid + (driver.state.params.rear_to_front + 2.0) * normal
    ego_far = VehicleState(float(far[0]), float(far[1]), psi, v=1.0, steer=0.0)
    assert not P.would_hit(driver.state, _at(driver, obs, ego_far, None), 1, 0.0)
