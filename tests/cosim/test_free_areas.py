"""Free areas in the co-simulation: a TPCAP benchmark case parked closed-loop in real SUMO, the
importer on the command line, and a free area with a traffic car on its lane."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim import RunConfig, run_scenario
from cosim.cli import main
from cosim.runs.result import RunResult
from sumo_net import import_tpcap, load_scenario

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

CASES = Path(__file__).resolve().parents[1] / "sumo_net" / "data" / "tpcap"


def test_tpcap_case_parks_at_its_goal_pose_without_collision():
    raw = run_scenario(import_tpcap(CASES / "Case4.csv"), RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["collided_with"] is None
    assert s["final_position_error_m"] <= 0.3  # a pose goal: 0.3 m and 5 degrees
    assert s["final_heading_error_rad"] <= np.radians(5.0)
    assert s["min_boundary_clearance_m"] > 0.0  # the outline and the 33 obstacle polygons
    assert s["cusps"] >= 1  # the case needs a reversal


def test_import_tpcap_command_writes_a_runnable_scenario(tmp_path, capsys):
    out = tmp_path / "case1.toml"
    assert main(["import-tpcap", str(CASES / "Case1.csv"), "--out", str(out)]) == 0
    scenario, direct = load_scenario(out), import_tpcap(CASES / "Case1.csv")
    assert scenario.obstacles == direct.obstacles and scenario.goal == direct.goal
    assert main(["import-tpcap", str(CASES / "Case1.csv"), "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


YARD = """
name = "yard"
timeout = 90.0
[area]
boundary = [[0.0, 0.0], [40.0, 0.0], [40.0, 22.0], [0.0, 22.0]]
[[obstacle]]
polygon = [[26.0, 14.0], [34.0, 14.0], [34.0, 20.0], [26.0, 20.0]]
[ego]
start = { x = 5.0, y = 11.0, psi = 0.0 }
goal = { x = 24.0, y = 4.0, psi = 3.14159 }
[[traffic]]
id = "t"
route = ["in"]
depart = 2.0
speed = 2.0
"""


def test_free_area_with_a_traffic_car_on_its_lane(tmp_path):
    path = tmp_path / "yard.toml"
    path.write_text(YARD)
    raw = run_scenario(load_scenario(path), RunConfig(seed=0))
    result = RunResult.from_raw(raw)
    assert "car_t" in set(result.tracks["id"])  # the car drove in SUMO
    assert result.summary["outcome"] == "reached_goal"
    assert result.summary["min_clearance_m"] > 0.5  # to the traffic car
