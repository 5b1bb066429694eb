"""Cars that arrive and park, closed-loop in real SUMO: the curve into the bay (nose-in and backed
in, no jump), the parked car it becomes, yielding to the ego, a goal taken, and the ego parking
beside an arrival."""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from typing import Any

import numpy as np
import pytest

from control import Command
from cosim import ParkingSim, RunConfig
from cosim.runs.loop import run_scenario
from sumo_net import Demand, analytic_geometry, apply_demand, resolve_scenario, scenario_from_dict
from sumo_net.lot import LotSpec

STEP_SLACK = 0.02  # [m] a car's centre moves at most speed * dt + this in one SUMO step
LOT = {"rows": 2, "bays_per_row": 8, "entrance": "west", "exit": "east"}


def small_lot(arriving: list[dict[str, Any]], ego_bay: str = "r0b0", **ego: Any) -> Any:
    """A 2 x 8 lot, the ego standing parked in ``ego_bay`` (out of every arrival's way) unless
    ``ego`` gives its start, goal r0b7, four parked cars."""
    bay = analytic_geometry(LotSpec(**LOT)).bay(ego_bay)
    p = bay.parked_pose()
    data = {
        "name": "arrivals",
        "timeout": 90.0,
        "lot": LOT,
        "ego": {"start": {"x": p.x, "y": p.y, "psi": p.psi}, "goal_bay": "r0b7", **ego},
        "occupancy": {"bays": ["r1b2", "r1b4", "r0b4", "r0b6"]},
        "arriving": arriving,
    }
    return scenario_from_dict(data)


def stand(sim: ParkingSim, steps: int) -> tuple[dict[str, list[tuple]], list[Any]]:
    """Keep the ego still for ``steps`` SUMO steps; each arrival's (t, x, y, heading, parked,
    moving) per step, and every observation."""
    tracks: dict[str, list[tuple]] = {}
    seen = []
    for _ in range(steps):
        obs, events = sim.step(Command(0.0, 0.0))
        seen.append(obs)
        o = obs.others
        for i, vid in enumerate(o.ids):
            if vid.startswith("arrive_"):
                c = o.centres[i]
                row = (obs.t, c[0], c[1], o.headings[i], bool(o.parked[i]), bool(o.moving[i]))
                tracks.setdefault(vid, []).append(row)
        if events.done:
            break
    return tracks, seen


def test_arrivals_curve_into_their_bays_nose_in_and_backed_in_without_a_jump() -> None:
    scenario = small_lot(
        [
            {"bay": "r1b3", "depart": 0.0, "speed": 2.5},
            {"bay": "r0b5", "depart": 4.0, "speed": 2.0, "park": "reverse"},
        ]
    )
    geometry = analytic_geometry(scenario.lot)
    speeds = {"arrive_r1b3": 2.5, "arrive_r0b5": 2.0}  # [m/s]
    with ParkingSim(scenario, RunConfig()) as sim:
        sim.reset()
        tracks, seen = stand(sim, 500)
        assert not seen[-1].others.moving.any()
        assert sim.events.collision is None
    dt = 0.1  # [s]
    for vid, rows in tracks.items():
        a = np.array(rows, dtype=float)
        bay = geometry.bay(vid.removeprefix("arrive_"))
        backed = vid == "arrive_r0b5"
        heading = bay.heading + (math.pi if backed else 0.0)
        moves = np.linalg.norm(np.diff(a[:, 1:3], axis=0), axis=1)
        assert moves.max() <= speeds[vid] * dt + STEP_SLACK, vid  # driven, never a jump
        turns = np.abs(np.angle(np.exp(1j * np.diff(a[:, 3]))))
        assert turns.max() <= math.radians(10.0), vid  # [rad] per step: it steers, not jumps
        assert np.linalg.norm(a[-1, 1:3] - bay.centre) <= 0.03, vid
        assert abs(math.remainder(a[-1, 3] - heading, 2 * math.pi)) <= math.radians(1.0), vid
        assert a[-1, 4] == 1.0  # parked at the end
        assert a[:, 4].argmax() > 20  # and a moving car before that
        assert a[a[:, 4] == 0.0, 5].any()


def test_an_arrival_waits_for_the_ego_standing_in_front_of_its_bay() -> None:
    # the ego stands in the aisle right in front of r1b3, the arrival's bay
    bay = analytic_geometry(LotSpec(**LOT)).bay("r1b3")
    front = bay.entry - 3.0 * bay.direction
    start = {"x": float(front[0]) - 1.4, "y": float(front[1]), "psi": 0.0}
    scenario = small_lot([{"bay": "r1b3", "depart": 0.0, "speed": 2.5}], start=start)
    with ParkingSim(scenario, RunConfig(stall_time=None)) as sim:
        sim.reset()
        tracks, seen = stand(sim, 400)
        assert sim.events.collision is None
    waited = [obs for obs in seen if "arrive_r1b3" in obs.yielding]
    assert len(waited) > 100  # it waited for the ego the whole time the ego stood there
    last = waited[-1]
    assert last.t - last.waiting_since["arrive_r1b3"] > 20.0  # [s] one unbroken wait at the end
    assert not tracks["arrive_r1b3"][-1][4]  # not parked: the ego never left


def test_an_arrival_at_the_egos_goal_ends_the_run_as_goal_taken() -> None:
    scenario = small_lot([{"bay": "r0b7", "depart": 1.0, "speed": 2.5}])
    with ParkingSim(scenario, RunConfig()) as sim:
        sim.reset()
        _, seen = stand(sim, 600)
        events = sim.events
        summary = sim.summary()
    assert events.outcome == "goal_taken"
    assert events.goal_taken == "arrive_r0b7"
    assert summary["goal_taken_by"] == "arrive_r0b7"
    assert seen[-1].t < 60.0


def e1_with(arriving: list[dict[str, Any]]) -> Any:
    """The built-in e1 with ``arriving`` added."""
    text = resources.files("sumo_net").joinpath("scenarios", "e1.toml").read_text("utf-8")
    data = tomllib.loads(text)
    return scenario_from_dict({**data, "name": "e1_arrival", "arriving": arriving})


@pytest.mark.parametrize("policy", ["smooth", "paper"])
def test_the_ego_parks_while_a_car_arrives_next_to_its_goal(policy: str) -> None:
    # r3b8, east of the goal r3b7, is the only free neighbour; the car arrives behind the ego
    scenario = e1_with([{"bay": "r3b8", "depart": 3.0, "speed": 2.5}])
    run = run_scenario(scenario, RunConfig(policy=policy))
    s = run.summary
    assert s["outcome"] == "reached_goal", s
    assert s["collided_with"] is None
    assert s["collided_with_kind"] is None
    assert s["min_clearance_m"] > 0.1
    assert s["waits"] >= 1 and s["wait_time_s"] > 0.0  # the arrival waited for the ego


def standing_beside_the_lane(release_after: float | None) -> Any:
    """The 2 x 8 lot, the ego standing still across the middle of the aisle, its side 0.2 m from
    the body of a car that drives along the aisle from t = 1 s (inside the car's held corridor,
    which is 0.3 m wider than the car either side, but out of its body's way)."""
    lanes = analytic_geometry(LotSpec(**LOT)).lanes
    lane_y = float(lanes["a0e"][0, 1])  # [m] the eastbound lane's centre line
    start = {"x": 28.0, "y": lane_y + 2.0, "psi": 0.0}  # 2.0 m = 0.9 + 0.9 + 0.2
    data = {
        "name": "mutual_wait",
        "timeout": 90.0,
        "lot": LOT,
        "ego": {"start": start, "goal_bay": "r0b7"},
        "occupancy": {"bays": ["r1b2", "r1b4", "r0b4", "r0b6"]},
        "traffic": [{"id": "0", "route": ["in", "a0e", "out"], "depart": 1.0, "speed": 2.5}],
    }
    if release_after is not None:
        data["yielding"] = {"release_after": release_after}
    return scenario_from_dict(data)


def test_a_mutual_wait_with_a_held_car_ends() -> None:
    """The ego stands (as a driver waiting for the car does) and the car is held for the ego:
    without the right-of-way rule neither ever moves; with it the car goes after
    release_after seconds, past the ego's body, without touching it."""
    ego_x = 28.0 + 1.35  # [m] the ego's body centre (rear axle + rear_to_centre)
    results = {}
    for release in (None, 4.0):
        with ParkingSim(standing_beside_the_lane(release), RunConfig(stall_time=None)) as sim:
            sim.reset()
            _, seen = stand(sim, 400)
            results[release] = (seen, sim.summary(), sim.events)
    seen, summary, events = results[None]
    last = seen[-1]
    i = last.others.ids.index("car_0")
    assert last.others.centres[i, 0] < ego_x  # still behind the ego after 40 s
    assert "car_0" in last.yielding and last.t - last.waiting_since["car_0"] > 25.0
    assert summary["deadlocks_resolved"] == 0
    seen, summary, events = results[4.0]
    assert events.collision is None
    assert min(obs.clearance for obs in seen) > 0.1  # [m]
    assert summary["deadlocks_resolved"] == 1
    passed = [
        obs.t
        for obs in seen
        if "car_0" not in obs.others.ids
        or (obs.others.centres[obs.others.ids.index("car_0"), 0] > ego_x + 5.0)
    ]
    assert passed and passed[0] < 30.0  # [s] it drove on once granted the right of way


def test_arrivals_and_demand_are_deterministic() -> None:
    """One scenario drawn from a demand twice, run twice with one seed: the same tracks."""

    def once() -> dict[str, list[tuple]]:
        scenario = small_lot([])
        data = {"arrivals": 900.0, "departures": 300.0, "through": 300.0, "horizon": 20.0}
        busy = apply_demand(scenario, Demand(**data, start=0.0, seed=5))
        assert busy.arriving  # the draw has something to show
        with ParkingSim(busy, RunConfig(seed=3, stall_time=None)) as sim:
            sim.reset()
            tracks, _ = stand(sim, 250)
        return tracks

    first, second = once(), once()
    assert first == second


def test_a_granted_arrival_that_has_parked_is_not_asked_for_its_way_in_sumo() -> None:
    # busy:31001 (replan): a car granted the way once it had waited for the ego parked and left
    # SUMO; the world asked SUMO for its lane and the run raised "Vehicle ... is not known"
    run = run_scenario(resolve_scenario("busy:31001"), RunConfig(policy="replan"))
    assert run.summary["outcome"] == "reached_goal"
