"""Background traffic and the ego: corridors that follow a car's lanes, holding with hysteresis,
SUMO's own lanes ahead of a car, realistic pull-outs, and the poses the ego makes room at."""

from __future__ import annotations

import dataclasses
import math
import tempfile

import numpy as np
import pytest

from control import VehicleParams
from cosim.config import RunConfig
from cosim.drivers.makeway import CLEAR, candidate_poses
from cosim.drivers.plan import car_shape
from cosim.world.adapter import SumoAdapter, Traffic, _truncate, rectangles
from cosim.world.geometry import overlaps
from cosim.world.observation import OtherCars
from cosim.world.pullout import PullOut
from cosim.world.sim import EGO_BODY
from cosim.world.traffic import RELEASE_SPEED, VelocityEstimator, blocked_cars, bodies_along
from planner import FootprintChecker, OccupancyGrid
from sumo_net import builtin_scenario
from sumo_net.build import build
from sumo_net.resolve import resolve_scenario


def one_car(speed: float, heading: float = 0.0) -> OtherCars:
    """A 4.5 x 1.8 m car not parked, its body centre at the origin."""
    centres = np.zeros((1, 2))
    h = np.array([heading])
    lengths, widths = np.array([4.5]), np.array([1.8])
    return OtherCars(
        ids=("c",),
        centres=centres,
        headings=h,
        speeds=np.array([speed]),
        lengths=lengths,
        widths=widths,
        parked=np.array([False]),
        velocities=np.array([[speed * math.cos(heading), speed * math.sin(heading)]]),
        moving=np.array([speed > 0.05]),
        rects=rectangles(centres, h, lengths, widths),
        yaw_rates=np.zeros(1),
    )


def box(x: float, y: float, heading: float = 0.0) -> np.ndarray:
    """An ego-sized rectangle (4, 2) centred at (x, y)."""
    return rectangles(np.array([[x, y]]), np.array([heading]), np.array([4.5]), np.array([1.8]))[0]


def l_bend(vid: str, distance: float) -> np.ndarray:
    """From the car's front bumper (2.25, 0): 3 m east, then north (a left turn)."""
    return _truncate(np.array([[2.25, 0.0], [5.25, 0.0], [5.25, 30.0]]), distance)


def test_the_corridor_follows_the_car_round_a_bend():
    cars = one_car(speed=2.5)  # reach 2 + 2 s * 2.5 m/s = 7 m beyond the bumper
    cfg = RunConfig()
    beyond_the_bend = box(5.25, 4.0, math.pi / 2)  # standing in the lane the car turns into
    assert blocked_cars(cars, beyond_the_bend, cfg, l_bend) == {"c"}
    assert blocked_cars(cars, beyond_the_bend, cfg) == set()  # straight ahead misses it
    straight_on = box(9.5, 0.0)  # where it would be without the bend
    assert blocked_cars(cars, straight_on, cfg, l_bend) == set()
    assert blocked_cars(cars, straight_on, cfg) == {"c"}


def test_a_held_car_is_let_go_only_once_it_can_start_off():
    cars = one_car(speed=0.0)  # held: standing
    cfg = RunConfig()
    reach_held = 2.0 + cfg.yield_time_gap * RELEASE_SPEED  # [m]
    ahead = box(2.25 + 0.5 * (2.0 + reach_held) + 2.25, 0.0)  # rear between the two reaches
    assert blocked_cars(cars, ahead, cfg) == set()  # a standing car that was not held
    assert blocked_cars(cars, ahead, cfg, held={"c"}) == {"c"}  # stays held


def test_bodies_along_a_bend_face_along_the_chord_as_sumo_places_a_car():
    # 4.5 m straight east (the body now), then a left turn of radius 4 m
    t = np.linspace(0.0, math.pi / 2, 60)
    turn = np.column_stack([4.0 * np.sin(t), 4.0 - 4.0 * np.cos(t)])
    path = np.vstack([[[-4.5, 0.0]], turn])
    rects = bodies_along(path, 4.5, 2.4)
    fronts = 0.5 * (rects[:, 1] + rects[:, 2])  # corners: rear-right, front-right, front-left
    backs = 0.5 * (rects[:, 0] + rects[:, 3])
    assert np.allclose(fronts[-1], turn[-1], atol=1e-6)  # the last body's front at the end
    assert np.allclose(np.hypot(fronts[:, 0], fronts[:, 1] - 4.0), 4.0, atol=0.01)  # on the arc
    assert np.allclose(np.hypot(*(fronts - backs).T), 4.5)
    # at the end of the turn the body faces the path's point 4.5 m behind the front: a chord,
    # turned less than the tangent there (north)
    a = (2.0 * math.pi - 4.5) / 4.0  # [rad] that point's angle on the arc
    behind = np.array([4.0 * math.sin(a), 4.0 - 4.0 * math.cos(a)])
    chord = math.atan2(*(turn[-1] - behind)[::-1])
    assert math.atan2(*(fronts[-1] - backs[-1])[::-1]) == pytest.approx(chord, abs=0.01)
    assert chord < math.pi / 2 - 0.3


@pytest.mark.sumo
def test_path_ahead_starts_at_the_bumper_and_follows_sumo_lanes():
    scenario = resolve_scenario("random:0")
    with tempfile.TemporaryDirectory() as d:
        built = build(scenario, d)
        adapter = SumoAdapter(built.sumocfg_file, vehicle=VehicleParams())
        with adapter:
            seen = 0
            for _ in range(600):
                adapter.step()
                api = adapter.api.vehicle
                for vid in api.getIDList():
                    if api.isStoppedParking(vid) or not api.getLaneID(vid):
                        continue
                    path = adapter.path_ahead(vid, 15.0)
                    assert path is not None
                    front = np.array(api.getPosition(vid))
                    assert np.linalg.norm(path[0] - front) < 0.5  # starts at the bumper
                    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
                    assert length <= 15.0 + 1e-6
                    seen += 1
                if seen >= 20:
                    break
    assert seen >= 20


@pytest.mark.sumo
@pytest.mark.parametrize("ref", ["e2", *(f"random:{s}" for s in range(10))])
def test_a_pull_out_backs_onto_the_lane_in_front_of_its_bay(ref: str):
    scenario = builtin_scenario(ref) if ref == "e2" else resolve_scenario(ref)
    with tempfile.TemporaryDirectory() as d:
        geometry = build(scenario, d).geometry
    for car in scenario.leaving:
        po = PullOut(car, geometry, *EGO_BODY)
        bay = geometry.bay(car.bay)
        # a short curve out of the bay, not a drive backwards down the aisle
        assert 3.0 < po.total < 10.0, (car.bay, po.total)
        end = po._curve[-1]
        assert np.linalg.norm(end - np.asarray(bay.entry)) < 6.0


def test_make_way_poses_are_free_and_clear_of_the_other_cars_way():
    # a 30 x 12 m lot; another car will drive along y = 6 from x = 0 to x = 30
    grid = OccupancyGrid(np.zeros((120, 300), dtype=bool), 0.1, (0.0, 0.0))
    car = car_shape(RunConfig())
    checker = FootprintChecker(grid, car, margin=0.1)
    keep_out = bodies_along(np.array([[-4.5, 6.0], [34.5, 6.0]]), 4.5, 2.4)
    start = (12.0, 6.0, 0.0)  # the ego stands in that way
    poses = candidate_poses(start, keep_out, checker, car)
    assert len(poses) > 0
    assert not checker.collides(poses).any()
    for p in poses:
        assert not overlaps(car.rectangle(p, grow=CLEAR), keep_out).any()
    # the cheapest is a short move: out of the way sideways, near where the ego stands
    assert np.hypot(poses[0, 0] - start[0], poses[0, 1] - start[1]) < 5.0


def _traffic(ids: tuple[str, ...], xs: list[float], speed: float) -> Traffic:
    n = len(ids)
    heading = math.radians(30.0)
    return Traffic(
        ids=ids,
        centres=np.column_stack([xs, np.zeros(n)]),
        headings=np.full(n, heading),
        speeds=np.full(n, speed),
        lengths=np.full(n, 4.5),
        widths=np.full(n, 1.8),
        parked=np.zeros(n, dtype=bool),
    )


def test_a_car_seen_for_the_first_time_moves_at_sumos_speed_along_its_heading():
    est = VelocityEstimator(dt=0.1)
    first = est(_traffic(("a",), [0.0], 3.0))  # just inserted: no centre a step before
    assert first.velocities[0] == pytest.approx(
        3.0 * np.array([math.cos(0.5236), math.sin(0.5236)]), abs=1e-3
    )
    assert first.moving[0]
    # a step later the change of centre counts (here 0.2 m in 0.1 s along x), and a new car
    # beside it gets SUMO's speed again
    later = est(_traffic(("a", "b"), [0.2, 9.0], 3.0))
    assert later.velocities[0] == pytest.approx([2.0, 0.0])
    assert np.linalg.norm(later.velocities[1]) == pytest.approx(3.0)


def test_yaw_rates_come_from_the_change_of_heading_across_the_branch_cut():
    est = VelocityEstimator(dt=0.1)
    cars = _traffic(("a", "b"), [0.0, 9.0], 1.0)
    first = est(cars)
    assert first.yaw_rates.tolist() == [0.0, 0.0]  # no heading a step before
    # "a" turns 0.02 rad left across +-pi (from pi - 0.01 to -pi + 0.01); "b" drives straight
    before = dataclasses.replace(cars, headings=np.array([math.pi - 0.01, 0.3]))
    after = dataclasses.replace(cars, headings=np.array([-math.pi + 0.01, 0.3]))
    est(before)
    assert est(after).yaw_rates == pytest.approx([0.2, 0.0])
