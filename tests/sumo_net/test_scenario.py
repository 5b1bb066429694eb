"""Scenario validation, TOML files, built-ins and resolve_scenario."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sumo_net import (
    AisleStop,
    LeavingCar,
    LotSpec,
    Pose,
    Scenario,
    ScenarioError,
    TrafficCar,
    analytic_geometry,
    builtin_scenario,
    load_scenario,
    random_scenario,
    resolve_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_toml,
)

BASE = """
name = "t"
[lot]
rows = 3
bays_per_row = 10
bay_angle_deg = 60
[ego]
start = "entrance"
goal_bay = "r1b4"
[occupancy]
bays = ["r0b0", "r1b5"]
[[traffic]]
id = "a"
route = ["in", "a0e", "ce0n", "out"]
depart = 3.0
speed = 2.5
[[leaving]]
bay = "r1b5"
leave_time = 4.0
route = ["a0w", "cw0n", "a1e", "out"]
"""


def _data() -> dict:
    return tomllib.loads(BASE)


def test_base_toml_loads(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(BASE)
    s = load_scenario(p)
    assert s.lot.bay_angle == pytest.approx(math.pi / 3)
    assert s.ego_start == s.lot.layout.entrance_pose
    assert s.traffic == (TrafficCar("a", ("in", "a0e", "ce0n", "out"), 3.0, 2.5),)
    assert s.leaving == (LeavingCar("r1b5", 4.0, ("a0w", "cw0n", "a1e", "out")),)
    assert resolve_scenario(str(p)) == s


def test_a_stop_in_the_aisle_loads_and_round_trips(tmp_path: Path) -> None:
    data = _data()
    data["traffic"][0]["stop"] = {"edge": "a0e", "pos": 12.5, "duration": 30.0}
    s = scenario_from_dict(data)
    assert s.traffic[0].stop == AisleStop("a0e", 12.5, 30.0)
    back = load_scenario(save_scenario(s, tmp_path / "s.toml"))
    assert back == s


@pytest.mark.parametrize("ref", ["e1", "e2", "random:3"])
def test_toml_round_trip(ref: str, tmp_path: Path) -> None:
    s = resolve_scenario(ref)
    back = load_scenario(save_scenario(s, tmp_path / "s.toml"))
    assert back == s
    assert scenario_to_toml(back) == scenario_to_toml(s)


def _set(d: dict, path: str, value: object) -> dict:
    keys = path.split(".")
    cur = d
    for k in keys[:-1]:
        cur = cur[k] if not k.isdigit() else cur[int(k)]
    cur[keys[-1]] = value
    return d


@pytest.mark.parametrize(
    ("path", "value", "expect"),
    [
        ("colour", "red", r"unknown key \(top level\)\.colour = 'red'"),
        ("lot.bay_angle_degrees", 60, r"unknown key lot\.bay_angle_degrees"),
        ("ego.speed", 3, r"unknown key ego\.speed = 3"),
        ("occupancy.free", [], r"unknown key occupancy\.free"),
        ("traffic.0.colour", "x", r"unknown key traffic\.colour"),
        ("lot.bay_angle_deg", 20, r"lot\.bay_angle_deg = 20 is out of range; allowed 45\.\.90"),
        ("lot.rows", 0, r"lot\.rows = 0 is invalid; allowed integers 1\.\.12"),
        ("ego.goal_bay", "r3b0", r"ego\.goal_bay = 'r3b0' is out of range; allowed .*row 0\.\.2"),
        ("ego.goal_bay", "r0b10", r"ego\.goal_bay = 'r0b10' is out of range; .*index 0\.\.9"),
        ("ego.goal_bay", "bay7", r"ego\.goal_bay = 'bay7' is not a bay id"),
        ("ego.goal_bay", "r0b0", r"ego\.goal_bay = 'r0b0' is occupied"),
        ("occupancy.bays", ["r0b0", "r9b1"], r"occupancy\.bays = 'r9b1' is out of range"),
        ("occupancy.bays", ["r0b0", "r0b0"], r"occupancy\.bays lists 'r0b0' twice"),
        ("ego.start", {"x": 1.0, "y": 1.0, "psi": 0.0}, r"ego\.start = .*outside the drivable"),
        ("ego.start", "exit", r"ego\.start = 'exit' is not a named start; allowed \('entrance',\)"),
        ("ego.start", {"x": 1.0, "y": 1.0}, r"missing key ego\.start\.psi"),
        ("traffic.0.route", ["in", "a5e"], r"traffic 'a' route: unknown edge 'a5e'; allowed"),
        ("traffic.0.route", ["in", "a0w"], r"edge 'a0w' does not follow 'in'.*allowed after"),
        ("traffic.0.speed", -1.0, r"traffic 'a' speed = -1\.0 is out of range"),
        ("traffic.0.stop", {"edge": "a1e", "pos": 5.0, "duration": 9.0}, r"is not on its route"),
        ("traffic.0.stop", {"edge": "a0e", "pos": 5.0}, r"missing key traffic\.stop\.duration"),
        ("traffic.0.stop", {"edge": "a0e", "pos": -1, "duration": 9}, r"stop pos = -1 is out of"),
        ("traffic.0.stop", "soon", r"traffic stop = 'soon'; give a table"),
        ("leaving.0.bay", "r1b6", r"leaving\.bay = 'r1b6' has no parked car"),
        ("leaving.0.route", ["a1e", "out"], r"route must start with one of \('a0e', 'a0w'\)"),
        ("leaving.0.leave_time", "soon", r"leave_time = 'soon' is not a number"),
        ("timeout", 0.0, r"timeout = 0\.0 is out of range"),
    ],
)
def test_scenario_errors_name_key_value_and_allowed(path: str, value: object, expect: str) -> None:
    with pytest.raises(ScenarioError, match=expect):
        scenario_from_dict(_set(_data(), path, value))


def test_error_from_file_names_the_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(BASE.replace('goal_bay = "r1b4"', 'goal_bay = "r1b40"'))
    with pytest.raises(ScenarioError, match=r"bad\.toml: ego\.goal_bay = 'r1b40'"):
        load_scenario(p)
    p.write_text("name = ")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(p)


def test_occupancy_fraction_is_seeded_and_keeps_leaving_cars() -> None:
    d = _data()
    d["occupancy"] = {"fraction": 0.5, "seed": 7}
    a, b = scenario_from_dict(d), scenario_from_dict(_data() | {"occupancy": d["occupancy"]})
    assert a.occupied == b.occupied
    assert "r1b4" not in a.occupied and "r1b5" in a.occupied
    assert abs(len(a.occupied) - 15) <= 1
    d2 = _data() | {"occupancy": {"fraction": 0.5, "seed": 8}}
    assert scenario_from_dict(d2).occupied != a.occupied


def test_resolve_rejects_unknown_refs() -> None:
    with pytest.raises(ScenarioError, match="allowed: e1, e2, e3, random:SEED"):
        resolve_scenario("e9")
    with pytest.raises(ScenarioError, match="SEED must be an integer"):
        resolve_scenario("random:x")
    with pytest.raises(ScenarioError, match="cannot read"):
        resolve_scenario("/nonexistent/s.toml")


def test_pose_and_direct_construction_validate() -> None:
    with pytest.raises(ScenarioError, match="Pose.psi"):
        Pose(0.0, 0.0, float("inf"))
    lot = LotSpec(rows=2, bays_per_row=4)
    with pytest.raises(ScenarioError, match="leaving 'r0b1' route"):
        Scenario("x", lot, lot.layout.entrance_pose, "r0b0", ("r0b1",),
                 leaving=(LeavingCar("r0b1", 1.0, ("a0e", "a0w")),))  # fmt: skip


def test_e1_is_a_static_mostly_full_car_park() -> None:
    s = builtin_scenario("e1")
    assert s.lot.rows >= 3 and s.lot.bays_per_row >= 10
    assert len(s.occupied) > 0.75 * s.lot.n_bays
    assert s.traffic == () and s.leaving == ()
    assert s.ego_start == s.lot.layout.entrance_pose
    # a good way in: goal more than 30 m from the start, not on the entrance aisle
    geom = analytic_geometry(s.lot)
    goal = geom.bay(s.goal_bay)
    assert np.hypot(goal.centre[0] - s.ego_start.x, goal.centre[1] - s.ego_start.y) > 30
    assert goal.aisle != 0


def _centre_path(s: Scenario) -> np.ndarray:
    """The e1/e2 route along road centre lines: entrance, west road, aisle, bay."""
    lay = s.lot.layout
    bay = analytic_geometry(s.lot).bay(s.goal_bay)
    ya = lay.aisle_y[bay.aisle]
    return np.array(
        [[s.ego_start.x, s.ego_start.y], [lay.x_west, lay.aisle_y[0]], [lay.x_west, ya],
         [bay.entry[0], ya], bay.centre]
    )  # fmt: skip


def test_e2_car_crosses_the_path_10_to_20_m_ahead_of_the_ego() -> None:
    e1, e2 = builtin_scenario("e1"), builtin_scenario("e2")
    same = ("lot", "goal_bay", "occupied", "ego_start")
    assert all(getattr(e2, k) == getattr(e1, k) for k in same)
    assert len(e2.leaving) == 1
    lv = e2.leaving[0]
    path = _centre_path(e2)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    leaving_bay = analytic_geometry(e2.lot).bay(lv.bay)
    assert leaving_bay.aisle == analytic_geometry(e2.lot).bay(e2.goal_bay).aisle
    # arc length where the leaving car's bay entry meets the ego's aisle leg
    s_cross = cum[2] + (leaving_bay.entry[0] - path[2, 0])
    assert cum[2] < s_cross < cum[3]  # the crossing is on the way, before the goal
    s_ego = 2.0 * lv.leave_time  # [m] the ego cruising at 2 m/s from t = 0
    assert 10.0 <= s_cross - s_ego <= 20.0


@pytest.mark.parametrize("seed", range(20))
def test_random_scenarios_are_valid_and_solvable(seed: int) -> None:
    from scipy import ndimage

    from sumo_net import occupancy_grid, parked_footprints

    s = random_scenario(seed)
    assert s == random_scenario(seed)  # deterministic
    geom = analytic_geometry(s.lot)
    grid = occupancy_grid(geom, 0.1, parked_footprints(geom, s.occupied), inflation=1.0)
    labels, _ = ndimage.label(~grid.occupied)
    goal = geom.bay(s.goal_bay).parked_pose()

    def cell(x: float, y: float) -> int:
        i = int((x - grid.origin[0]) / grid.resolution)
        j = int((y - grid.origin[1]) / grid.resolution)
        return int(labels[j, i])

    assert cell(s.ego_start.x, s.ego_start.y) == cell(goal.x, goal.y) != 0


def test_random_scenarios_vary() -> None:
    scenarios = [random_scenario(k) for k in range(20)]
    assert len({round(s.lot.bay_angle, 3) for s in scenarios}) == 3
    assert len({s.lot.rows for s in scenarios}) >= 3
    assert any(s.traffic for s in scenarios) and any(s.leaving for s in scenarios)
    assert any(s.ego_start != s.lot.layout.entrance_pose for s in scenarios)
    assert len({s.occupied for s in scenarios}) == 20


def test_example_in_docs_loads(tmp_path: Path) -> None:
    doc = Path(__file__).parents[2] / "docs" / "scenarios.md"
    block = doc.read_text().split("```toml\n", 1)[1].split("```", 1)[0]
    p = tmp_path / "doc.toml"
    p.write_text(block)
    s = load_scenario(p)
    assert s.name == "my_lot" and s.lot.bay_angle == pytest.approx(math.pi / 3)
    assert s.traffic[0].route == ("in", "a0e", "ce0n", "out") and s.leaving[0].bay == "r1b5"


def test_e3_is_e1_with_both_goal_neighbours_parked() -> None:
    e1, e3 = builtin_scenario("e1"), builtin_scenario("e3")
    assert (e3.lot, e3.goal_bay, e3.ego_start) == (e1.lot, e1.goal_bay, e1.ego_start)
    assert set(e3.occupied) == set(e1.occupied) | {"r3b8"}
    assert {"r3b6", "r3b8"} <= set(e3.occupied)
    assert e3.traffic == () and e3.leaving == () and resolve_scenario("e3") == e3


def test_random_goals_are_not_eased() -> None:
    """Occupancy falls as drawn: goals between two parked cars are common (issue 9)."""
    both, fractions = 0, []
    for seed in range(40):
        s = random_scenario(seed)
        bay = analytic_geometry(s.lot).bay(s.goal_bay)
        both += {f"r{bay.row}b{bay.index - 1}", f"r{bay.row}b{bay.index + 1}"} <= set(s.occupied)
        fractions.append(len(s.occupied) / (s.lot.n_bays - 1))
    assert both >= 8  # 13 of these 40 seeds
    assert 0.29 <= min(fractions) and max(fractions) <= 0.96 and max(fractions) > 0.9
