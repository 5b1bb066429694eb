"""The paper's driver: harmonic field → path → orientation marks, an NN (or pure-pursuit) tracker,
a Mamdani fuzzy avoider and a supervisor that picks or blends them.

The route is a car's (see :mod:`cosim.drivers.plan`): the field's path where the car fits, and
manoeuvres with reverse stretches where it does not. What the driver does with it is a set of
named behaviours (:mod:`cosim.drivers.behaviours`): follow the route, wait for a car across it,
make room for cars that wait for the ego, stand where the stopping check stopped the car, give up
where no drivable route is left; one transition table says which event moves the driver from
which behaviour to which (``docs/behaviours.md`` draws it). This module builds the controllers,
the plan and the shared state for a run and hands every step to the behaviours.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from control import (
    FuzzyAvoider,
    NNTracker,
    PurePursuit,
    Supervisor,
    SupervisorConfig,
    VehicleParams,
)
from control.pursuit import MarkTracker
from cosim.drivers.base import Action
from cosim.drivers.behaviours import BehaviourMachine, DriverState
from cosim.drivers.plan import Plan, car_shape, make_plan
from cosim.drivers.refresh import FieldRefresher
from cosim.world.observation import Context, Observation
from cosim.world.sim import wall_segments


def make_tracker(name: str, params: VehicleParams) -> MarkTracker:
    """The mark tracker by name for the car ``params``: ``"nn"`` (shipped weights) or
    ``"pure-pursuit"``."""
    if name == "nn":
        return NNTracker.load_default(params=params)
    return PurePursuit(params=params)


class PaperDriver:
    """The paper's stack as one driver (see the module docstring).

    ``policy`` and ``tracker`` default to the run's :class:`RunConfig` values.
    """

    def __init__(self, policy: str | None = None, tracker: str | None = None) -> None:
        self.policy = policy
        self.tracker_name = tracker
        self.timers = {"planner": 0.0, "controllers": 0.0}
        self._state: DriverState | None = None
        self._machine: BehaviourMachine | None = None

    def reset(self, context: Context) -> None:
        """Solve the field for this run's lot and goal, and reset the controllers."""
        config = context.config
        if self.policy is not None or self.tracker_name is not None:
            config = replace(
                config,
                policy=self.policy or config.policy,
                tracker=self.tracker_name or config.tracker,
            )
        tracker = make_tracker(config.tracker, context.vehicle)
        tracker.reset()
        supervisor = Supervisor(
            SupervisorConfig(policy="paper" if config.policy == "paper" else "smooth")
        )
        supervisor.reset()
        plan = make_plan(context.geometry, context.scenario, context.parked, config)
        refresher = None
        if config.policy == "replan":
            refresher = FieldRefresher(config, plan.grid.occupied.size)
        state = DriverState(
            config=config,
            context=context,
            params=context.vehicle,
            beam_angles=context.sonar.beam_angles,
            tracker=tracker,
            avoider=FuzzyAvoider.default(max_speed=config.fc_max_speed),
            supervisor=supervisor,
            plan=plan,
            base_field=plan.field,
            refresher=refresher,
            walls=wall_segments(context.geometry),
            car=car_shape(config),
            give_up=plan.failure,
        )
        state.timers["planner"] += plan.seconds
        self.timers = state.timers
        self._state = state
        self._machine = BehaviourMachine(state)

    @property
    def state(self) -> DriverState:
        """What the behaviours share (:class:`DriverState`)."""
        if self._state is None:
            raise RuntimeError("PaperDriver.reset(context) must be called before it drives")
        return self._state

    @property
    def plan(self) -> Plan | None:
        """The run's plan (None before ``reset``)."""
        return self._state.plan if self._state is not None else None

    @property
    def behaviour(self) -> str:
        """The name of the acting behaviour."""
        if self._machine is None:
            raise RuntimeError("PaperDriver.reset(context) must be called before it drives")
        return self._machine.name

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the current drivable path [m]."""
        return self.state.plan.path

    @property
    def marks(self) -> np.ndarray:
        """(m, 3) the current orientation marks."""
        return self.state.plan.marks

    def act(self, obs: Observation) -> Action:
        """The command for this step: new at a controller tick, else the last one held."""
        state = self.state
        if self._machine is None:
            raise RuntimeError("PaperDriver.reset(context) must be called before it drives")
        t_c = time.perf_counter()
        action = self._machine.step(obs)
        state.timers["controllers"] += time.perf_counter() - t_c
        return action

    def summary(self) -> dict[str, Any]:
        """Planner entries of the run summary."""
        state = self.state
        plan = state.plan
        route = plan.route
        return {
            **plan.summary(),
            "manoeuvre_seconds": route.manoeuvre_seconds if route is not None else 0.0,
            "corrections": state.corrections,
            "made_way": state.make_ways,
            # the road users the ego had to avoid: all, and the people among them
            "users_avoided": len(state.avoided),
            "people_avoided": sum(1 for k in state.avoided.values() if k == "person"),
            "no_path_detail": state.give_up,
            **(state.refresher.summary() if state.refresher is not None else {}),
        }
