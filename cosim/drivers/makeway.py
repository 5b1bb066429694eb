"""Making way for a car that waits for the ego.

A car that is not parked can stand across the ego's route while it waits for the ego itself: a
SUMO car held because the ego stands in the way it will drive, or a car backing out of its bay
into the strip where the ego stands. Neither moves until the ego does, and the ego cannot drive
through it. A driver then makes room: a short manoeuvre to a nearby pose out of the way the
other car will take, a wait there until it has gone, and a new route to the goal.

The world says which cars wait and where they will drive (``Observation.yielding``); this module
picks the poses to make room at, nearest first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.world.geometry import overlaps
from planner import CarShape, FootprintChecker

# offsets of the candidate poses from the ego's own: along its axis [m], across it [m], and
# turned [rad]; the search drives to the first reachable of the cheapest. Across, 0.5 m apart:
# beside the way of a car in the other lane, a 6.1 m aisle leaves a band 0.4 m wide for the
# ego's centre that 1 m steps miss (pinned by
# test_the_ego_makes_room_for_the_waiting_cars_ahead_when_it_cannot_for_all)
ALONG = tuple(float(a) for a in np.arange(-10.0, 10.01, 1.0))
ACROSS = tuple(float(a) for a in np.arange(-10.0, 10.01, 0.5))
TURN = (0.0, -0.4, 0.4, -0.8, 0.8, -1.2, 1.2, math.pi)
CLEAR = 0.8  # [m] kept between the ego's rectangle there and the way the other car takes
# (more than the world's yielding test keeps, with room for the tracking error)
BATCH = 12  # candidate poses given to one search
BATCHES = 3  # searches tried, cheapest candidates first
WAIT_MIN = 1.0  # [s] standing at the pose before driving on
WAIT_MAX = 10.0  # [s] at most, whether or not the cars have gone (less than a stall)
REVERSE_WEIGHT = 1.5  # a pose behind the car costs this much more per metre
ACROSS_WEIGHT = 2.0  # per metre sideways
TURN_WEIGHT = 3.0  # [m/rad] per radian turned


def candidate_poses(
    pose: tuple[float, float, float],
    keep_out: np.ndarray,
    checker: FootprintChecker,
    car: CarShape,
) -> np.ndarray:
    """Rear-axle poses (k, 3) near ``pose`` (x, y, psi) where the car's rectangle is free on
    ``checker`` and ``CLEAR`` from every rectangle of ``keep_out`` (m, 4, 2), cheapest first
    (a short way, forwards rather than backwards, little sideways and little turning)."""
    x, y, psi = pose
    grid = np.array([(a, c, t) for a in ALONG for c in ACROSS for t in TURN])
    c, s = math.cos(psi), math.sin(psi)
    poses = np.column_stack(
        [
            x + grid[:, 0] * c - grid[:, 1] * s,
            y + grid[:, 0] * s + grid[:, 1] * c,
            np.arctan2(np.sin(psi + grid[:, 2]), np.cos(psi + grid[:, 2])),
        ]
    )
    cost = (
        np.where(grid[:, 0] < 0, REVERSE_WEIGHT, 1.0) * np.abs(grid[:, 0])
        + ACROSS_WEIGHT * np.abs(grid[:, 1])
        + TURN_WEIGHT * np.abs(grid[:, 2])
    )
    free = ~checker.collides(poses)
    keep: list[int] = []
    for i in np.flatnonzero(free)[np.argsort(cost[free], kind="stable")]:
        if not overlaps(car.rectangle(poses[i], grow=CLEAR), keep_out).any():
            keep.append(int(i))
        if len(keep) >= BATCH * BATCHES:
            break
    return poses[keep]


@dataclass
class MakingWay:
    """The driver is making room for ``cars`` (ids): driving to the pose, then waiting there
    (since ``arrived`` [s]) until they have gone."""

    cars: frozenset[str]
    arrived: float | None = None
    still_since: float | None = None  # [s] standing still short of the pose since

    def stuck(self, t: float, standing: bool, patience: float) -> bool:
        """Whether the car has stood still (``standing``) for ``patience`` [s] at time ``t``
        [s] on its way to the pose: a car that was moving when the pose was chosen may stand
        across the way there now, waiting for the ego in turn."""
        if not standing:
            self.still_since = None
            return False
        if self.still_since is None:
            self.still_since = t
        return t - self.still_since >= patience

    def done_waiting(self, t: float, waiting: set[str], standing_near: set[str]) -> bool:
        """Whether to drive on at time ``t`` [s]: none of ``cars`` still waits for the ego
        (``waiting``) or stands near (``standing_near``), or ``WAIT_MAX`` has passed."""
        if self.arrived is None:
            self.arrived = t
        waited = t - self.arrived
        if waited >= WAIT_MAX:
            return True
        return waited >= WAIT_MIN and not (self.cars & (waiting | standing_near))
