"""Making room, closed loop in real SUMO: a car pulls out of the bay next to the goal and drives
down the aisle towards the ego. It waits for the ego (held by the yielding, which sees the ego in
its way) while the ego waits for it (it stands across the route). The ego makes room, lets it
pass and parks."""

from __future__ import annotations

import pytest

from cosim import RunConfig, run_scenario
from cosim.runs.result import RunResult
from sumo_net import load_scenario

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

ONCOMING = """name = "oncoming_pull_out"
timeout = 120.0
[lot]
rows = 2
bays_per_row = 9
bay_width = 2.7
bay_length = 5.4
aisle_width = 6.5
bay_angle = 1.5707963267948966
entrance = "west"
exit = "west"
[ego]
start = { x = 3.5, y = 7.1, psi = 0.0 }
goal_bay = "r1b6"
[occupancy]
bays = ["r0b0", "r0b4", "r0b5", "r0b6", "r0b7", "r0b8", "r1b0", "r1b1", "r1b2", "r1b3", "r1b4",
        "r1b5", "r1b7", "r1b8"]
[[leaving]]
bay = "r1b7"
leave_time = 6.0
route = ["a0w", "out"]
"""


def test_the_ego_makes_room_for_a_car_that_waits_for_it(tmp_path):
    path = tmp_path / "oncoming.toml"
    path.write_text(ONCOMING)
    raw = run_scenario(load_scenario(str(path)), RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["made_way"] >= 1
    assert s["min_clearance_m"] > 0.0
    run = RunResult.from_raw(raw)
    car = run.tracks[run.tracks["id"] == "leave_r1b7"]
    # the car drove on past the ego, to the west end of the aisle
    assert car["x"].min() < run.steps["x"].min() + 5.0
