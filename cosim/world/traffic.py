"""Background traffic seen from the ego: velocities from positions, and 2-D yielding to the ego.

SUMO's cars react to the ego only when it is mapped onto their own lane ahead of them (see
../shared/SUMO_NOTES.md), so the world makes them yield in 2-D itself: a car whose forward corridor
the ego's footprint blocks is held (``setSpeed(0)``) until it is free again.
"""

from __future__ import annotations

import numpy as np

from cosim.config import RunConfig
from cosim.world.adapter import SumoAdapter, Traffic, rectangles
from cosim.world.geometry import overlaps_compiled
from cosim.world.observation import OtherCars

MOVING_SPEED = 0.05  # [m/s] a car faster than this (and not parked) counts as moving
CORRIDOR_BASE = 2.0  # [m] a held car's corridor reaches at least this far beyond its bumper
CORRIDOR_WIDEN = 0.6  # [m] the corridor is this much wider than the car


class VelocityEstimator:
    """Velocity of every car from the change of its centre over one SUMO step."""

    def __init__(self, dt: float) -> None:
        self.dt = dt  # [s]
        self._prev_ids: tuple[str, ...] = ()
        self._prev_centres = np.zeros((0, 2))

    def __call__(self, traffic: Traffic) -> OtherCars:
        """The cars of ``traffic`` with velocities and the moving mask added (0 for a car not
        seen in the step before)."""
        if traffic.ids == self._prev_ids:  # the usual case: the same cars as one step ago
            vel = (traffic.centres - self._prev_centres) / self.dt
        else:
            index = {vid: i for i, vid in enumerate(self._prev_ids)}
            prev = np.array([index.get(vid, -1) for vid in traffic.ids], dtype=np.intp)
            seen = prev >= 0
            vel = np.zeros((len(traffic), 2))
            vel[seen] = (traffic.centres[seen] - self._prev_centres[prev[seen]]) / self.dt
        self._prev_ids, self._prev_centres = traffic.ids, traffic.centres
        moving = ~traffic.parked & (np.linalg.norm(vel, axis=1) > MOVING_SPEED)
        return OtherCars(
            ids=traffic.ids,
            centres=traffic.centres,
            headings=traffic.headings,
            speeds=traffic.speeds,
            lengths=traffic.lengths,
            widths=traffic.widths,
            parked=traffic.parked,
            velocities=vel,
            moving=moving,
            rects=traffic.rects,
        )


def blocked_cars(cars: OtherCars, ego_rect: np.ndarray, config: RunConfig) -> set[str]:
    """Ids of the moving (not parked) cars whose forward corridor ``ego_rect`` (4, 2) blocks."""
    moving = np.nonzero(~cars.parked)[0]
    if not len(moving):
        return set()
    speed = np.maximum(cars.speeds[moving], 0.0)
    reach = CORRIDOR_BASE + config.yield_time_gap * speed  # [m] corridor beyond the front bumper
    lengths = cars.lengths[moving] + reach
    # corridor rectangle: from the car's rear to `reach` beyond its front, a little wider
    shift = reach / 2.0
    h = cars.headings[moving]
    centres = cars.centres[moving] + shift[:, None] * np.stack([np.cos(h), np.sin(h)], 1)
    corridors = rectangles(centres, h, lengths, cars.widths[moving] + CORRIDOR_WIDEN)
    blocked = overlaps_compiled(ego_rect, corridors)
    return {cars.ids[i] for i, b in zip(moving, blocked, strict=True) if b}


class Yielding:
    """Holds the background cars the ego blocks, releases them when it no longer does.

    Cars pulling out of a bay are scripted by :class:`PullOut` (``scripted``: their ids) and are
    not held while it moves them; once handed back to SUMO they yield like every other car.
    """

    def __init__(self) -> None:
        self.held: set[str] = set()

    def update(
        self,
        sim: SumoAdapter,
        cars: OtherCars,
        ego_rect: np.ndarray,
        config: RunConfig,
        scripted: frozenset[str] = frozenset(),
    ) -> None:
        """Hold and release cars for the ego's new footprint ``ego_rect`` (4, 2)."""
        now_held = blocked_cars(cars, ego_rect, config) - scripted
        for vid in now_held - self.held:
            sim.hold(vid, True)
        for vid in self.held - now_held:
            if vid in cars.ids and vid not in scripted:
                sim.hold(vid, False)
        self.held = now_held
