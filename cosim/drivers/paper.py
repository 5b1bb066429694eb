"""The paper's driver: harmonic field → path → orientation marks, an NN (or pure-pursuit) tracker,
a Mamdani fuzzy avoider and a supervisor that picks or blends them.

Every controller period it reads the sonar and the other cars from the observation, lets the
tracker and the avoider both compute, predicts whether a moving car gets onto the path ahead, and
lets the supervisor decide (``policy="paper"``: the paper's hard switch; ``"smooth"``: ours, with
hysteresis and blending). With ``smooth`` a hand-back from the avoider to the tracker descends the
same field again from where the avoider left the car. Between controller periods the last command
is held.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from control import (
    Command,
    Decision,
    FuzzyAvoider,
    NNTracker,
    PurePursuit,
    Situation,
    Supervisor,
    SupervisorConfig,
    predict_path_conflict,
)
from control.pursuit import MarkTracker
from cosim.config import RunConfig
from cosim.drivers.base import Action, DriverRecord
from cosim.drivers.plan import Plan, make_plan
from cosim.world.geometry import path_progress
from cosim.world.observation import Context, Observation
from cosim.world.sim import wrap

LOOK_AHEAD_POINTS = 120  # path points (0.25 m apart: 30 m) checked for conflicts
PROGRESS_WINDOW = 80  # path points searched for the ego's progress each step


def make_tracker(name: str) -> MarkTracker:
    """The mark tracker by name: ``"nn"`` (shipped weights) or ``"pure-pursuit"``."""
    return NNTracker.load_default() if name == "nn" else PurePursuit()


class PaperDriver:
    """The paper's stack as one driver (see the module docstring).

    ``policy`` and ``tracker`` default to the run's :class:`RunConfig` values.
    """

    def __init__(self, policy: str | None = None, tracker: str | None = None) -> None:
        self.policy = policy
        self.tracker_name = tracker
        self.timers = {"planner": 0.0, "controllers": 0.0}
        self.plan: Plan | None = None

    def reset(self, context: Context) -> None:
        """Solve the field for this run's lot and goal, and reset the controllers."""
        config = context.config
        if self.policy is not None or self.tracker_name is not None:
            config = replace(
                config,
                policy=self.policy or config.policy,
                tracker=self.tracker_name or config.tracker,
            )
        self.config: RunConfig = config
        self.params = context.vehicle
        self.beam_angles = context.sonar.beam_angles
        self.tracker = make_tracker(config.tracker)
        self.tracker.reset()
        self.avoider = FuzzyAvoider.default(max_speed=config.fc_max_speed)
        self.supervisor = Supervisor(
            SupervisorConfig(policy="paper" if config.policy == "paper" else "smooth")
        )
        self.supervisor.reset()
        self.timers = {"planner": 0.0, "controllers": 0.0}
        self.plan = make_plan(context.geometry, context.scenario, context.parked, config)
        self.timers["planner"] += self.plan.seconds
        self._progress = 0
        self._action = Action(Command(0.0, 0.0))  # replaced at the first controller tick

    @property
    def path(self) -> np.ndarray:
        """(k, 2) the current drivable path [m]."""
        return self._plan.path

    @property
    def marks(self) -> np.ndarray:
        """(m, 3) the current orientation marks."""
        return self._plan.marks

    @property
    def _plan(self) -> Plan:
        if self.plan is None:
            raise RuntimeError("PaperDriver.reset(context) must be called before it drives")
        return self.plan

    def act(self, obs: Observation) -> Action:
        """The command for this step: new at a controller tick, else the last one held."""
        t_c = time.perf_counter()
        s = obs.ego
        point = np.array([s.x, s.y])
        self._progress, cte = path_progress(self.path, point, self._progress, PROGRESS_WINDOW)
        last = self._action
        if obs.control_tick:
            self._action = self._decide(obs, point, cte)
        else:  # held between controller ticks; no conflict is predicted in these steps
            record = replace(last.record, cross_track_error=cte, conflict=False)
            self._action = replace(last, record=record)
        self.timers["controllers"] += time.perf_counter() - t_c
        return self._action

    def _decide(self, obs: Observation, point: np.ndarray, cte: float) -> Action:
        plan, s, cfg = self._plan, obs.ego, self.config
        nn_cmd, mark_index, _done = self.tracker.command(s, plan.marks)
        mark = plan.marks[min(mark_index, len(plan.marks) - 1)]
        rel = mark[:2] - point
        bearing = wrap(math.atan2(rel[1], rel[0]) - s.psi)
        fc_cmd, fired = self.avoider.command(obs.sonar, self.beam_angles, bearing, s.v)
        conflict = self._conflict(obs, point)
        in_reach = bool(np.linalg.norm(rel) <= cfg.mark_reach and abs(bearing) <= cfg.mark_fov)
        situation = Situation(
            t=obs.t,
            conflict=conflict,
            nearest_range=float(obs.sonar_cars.min()),
            marks_in_reach=in_reach,
            cross_track_error=cte,
        )
        was = self.supervisor.target
        cmd, decision = self.supervisor.step(situation, nn_cmd, fc_cmd, cfg.control_period)
        if was == "FC" and self.supervisor.target == "NN" and cfg.replans:
            self._replan(s.x, s.y)
        record = _record(decision, mark_index, cte, conflict, nn_cmd, fc_cmd, fired)
        return Action(cmd, record)

    def _conflict(self, obs: Observation, point: np.ndarray) -> bool:
        """Whether a moving car (not one following the ego) gets onto the path ahead."""
        cars, s = obs.others, obs.ego
        ahead = self.path[self._progress : self._progress + LOOK_AHEAD_POINTS]
        # a car behind the ego driving the same way is a follower: it yields to the ego (see
        # cosim.world.traffic), the ego does not avoid it
        heading = np.array([math.cos(s.psi), math.sin(s.psi)])
        follower = ((cars.centres - point) @ heading < 0.0) & (cars.velocities @ heading > 0.0)
        watched = cars.moving & ~follower
        if not watched.any() or len(ahead) <= 1:
            return False
        radius = 0.5 * np.hypot(cars.lengths[watched], cars.widths[watched])
        flags = predict_path_conflict(
            ahead,
            s,
            self.params,
            cars.centres[watched],
            cars.velocities[watched],
            radius,
            self.config.horizon,
            self.config.control_period,
        )
        return bool(np.any(flags))

    def _replan(self, x: float, y: float) -> None:
        """The avoider left the path: descend the same field again from here."""
        t_p = time.perf_counter()
        if self._plan.replan((x, y)):
            self._progress = 0
        spent = time.perf_counter() - t_p
        self.timers["planner"] += spent
        self.timers["controllers"] -= spent  # counted once, as planner time

    def summary(self) -> dict[str, Any]:
        """Planner entries of the run summary."""
        plan = self._plan
        return {
            "planner_method": plan.field.method,
            "planner_seconds": plan.seconds,
            "planner_iterations": int(plan.field.iterations),
            "replans": plan.replans,
            "entry_manoeuvre": bool(plan.info.get("entry_manoeuvre", False)),
            "entry_clearance_m": plan.info.get("entry_clearance_m"),
            "path_length_m": float(np.linalg.norm(np.diff(plan.path, axis=0), axis=1).sum()),
            "marks": len(plan.marks),
        }


def _record(
    decision: Decision,
    mark_index: int,
    cte: float,
    conflict: bool,
    nn_cmd: Command,
    fc_cmd: Command,
    fired: bool,
) -> DriverRecord:
    return DriverRecord(
        mode=decision.mode,
        blend=decision.blend,
        reason=decision.reason,
        mark_index=mark_index,
        cross_track_error=cte,
        conflict=conflict,
        nn_steer=nn_cmd.steer,
        nn_accel=nn_cmd.accel,
        fc_steer=fc_cmd.steer,
        fc_accel=fc_cmd.accel,
        fc_fired=fired,
    )
