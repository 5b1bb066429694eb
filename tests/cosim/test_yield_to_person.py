"""The ego yields to people, closed-loop in real SUMO on small lots built for it: a person
crossing the aisle as the ego drives off, and a person standing in the aisle on its way for the
whole run (the ego creeps round them). The ego reaches its goal and keeps at least
``PERSON_CLEAR`` from everyone."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim import RunConfig, run_scenario
from cosim.drivers.behaviours.yield_to_person import PERSON_CLEAR
from cosim.runs.result import RunResult
from sumo_net import load_scenario

LOTS = Path(__file__).resolve().parent / "lots"


@pytest.mark.parametrize("policy", ["paper", "smooth"])
def test_the_ego_yields_to_a_person_crossing_the_aisle(policy: str) -> None:
    raw = run_scenario(load_scenario(str(LOTS / "person_crossing.toml")), RunConfig(policy=policy))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["min_person_clearance_m"] >= PERSON_CLEAR
    assert s["people_avoided"] == 1 and s["users_avoided"] == 1
    steps = RunResult.from_raw(raw).steps
    assert "yield_to_person" in set(steps["behaviour"])


def test_the_ego_creeps_round_a_person_standing_in_the_aisle() -> None:
    raw = run_scenario(load_scenario(str(LOTS / "person_standing.toml")), RunConfig())
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["min_person_clearance_m"] >= PERSON_CLEAR
    assert s["switches"] <= 2 * s["users_avoided"]
    steps = RunResult.from_raw(raw).steps
    behaviour = steps["behaviour"].to_numpy()
    yielded = [k for k in range(1, len(steps)) if behaviour[k - 1] == "yield_to_person"]
    # one stop for the person, then the creeping route drives on to the goal
    assert len(yielded) > 0 and behaviour[yielded[-1]] == "follow"
    assert steps["behaviour"].iloc[-1] == "follow"
