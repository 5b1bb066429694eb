"""``stand``, ``make_room``, ``give_up`` and the standstill watch on hand-built observations of
e1's empty lot (no simulation)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from control import VehicleState, footprint
from cosim.drivers.behaviours import BehaviourMachine
from cosim.drivers.behaviours.drive import GUARD_GROW
from cosim.drivers.behaviours.give_up import GIVE_UP_BRAKE, GiveUp
from cosim.drivers.behaviours.make_room import MakeRoom
from cosim.drivers.behaviours.stand import Stand
from cosim.drivers.behaviours.watch import MAX_CORRECTIONS, TRAP_TIME, watch_standstill
from cosim.drivers.paper import PaperDriver
from cosim.world.geometry import polygon_distances
from tests.cosim.drivers.conftest import cars, observe, route_pose


def _car_just_ahead(state, ego: VehicleState, gap: float):  # type: ignore[no-untyped-def]
    """A parked car in line ``gap`` [m] beyond the ego's front bumper."""
    d = state.params.rear_to_front + gap + 2.25
    return cars(("near", ego.x + d * math.cos(ego.psi), ego.y + d * math.sin(ego.psi), ego.psi,
                 0.0, True))  # fmt: skip


def _measured(state, obs):  # type: ignore[no-untyped-def]
    """``obs`` with its car clearance measured as the world measures it."""
    body = footprint(obs.ego, state.params)
    gap = float(polygon_distances(body, obs.others.rects).min())
    return dataclasses.replace(obs, clearance=gap)


def test_the_stopping_check_moves_follow_to_stand_until_the_route_is_replaced(
    fresh: Callable[[], PaperDriver],
) -> None:
    driver = fresh()
    state = driver.state
    ego = route_pose(state, 0)
    near = _car_just_ahead(state, ego, 0.5 * GUARD_GROW)
    first = driver.act(_measured(state, observe(state, ego, others=near)))
    assert first.record.behaviour == "follow" and first.record.reason == "guard"
    assert first.command.accel == -state.params.max_decel and driver.behaviour == "stand"
    # standing: every period brakes on this route, even once the car is gone
    again = driver.act(observe(state, ego, t=0.1))
    assert again.record.behaviour == "stand" and again.record.reason == "guard"
    assert state.guarded is state.plan.current
    assert state.plan.replan((ego.x, ego.y, ego.psi))  # a new route from where it stands
    assert Stand().watch(state, observe(state, ego, t=0.2)).now == "new_route"
    assert driver.act(observe(state, ego, t=0.3)).record.behaviour == "follow"


def test_the_standstill_watch_corrects_then_gives_up_after_max_corrections(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    events = []
    for t in np.arange(0.0, (MAX_CORRECTIONS + 1) * (TRAP_TIME + 0.1) + 0.05, 0.1):
        events.append(watch_standstill(state, observe(state, ego, t=float(t))))
    fired = [e for e in events if e is not None]
    assert fired == ["standstill"] * MAX_CORRECTIONS + ["no_route"]
    assert state.corrections == MAX_CORRECTIONS + 1
    assert state.give_up is not None and f"after {MAX_CORRECTIONS} corrections" in state.give_up


def test_standing_while_waiting_for_a_car_is_no_standstill(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    state.action = dataclasses.replace(
        state.action, record=dataclasses.replace(state.action.record, conflict=True)
    )
    for t in np.arange(0.0, 2 * TRAP_TIME, 0.1):
        assert watch_standstill(state, observe(state, ego, t=float(t))) is None
    assert state.corrections == 0


def test_make_room_gives_the_pose_up_when_it_stands_on_the_way(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    ego = route_pose(state, 0)
    state.room_for = frozenset({"van"})
    room = MakeRoom()
    room.enter(state, observe(state, ego))
    assert room.way.cars == {"van"}
    events: list[str] = []
    for t in np.arange(0.0, TRAP_TIME + 0.15, 0.1):
        obs = observe(state, ego, t=float(t))
        events += room.act(state, obs, np.array([ego.x, ego.y]), 0.0).events
        state.action = dataclasses.replace(
            state.action, record=dataclasses.replace(state.action.record, conflict=False)
        )
    # nobody waits for the ego now: no room to make again, a route to the goal instead
    assert events[0] == "stuck"


def test_make_room_waits_at_the_pose_then_plans_on(fresh: Callable[[], PaperDriver]) -> None:
    state = fresh().state
    marks = state.plan.marks
    x, y, psi = (float(v) for v in marks[-1][:3])
    at_pose = VehicleState(x, y, psi)
    for mark in marks:  # the tracker stood at every mark in turn: the manoeuvre is done
        state.tracker.command(VehicleState(*(float(v) for v in mark[:3])), marks)
    assert state.tracker.done
    state.room_for = frozenset({"van"})
    room = MakeRoom()
    room.enter(state, observe(state, at_pose))
    point = np.array([x, y])
    first = room.act(state, observe(state, at_pose, t=0.0, yielding={"van": np.zeros((1, 4, 2))}),
                     point, 0.0)  # fmt: skip
    assert first.events == () and first.action.record.reason == "wait"
    # the van has gone (it neither waits nor stands near): after makeway.WAIT_MIN, plan on
    waited = [room.act(state, observe(state, at_pose, t=t), point, 0.0) for t in (0.5, 1.0)]
    assert waited[0].events == ()
    assert waited[1].events[0] == "room_made"


def test_give_up_brakes_says_why_and_is_final(fresh: Callable[[], PaperDriver]) -> None:
    state = fresh().state
    state.give_up = "no drivable route from where the car stands"
    machine = BehaviourMachine(state)
    assert machine.name == "give_up" and GiveUp.final
    ego = route_pose(state, 0)
    held = dataclasses.replace(observe(state, ego, t=0.05), control_tick=False)
    for obs in (observe(state, ego), held):  # in every step, tick or not
        action = machine.step(obs)
        assert action.command.accel == -GIVE_UP_BRAKE and action.give_up == state.give_up
        assert action.record.behaviour == "give_up"
    machine.apply("room", observe(state, ego))  # no row needed: nothing leaves it
    assert machine.name == "give_up"
