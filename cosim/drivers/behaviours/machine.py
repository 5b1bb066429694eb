"""The machine that runs the behaviours: one acting behaviour, moved along the transition table
(:mod:`cosim.drivers.behaviours.table`) by the events the behaviours report.

Every SUMO step it updates the ego's progress along the route. At a controller tick the acting
behaviour watches (an event there hands over at once), then acts; the events of that period move
the driver along the table, the new behaviour acting from the next tick. Between ticks the last
action is held. A final behaviour (give up) acts in every step. Every action's record names the
behaviour that acted.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cosim.drivers.base import Action
from cosim.drivers.behaviours.base import Behaviour
from cosim.drivers.behaviours.state import DriverState
from cosim.drivers.behaviours.table import BEHAVIOURS, GIVE_UP, START, TRANSITIONS
from cosim.world.geometry import path_progress
from cosim.world.observation import Observation

PROGRESS_WINDOW = 80  # path points searched for the ego's progress each step


class TransitionError(RuntimeError):
    """A behaviour reported an event the transition table has no row for: a driver fault."""


class BehaviourMachine:
    """The acting behaviour of one run, and the table that moves it (see the module docstring).
    ``transitions`` defaults to the driver's table."""

    def __init__(
        self,
        state: DriverState,
        transitions: dict[tuple[str, str], str] | None = None,
        behaviours: dict[str, type[Behaviour]] | None = None,
    ) -> None:
        self.state = state
        self.transitions = TRANSITIONS if transitions is None else transitions
        kinds = BEHAVIOURS if behaviours is None else behaviours
        self.behaviours = {name: kind() for name, kind in kinds.items()}
        self.current = self.behaviours[START if state.give_up is None else GIVE_UP]

    @property
    def name(self) -> str:
        """The acting behaviour's name."""
        return self.current.name

    def step(self, obs: Observation) -> Action:
        """The action for this SUMO step (see the module docstring)."""
        state = self.state
        if self.current.final:
            return self._named(self.current.act(state, obs, np.zeros(2), 0.0).action)
        s = obs.ego
        point = np.array([s.x, s.y])
        start, left = leg_window(state)
        path = state.plan.path
        state.progress, cte = path_progress(path, point, start, min(PROGRESS_WINDOW, left))
        if not obs.control_tick:  # held; no conflict is predicted in these steps
            last = state.action
            state.action = replace(
                last, record=replace(last.record, cross_track_error=cte, conflict=False)
            )
            return state.action
        seen = self.current.watch(state, obs)
        if seen.now is not None:
            self.apply(seen.now, obs)
        acting = self.current
        step = acting.act(state, obs, point, cte)
        for event in (*seen.later, *step.events):
            self.apply(event, obs)
        action = step.action
        state.action = replace(action, record=replace(action.record, behaviour=acting.name))
        return state.action

    def apply(self, event: str, obs: Observation) -> None:
        """Move along the table on ``event`` (nothing once the acting behaviour is final)."""
        if self.current.final:
            return
        key = (self.current.name, event)
        if key not in self.transitions:
            raise TransitionError(
                f"behaviour {key[0]!r} reported event {key[1]!r}, which the transition table "
                "has no row for: add the row to cosim/drivers/behaviours/table.py"
            )
        target = self.behaviours[self.transitions[key]]
        if target is not self.current:
            self.current.exit(self.state)
            self.current = target
            target.enter(self.state, obs)

    def _named(self, action: Action) -> Action:
        self.state.action = replace(action, record=replace(action.record, behaviour=self.name))
        return self.state.action


def leg_window(state: DriverState) -> tuple[int, int]:
    """Where to look for the ego's progress: (the first route pose, the number of poses from
    there to the end of the leg the tracker drives), from :attr:`DriverState.progress` on.

    The legs of a multi-point manoeuvre lie over one another (a forward leg, a reverse one back
    along it, a forward one out past both), so the nearest pose ahead can lie on a later leg;
    the search stays on the leg the tracker drives
    (``test_the_leg_the_ego_drives_is_the_one_checked_for_blockers``). Each leg of the route's
    poses is the run of one gear, as the tracker's segments are runs of the marks' gear; where
    the tracker does not track this route's marks yet, or their counts differ, the whole
    route."""
    plan, tracker, progress = state.plan, state.tracker, state.progress
    n = len(plan.path)
    if (
        n == 0
        or not tracker.follows(plan.marks)
        or len(plan.current.leg_starts) != tracker.segment_count
    ):
        return progress, max(n - progress, 1)
    starts, k = plan.current.leg_starts, tracker.segment_index
    start = max(progress, int(starts[k]) - 1)  # from the cusp the leg starts at
    last = int(starts[k + 1]) - 1 if k + 1 < len(starts) else n - 1  # the cusp it ends at
    return start, max(last + 1 - start, 1)
