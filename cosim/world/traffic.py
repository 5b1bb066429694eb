"""Background traffic seen from the ego: velocities from positions, and 2-D yielding to the ego.

SUMO's cars react to the ego only when it is mapped onto their own lane ahead of them (see
../shared/SUMO_NOTES.md), so the world makes them yield in 2-D itself: a car whose forward corridor
the ego's footprint blocks is held (``setSpeed(0)``) until it is free again. The corridor
follows the lanes SUMO will drive the car along, so a car turning into the aisle where the ego
stands is held too.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cosim.config import RunConfig
from cosim.world.adapter import SumoAdapter, Traffic, rectangles
from cosim.world.geometry import overlaps_compiled
from cosim.world.observation import OtherCars

MOVING_SPEED = 0.05  # [m/s] a car faster than this (and not parked) counts as moving
CORRIDOR_BASE = 2.0  # [m] a held car's corridor reaches at least this far beyond its bumper
CORRIDOR_WIDEN = 0.6  # [m] the corridor is this much wider than the car
RELEASE_SPEED = 1.0  # [m/s] a held car's corridor is as long as at this speed, at least
EGO_RADIUS = 3.0  # [m] more than half the ego's diagonal: cars farther away are not tested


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


PIECE = 1.0  # [m] a curved corridor is built of rectangles at most this long
KEEP_OUT = 30.0  # [m] beyond its bumper: the way a held car will drive once the ego makes room
Paths = Callable[[str, float], "np.ndarray | None"]  # (car id, distance [m]) -> centre line


def corridor(cars: OtherCars, i: int, reach: float, paths: Paths | None = None) -> np.ndarray:
    """Rectangles (m, 4, 2) of car ``i``'s corridor: its body and the next ``reach`` [m] beyond
    its front bumper, ``CORRIDOR_WIDEN`` wider than the car. Beyond the bumper it follows
    ``paths(id, reach)``, the centre line SUMO will drive the car along (through a turn, onto
    the next aisle); where that is None or not given, it runs straight ahead."""
    h = cars.headings[i : i + 1]
    width = cars.widths[i : i + 1] + CORRIDOR_WIDEN
    path = paths(cars.ids[i], reach) if paths is not None else None
    if path is None or len(path) < 2:
        centre = cars.centres[i : i + 1] + reach / 2.0 * np.column_stack([np.cos(h), np.sin(h)])
        return rectangles(centre, h, cars.lengths[i : i + 1] + reach, width)
    body = rectangles(cars.centres[i : i + 1], h, cars.lengths[i : i + 1], width)
    return np.concatenate([body, along(path, float(width[0]))])


def blocked_cars(
    cars: OtherCars,
    ego_rect: np.ndarray,
    config: RunConfig,
    paths: Paths | None = None,
    held: set[str] | frozenset[str] = frozenset(),
) -> set[str]:
    """Ids of the moving (not parked) cars whose :func:`corridor` over the next
    ``CORRIDOR_BASE + yield_time_gap * speed`` metres ``ego_rect`` (4, 2) blocks. A car already
    ``held`` is measured as if it drove at ``RELEASE_SPEED`` at least: it is let go only once it
    can start off without being held again at once."""
    moving = np.nonzero(~cars.parked)[0]
    if not len(moving):
        return set()
    speed = np.maximum(cars.speeds[moving], 0.0)
    if held:
        was_held = np.array([cars.ids[i] in held for i in moving])
        speed = np.where(was_held, np.maximum(speed, RELEASE_SPEED), speed)
    reach = CORRIDOR_BASE + config.yield_time_gap * speed  # [m] corridor beyond the front bumper
    near = np.linalg.norm(cars.centres[moving] - ego_rect.mean(axis=0), axis=1) <= (
        cars.lengths[moving] + reach + EGO_RADIUS
    )
    blocked = set()
    for k, i in enumerate(moving.tolist()):
        if near[k] and overlaps_compiled(ego_rect, corridor(cars, i, float(reach[k]), paths)).any():
            blocked.add(cars.ids[i])
    return blocked


def along(path: np.ndarray, width: float) -> np.ndarray:
    """Rectangles (m, 4, 2) of ``width`` [m] covering polyline ``path`` (k, 2), each at most
    ``PIECE`` long and overlapping the next by half the width (so a bend leaves no gap)."""
    centres, headings, lengths = [], [], []
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-9:
            continue
        n = max(1, math.ceil(length / PIECE))
        t = (np.arange(n) + 0.5) / n
        centres.append(a + t[:, None] * d)
        headings.append(np.full(n, math.atan2(d[1], d[0])))
        lengths.append(np.full(n, length / n + 0.5 * width))
    if not centres:
        return np.zeros((0, 4, 2))
    heading = np.concatenate(headings)
    return rectangles(
        np.concatenate(centres), heading, np.concatenate(lengths), np.full(len(heading), width)
    )


class Yielding:
    """Holds the background cars the ego blocks, releases them when it no longer does.

    Cars pulling out of a bay are scripted by :class:`PullOut` (``scripted``: their ids) and are
    not held while it moves them; once handed back to SUMO they yield like every other car.
    ``keep_out`` maps each held car to the corridor it will drive along once free (its next
    ``KEEP_OUT`` metres): where the ego must not stand for the car to pass.
    """

    def __init__(self) -> None:
        self.held: set[str] = set()
        self.keep_out: dict[str, np.ndarray] = {}

    def update(
        self,
        sim: SumoAdapter,
        cars: OtherCars,
        ego_rect: np.ndarray,
        config: RunConfig,
        scripted: frozenset[str] = frozenset(),
    ) -> None:
        """Hold and release cars for the ego's new footprint ``ego_rect`` (4, 2)."""
        now_held = blocked_cars(cars, ego_rect, config, sim.path_ahead, self.held) - scripted
        for vid in now_held - self.held:
            sim.hold(vid, True)
        for vid in self.held - now_held:
            if vid in cars.ids and vid not in scripted:
                sim.hold(vid, False)
        self.held = now_held
        index = {vid: i for i, vid in enumerate(cars.ids)}
        self.keep_out = {
            vid: corridor(cars, index[vid], KEEP_OUT, sim.path_ahead) for vid in sorted(now_held)
        }
