"""Background traffic seen from the ego: velocities from positions, and 2-D yielding to the ego.

SUMO would see the ego only through its lane mapping (see ../shared/SUMO_NOTES.md), so its cars
are told to ignore the ego (:class:`SumoAdapter`) and the world makes them yield in 2-D itself: a
car whose corridor the ego's footprint blocks is held (``setSpeed(0)``) until it is free again.
The corridor follows the lanes SUMO will drive the car along, so a car turning into the aisle
where the ego stands is held too.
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
    """Velocity and yaw rate of every car from the change of its centre and heading over one
    SUMO step (SUMO's speed along its heading, and no turning, in the step a car is first
    seen)."""

    def __init__(self, dt: float) -> None:
        self.dt = dt  # [s]
        self._prev_ids: tuple[str, ...] = ()
        self._prev_centres = np.zeros((0, 2))
        self._prev_headings = np.zeros(0)

    def __call__(self, traffic: Traffic) -> OtherCars:
        """The cars of ``traffic`` with velocities, yaw rates and the moving mask added (SUMO's
        speed along the heading, and a yaw rate of 0, for a car not seen in the step before)."""
        if traffic.ids == self._prev_ids:  # the usual case: the same cars as one step ago
            vel = (traffic.centres - self._prev_centres) / self.dt
            turn = traffic.headings - self._prev_headings
        else:
            index = {vid: i for i, vid in enumerate(self._prev_ids)}
            prev = np.array([index.get(vid, -1) for vid in traffic.ids], dtype=np.intp)
            seen = prev >= 0
            # a car not seen before (just inserted): SUMO's speed along its heading
            vel = traffic.speeds[:, None] * np.column_stack(
                [np.cos(traffic.headings), np.sin(traffic.headings)]
            )
            vel[seen] = (traffic.centres[seen] - self._prev_centres[prev[seen]]) / self.dt
            turn = np.zeros(len(traffic.ids))
            turn[seen] = traffic.headings[seen] - self._prev_headings[prev[seen]]
        self._prev_ids, self._prev_centres = traffic.ids, traffic.centres
        self._prev_headings = traffic.headings
        yaw_rates = (np.mod(turn + math.pi, 2.0 * math.pi) - math.pi) / self.dt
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
            yaw_rates=yaw_rates,
        )


PIECE = 0.5  # [m] between two of the bodies a curved corridor is built of
KEEP_OUT = 30.0  # [m] beyond its bumper: the way a held car will drive once the ego makes room
Paths = Callable[[str, float], "np.ndarray | None"]  # (car id, distance [m]) -> centre line


def corridor(
    cars: OtherCars,
    i: int,
    reach: float,
    paths: Paths | None = None,
    widen: float = CORRIDOR_WIDEN,
) -> np.ndarray:
    """Rectangles (m, 4, 2) of car ``i``'s corridor: its body now and where its body will be
    over the next ``reach`` [m], ``widen`` [m] wider than the car. The front bumper follows
    ``paths(id, reach)``, the centre line SUMO will drive the car along (through a turn, onto
    the next aisle), the body trailing behind it along the line's direction, as our collision
    check models it; where that is None or not given, it runs straight ahead."""
    h = cars.headings[i : i + 1]
    length, width = float(cars.lengths[i]), float(cars.widths[i] + widen)
    path = paths(cars.ids[i], reach) if paths is not None else None
    if path is None or len(path) < 2:
        centre = cars.centres[i : i + 1] + reach / 2.0 * np.column_stack([np.cos(h), np.sin(h)])
        return rectangles(centre, h, np.array([length + reach]), np.array([width]))
    body = rectangles(cars.centres[i : i + 1], h, cars.lengths[i : i + 1], np.array([width]))
    rear = cars.centres[i] - 0.5 * length * np.array([math.cos(h[0]), math.sin(h[0])])
    return np.concatenate([body, bodies_along(np.vstack([rear, path]), length, width)])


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


def bodies_along(path: np.ndarray, length: float, width: float) -> np.ndarray:
    """Rectangles (m, 4, 2) of a ``length`` x ``width`` [m] body driving along polyline ``path``
    (k, 2), whose first ``length`` metres lie under the body now (its rear to its front bumper):
    at every ``PIECE`` metres of the front's travel, and at the end. As SUMO places a car, the
    body faces from the point ``length`` behind the front along the path to the front (through
    a bend it is the chord, not the tangent)."""
    seg = np.diff(path, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    keep = seg_len > 1e-9
    seg, seg_len, starts = seg[keep], seg_len[keep], path[:-1][keep]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    if cum[-1] <= length:
        return np.zeros((0, 4, 2))
    at = np.append(np.arange(length + PIECE, cum[-1], PIECE), cum[-1])

    def point(s: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        return starts[k] + ((s - cum[k]) / seg_len[k])[:, None] * seg[k]

    fronts, backs = point(at), point(at - length)
    heading = np.arctan2(fronts[:, 1] - backs[:, 1], fronts[:, 0] - backs[:, 0])
    centres = fronts - 0.5 * length * np.column_stack([np.cos(heading), np.sin(heading)])
    n = len(at)
    return rectangles(centres, heading, np.full(n, length), np.full(n, width))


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
        # id -> (centre x, y [m], heading [rad]) its way was built at, and that way
        self._ways: dict[str, tuple[tuple[float, float, float], np.ndarray]] = {}

    def update(
        self,
        sim: SumoAdapter,
        cars: OtherCars,
        ego_rect: np.ndarray,
        config: RunConfig,
        scripted: frozenset[str] = frozenset(),
        free_to_go: Callable[[np.ndarray], set[str]] | None = None,
    ) -> None:
        """Hold and release cars for the ego's new footprint ``ego_rect`` (4, 2).
        ``free_to_go(ego_rect)``: the cars with the right of way that the ego's body leaves a
        way for; they are not held."""
        now_held = blocked_cars(cars, ego_rect, config, sim.path_ahead, self.held) - scripted
        if free_to_go is not None:
            now_held -= free_to_go(ego_rect)
        for vid in now_held - self.held:
            sim.hold(vid, True)
        for vid in self.held - now_held:
            if vid in cars.ids and vid not in scripted:
                sim.hold(vid, False)
        self.held = now_held
        index = {vid: i for i, vid in enumerate(cars.ids)}
        keep_out = {}
        for vid in sorted(now_held):
            i = index[vid]
            where = (float(cars.centres[i, 0]), float(cars.centres[i, 1]), float(cars.headings[i]))
            known = self._ways.get(vid)
            if known is None or known[0] != where:  # a held car stands: its way is known
                known = (where, corridor(cars, i, KEEP_OUT, sim.path_ahead))
            keep_out[vid] = known[1]
            self._ways[vid] = known
        self.keep_out = keep_out
        self._ways = {vid: self._ways[vid] for vid in keep_out}
