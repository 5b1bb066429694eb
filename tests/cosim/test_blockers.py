"""Cars that are not parked and stand across the route, closed loop in real SUMO.

- A car pulls out of the bay next to the goal and drives down the aisle towards the ego. It waits
  for the ego (held by the yielding, which sees the ego in its way) while the ego waits for it (it
  stands across the route). The ego makes room, lets it pass and parks.
- A van stops in the aisle (a SUMO stop on the lane, not in a bay) 18 m beyond where the ego
  first sees it across its route: the ego plans round it and parks beyond it.
- The ego backs up to make room; a car that pulled out behind it since stops there, waiting for
  the ego in turn: the ego gives that manoeuvre up and makes room again from where it stands.
- Policy ``replan``: a van stops in the aisle ahead of the ego; the refreshed field routes the
  ego round it before it is close, with no avoider at all.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim import RunConfig, run_scenario
from cosim.drivers import makeway
from cosim.drivers.makeway import MakingWay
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
leave_time = 9.0
route = ["a0w", "out"]
"""
# leave_time: the car comes out while the ego is on its way past it, so that each waits for the
# other (7 and 9-12 s give that; at 6 s the ego already waits where the car can drive past it,
# and at 8 s, since a car driving straight is its rectangle in the conflict check, a1c9ef3, the
# ego gets past the bay before the car is out: no room needs making either)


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


# a van stops in the aisle 8 m along it (the example scenario); the smooth test moves its stop
# to 20 m, 18 m beyond where the ego first sees it across its route
VAN_FILE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "van_in_the_aisle.toml"
VAN = VAN_FILE.read_text(encoding="utf-8")


def test_the_ego_plans_round_a_van_stopped_in_the_aisle(tmp_path):
    path = tmp_path / "van.toml"
    path.write_text(VAN.replace("pos = 8.0", "pos = 20.0"))
    raw = run_scenario(load_scenario(str(path)), RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["min_clearance_m"] > 0.1  # the nearest is in the bay: its route's margin is 0.2 m
    run = RunResult.from_raw(raw)
    van = run.tracks[run.tracks["id"] == "car_van"]
    stood = van[van["speed"] == 0.0]
    x_van = float(stood["x"].iloc[0])
    assert np.ptp(stood["x"]) < 1e-6  # it stood at its stop, on the lane, all along
    assert not van["parked"].any()  # a stop in the aisle is not parking
    passed = run.steps[run.steps["x"] > x_van + 3.0]
    assert len(passed) and (passed["t"].iloc[0] < stood["t"].iloc[-1])  # passed while it stood
    # while the van drove on ahead of the ego (a leader), the ego neither waited nor avoided
    assert (run.steps.loc[run.steps["mode"] != "NN", "t"] >= stood["t"].iloc[0]).all()


def test_the_refreshed_field_routes_round_a_van_with_no_avoider():
    raw = run_scenario(load_scenario(str(VAN_FILE)), RunConfig(seed=0, policy="replan"))
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["switches"] == 0 and s["fc_steps"] == 0, s  # neither waiting nor avoiding
    assert s["field_refreshes"] >= 1
    assert s["min_clearance_m"] > 0.2
    run = RunResult.from_raw(raw)
    van = run.tracks[run.tracks["id"] == "car_van"]
    stood = van[van["speed"] == 0.0]
    x_van, y_van = float(stood["x"].iloc[0]), float(stood["y"].iloc[0])
    assert np.ptp(stood["x"]) < 1e-6
    # the ego drove past it while it stood, beside it: its rear axle abeam of the van's centre
    # is more than half the van's and half the ego's width off the van's line
    abeam = run.steps[(run.steps["x"] - x_van).abs() < 0.5]
    assert len(abeam) and abeam["t"].iloc[0] < stood["t"].iloc[-1]
    assert (abeam["y"] - y_van).abs().min() > 1.8


# random:164 as its run wrote it: the ego waits for r1b2's car pulling out ahead and backs up to
# make room; r1b7's car, pulling out behind while the pose was chosen, stops behind the reversing
# ego and waits for it. The ego stood there with its rear sonar at 0.12 m until the timeout.
BACKED_INTO_A_WAITING_CAR = "random_164"


# lots as the runs of random:SEED wrote them (scenario.toml), for the tests below
LOTS = Path(__file__).resolve().parent / "lots"
# the make-room candidate poses 1 m apart across, as when the runs below were written (fd7bca4)
OLD_ACROSS = tuple(float(a) for a in np.arange(-10.0, 10.01, 1.0))


def _run(lot: str, policy: str):  # type: ignore[no-untyped-def]
    """One real SUMO run of the lot ``lot`` (a file in ``LOTS``) with ``policy``."""
    return run_scenario(load_scenario(str(LOTS / f"{lot}.toml")), RunConfig(seed=0, policy=policy))


def _longest(steps, mask) -> float:  # type: ignore[no-untyped-def]
    """The longest stretch [s] of consecutive steps where ``mask`` holds."""
    runs = (mask != mask.shift()).cumsum()[mask]
    return float(steps[mask].groupby(runs)["t"].agg(lambda t: t.max() - t.min()).max())


def test_a_make_room_manoeuvre_blocked_by_a_car_that_came_since_is_given_up(monkeypatch):
    # the candidate poses 1 m apart across, as when this run was written: with 0.5 m the ego
    # makes room elsewhere and is never blocked (it reaches the goal either way, see below)
    monkeypatch.setattr(makeway, "ACROSS", OLD_ACROSS)
    raw = _run(BACKED_INTO_A_WAITING_CAR, "smooth")
    s = raw.summary
    assert s["outcome"] == "reached_goal", s
    assert s["made_way"] >= 2  # the blocked manoeuvre, then room made again from where it stood
    assert s["min_clearance_m"] > 0.0
    steps = RunResult.from_raw(raw).steps
    # it stood no longer than TRAP_TIME (5 s) plus a control period with its rear to that car
    rear = steps["reason"] == "rear_close"
    assert rear.any() and _longest(steps, rear) <= 6.0  # braking, TRAP_TIME still, a control period


def test_the_lot_of_the_blocked_make_room_manoeuvre_with_todays_candidate_poses():
    raw = _run(BACKED_INTO_A_WAITING_CAR, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary
    assert raw.summary["made_way"] >= 1
    assert raw.summary["min_clearance_m"] > 0.0


def test_making_way_counts_standing_still_on_the_way_to_the_pose():
    way = MakingWay(frozenset({"a"}))
    assert not way.stuck(10.0, True, 5.0)
    assert not way.stuck(14.9, True, 5.0)
    assert way.stuck(15.0, True, 5.0)
    assert not way.stuck(15.1, False, 5.0)  # it moved: the count starts again
    assert not way.stuck(19.0, True, 5.0)
    assert way.stuck(24.0, True, 5.0)


# random:11088 as its run wrote it: the avoider takes the ego past the goal bay round r0b6's car
# pulling out; from a new route the ego would back up, while car_1 drives toward it in the
# aisle's other lane, 3.6 m to its side. That car's bounding circle (2.47 m) reached the path:
# a conflict for its whole approach, 15 s standing still, and the run stalled.
ONCOMING_IN_THE_OTHER_LANE = "random_11088"


def test_a_car_in_the_other_lane_is_no_conflict():
    raw = _run(ONCOMING_IN_THE_OTHER_LANE, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary
    steps = RunResult.from_raw(raw).steps
    # it stood 15 s, waiting for car_1 to pass in the other lane
    assert _longest(steps, steps["v"].abs() < 0.05) < 10.0


# random:7036 as its run wrote it (code a1c9ef3): after making room in the free bay r0b1 the ego
# drives out on a manoeuvre planned 0.15 m from the car in r0b3 (rung 1: 0.1 m margin); the
# tracker's error of 0.1-0.2 m on it ended in a collision with that car at 71.1 s.
TRACKED_INTO_A_PARKED_CAR = "random_7036"


def test_the_lot_where_the_tracker_took_the_car_into_a_parked_one():
    # since the make-room poses 0.5 m apart across the ego makes
    # room elsewhere and reaches the goal; before, the stopping check (now tested on its own in
    # test_stopping_check.py) turned the collision into a stall
    raw = _run(TRACKED_INTO_A_PARKED_CAR, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary
    assert raw.summary["min_clearance_m"] > 0.0


# random:5026 as its run wrote it (code 3ab110d): backing out of the goal's aisle on a new route,
# the ego closed in on car_1, which came along the aisle behind it at 3.7 m/s and yielded. The
# stopping check stood the ego 0.02 m from that car, nearer than its own growth (0.02 m), so the
# check then stopped every new route at once, even one driving away: 12 s still, then the stall.
STOPPED_NEARER_THAN_THE_GROWTH = "random_5026"


def test_the_stopping_check_stands_the_car_before_the_lots_edge():
    # fd7bca4 let the car drive away from car_1; since the make-room poses 0.5 m apart across
    # it no longer gets there: a forward manoeuvre swings the wheels from one lock to the other
    # at 1.6 m/s, the tracker runs 0.4 m wide of the route, and the car drove into the lot's
    # edge. The check now watches the walls too and stands it 0.04 m short. From there no route
    # was found (the planner's smallest margin, 0.05 m, reached off its grid, where no cell
    # could be freed) and the run ended as no_path; since the route checker rings its grid
    # with cells it can free (test_route_checker.py), the car drives away and parks.
    raw = _run(STOPPED_NEARER_THAN_THE_GROWTH, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary  # no_path on 427c323
    assert raw.summary["min_boundary_clearance_m"] > 0.0
    steps = RunResult.from_raw(raw).steps
    guard = steps["reason"] == "guard"
    assert guard.any()
    assert steps.loc[guard, "boundary_clearance"].min() < 0.1  # it stood for the wall


# random:13089 as its run wrote it (code fd7bca4): two cars pulled out ahead of the ego, side by
# side across the aisle; one waits to back out the last metre into the ego's front, the other is
# held because the ego's body reaches 0.5 m into its lane, and car_0 is held behind the ego. No
# pose was out of all three ways, the gap between the two is too narrow to plan through: the ego
# stood 15 s and the run stalled.
HEMMED_IN_BY_THREE_WAITING_CARS = "random_13089"


def test_the_ego_makes_room_for_the_waiting_cars_ahead_when_it_cannot_for_all():
    raw = _run(HEMMED_IN_BY_THREE_WAITING_CARS, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary
    assert raw.summary["made_way"] >= 2  # for the first car out, then for the two ahead
    assert raw.summary["min_clearance_m"] > 0.0


# random:16072 as its run wrote it (code 9f5440d): the ego's route into the goal bay is a
# forward leg, a reverse leg back along it and a forward leg out past both. The progress along
# the route jumped to the last leg while the ego still drove the first, so the reverse leg,
# which ran into r1b3's car (it had pulled out and stood waiting since), was never checked for
# blockers: the ego reversed until the avoider's rear_close stood it 0.12 m from that car.
REVERSED_INTO_A_WAITING_CAR = "random_16072"


def test_the_leg_the_ego_drives_is_the_one_checked_for_blockers():
    raw = _run(REVERSED_INTO_A_WAITING_CAR, "smooth")
    assert raw.summary["outcome"] == "reached_goal", raw.summary
    steps = RunResult.from_raw(raw).steps
    assert not (steps["reason"] == "rear_close").any()  # 46 steps of it on 9f5440d
    assert raw.summary["min_clearance_m"] > 0.3  # 0.12 m on 9f5440d
