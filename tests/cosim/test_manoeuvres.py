"""Parking like a car, closed loop in real SUMO: a tight 90-degree bay between two parked cars off
a 6.5 m aisle is reached with a reverse stretch, and an unreachable goal ends as ``no_path`` with
the car standing clear of everything."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim import RunConfig, run_scenario
from cosim.runs.result import RunResult
from sumo_net import load_scenario

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

ROWS, BAYS = 4, 14


def tight_lot(tmp_path, goal: str, extra: str = "", park: str = "any") -> str:
    """Every bay but ``goal`` taken, 6.5 m aisles: the commonest bay there is, and the hardest."""
    bays = [f"r{r}b{b}" for r in range(ROWS) for b in range(BAYS) if f"r{r}b{b}" != goal]
    path = tmp_path / "tight.toml"
    path.write_text(
        f"""name = "tight"
timeout = 150.0
[lot]
rows = {ROWS}
bays_per_row = {BAYS}
aisle_width = 6.5
[ego]
start = "entrance"
goal_bay = "{goal}"
park = "{park}"
[occupancy]
bays = {json.dumps(bays)}
{extra}
"""
    )
    return str(path)


@pytest.mark.parametrize("goal", ["r1b6", "r3b12"])
def test_tight_bay_between_parked_cars_is_reached_with_reverse(tmp_path, goal):
    raw = run_scenario(load_scenario(tight_lot(tmp_path, goal)), RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["reverse_length_m"] > 1.0  # backed in, or a multi-point manoeuvre
    assert s["cusps"] >= 1
    assert s["min_clearance_m"] > 0.0
    steps = RunResult.from_raw(raw).steps
    assert set(steps["gear"].unique()) == {1, -1}
    # it stopped at every gear change
    change = np.flatnonzero(np.diff(steps["gear"].to_numpy()) != 0)
    assert np.all(np.abs(steps["v"].to_numpy()[change + 1]) < 0.05)  # where the new gear starts


def test_unreachable_goal_ends_as_no_path_standing_clear(tmp_path):
    # a kerb across the mouth of the goal bay r1b6, whose entry edge runs from (35.0, 11.5) to
    # (37.5, 11.5) m (the bay opens south onto aisle 0)
    kerb = """
[[obstacle]]
polygon = [[34.9, 11.0], [37.6, 11.0], [37.6, 11.45], [34.9, 11.45]]
"""
    scenario = load_scenario(tight_lot(tmp_path, "r1b6", extra=kerb))
    raw = run_scenario(scenario, RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "no_path", s
    assert s["no_path_reason"]
    assert s["min_clearance_m"] > 0.0
    assert s["min_boundary_clearance_m"] > 0.0
    assert s["collided_with"] is None
