"""The world's road-user parts without SUMO: the wait book, the end check's precedence and
collision kinds, the arrival's manoeuvre curve, and busy:SEED ranges in a batch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.config import RunConfig
from cosim.runs.batch import BatchError, make_specs, parse_scenarios
from cosim.world.adapter import rectangles
from cosim.world.arrivals import manoeuvre_curve
from cosim.world.ending import EndCheck
from cosim.world.observation import OUTCOMES, Events, OtherCars
from cosim.world.users import WaitBook
from sumo_net import builtin_scenario


def no_cars() -> OtherCars:
    """An empty set of other cars."""
    z = np.zeros(0)
    return OtherCars(
        ids=(),
        centres=np.zeros((0, 2)),
        headings=z,
        speeds=z,
        lengths=z,
        widths=z,
        parked=np.zeros(0, dtype=bool),
        velocities=np.zeros((0, 2)),
        moving=np.zeros(0, dtype=bool),
        rects=rectangles(np.zeros((0, 2)), z, z, z),
        yaw_rates=z,
    )


def test_the_wait_book_counts_episodes_and_time() -> None:
    book = WaitBook()
    for k, waiting in enumerate([{"a"}, {"a", "b"}, {"b"}, set(), {"a"}]):
        book.update(waiting, t=0.1 * k, dt=0.1)
    assert book.waits == 3  # a, b, then a again
    assert book.wait_time == pytest.approx(0.5)  # [s] five car-steps of 0.1 s
    assert book.since == {"a": pytest.approx(0.4)}


def test_end_check_precedence_and_collision_kinds() -> None:
    scenario = builtin_scenario("e1")
    goals = scenario.goal_poses()
    check = EndCheck(RunConfig(), scenario, goals)
    centre = np.array([0.0, 0.0])
    far = (50.0, 1.0)  # [m], [rad] from the goal
    hit = check.events(
        1, 0.0, ("lot boundary", "wall"), far, None, "arrive_r3b7", no_cars(), centre
    )
    assert hit.outcome == "collision" and hit.collision_kind == "wall"
    taken = check.events(1, 1.0, None, far, None, "arrive_r3b7", no_cars(), centre)
    assert taken.outcome == "goal_taken" and taken.terminated and taken.goal_taken == "arrive_r3b7"
    reached = check.events(1, 0.0, None, (0.0, 0.0), None, "arrive_r3b7", no_cars(), centre)
    assert reached.outcome == "reached_goal"  # parked first: the arrival is too late
    assert "goal_taken" in OUTCOMES and Events().outcome is None


@pytest.mark.parametrize("backwards", [False, True])
def test_the_manoeuvre_curve_leaves_along_the_lane_and_enters_along_the_bay(
    backwards: bool,
) -> None:
    start = np.array([10.0, 6.6]) if not backwards else np.array([17.0, 6.6])
    motion = np.array([1.0, 0.0]) if not backwards else np.array([-1.0, 0.0])
    goal, axis = np.array([14.0, 11.0]), np.array([0.0, 1.0])  # a bay north of the lane
    curve = manoeuvre_curve(start, motion, goal, axis)
    assert np.allclose(curve[0], start) and np.allclose(curve[-1], goal)
    first, last = curve[1] - curve[0], curve[-1] - curve[-2]
    assert math.atan2(first[1], first[0]) == pytest.approx(
        math.atan2(motion[1], motion[0]), abs=1e-3
    )
    assert math.atan2(last[1], last[0]) == pytest.approx(math.pi / 2, abs=1e-3)
    steps = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    assert steps.max() < 0.05  # [m] densely sampled: moving along it never jumps


def test_busy_ranges_in_a_batch() -> None:
    assert parse_scenarios("busy:3-5,random:1") == ["busy:3", "busy:4", "busy:5", "random:1"]
    specs = make_specs(["busy:7"], ["smooth"])
    assert specs[0].run_id == "busy-7__smooth__s0"
    with pytest.raises(BatchError, match="not a busy range"):
        parse_scenarios("busy:x")
    with pytest.raises(BatchError, match="busy:LOW-HIGH"):
        parse_scenarios("busy:5-1")
