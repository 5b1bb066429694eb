"""Free areas: polygon and pose validation, vehicles, goal poses, islands, grids, SUMO build."""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sumo_net import (
    ISLAND_WIDTH,
    LotSpec,
    Pose,
    Scenario,
    ScenarioError,
    TrafficCar,
    VehicleSpec,
    analytic_geometry,
    build,
    builtin_scenario,
    load_scenario,
    occupancy_grid,
    save_scenario,
    scenario_from_dict,
    scenario_geometry,
    scenario_to_toml,
)

# A 30 x 20 m yard; an L-shaped (non-convex) block in the north-east, a box in the south-east.
AREA = """
name = "yard"
[area]
boundary = [[0.0, 0.0], [30.0, 0.0], [30.0, 20.0], [0.0, 20.0]]
[[obstacle]]
polygon = [[20.0, 12.0], [28.0, 12.0], [28.0, 18.0], [25.0, 18.0], [25.0, 15.0], [20.0, 15.0]]
[[obstacle]]
polygon = [[22.0, 2.0], [28.0, 2.0], [28.0, 6.0], [22.0, 6.0], [22.0, 2.0]]
[vehicle]
wheelbase = 2.8
width = 1.9
[ego]
start = { x = 4.0, y = 10.0, psi = 0.0 }
goal = { x = 23.5, y = 7.5, psi = 3.14159 }
park = "reverse"
[[traffic]]
id = "t"
route = ["in", "out"]
depart = 1.0
speed = 2.0
"""


def _area() -> dict:
    return tomllib.loads(AREA)


def _set(d: dict, path: str, value: object) -> dict:
    cur = d
    keys = path.split(".")
    for k in keys[:-1]:
        cur = cur[int(k)] if k.isdigit() else cur[k]
    if value is None:
        del cur[keys[-1]]
    else:
        cur[keys[-1]] = value
    return d


def test_free_area_loads_and_round_trips(tmp_path: Path) -> None:
    s = scenario_from_dict(_area())
    assert s.kind == "area" and s.lot is None and s.goal_bay is None
    assert s.vehicle == VehicleSpec(wheelbase=2.8, width=1.9)
    assert s.vehicle.length == pytest.approx(0.9 + 2.8 + 0.9)
    assert s.obstacles[1] == ((22.0, 2.0), (28.0, 2.0), (28.0, 6.0), (22.0, 6.0))  # closing dropped
    assert s.goal_poses() == (Pose(23.5, 7.5, 3.14159),)
    back = load_scenario(save_scenario(s, tmp_path / "yard.toml"))
    assert back == s
    assert scenario_to_toml(back) == scenario_to_toml(s)


_BOW_TIE = [[0.0, 0.0], [4.0, 4.0], [4.0, 0.0], [0.0, 4.0]]


@pytest.mark.parametrize(
    ("path", "value", "expect"),
    [
        ("obstacle.0.polygon", _BOW_TIE, r"obstacle\[0\]\.polygon is self-intersecting: edge 0"),
        ("area.boundary", [[0, 0], [30, 0], [0, 0]], r"area\.boundary has 2 distinct vertices"),
        ("area.boundary", [[0, 0], [10, 0], [20, 0]], r"area\.boundary encloses no area"),
        ("obstacle.1.polygon", [[1, 1], [2, "x"], [3, 1]], r"obstacle\[1\]\.polygon\[1\] = "),
        ("obstacle.1.polygon", [[1, 1], [2, math.nan], [3, 1]], r"must be finite"),
        ("obstacle.1.polygon", [[1, 1, 0], [2, 2], [3, 1]], r"is not a vertex \[x, y\]"),
        ("ego.start", {"x": 24.0, "y": 4.0, "psi": 0.0}, r"ego\.start = .* inside obstacle 1"),
        ("ego.goal", {"x": 26.0, "y": 16.0, "psi": 0.0}, r"ego\.goal = .* inside obstacle 0"),
        ("ego.start", {"x": 40.0, "y": 10.0, "psi": 0.0}, r"ego\.start = .* outside the area"),
        ("ego.goal", {"x": 5.0, "y": -1.0, "psi": 0.0}, r"ego\.goal = .* outside the area"),
        ("ego.goal", {"x": 1.0, "y": 10.0, "psi": 3.1}, r"does not fit at ego\.goal.*boundary"),
        ("ego.goal", {"x": 19.0, "y": 4.0, "psi": 0.0}, r"does not fit .*overlaps obstacle 1"),
        ("vehicle.width", 3.5, r"does not fit at ego\.goal"),
        ("vehicle.width", 0.2, r"vehicle\.width = 0\.2 is out of range; allowed 1\.0\.\.3\.5 m"),
        ("vehicle.max_steer", "wide", r"vehicle\.max_steer = 'wide' is not a number"),
        ("vehicle.mass", 1500, r"unknown key vehicle\.mass"),
        ("ego.park", "sideways", r"ego\.park = 'sideways' is invalid; allowed \('forward'"),
        ("ego.goal_bay", "r0b0", r"exactly one of ego\.goal_bay .* and ego\.goal"),
        ("ego.goal", None, r"exactly one of ego\.goal_bay"),
        ("ego.start", "entrance", r"not a named start; allowed none in a free area"),
        ("ego.start", {"x": 4.0, "y": math.inf, "psi": 0.0}, r"ego\.start\.y = inf is not a"),
        ("occupancy", {"bays": ["r0b0"]}, r"occupancy needs the bays of a generated \[lot\]"),
        ("lot", {"rows": 2, "bays_per_row": 4}, r"exactly one of \[lot\] .* and \[area\]"),
        ("traffic.0.route", ["in", "a0e"], r"traffic 't' route: unknown edge 'a0e'"),
        ("traffic.0.route", ["in", "in"], r"edge 'in' does not follow 'in'"),
        ("area.edges", 3, r"unknown key area\.edges"),
    ],
)
def test_free_area_errors(path: str, value: object, expect: str) -> None:
    with pytest.raises(ScenarioError, match=expect):
        scenario_from_dict(_set(_area(), path, value))


def test_area_too_small_for_any_lane() -> None:
    d = _area()
    d["area"]["boundary"] = [[0, 0], [6, 0], [6, 4], [0, 4]]
    d["obstacle"] = []
    d["ego"]["start"] = {"x": 1.0, "y": 2.0, "psi": 0.0}
    d["ego"]["goal"] = {"x": 1.0, "y": 2.0, "psi": 0.0}
    d["vehicle"] = {}
    del d["traffic"]
    with pytest.raises(ScenarioError, match="no straight stretch 5.0 m long"):
        scenario_from_dict(d)


def test_goal_poses_of_a_bay_follow_park_mode_and_vehicle() -> None:
    e1 = builtin_scenario("e1")
    bay = analytic_geometry(e1.lot).bay("r3b7")  # top row, nose-in faces north
    fwd, back_in = e1.goal_poses()  # park = "any": nose-in first, then backed in
    assert fwd == bay.parked_pose() and back_in == bay.parked_pose(reverse=True)
    assert fwd.psi == pytest.approx(math.pi / 2)
    long_car = VehicleSpec(wheelbase=3.0, front_overhang=0.9, rear_overhang=1.0)
    s = Scenario("x", e1.lot, e1.ego_start, "r3b7", e1.occupied, vehicle=long_car, park="reverse")
    (rev,) = s.goal_poses()
    assert rev.psi == pytest.approx(-math.pi / 2)  # backed in, facing the aisle (south)
    assert rev.x == pytest.approx(bay.centre[0])
    assert rev.y == pytest.approx(bay.centre[1] + long_car.length / 2 - long_car.rear_overhang)
    only = Scenario("x", e1.lot, e1.ego_start, "r3b7", e1.occupied, park="forward")
    assert only.goal_poses() == (fwd,)


def test_lot_rejects_a_vehicle_bigger_than_its_bays() -> None:
    lot = LotSpec(rows=2, bays_per_row=4)
    big = VehicleSpec(wheelbase=3.5, front_overhang=1.0, rear_overhang=1.0)
    with pytest.raises(ScenarioError, match=r"does not fit the lot's 5\.0 x 2\.5 m bays"):
        Scenario("x", lot, lot.layout.entrance_pose, "r0b0", vehicle=big)


def test_lot_obstacles_and_islands(tmp_path: Path) -> None:
    d = tomllib.loads(
        "name = 'isl'\n[lot]\nrows = 4\nbays_per_row = 6\nislands = true\n"
        "[ego]\nstart = 'entrance'\ngoal_bay = 'r3b2'\n"
        "[[obstacle]]\npolygon = [[30.0, 8.0], [31.0, 8.0], [31.0, 9.0]]\n"
    )
    s = scenario_from_dict(d)
    assert load_scenario(save_scenario(s, tmp_path / "s.toml")) == s
    geom = scenario_geometry(s)
    assert len(geom.obstacles) == 2  # one island (rows 1|2) and the triangle
    island = geom.obstacles[0]
    assert np.ptp(island[:, 1]) == pytest.approx(ISLAND_WIDTH)
    r1, r2 = geom.bay("r1b3"), geom.bay("r2b3")
    assert r2.polygon[:, 1].min() - r1.polygon[:, 1].max() == pytest.approx(ISLAND_WIDTH)
    mid = np.array([[r1.centre[0], (r1.polygon[:, 1].max() + r2.polygon[:, 1].min()) / 2]])
    assert not geom.contains(mid)[0]
    assert not geom.contains(np.array([[30.7, 8.3]]))[0]  # inside the triangle
    with pytest.raises(ScenarioError, match="inside obstacle 0"):
        scenario_from_dict(
            d | {"ego": {"start": {"x": 30.7, "y": 8.3, "psi": 0.0}, "goal_bay": "r3b2"}}
        )

    grid = occupancy_grid(geom, 0.1)
    plain = analytic_geometry(LotSpec(rows=4, bays_per_row=6))
    grid0 = occupancy_grid(plain, 0.1)
    for g, gm, expect in ((grid, geom, True), (grid0, plain, False)):
        a, b = gm.bay("r1b3").centre, gm.bay("r2b3").centre
        i = int((a[0] - g.origin[0]) / g.resolution)
        js = range(int((a[1] - g.origin[1]) / 0.1), int((b[1] - g.origin[1]) / 0.1))
        assert any(g.occupied[j, i] for j in js) is expect


def test_grid_rasterises_non_convex_obstacles() -> None:
    s = scenario_from_dict(_area())
    geom = scenario_geometry(s)
    grid = occupancy_grid(geom, 0.1)

    def occ(x: float, y: float) -> bool:
        i = int((x - grid.origin[0]) / grid.resolution)
        j = int((y - grid.origin[1]) / grid.resolution)
        return bool(grid.occupied[j, i])

    assert occ(21.0, 13.0) and occ(27.0, 17.0) and occ(25.0, 4.0)  # inside the obstacles
    assert not occ(22.0, 17.0)  # the L's notch is free
    assert not occ(10.0, 10.0) and not occ(15.0, 1.0)
    assert occupancy_grid(geom, 0.1, inflation=1.0).occupied.sum() > grid.occupied.sum()
    assert list(geom.contains(np.array([[22.0, 17.0], [21.0, 13.0], [31.0, 5.0]]))) == [
        True,
        False,
        False,
    ]


def test_free_area_builds_a_sumo_scenario(tmp_path: Path, libsumo_sim) -> None:
    s = scenario_from_dict(_area())
    plan = s.road_plan()
    assert plan is not None and plan.two_way and plan.length >= 10.0
    built = build(s, tmp_path)
    geom = built.geometry
    assert geom.bays == () and set(geom.lanes) == {"in", "out"}
    assert len(geom.obstacles) == 2
    assert geom.contains(np.vstack([line for line in geom.lanes.values()])).all()
    polys = ET.parse(built.additional_file).getroot().findall("poly")
    assert [p.get("id") for p in polys] == ["area", "obstacle_0", "obstacle_1"]
    shape = [tuple(map(float, pt.split(","))) for pt in polys[1].get("shape").split()]
    assert np.allclose(shape, s.obstacles[0])
    sim = libsumo_sim(built.sumocfg_file)
    assert set(sim.polygon.getIDList()) == {"area", "obstacle_0", "obstacle_1"}
    assert {lane for lane in sim.lane.getIDList() if not lane.startswith(":")} == {
        "in_0",
        "out_0",
    }
    seen = set()
    for _ in range(int((built.warmup + 6.0) / 0.1)):
        sim.simulationStep()
        if "car_t" in sim.vehicle.getIDList():
            seen.add(sim.vehicle.getLaneID("car_t"))
    assert {"in_0"} <= seen  # the traffic car drove on the area's lane


def test_free_area_network_avoids_obstacles() -> None:
    """A wall of obstacles across the middle leaves only the southern strip for the road."""
    d = _area()
    d["obstacle"] = [{"polygon": [[0, 7.5], [30, 7.5], [30, 20], [0, 20]]}]
    d["ego"]["start"] = {"x": 4.0, "y": 3.5, "psi": 0.0}
    d["ego"]["goal"] = {"x": 20.0, "y": 3.5, "psi": 0.0}
    plan = scenario_from_dict(d).road_plan()
    assert plan is not None and plan.two_way and plan.length > 20.0
    for line in plan.lanes.values():  # lane centres 1.5 m off the road's centre line
        assert (line[:, 1] < 7.5 - 1.5).all() and (line[:, 1] > 1.5).all()
    d["obstacle"] = [{"polygon": [[0, 6.0], [30, 6.0], [30, 20], [0, 20]]}]
    del d["traffic"]
    plan = scenario_from_dict(d).road_plan()  # 6 m: too narrow for two lanes and margins
    assert plan is not None and not plan.two_way and set(plan.lanes) == {"in"}


def test_direct_construction_validates_kinds() -> None:
    area = ((0.0, 0.0), (30.0, 0.0), (30.0, 20.0), (0.0, 20.0))
    start, goal = Pose(4.0, 10.0, 0.0), Pose(20.0, 10.0, 0.0)
    s = Scenario("a", None, start, goal=goal, area=area, traffic=(TrafficCar("x", ("in",), 0, 1),))
    assert s.kind == "area" and s.area_polygon is not None
    with pytest.raises(ScenarioError, match=r"exactly one of \[lot\]"):
        Scenario("a", None, start, goal=goal)
    with pytest.raises(ScenarioError, match="give exactly one goal"):
        Scenario("a", None, start, area=area)


def test_free_area_example_in_docs_loads(tmp_path: Path) -> None:
    doc = Path(__file__).parents[2] / "docs" / "scenarios.md"
    blocks = [b.split("```", 1)[0] for b in doc.read_text().split("```toml\n")[1:]]
    (yard,) = [b for b in blocks if "[area]" in b]
    p = tmp_path / "yard.toml"
    p.write_text(yard)
    s = load_scenario(p)
    assert s.kind == "area" and len(s.obstacles) == 2 and s.park == "reverse"
    assert s.goal == Pose(23.5, 7.5, 3.14159) and s.vehicle == VehicleSpec(wheelbase=2.8)
    assert s.traffic[0].route == ("in", "out")


def test_lot_with_a_goal_pose() -> None:
    e1 = builtin_scenario("e1")
    pose = analytic_geometry(e1.lot).bay("r3b7").parked_pose(reverse=True)
    s = Scenario("p", e1.lot, e1.ego_start, goal=pose, occupied=e1.occupied)
    assert s.kind == "lot" and s.goal_bay is None and s.goal_poses() == (pose,)
    assert load_scenario_text(scenario_to_toml(s)) == s
    with pytest.raises(ScenarioError, match=r"ego\.goal = .* outside the drivable area"):
        Scenario("p", e1.lot, e1.ego_start, goal=Pose(1.0, 1.0, 0.0))


def load_scenario_text(text: str) -> Scenario:
    return scenario_from_dict(tomllib.loads(text))
