"""The field that follows traffic (policy ``replan``): the cars that are not parked go into the
harmonic field every few controller periods, and the route is planned again on it, so that it
bends round a car pulling out before the car is close and the avoider is left for what the field
cannot foresee.

A car enters the inflated grid as its footprint now plus a short predicted sweep along its
velocity (``SWEEP_TIME``), grown like the parked cars (the ego's half-width and the safety
margin). The field is refreshed from the last one (:meth:`planner.Field.update`, exact to the
solve's tolerance) and the route re-planned from the ego's pose. Refreshing takes longer than a
controller period on large lots; the refresher then refreshes every ``k`` periods. ``k`` comes from
the grid's size (``REFRESH_RATE`` cells per second, measured on e2: 231 k cells, field and route
again in about 158 ms), never from the wall clock, so that the same scenario and seed give the same
step log; the summary says ``k`` and the measured mean cost.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cosim.config import RunConfig
from cosim.drivers.plan import Plan
from cosim.world.adapter import rectangles
from cosim.world.observation import Observation
from planner import Field, NoPathError, PlannerError
from sumo_net.geometry import rasterise

SWEEP_TIME = 2.0  # [s] a moving car's predicted sweep along its velocity
SWEEP_STEP = 0.5  # [s] between the sweep's footprints
REACH = 30.0  # [m] cars farther than this from the ego are left out of the field
REFRESH_RATE = 1.5e6  # [cells/s] field refresh and route again, measured on e2 (see above)
DETOUR = 8.0  # [m] a refreshed route may be this much longer than the rest of the current one
SLOW = 0.5  # [m/s] cars near the ego all slower than this: they block long, any detour up to
DETOUR_SLOW = 1.0  # ... this share of the rest of the current route longer is taken


class FieldRefresher:
    """Keeps one plan's field and route up to date with the cars that are not parked."""

    def __init__(self, config: RunConfig, cells: int) -> None:
        self.config = config
        self.refreshes = 0
        self.seconds = 0.0  # [s] wall time of all refreshes
        # refresh every this many controller periods (from the grid's size: deterministic)
        self.every = max(1, math.ceil(cells / REFRESH_RATE / config.control_period))
        self._ticks = 0
        self._dirty = False  # the field holds cars: refresh once more when they are gone
        self._seen: frozenset[str] = frozenset()  # the cars that were near at the last look

    def due(self, obs: Observation) -> bool:
        """Whether this controller period refreshes: every ``self.every`` periods, and at once
        when a car that is not parked comes near (a car starting to pull out)."""
        self._ticks += 1
        cars, s = obs.others, obs.ego
        near = ~cars.parked & (np.hypot(*(cars.centres - [s.x, s.y]).T) < REACH)
        ids = frozenset(c for c, n in zip(cars.ids, near, strict=True) if n)
        new = bool(ids - self._seen)
        self._seen = ids
        return new or self._ticks % self.every == 0

    def refresh(self, plan: Plan, base: Field, obs: Observation, remaining: float) -> bool:
        """Field and route again with the cars near the ego; True where the route changed. A new
        route longer than ``remaining`` (the current one's rest [m]) + ``DETOUR`` is not taken:
        the car that blocks the way will soon be gone, and waiting beats the long way round;
        where the cars near the ego all stand or creep (slower than ``SLOW``), a detour of up to
        ``DETOUR_SLOW`` of the rest is taken."""
        masks = self._cars_mask(plan, obs)
        extra, bare = masks if masks is not None else (None, None)
        if extra is None and not self._dirty:
            return False
        t0 = time.perf_counter()
        try:
            field = (
                base if extra is None else plan.router.field.update(plan.grid.with_occupied(extra))
            )
            pose = (obs.ego.x, obs.ego.y, obs.ego.psi)
            allowed = remaining + DETOUR
            if self._slow(obs):
                allowed += DETOUR_SLOW * remaining
            changed = plan.follow(field, pose, max_length=allowed, cars=bare)
        except (NoPathError, PlannerError):
            changed = False  # e.g. the goal covered for a moment: keep the route
        spent = time.perf_counter() - t0
        self.refreshes += 1
        self.seconds += spent
        self._dirty = extra is not None
        return changed

    def _slow(self, obs: Observation) -> bool:
        """Whether every car that is not parked near the ego stands or creeps."""
        cars, s = obs.others, obs.ego
        near = ~cars.parked & (np.hypot(*(cars.centres - [s.x, s.y]).T) < REACH)
        speed = np.hypot(*cars.velocities[near].T) if near.any() else np.zeros(0)
        return bool(near.any() and np.all(speed < SLOW))

    def _cars_mask(self, plan: Plan, obs: Observation) -> tuple[np.ndarray, np.ndarray] | None:
        """Cells (ny, nx) of the grown footprints and sweeps of the cars that are not parked and
        near the ego, and of their bare footprints now; None where there are none, or where a
        sweep covers the ego's own rear axle (it is that close: the avoider's)."""
        cars, s = obs.others, obs.ego
        near = ~cars.parked & (np.hypot(*(cars.centres - [s.x, s.y]).T) < REACH)
        if not near.any():
            return None
        grid = plan.grid
        grow = 2 * (self.config.vehicle.width / 2 + self.config.safety_margin)  # [m]
        times = np.arange(0.0, SWEEP_TIME + 1e-9, SWEEP_STEP)
        idx = np.flatnonzero(near)
        rects = []
        n = len(times)
        for k in idx:
            centres = cars.centres[k] + times[:, None] * cars.velocities[k]
            rects.append(
                rectangles(
                    centres,
                    np.full(n, cars.headings[k]),
                    np.full(n, cars.lengths[k] + grow),
                    np.full(n, cars.widths[k] + grow),
                )
            )
        mask = rasterise(np.concatenate(rects), grid.shape, grid.origin, grid.resolution)
        col, row = grid.world_to_cell(s.x, s.y)
        if mask[row, col]:
            return None
        bare = rasterise(cars.rects[idx], grid.shape, grid.origin, grid.resolution)
        return mask, bare

    def summary(self) -> dict[str, float | int]:
        """Refresh entries of the run summary."""
        return {
            "field_refreshes": self.refreshes,
            "field_refresh_ms_mean": 1000 * self.seconds / self.refreshes
            if self.refreshes
            else 0.0,
            "field_refresh_every_periods": self.every,
            "field_refresh_fits_period": self.refreshes == 0
            or self.seconds / self.refreshes <= self.every * self.config.control_period,
        }
