"""Arrivals in the schema, demand drawn from rates, and the busy:SEED generator (no SUMO)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sumo_net import (
    ArrivingCar,
    Demand,
    ScenarioError,
    apply_demand,
    busy_scenario,
    load_scenario,
    random_scenario,
    resolve_scenario,
    save_scenario,
    scenario_from_dict,
)
from sumo_net.demand import BUSY_MOVEMENTS, busy_demand, event_times

BASE = """
name = "t"
[lot]
rows = 4
bays_per_row = 10
[ego]
start = "entrance"
goal_bay = "r1b4"
[occupancy]
bays = ["r0b0", "r1b5", "r2b2"]
"""


def base(**extra: Any) -> dict[str, Any]:
    """The BASE scenario as a dict, with ``extra`` top-level entries."""
    return {**tomllib.loads(BASE), **extra}


def test_arrivals_load_and_round_trip(tmp_path: Path) -> None:
    s = scenario_from_dict(
        base(
            arriving=[
                {"bay": "r1b3", "depart": 4.0, "speed": 2.0},
                {"bay": "r2b6", "depart": 9.5, "park": "reverse"},
            ],
            yielding={"release_after": 6.0},
        )
    )
    assert s.arriving == (
        ArrivingCar("r1b3", 4.0, 2.0, "forward"),
        ArrivingCar("r2b6", 9.5, 2.5, "reverse"),
    )
    assert s.release_held_after == 6.0
    back = load_scenario(save_scenario(s, tmp_path / "a.toml"))
    assert back == s


@pytest.mark.parametrize(
    ("arriving", "expect"),
    [
        ({"bay": "r9b1", "depart": 1.0}, "arriving.bay = 'r9b1' is out of range"),
        ({"bay": "r0b0", "depart": 1.0}, "taken by a parked car"),
        ({"bay": "r1b3", "depart": -1.0}, "depart = -1.0 is out of range"),
        ({"bay": "r1b3", "depart": 1.0, "speed": 0.0}, "speed = 0.0 is out of range"),
        ({"bay": "r1b3", "depart": 1.0, "park": "sideways"}, "park = 'sideways' is invalid"),
        ({"bay": "r1b3", "depart": 1.0, "colour": "red"}, "unknown key arriving.colour"),
        ({"depart": 1.0}, "missing key arriving.bay"),
    ],
)
def test_bad_arrivals_say_what_to_fix(arriving: dict[str, Any], expect: str) -> None:
    with pytest.raises(ScenarioError, match=expect.replace("(", r"\(").replace(".", r"\.")):
        scenario_from_dict(base(arriving=[arriving]))


def test_two_arrivals_for_one_bay_are_refused() -> None:
    two = [{"bay": "r1b3", "depart": 1.0}, {"bay": "r1b3", "depart": 5.0}]
    with pytest.raises(ScenarioError, match="bay of two arrivals"):
        scenario_from_dict(base(arriving=two))


def test_an_arrival_may_take_a_bay_once_its_car_has_left() -> None:
    data = base(
        leaving=[{"bay": "r0b0", "leave_time": 2.0, "route": ["a0e", "ce0n", "out"]}],
        arriving=[{"bay": "r0b0", "depart": 20.0}],
    )
    assert scenario_from_dict(data).arriving[0].bay == "r0b0"
    data["arriving"] = [{"bay": "r0b0", "depart": 1.0}]  # before the parked car has gone
    with pytest.raises(ScenarioError, match="leave_time < depart"):
        scenario_from_dict(data)


def test_backing_into_an_angled_bay_is_refused() -> None:
    data = base(arriving=[{"bay": "r1b3", "depart": 1.0, "park": "reverse"}])
    data["lot"]["bay_angle_deg"] = 60
    with pytest.raises(ScenarioError, match="backing into an angled bay"):
        scenario_from_dict(data)


@pytest.mark.parametrize(
    ("demand", "expect"),
    [
        ({"arrivals": -5.0}, "demand.arrivals = -5.0 is out of range"),
        ({"through": "many"}, "demand.through = 'many' is not a number"),
        ({"horizon": 0.0}, "demand.horizon = 0.0 is out of range"),
        ({"horizon": 30.0, "start": 40.0}, "demand.start = 40.0 is out of range"),
        ({"seed": -1}, "demand.seed = -1"),
        ({"rush": 1}, "unknown key demand.rush"),
    ],
)
def test_bad_demand_says_what_to_fix(demand: dict[str, Any], expect: str) -> None:
    with pytest.raises(ScenarioError, match=expect.replace(".", r"\.")):
        scenario_from_dict(base(demand=demand))


def test_demand_in_a_free_area_is_refused() -> None:
    area = {
        "name": "a",
        "area": {"boundary": [[0, 0], [30, 0], [30, 20], [0, 20]]},
        "ego": {"start": {"x": 5, "y": 10, "psi": 0}, "goal": {"x": 20, "y": 10, "psi": 0}},
        "demand": {"arrivals": 100.0},
    }
    with pytest.raises(ScenarioError, match=r"\[demand\] draws bays"):
        scenario_from_dict(area)


def test_demand_draws_are_seeded_valid_and_follow_the_rates() -> None:
    d = {"arrivals": 600.0, "departures": 300.0, "through": 300.0, "horizon": 120.0}
    a = scenario_from_dict(base(demand={**d, "seed": 3}))
    b = scenario_from_dict(base(demand={**d, "seed": 3}))
    c = scenario_from_dict(base(demand={**d, "seed": 4}))
    assert a == b
    assert a != c
    occupied = set(a.occupied)
    for car in a.arriving:
        assert car.bay not in occupied and car.bay != a.goal_bay
        assert 5.0 <= car.depart <= 120.0
    assert {lv.bay for lv in a.leaving} <= occupied
    # Poisson counts over many seeds: the mean count is rate * (horizon - start) / 3600
    rng = np.random.default_rng(0)
    demand = Demand(arrivals=600.0, horizon=120.0, start=0.0)
    counts = [len(event_times(600.0, demand, rng)) for _ in range(2000)]
    assert abs(np.mean(counts) - 20.0) < 0.5


def test_demand_never_draws_the_goal_and_spares_its_neighbours_when_asked() -> None:
    dense = {"arrivals": 5000.0, "departures": 5000.0, "horizon": 300.0}
    near = {"r1b3", "r1b5"}
    keep_out = scenario_from_dict(base(demand={**dense, "goal_neighbours": False}))
    assert all(c.bay not in near | {"r1b4"} for c in keep_out.arriving)
    assert all(lv.bay not in near for lv in keep_out.leaving)
    allowed = scenario_from_dict(base(demand=dense))
    assert "r1b3" in {c.bay for c in allowed.arriving}  # 5000/h fills every free bay
    assert "r1b5" in {lv.bay for lv in allowed.leaving}


def test_the_pedestrians_hook_gets_the_rate_and_the_generator() -> None:
    seen = []

    def people(s, demand, rng):  # type: ignore[no-untyped-def]
        seen.append((demand.pedestrians, float(rng.random())))
        return dataclasses.replace(s, name="with_people")

    s = scenario_from_dict(base())
    out = apply_demand(s, Demand(pedestrians=150.0, seed=2), draw_pedestrians=people)
    assert out.name == "with_people"
    assert seen[0][0] == 150.0
    assert apply_demand(s, Demand(seed=2), draw_pedestrians=people).name == "t"  # rate 0: no call


@pytest.mark.parametrize("seed", [0, 1, 7, 42])
def test_busy_is_random_with_a_rush_hour(seed: int) -> None:
    busy, plain = busy_scenario(seed), random_scenario(seed)
    assert resolve_scenario(f"busy:{seed}") == busy
    assert busy.lot == plain.lot and busy.occupied == plain.occupied
    assert busy.ego_start == plain.ego_start and busy.goal_bay == plain.goal_bay
    assert busy.traffic[: len(plain.traffic)] == plain.traffic
    assert busy.leaving[: len(plain.leaving)] == plain.leaving
    assert busy.release_held_after is not None
    demand = busy_demand(seed, plain.lot.n_bays if plain.lot else 0)
    per_100 = demand.movements_per_hour * 100.0 / (plain.lot.n_bays if plain.lot else 1)
    assert BUSY_MOVEMENTS[0] - 1.0 <= per_100 <= BUSY_MOVEMENTS[1] + 1.0


def test_busy_is_busier_than_random_over_seeds() -> None:
    added = [
        len(busy_scenario(k).arriving)
        + len(busy_scenario(k).leaving)
        + len(busy_scenario(k).traffic)
        - len(random_scenario(k).leaving)
        - len(random_scenario(k).traffic)
        for k in range(10)
    ]
    assert sum(added) >= 30  # 200-600 per hour per 100 bays over 85 s of demand
    assert sum(len(busy_scenario(k).arriving) for k in range(10)) >= 10


def test_demand_puts_people_on_foot_at_taken_bays_after_its_start() -> None:
    s = scenario_from_dict(base())
    demand = Demand(pedestrians=3000.0, start=5.0, horizon=60.0, seed=4)
    out = apply_demand(s, demand)
    assert out.pedestrians, "3000 people per hour over 55 s drew nobody"
    assert out.pedestrians == apply_demand(s, demand).pedestrians  # seeded
    assert all(demand.start <= p.start < demand.horizon for p in out.pedestrians)
    at_cars = [p for p in out.pedestrians if p.kind != "crossing"]
    assert all(p.where in s.occupied for p in at_cars)
    assert len({p.id for p in out.pedestrians}) == len(out.pedestrians)


def test_busy_lots_have_people_on_foot_over_seeds() -> None:
    people = [len(busy_scenario(k).pedestrians) for k in range(10)]
    assert sum(people) >= 20  # 100-300 per hour over 85 s: 2.4-7 a lot on average
    assert all(not random_scenario(k).pedestrians for k in range(10))


def test_busy_seed_must_be_a_whole_number() -> None:
    with pytest.raises(ScenarioError, match="SEED must be an integer"):
        resolve_scenario("busy:x")
