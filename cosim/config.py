"""Run configuration: everything about one co-simulation except the scenario.

It lives apart from the world (``cosim.world``) and the drivers (``cosim.drivers``) so that both
can import it without a circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from control import SonarConfig, VehicleParams
from cosim.errors import CosimError

POLICIES = ("paper", "smooth", "replan")
TRACKERS = ("nn", "pure-pursuit")
BACK_WALL = 0.2  # [m] thickness of the planner-only wall across the back of the goal bay


@dataclass(frozen=True)
class RunConfig:
    """Everything about one co-simulation except the scenario."""

    seed: int = 0
    policy: str = "smooth"
    tracker: str = "nn"
    step_length: float = 0.1  # [s] SUMO step
    control_period: float = 0.1  # [s] controller period (a multiple of the step length)
    resolution: float = 0.1  # [m] planner grid cell
    planner_method: str | None = None  # None: the planner's default
    safety_margin: float = 0.15  # [m] inflation beyond the ego's half-width (safety range)
    # [m] clearance the manoeuvre planner keeps round the ego's rectangle (true obstacles)
    manoeuvre_margin: float = 0.2
    # share of the wheel's lock the planner may use: the tracker keeps the rest to correct errors
    # (a route planned at full lock cannot be recovered once the car is off it)
    plan_steer_share: float = 0.85
    # [m/s] fastest forward speed on a searched manoeuvre where it passes close to a parked car
    # (it may pass 0.05 m from one; more room, faster: drivers.behaviours.drive.MANOEUVRE_*;
    # reverse is slower already, TrackerConfig.reverse_speed)
    manoeuvre_speed: float = 1.0
    mark_spacing: float = 2.0  # [m] between orientation marks
    horizon: float = 6.0  # [s] conflict prediction horizon
    mark_reach: float = 4.0  # [m] a mark farther than this is "lost" (paper's trigger)
    mark_fov: float = math.radians(75.0)  # [rad] half-angle in which a mark is "seen"
    fc_max_speed: float = 1.5  # [m/s] the avoider's "fast": it creeps round obstacles
    # new path from the same field when FC hands back to NN; None: ours (smooth) does, the
    # paper's policy does not (the paper never recomputes)
    replan_on_handback: bool | None = None
    yield_time_gap: float = 2.0  # [s] background cars keep this far ahead of the ego (at speed)
    goal_position_tol: float = 0.5  # [m] body centre to bay centre
    goal_heading_tol: float = math.radians(10.0)  # [rad]
    goal_speed_tol: float = 0.05  # [m/s]
    # a goal given as a pose (free areas, TPCAP) is checked tighter: rear-axle pose's body centre
    pose_goal_position_tol: float = 0.3  # [m]
    pose_goal_heading_tol: float = math.radians(5.0)  # [rad]
    warmup_max: float = 30.0  # [s]
    # a run ends early (outcome "timeout", summary "stalled": true) once the ego has stood still
    # (|v| <= goal_speed_tol) this long without reaching the goal; None: never. The clock holds
    # (neither runs nor restarts) while a car within stall_radius of the ego moves: the ego may
    # be waiting for it (random:14038, random:194 stood 15 s for passing cars, then drove on)
    stall_time: float | None = 15.0  # [s]
    stall_radius: float = 25.0  # [m] ego centre to a moving car's centre; 0: no car holds it
    gui: bool = False
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    # 24 beams (15 degrees apart): with 12, a car dead ahead can fall between two beams until it
    # is too close for the avoider (measured in control's closed-loop tests)
    sonar: SonarConfig = field(default_factory=lambda: SonarConfig(n_beams=24))

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CosimError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.policy not in POLICIES:
            raise CosimError(f"unknown policy {self.policy!r}: choose one of {', '.join(POLICIES)}")
        if self.tracker not in TRACKERS:
            raise CosimError(f"unknown tracker {self.tracker!r}: choose one of {TRACKERS}")
        if self.stall_time is not None and not self.stall_time > 0:
            raise CosimError(
                f"RunConfig.stall_time must be > 0 [s] or None (never end early), got "
                f"{self.stall_time!r}"
            )
        if not self.stall_radius >= 0:
            raise CosimError(
                f"RunConfig.stall_radius must be >= 0 [m] (0: no moving car holds the stall "
                f"clock), got {self.stall_radius!r}"
            )
        for name in (
            "step_length", "control_period", "resolution", "horizon", "mark_spacing",
            "manoeuvre_speed",
        ):  # fmt: skip
            if not getattr(self, name) > 0:
                raise CosimError(f"RunConfig.{name} must be > 0, got {getattr(self, name)!r}")
        ratio = self.control_period / self.step_length
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise CosimError(
                f"control_period {self.control_period} s must be a whole multiple of the step "
                f"length {self.step_length} s"
            )

    @property
    def replans(self) -> bool:
        """Whether a hand-back from FC to NN replans (see ``replan_on_handback``)."""
        if self.replan_on_handback is None:
            return self.policy in ("smooth", "replan")
        return self.replan_on_handback

    @property
    def steps_per_control(self) -> int:
        """SUMO steps per controller period."""
        return round(self.control_period / self.step_length)
