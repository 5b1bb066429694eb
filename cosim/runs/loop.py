"""One co-simulation as a short loop: reset the world, reset the driver, step until an end event.

    sim.reset() → driver.reset(sim.context) → [driver.act(obs) → record → sim.step(command)]*

The world (:class:`cosim.world.ParkingSim`) owns SUMO, the sensors and the end conditions; the
driver (by default the paper's stack, :class:`cosim.drivers.PaperDriver`) only sees observations;
the :class:`Recorder` keeps the step log that becomes ``steps.parquet``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.config import RunConfig
from cosim.drivers.base import Driver
from cosim.drivers.paper import PaperDriver
from cosim.runs.recorder import Recorder
from cosim.world.observation import Events
from cosim.world.sim import ParkingSim
from sumo_net import BuiltScenario, Scenario


@dataclass
class RawRun:
    """Records of one run before they become DataFrames (see :mod:`cosim.runs.result`)."""

    scenario: Scenario
    config: RunConfig
    built: BuiltScenario
    driver: Driver
    path: np.ndarray  # (k, 2) the driver's final path [m] (empty if it plans none)
    marks: np.ndarray  # (m, 3+) its final orientation marks (empty if none)
    steps: list[tuple]
    tracks: list[tuple]
    summary: dict[str, Any]


def run_scenario(
    scenario: Scenario,
    config: RunConfig | None = None,
    work_dir: Path | None = None,
    driver: Driver | None = None,
) -> RawRun:
    """Run one co-simulation of ``scenario`` with ``driver`` (default: :class:`PaperDriver`).

    SUMO files go to ``work_dir`` (a temporary folder if None).
    """
    config = config or RunConfig()
    driver = driver if driver is not None else PaperDriver()
    wall0 = time.perf_counter()
    recorder = Recorder()
    with ParkingSim(scenario, config, work_dir) as sim:
        config = sim.config  # with the scenario's own vehicle
        obs = sim.reset(seed=config.seed)
        driver.reset(sim.context)
        events = sim.events
        while True:
            action = driver.act(obs)
            recorder.record(obs, action)
            if events.terminated or events.stalled:
                break
            obs, events = sim.step(action.command, gear=action.gear, give_up=action.give_up)
            if events.timeout:  # the step that reached the timeout is not logged
                break
        built, world_timers = sim.built_scenario, dict(sim.timers)
        goals = [[g.x, g.y, g.psi] for g in sim.context.goals]
        world = sim.summary()  # collision kind, goal taken, waits for the ego
    summary = _summary(scenario, config, driver, recorder, events, world_timers, wall0)
    summary.update(world)
    summary["goal_poses"] = goals
    path = getattr(driver, "path", np.zeros((0, 2)))
    marks = getattr(driver, "marks", np.zeros((0, 3)))
    return RawRun(
        scenario, config, built, driver, path, marks, recorder.steps, recorder.tracks, summary
    )


def _summary(
    scenario: Scenario,
    config: RunConfig,
    driver: Driver,
    recorder: Recorder,
    events: Events,
    world_timers: dict[str, float],
    wall0: float,
) -> dict[str, Any]:
    """The run's summary: identity, the recorder's aggregates, the driver's entries, timings."""
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": config.seed,
        "policy": config.policy,
        "tracker": config.tracker,
        "driver": type(driver).__name__,
        **recorder.summary(events, config.step_length),
    }
    summary["wall_time_s"] = time.perf_counter() - wall0
    extra = getattr(driver, "summary", None)
    if callable(extra):
        summary.update(extra())
    summary.update(
        {
            "goal_bay": scenario.goal_bay,
            "step_length_s": config.step_length,
            "control_period_s": config.control_period,
            "vehicle_m": {
                name: getattr(config.vehicle, name)
                for name in ("wheelbase", "front_overhang", "rear_overhang", "width")
            },
        }
    )
    timers = {**world_timers, **getattr(driver, "timers", {})}
    summary["timing_s"] = {name: round(v, 4) for name, v in timers.items()}
    # the rest: loading the tracker's weights, the summary itself, SUMO's close
    summary["timing_s"]["other"] = round(summary["wall_time_s"] - sum(timers.values()), 4)
    return summary
