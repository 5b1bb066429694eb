"""The transition table and the machine that runs it: every row names behaviours that exist,
every behaviour is reachable and can be left (but the final one), an event with no row is a
fault, and a new behaviour is one class plus rows."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import pytest

from cosim.drivers.behaviours import (
    BEHAVIOURS,
    TRANSITIONS,
    Behaviour,
    BehaviourMachine,
    Step,
    TransitionError,
)
from cosim.drivers.behaviours.drive import braking
from cosim.drivers.behaviours.table import GIVE_UP, START
from cosim.drivers.paper import PaperDriver
from tests.cosim.drivers.conftest import observe, route_pose


def test_every_row_names_behaviours_that_exist() -> None:
    for (source, event), target in TRANSITIONS.items():
        assert source in BEHAVIOURS and target in BEHAVIOURS, (source, event, target)
        assert event and event.isidentifier()


def test_every_behaviour_is_reached_and_only_the_final_one_is_never_left() -> None:
    reached = {START, GIVE_UP} | {t for (s, _), t in TRANSITIONS.items() if s != t}
    assert reached == set(BEHAVIOURS)
    for name, kind in BEHAVIOURS.items():
        leaves = {t for (s, _), t in TRANSITIONS.items() if s == name and t != name}
        assert (not leaves) == kind.final, name
    assert [n for n, k in BEHAVIOURS.items() if k.final] == [GIVE_UP]


def test_an_event_with_no_row_is_a_fault(fresh: Callable[[], PaperDriver]) -> None:
    state = fresh().state
    machine = BehaviourMachine(state)
    obs = observe(state, route_pose(state, 0))
    with pytest.raises(TransitionError, match="'follow' reported event 'teleported'"):
        machine.apply("teleported", obs)
    assert machine.name == "follow"


class _YieldToPedestrian(Behaviour):
    """A behaviour the driver does not have: brakes, and counts its enters and exits."""

    name = "yield"

    def __init__(self) -> None:
        self.entered = self.left = 0

    def enter(self, state, obs):  # type: ignore[no-untyped-def]
        self.entered += 1

    def exit(self, state):  # type: ignore[no-untyped-def]
        self.left += 1

    def act(self, state, obs, point, cte):  # type: ignore[no-untyped-def]
        return Step(braking(state, obs, cte), ("gone",))


def test_a_new_behaviour_is_one_class_and_rows_of_the_table(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    rows = {**TRANSITIONS, ("follow", "pedestrian"): "yield", ("yield", "gone"): "follow"}
    machine = BehaviourMachine(state, rows, {**BEHAVIOURS, "yield": _YieldToPedestrian})
    obs = observe(state, route_pose(state, 0))
    machine.apply("pedestrian", obs)
    assert machine.name == "yield"
    action = machine.step(obs)  # it acts, names itself, and its event moves the driver on
    assert action.record.behaviour == "yield" and action.record.reason == "wait"
    assert machine.name == "follow"
    added = machine.behaviours["yield"]
    assert isinstance(added, _YieldToPedestrian) and (added.entered, added.left) == (1, 1)


def test_a_row_to_the_same_behaviour_keeps_it_without_exit_or_enter(
    fresh: Callable[[], PaperDriver],
) -> None:
    state = fresh().state
    rows = {**TRANSITIONS, ("yield", "again"): "yield", ("follow", "pedestrian"): "yield"}
    machine = BehaviourMachine(state, rows, {**BEHAVIOURS, "yield": _YieldToPedestrian})
    obs = observe(state, route_pose(state, 0))
    machine.apply("pedestrian", obs)
    machine.apply("again", obs)
    added = machine.behaviours["yield"]
    assert isinstance(added, _YieldToPedestrian) and (added.entered, added.left) == (1, 0)


def test_held_steps_keep_the_behaviour_that_acted(fresh: Callable[[], PaperDriver]) -> None:
    driver = fresh()
    state = driver.state
    ego = route_pose(state, 0)
    first = driver.act(observe(state, ego))
    held = driver.act(dataclasses.replace(observe(state, ego, t=0.05), control_tick=False))
    assert first.record.behaviour == held.record.behaviour == "follow"
    assert held.command == first.command and held.record.conflict is False
