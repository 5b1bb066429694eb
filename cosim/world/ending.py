"""The end conditions of a run: goal, collision, no path, goal taken, stall and timeout."""

from __future__ import annotations

import math

import numpy as np

from cosim.config import RunConfig
from cosim.world.observation import Events, OtherCars
from sumo_net import Pose, Scenario


def goal_tolerances(config: RunConfig, scenario: Scenario) -> tuple[float, float]:
    """Position [m] and heading [rad] tolerances of the goal check: a bay's, or a goal pose's
    (tighter: a free area's goal is a pose, as in the parking benchmarks)."""
    if scenario.goal is not None:
        return config.pose_goal_position_tol, config.pose_goal_heading_tol
    return config.goal_position_tol, config.goal_heading_tol


class EndCheck:
    """Decides, step by step, whether the run has ended and how (:class:`Events`)."""

    def __init__(self, config: RunConfig, scenario: Scenario, goals: tuple[Pose, ...]) -> None:
        self.config = config
        self.n_steps = int(round(scenario.timeout / config.step_length))
        self.still = 0  # steps the ego has stood still with no car moving near
        self.tolerances = goal_tolerances(config, scenario)
        # the goal check looks at the body centre: a goal pose's centre and heading
        off = config.vehicle.rear_to_centre
        self.goal_centres = np.array(
            [[g.x + off * math.cos(g.psi), g.y + off * math.sin(g.psi)] for g in goals]
        )
        self.goal_headings = np.array([g.psi for g in goals])

    def goal_errors(self, centre: np.ndarray, psi: float) -> tuple[float, float]:
        """Body-centre distance [m] and heading error [rad] to the nearest allowed goal pose."""
        pos = np.linalg.norm(self.goal_centres - centre, axis=1)
        head = np.abs(
            np.arctan2(np.sin(psi - self.goal_headings), np.cos(psi - self.goal_headings))
        )
        i = int(np.argmin(pos + head * 1.0))  # [m/rad]: nearest in position, then heading
        return float(pos[i]), float(head[i])

    def moving_near(self, cars: OtherCars, centre: np.ndarray) -> bool:
        """Whether a car within ``RunConfig.stall_radius`` of the ego's centre [m] moves."""
        if not cars.moving.any():
            return False
        d2 = np.sum((cars.centres[cars.moving] - centre) ** 2, axis=1)  # [m^2]
        return bool(np.any(d2 <= self.config.stall_radius**2))

    def events(
        self,
        step: int,
        speed: float,
        collided: tuple[str, str] | None,
        errors: tuple[float, float],
        no_path: str | None,
        goal_taken: str | None,
        cars: OtherCars,
        centre: np.ndarray,
    ) -> Events:
        """Collision, goal, no path, goal taken, stall and timeout at ``step``, in that
        precedence (``speed``: the ego's [m/s]; ``collided``: what it hit and its kind;
        ``errors``: position [m] and heading [rad] errors to the goal; ``centre``: the ego's
        body centre [m]). The stall clock counts the steps the ego has stood still while no car
        within ``RunConfig.stall_radius`` moved."""
        cfg = self.config
        stopped = abs(speed) <= cfg.goal_speed_tol
        timeout = step >= self.n_steps
        if collided is not None:
            return Events(collision=collided[0], collision_kind=collided[1], timeout=timeout)
        pos_tol, head_tol = self.tolerances
        if errors[0] <= pos_tol and errors[1] <= head_tol and stopped:
            return Events(reached_goal=True, timeout=timeout)
        if no_path is not None and stopped:
            return Events(no_path=no_path, timeout=timeout)
        if goal_taken is not None:
            return Events(goal_taken=goal_taken, timeout=timeout)
        if not stopped:
            self.still = 0
        elif not self.moving_near(cars, centre):  # a car moving near: the clock holds
            self.still += 1
        stall_steps = (
            math.inf if cfg.stall_time is None else round(cfg.stall_time / cfg.step_length)
        )
        return Events(stalled=self.still >= stall_steps, timeout=timeout)
