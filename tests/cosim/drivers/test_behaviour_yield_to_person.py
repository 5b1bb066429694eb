"""``yield_to_person`` on hand-built observations of e1's empty lot (no simulation): a person in
the ego's way hands over before anything acts, with a clearance that grows with the ego's
speed; a person is never a blocker of ``wait``; the ego drives on once no one has been in the
way ``PERSON_GONE``, and creeps round a person who stands in the way ``PERSON_WAIT``."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from control import VehicleState
from cosim.drivers.behaviours.drive import STOP_SPEED
from cosim.drivers.behaviours.follow import Follow
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.yield_to_person import (
    PERSON_CLEAR,
    PERSON_GONE,
    PERSON_SPEED,
    PERSON_WAIT,
    REACTION,
    YieldToPerson,
    people_in_way,
    person_clearance,
)
from cosim.drivers.paper import PaperDriver
from cosim.world.adapter import rectangles
from cosim.world.observation import OtherCars
from tests.cosim.drivers.conftest import ahead_on_route, cars, observe, route_pose

SIZE = 0.5  # [m] a person's square body


def person(state: DriverState, metres: float, gap: float, speed: float = 0.0) -> OtherCars:
    """A person ``metres`` along the route, ``gap`` [m] from the side of the ego's body there
    (negative: inside it), walking at ``speed`` [m/s] along the route."""
    x, y, psi = ahead_on_route(state, metres)
    p = state.params
    side = 0.5 * p.width + 0.5 * SIZE + gap  # [m] centre to the route's centre line
    cx = x + p.rear_to_centre * math.cos(psi) - side * math.sin(psi)
    cy = y + p.rear_to_centre * math.sin(psi) + side * math.cos(psi)
    base = cars(("ped_0", cx, cy, psi, speed, False))
    centres, headings = base.centres, base.headings
    size = np.full(1, SIZE)
    return dataclasses.replace(
        base,
        lengths=size,
        widths=size,
        rects=rectangles(centres, headings, size, size).reshape(1, 4, 2),
        kinds=np.array(["person"], dtype=object),
    )


def test_the_clearance_grows_with_speed_by_a_walk_in_the_reaction_time() -> None:
    assert person_clearance(0.0) == PERSON_CLEAR
    assert math.isclose(person_clearance(0.5), PERSON_CLEAR + 0.5 * REACTION)
    assert math.isclose(person_clearance(3.0), PERSON_CLEAR + PERSON_SPEED * REACTION)
    assert person_clearance(-3.0) == person_clearance(3.0)  # reversing as forwards


def test_a_person_beside_the_route_is_in_the_way_of_a_moving_ego_only(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    standing = route_pose(state, 0)
    moving = dataclasses.replace(standing, v=2.0)
    beside = person(state, 3.0, gap=0.75)  # [m] more than 0.5, less than 1.0
    assert people_in_way(state, observe(state, standing, others=beside)) == frozenset()
    assert Follow().watch(state, observe(state, standing, others=beside)).now is None
    assert people_in_way(state, observe(state, moving, others=beside)) == {"ped_0"}
    seen = Follow().watch(state, observe(state, moving, others=beside))
    assert seen.now == "person" and "ped_0" in state.avoided
    assert state.avoided["ped_0"] == "person"
    far = person(state, 3.0, gap=1.2)
    assert Follow().watch(state, observe(state, moving, others=far)).now is None


def test_a_person_on_the_route_is_no_blocker_of_wait_but_yielded_to(
    fresh: Callable[[], PaperDriver],
) -> None:
    driver = fresh()
    state = driver.state
    ego = route_pose(state, 0)
    on_route = person(state, 4.0, gap=-1.0)
    action = driver.act(observe(state, ego, others=on_route))
    assert action.record.behaviour == "yield_to_person" and driver.behaviour == "yield_to_person"
    assert action.command.accel == -state.params.max_decel and state.blockers == frozenset()
    # the person walks off: the ego drives on PERSON_GONE later, not before
    t = 0.1
    while t < PERSON_GONE:
        assert driver.act(observe(state, ego, t=t)).record.behaviour == "yield_to_person"
        t = round(t + 0.1, 6)
    back = driver.act(observe(state, ego, t=round(t + 0.1, 6)))
    assert back.record.behaviour == "follow" and driver.behaviour == "follow"


def test_the_ego_creeps_round_a_person_standing_in_the_way(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    standing = person(state, 5.0, gap=-0.3)  # on the route's edge: room to pass
    behaviour = YieldToPerson()
    behaviour.enter(state, observe(state, ego))
    plan = state.plan
    steps = np.arange(0.0, PERSON_WAIT + 0.05, 0.1)
    for t in steps[:-1]:
        obs = observe(state, ego, t=float(t), others=standing)
        assert behaviour.watch(state, obs).now is None
        step = behaviour.act(state, obs, np.array([ego.x, ego.y]), 0.0)
        assert step.events == () and state.plan is plan
    obs = observe(state, ego, t=float(steps[-1]), others=standing)
    step = behaviour.act(state, obs, np.array([ego.x, ego.y]), 0.0)
    assert step.events == ("creep",) and state.plan is not plan
    assert state.planned_around == {"ped_0"}
    # on the new route the standing person keeps PERSON_CLEAR and is not in the way
    assert people_in_way(state, observe(state, route_pose(state, 0), others=standing)) == set()


def test_the_creep_clock_runs_only_while_the_ego_and_the_person_stand(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    rolling = VehicleState(ego.x, ego.y, ego.psi, 2 * STOP_SPEED)
    for who, p in ((rolling, person(state, 5.0, -0.3)), (ego, person(state, 5.0, -1.0, 0.5))):
        behaviour = YieldToPerson()
        behaviour.enter(state, observe(state, who))
        plan = state.plan
        for t in np.arange(0.0, 2 * PERSON_WAIT, 0.1):
            obs = observe(state, who, t=float(t), others=p)
            assert behaviour.act(state, obs, np.zeros(2), 0.0).events == ()
        assert state.plan is plan and behaviour.still_since is None


def test_make_room_stands_on_its_way_for_a_person_in_the_way(
    fresh: Callable[[], PaperDriver],
) -> None:
    from cosim.drivers.behaviours.make_room import MakeRoom

    state = fresh().state
    ego = route_pose(state, 0)
    room = MakeRoom()
    room.enter(state, observe(state, ego))
    obs = observe(state, ego, others=person(state, 3.0, gap=-1.0))
    step = room.act(state, obs, np.array([ego.x, ego.y]), 0.0)
    assert step.events == () and step.action.command.accel == -state.params.max_decel
    assert step.action.record.reason == "wait"
    clear = room.act(state, observe(state, ego, t=0.1), np.array([ego.x, ego.y]), 0.0)
    assert clear.action.record.reason != "wait"  # no one in the way: it drives
