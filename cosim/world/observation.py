"""What the world shows a driver: the context once per run, an observation every step, end events.

All in our conventions: the ego's rear-axle centre (x, y) [m], heading psi [rad] counter-clockwise
from +x; other cars by body centre and heading. Nothing here refers to SUMO.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from control import SonarConfig, VehicleParams, VehicleState
from cosim.config import RunConfig
from sumo_net import LotGeometry, Pose, Scenario

OUTCOMES = ("reached_goal", "collision", "timeout", "no_path", "goal_taken")
COLLISION_KINDS = ("car", "person", "wall")


@dataclass(frozen=True)
class OtherCars:
    """Every car but the ego at one instant, as arrays (n = number of cars)."""

    ids: tuple[str, ...]
    centres: np.ndarray  # (n, 2) body centres [m]
    headings: np.ndarray  # (n,) [rad]
    speeds: np.ndarray  # (n,) [m/s] as SUMO reports them (never negative)
    lengths: np.ndarray  # (n,) [m]
    widths: np.ndarray  # (n,) [m]
    parked: np.ndarray  # (n,) bool: standing in a parking area
    velocities: np.ndarray  # (n, 2) [m/s] from the change of centre over the last SUMO step
    moving: np.ndarray  # (n,) bool: not parked and faster than 0.05 m/s
    rects: np.ndarray  # (n, 4, 2) body rectangles [m]
    yaw_rates: np.ndarray  # (n,) [rad/s] from the change of heading over the last SUMO step
    # (n,) "car" | "person" (cosim.world.pedestrians); None: every row is a car
    kinds: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True)
class Observation:
    """The world at one SUMO step, as a driver sees it."""

    step: int  # SUMO steps since the ego was inserted
    t: float  # [s] since the ego was inserted
    ego: VehicleState
    goal: Pose  # rear-axle target pose of the parked ego (the first allowed one)
    others: OtherCars
    sonar: np.ndarray  # (n_beams,) [m] nearest hit per beam, cars and lot walls together
    sonar_cars: np.ndarray  # (n_beams,) [m] cars only (the supervisor's "too close")
    sonar_walls: np.ndarray  # (n_beams,) [m] lot boundary only
    control_tick: bool  # a controller period starts: the sonar was scanned in this step
    clearance: float  # [m] ego body to the nearest car or person (<= 0: touching)
    boundary_clearance: float  # [m] ego body to the lot boundary
    position_error: float  # [m] ego body centre to the nearest goal pose's body centre
    heading_error: float  # [rad] |ego heading - that goal's heading|
    # cars waiting for the ego (held for it, or backing out of a bay and waiting): id -> the
    # rectangles (m, 4, 2) [m] of the way each will drive once the ego is out of it
    yielding: dict[str, np.ndarray] = field(default_factory=dict)
    # the same cars: id -> run time [s] since which it has waited for the ego without a break
    waiting_since: dict[str, float] = field(default_factory=dict)
    person_clearance: float | None = None  # [m] ego body to the nearest person; None: nobody


@dataclass(frozen=True)
class Events:
    """What ended (or did not end) the run at one step."""

    collision: str | None = None  # id of what the ego hit ("lot boundary" for the outline)
    reached_goal: bool = False
    # stood still for RunConfig.stall_time away from the goal, no car moving near it meanwhile
    stalled: bool = False
    timeout: bool = False  # the scenario's timeout was reached
    no_path: str | None = None  # the driver found no drivable path (its reason), ego stopped
    collision_kind: str | None = None  # what ``collision`` is: one of COLLISION_KINDS
    # id of an arriving car that began to park in the ego's goal bay before the ego got there
    goal_taken: str | None = None

    @property
    def terminated(self) -> bool:
        """The episode is over for a reason inside it (goal, collision, no path, goal taken)."""
        return (
            self.collision is not None
            or self.reached_goal
            or self.no_path is not None
            or self.goal_taken is not None
        )

    @property
    def truncated(self) -> bool:
        """The episode was cut off from outside (timeout, or a stall that would never end)."""
        return self.timeout or self.stalled

    @property
    def done(self) -> bool:
        """Either of the two."""
        return self.terminated or self.truncated

    @property
    def outcome(self) -> str | None:
        """One of :data:`OUTCOMES`, or None while the run goes on (a stall counts as timeout)."""
        if self.collision is not None:
            return "collision"
        if self.reached_goal:
            return "reached_goal"
        if self.no_path is not None:
            return "no_path"
        if self.goal_taken is not None:
            return "goal_taken"
        if self.truncated:
            return "timeout"
        return None


@dataclass(frozen=True)
class Context:
    """What a driver is given once per run, before the first step."""

    scenario: Scenario
    geometry: LotGeometry
    config: RunConfig
    vehicle: VehicleParams
    sonar: SonarConfig
    parked: np.ndarray  # (n, 4, 2) rectangles of the parked cars after the warm-up [m]
    start: VehicleState
    goal: Pose  # rear-axle target pose (the first of ``goals``)
    goals: tuple[Pose, ...]  # every pose the run may end at (nose-in and backed in, say)
