"""The busy car park's metrics on hand-made runs: switches per road user avoided, and the
per-policy counts (collisions by kind, stalls, goals taken, waits, mutual waits resolved, the
smallest clearance to a person, pooled switches per road user)."""

from __future__ import annotations

import math

import pandas as pd

from cosim.runs.analysis import policy_summary, run_metrics
from tests.cosim.test_analysis import SUMMARY, make_steps

# NN FC FC NN FC NN: four switches
STEPS = make_steps([0.0, 0.1, 0.2, 0.3, 0.4, 0.5], ["NN", "FC", "FC", "NN", "FC", "NN"])


def test_switches_per_user_divides_by_the_road_users_avoided() -> None:
    m = run_metrics(STEPS, {**SUMMARY, "users_avoided": 2, "people_avoided": 1})
    assert m["switches"] == 4 and m["switches_per_user"] == 2.0
    assert m["users_avoided"] == 2 and m["people_avoided"] == 1
    assert math.isnan(run_metrics(STEPS, {**SUMMARY, "users_avoided": 0})["switches_per_user"])
    assert math.isnan(run_metrics(STEPS, SUMMARY)["switches_per_user"])  # an older run


def _row(policy: str, outcome: str, **values: object) -> dict[str, object]:
    base = {"policy": policy, "outcome": outcome, "switches": 0, "users_avoided": 0}
    return {**base, **values}


def test_the_policy_summary_counts_the_busy_car_parks_events() -> None:
    frame = pd.DataFrame(
        [
            _row("smooth", "reached_goal", switches=4, users_avoided=2, waits=3,
                 wait_time_s=5.0, deadlocks_resolved=1, min_person_clearance_m=0.7),
            _row("smooth", "collision", switches=2, users_avoided=2,
                 collided_with_kind="person", min_person_clearance_m=0.0),
            _row("smooth", "timeout", switches=3, stalled=True, min_person_clearance_m=None),
            _row("paper", "goal_taken", switches=1, users_avoided=1, collided_with_kind=None),
            _row("paper", "collision", collided_with_kind="wall", deadlocks_resolved=2),
        ]
    )  # fmt: skip
    s = policy_summary(frame)
    smooth, paper = s.loc["smooth"], s.loc["paper"]
    assert smooth["collisions"] == 1 and smooth["collisions_person"] == 1
    assert smooth["collisions_car"] == 0 and smooth["collisions_wall"] == 0
    assert smooth["stalls"] == 1 and smooth["timeouts"] == 1 and smooth["goal_taken"] == 0
    assert smooth["deadlocks_resolved"] == 1 and smooth["min_person_clearance_m"] == 0.0
    # the runs that avoided someone: 4 + 2 switches for 2 + 2 road users
    assert smooth["pooled_switches_per_user"] == 1.5
    assert paper["collisions_wall"] == 1 and paper["goal_taken"] == 1
    assert paper["deadlocks_resolved"] == 2 and paper["stalls"] == 0
    assert paper["pooled_switches_per_user"] == 1.0
    assert math.isnan(paper["min_person_clearance_m"])  # no person in either run
