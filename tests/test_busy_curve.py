"""bench/busy_curve.py without SUMO: the levels differ in demand alone, and the table sums
runs per level and policy."""

from __future__ import annotations

import math

import pandas as pd

from bench.busy_curve import curve, level_scenario
from sumo_net.random_gen import random_scenario


def test_a_level_is_the_random_lot_with_that_demand_on_top() -> None:
    base = random_scenario(4)
    quiet, busy = level_scenario(4, 0.0, 0.0), level_scenario(4, 2400.0, 800.0)
    for s in (quiet, busy):
        assert s.lot == base.lot and s.goal_bay == base.goal_bay and s.ego_start == base.ego_start
    assert (quiet.arriving, quiet.traffic, quiet.pedestrians) == ((), base.traffic, ())
    drawn = len(busy.arriving) + len(busy.leaving) + len(busy.traffic) + len(busy.pedestrians)
    assert drawn > len(base.leaving) + len(base.traffic)


def test_the_curve_table_sums_runs_per_level_and_policy() -> None:
    frame = pd.DataFrame(
        {
            "run_id": ["level0_1__smooth__s0", "level0_2__smooth__s0", "level400_1__smooth__s0"],
            "policy": ["smooth"] * 3,
            "outcome": ["reached_goal", "no_path", "reached_goal"],
            "switches": [2, 4, 0],
            "users_avoided": [1, 1, 0],
            "time_to_goal_s": [20.0, math.nan, 30.0],
        }
    )
    table = curve(frame).set_index("movements_per_h_100_bays")
    assert table.loc[0, "runs"] == 2 and table.loc[0, "success_rate"] == 0.5
    assert table.loc[0, "switches_per_run"] == 3.0 and table.loc[0, "switches_per_user"] == 3.0
    assert table.loc[0, "time_to_goal_s"] == 20.0
    assert math.isnan(table.loc[400, "switches_per_user"])  # nobody avoided
