"""The field that follows traffic (policy ``replan``): the cars that are not parked go into the
harmonic field every few controller periods, and the route is planned again on it, so that it
bends round a car pulling out before the car is close and the avoider is left for what the field
cannot foresee.

A car enters the inflated grid as its footprint now plus a short predicted sweep along its
velocity (``SWEEP_TIME``), grown like the parked cars by the ego's half-width, but with a wider
margin (``CAR_MARGIN``); the route's footprint check sees the same cells, grown less. The field
is refreshed from the last one (:meth:`planner.Field.update`, exact to the solve's tolerance) and
the route re-planned from the ego's pose. Refreshing takes longer than a controller period on
large lots; the refresher then refreshes every ``k`` periods. ``k`` comes from the grid's size
(``REFRESH_RATE`` cells per second, measured on e2: 231 k cells, field and route again in about
158 ms), never from the wall clock, so that the same scenario and seed give the same step log;
the summary says ``k`` and the measured mean cost.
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
from planner.marks import arc_length
from sumo_net.geometry import rasterise

SWEEP_TIME = 2.0  # [s] a moving car's predicted sweep along its velocity
SWEEP_STEP = 0.5  # [s] between the sweep's footprints
CAR_MARGIN = 0.45  # [m] a car that is not parked is kept this far from the ego's side: more than
# the parked cars' safety margin (it moves) and than the driver's BLOCK_GROW (0.3 m), so that a
# route round it is not read as blocked by it
BODY_GROW = 0.25  # [m] the cars' footprints and sweeps grown by this for the car route's footprint
# check, on top of the route's own margin (0.05-0.2 m): the route keeps more than BLOCK_GROW
REACH = 30.0  # [m] cars farther than this from the ego are left out of the field
REFRESH_RATE = 1.5e6  # [cells/s] field refresh and route again, measured on e2 (see above)
DETOUR = 8.0  # [m] a refreshed route may be this much longer than the rest of the current one
SLOW = 0.5  # [m/s] cars near the ego all slower than this: they block long, any detour up to
DETOUR_SLOW = 1.0  # ... this share of the rest of the current route longer is taken
SHORTER = 2.0  # [m] a route planned round cars gives way to one this much shorter once they go


class FieldRefresher:
    """Keeps one plan's field and route up to date with the cars that are not parked."""

    def __init__(self, config: RunConfig, cells: int) -> None:
        self.config = config
        self.refreshes = 0
        self.seconds = 0.0  # [s] wall time of all refreshes
        # refresh every this many controller periods (from the grid's size: deterministic)
        self.every = max(1, math.ceil(cells / REFRESH_RATE / config.control_period))
        self._ticks = 0
        self._detour = False  # the route was planned on a field that held cars
        self._seen: frozenset[str] = frozenset()  # the cars that were near at the last look

    def due(self, obs: Observation) -> bool:
        """Whether this controller period refreshes: every ``self.every`` periods, and at once
        when a car that is not parked comes near (a car starting to pull out)."""
        self._ticks += 1
        cars, near = obs.others, _near(obs)
        ids = frozenset(c for c, n in zip(cars.ids, near, strict=True) if n)
        new = bool(ids - self._seen)
        self._seen = ids
        return new or self._ticks % self.every == 0

    def refresh(self, plan: Plan, base: Field, obs: Observation, ahead: np.ndarray) -> bool:
        """Field and route again with the cars near the ego; True where the route changed.
        ``ahead`` (k, 3): the current route's poses still to drive.

        Where those cars' cells cross the route ahead, a new route up to ``DETOUR`` longer than
        the rest of the current one is taken (longer still, ``DETOUR_SLOW`` of the rest, where
        the cars near the ego all stand or creep, slower than ``SLOW``): past that, the car will
        soon be gone and waiting beats the long way round. Where they do not cross it, the route
        is kept, unless it was planned round cars (on a field that held them) and a route
        ``SHORTER`` shorter is found now (they have gone)."""
        masks = self._cars_mask(plan, obs)
        extra, bodies = masks if masks is not None else (None, None)
        crossed = extra is not None and _crosses(plan, extra, ahead)
        if not (crossed or self._detour):
            return False
        remaining = float(arc_length(ahead)[-1]) if len(ahead) > 1 else 0.0
        if not crossed:
            allowed = remaining - SHORTER
        else:
            allowed = remaining + DETOUR + (DETOUR_SLOW * remaining if self._slow(obs) else 0.0)
        t0 = time.perf_counter()
        try:
            field = (
                base if extra is None else plan.router.field.update(plan.grid.with_occupied(extra))
            )
            pose = (obs.ego.x, obs.ego.y, obs.ego.psi)
            changed = plan.follow(field, pose, max_length=allowed, cars=bodies)
        except (NoPathError, PlannerError):
            changed = False  # e.g. the goal covered for a moment: keep the route
        self.refreshes += 1
        self.seconds += time.perf_counter() - t0
        if changed:
            self._detour = extra is not None
        return changed

    def _slow(self, obs: Observation) -> bool:
        """Whether every car that is not parked near the ego stands or creeps."""
        cars, near = obs.others, _near(obs)
        speed = np.hypot(*cars.velocities[near].T) if near.any() else np.zeros(0)
        return bool(near.any() and np.all(speed < SLOW))

    def _cars_mask(self, plan: Plan, obs: Observation) -> tuple[np.ndarray, np.ndarray] | None:
        """Cells (ny, nx) of the footprints and sweeps of the cars that are not parked and near
        the ego, grown for the field (the ego's half-width and ``CAR_MARGIN``) and for the car
        route's footprint check (``BODY_GROW``); None where there are none, or where the field's
        cells cover the ego's own rear axle (it is that close: the avoider's)."""
        cars, s, near = obs.others, obs.ego, _near(obs)
        if not near.any():
            return None
        grid = plan.grid
        times = np.arange(0.0, SWEEP_TIME + 1e-9, SWEEP_STEP)
        idx = np.flatnonzero(near)
        centres = np.concatenate(
            [cars.centres[k] + times[:, None] * cars.velocities[k] for k in idx]
        )
        headings, lengths, widths = (
            np.repeat(a[idx], len(times)) for a in (cars.headings, cars.lengths, cars.widths)
        )

        def cells(grow: float) -> np.ndarray:
            rects = rectangles(centres, headings, lengths + 2 * grow, widths + 2 * grow)
            return rasterise(rects, grid.shape, grid.origin, grid.resolution)

        mask = cells(self.config.vehicle.width / 2 + max(self.config.safety_margin, CAR_MARGIN))
        col, row = grid.world_to_cell(s.x, s.y)
        if mask[row, col]:
            return None
        return mask, cells(BODY_GROW)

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


def _near(obs: Observation) -> np.ndarray:
    """(n,) bool: the cars that are not parked and within ``REACH`` of the ego."""
    cars, s = obs.others, obs.ego
    return ~cars.parked & (np.hypot(*(cars.centres - [s.x, s.y]).T) < REACH)


def _crosses(plan: Plan, cells: np.ndarray, ahead: np.ndarray) -> bool:
    """Whether the rear axle, on the poses ``ahead`` within ``REACH``, passes over ``cells``
    (the field's cells of the cars: grown by the ego's half-width and ``CAR_MARGIN``)."""
    near = ahead[arc_length(ahead) < REACH] if len(ahead) > 1 else ahead
    return bool(plan.grid.sample(cells, near[:, :2]).any())
