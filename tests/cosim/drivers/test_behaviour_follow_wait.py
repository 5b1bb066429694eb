"""``follow`` and ``wait`` on hand-built observations of e1's empty lot (no simulation): a car
that is not parked across the route ahead hands over to ``wait`` before anything acts; the wait's
clock runs only while everything stands, and after ``BLOCK_WAIT`` the route goes round the car;
a free route hands back to ``follow``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from control import VehicleState
from cosim.drivers.behaviours.follow import Follow
from cosim.drivers.behaviours.wait import BLOCK_WAIT, Wait
from cosim.drivers.behaviours.watch import BLOCK_CLEAR
from cosim.drivers.paper import PaperDriver
from tests.cosim.drivers.conftest import ahead_on_route, cars, observe, route_pose


def _van(state, metres: float, speed: float = 0.0, across: bool = True):  # type: ignore[no-untyped-def]
    """A van that is not parked ``metres`` along the route, across it (or along it)."""
    x, y, psi = ahead_on_route(state, metres)
    return cars(("van", x, y, psi + (np.pi / 2 if across else 0.0), speed, False))


def test_follow_watches_a_clear_route_and_hands_over_for_a_van_across_it(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    assert Follow().watch(state, observe(state, ego)).now is None
    seen = Follow().watch(state, observe(state, ego, t=0.1, others=_van(state, 6.0)))
    assert seen.now == "blocked" and state.blockers == {"van"}


def test_a_parked_car_or_one_driving_on_along_the_route_is_no_blocker(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    x, y, psi = ahead_on_route(state, 6.0)
    parked = cars(("bay_car", x, y, psi, 0.0, True))
    assert Follow().watch(state, observe(state, ego, others=parked)).now is None
    leader = _van(state, 8.0, speed=2.0, across=False)
    assert Follow().watch(state, observe(state, ego, others=leader)).now is None


def test_the_machine_names_the_behaviour_that_acted(fresh: Callable[[], PaperDriver]) -> None:
    driver = fresh()
    state = driver.state
    ego = route_pose(state, 0)
    first = driver.act(observe(state, ego))
    assert first.record.behaviour == "follow" and first.record.mode == "NN"
    blocked = driver.act(observe(state, ego, t=0.1, others=_van(state, 6.0)))
    assert blocked.record.behaviour == "wait" and driver.behaviour == "wait"
    assert blocked.record.reason == "wait" and blocked.command.accel == -state.params.max_decel
    # the hysteresis holds the wait BLOCK_CLEAR after the van has gone, then follow drives
    assert driver.act(observe(state, ego, t=0.2)).record.behaviour == "wait"
    back = driver.act(observe(state, ego, t=0.2 + BLOCK_CLEAR))
    assert back.record.behaviour == "follow" and driver.behaviour == "follow"


def test_the_wait_plans_round_a_van_after_everything_stood_block_wait(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    van = _van(state, 6.0, across=False)  # stopped in the lane: room beside it
    wait = Wait()
    wait.enter(state, observe(state, ego))
    plan = state.plan
    steps = np.arange(0.0, BLOCK_WAIT + 0.05, 0.1)
    for t in steps[:-1]:
        obs = observe(state, ego, t=float(t), others=van)
        wait.watch(state, obs)
        step = wait.act(state, obs, np.array([ego.x, ego.y]), 0.0)
        assert step.events == () and state.plan is plan
        assert step.action.command.accel == -state.params.max_decel
    obs = observe(state, ego, t=float(steps[-1]), others=van)
    wait.watch(state, obs)
    step = wait.act(state, obs, np.array([ego.x, ego.y]), 0.0)
    assert step.events == ()  # the van does not wait for the ego: round it, not out of its way
    assert state.plan is not plan and state.planned_around == {"van"}
    assert state.plan.replans == plan.replans + 1


def test_the_wait_clock_runs_only_while_the_ego_and_the_blockers_stand(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    rolling = VehicleState(ego.x, ego.y, ego.psi, 0.5)
    creeping = _van(state, 6.0, speed=0.5)
    for who, van in ((rolling, _van(state, 6.0)), (ego, creeping)):
        wait = Wait()
        wait.enter(state, observe(state, who))
        plan = state.plan
        state.blockers = frozenset({"van"})
        for t in np.arange(0.0, 2 * BLOCK_WAIT, 0.1):
            step = wait.act(state, observe(state, who, t=float(t), others=van), np.zeros(2), 0.0)
            assert step.events == ()
        assert state.plan is plan and wait.still_since is None


def test_the_wait_makes_room_for_a_van_that_waits_for_the_ego(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    van = _van(state, 6.0)
    # the van will drive along the route, back past the ego: the way it takes once the ego is out
    way = van.rects + np.array([-3.0, 0.0])
    wait = Wait()
    wait.enter(state, observe(state, ego))
    events: tuple[str, ...] = ()
    for t in np.arange(0.0, BLOCK_WAIT + 0.15, 0.1):
        obs = observe(state, ego, t=float(t), others=van, yielding={"van": way})
        wait.watch(state, obs)
        events += wait.act(state, obs, np.array([ego.x, ego.y]), 0.0).events
    assert events == ("room",)
    assert state.room_for == {"van"} and state.make_ways == 1
    assert state.plan.current.in_manoeuvre.all()  # the manoeuvre to the pose out of its way
