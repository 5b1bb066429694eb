"""The car's shape and its rectangle checked against an occupancy grid of true obstacles.

A pose collides when an occupied cell comes within ``margin`` of the car's rectangle. The test is
conservative by at most half a cell diagonal: a cell counts by its centre, against the rectangle
grown by ``margin + resolution * sqrt(2) / 2``, which holds the whole cell square.

It is fast because most poses are decided by a Euclidean distance transform of the grid
(distance from each cell centre to the nearest occupied one): far from everything (a few disks
covering the grown rectangle are all clear) is accepted, an obstacle nearer the centre than the
half-width is rejected, and the rest is scanned row by row over the rectangle's cells, jumping
ahead by the free distance the transform guarantees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from planner.errors import PlannerError
from planner.grid import OccupancyGrid

#: Disks covering the grown rectangle for the quick accept.
N_DISKS = 4
#: Layout of the compiled geometry vector ``FootprintChecker.geo``.
G_OX, G_OY, G_RES, G_OFF, G_A, G_B, G_RDISK, G_RCIRC, G_SLACK = range(9)


@dataclass(frozen=True)
class CarShape:
    """A car as the planner sees it: a rectangle round the rear axle and a steering limit.

    ``wheelbase``, overhangs (rear axle to rear bumper, front axle to front bumper) and ``width``
    in [m]; ``max_steer`` [rad] is the largest front-wheel angle.
    """

    wheelbase: float = 2.7  # [m]
    front_overhang: float = 0.9  # [m]
    rear_overhang: float = 0.9  # [m]
    width: float = 1.8  # [m]
    max_steer: float = 0.6  # [rad]

    def __post_init__(self) -> None:
        for name in ("wheelbase", "front_overhang", "rear_overhang", "width", "max_steer"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0.0:
                raise PlannerError(f"CarShape.{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.wheelbase <= 0.0 or self.width <= 0.0:
            raise PlannerError("CarShape needs wheelbase > 0 and width > 0 [m]")
        if not 0.0 < self.max_steer < math.pi / 2:
            raise PlannerError(
                f"CarShape.max_steer must be in (0, pi/2) rad, got {self.max_steer!r}"
            )

    @property
    def length(self) -> float:
        """Bumper to bumper [m]."""
        return self.rear_overhang + self.wheelbase + self.front_overhang

    @property
    def min_radius(self) -> float:
        """Smallest turning radius of the rear axle [m]: wheelbase / tan(max_steer)."""
        return self.wheelbase / math.tan(self.max_steer)

    @property
    def centre_offset(self) -> float:
        """Distance [m] from the rear axle forward to the rectangle's centre."""
        return self.length / 2.0 - self.rear_overhang

    def rectangle(self, pose: ArrayLike, grow: float = 0.0) -> NDArray[np.float64]:
        """Corners (4, 2), counter-clockwise, of the body at rear-axle ``pose``, grown [m]."""
        x, y, psi = (float(v) for v in np.asarray(pose, dtype=float)[:3])
        c, s = math.cos(psi), math.sin(psi)
        cx, cy = x + self.centre_offset * c, y + self.centre_offset * s
        a, b = self.length / 2 + grow, self.width / 2 + grow
        local = np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
        return np.column_stack(
            [cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]]
        )


@njit(cache=True)
def _edt_at(edt, geo, px, py):  # pragma: no cover - compiled
    """Distance-transform value [cells] of the padded cell holding (px, py); 0 outside."""
    i = int(math.floor((px - geo[G_OX]) / geo[G_RES])) + 1
    j = int(math.floor((py - geo[G_OY]) / geo[G_RES])) + 1
    if i < 0 or j < 0 or j >= edt.shape[0] or i >= edt.shape[1]:
        return 0.0
    return edt[j, i]


@njit(cache=True)
def _interval(p, q, lim):  # pragma: no cover - compiled
    """dx range with |p * dx + q| <= lim (p may be 0)."""
    if abs(p) < 1e-12:
        if abs(q) <= lim:
            return -1e18, 1e18
        return 1.0, -1.0
    lo = (-lim - q) / p
    hi = (lim - q) / p
    if lo > hi:
        lo, hi = hi, lo
    return lo, hi


@njit(cache=True)
def _scan(occ, edt, geo, cx, cy, c, s):  # pragma: no cover - compiled
    """Exact test: is any occupied (padded) cell centre inside the grown rectangle?"""
    res = geo[G_RES]
    a = geo[G_A]
    b = geo[G_B]
    ext_y = abs(s) * a + abs(c) * b
    j0 = int(math.ceil((cy - ext_y - geo[G_OY]) / res - 0.5)) + 1
    j1 = int(math.floor((cy + ext_y - geo[G_OY]) / res - 0.5)) + 1
    ny, nx = occ.shape
    if j0 < 0 or j1 >= ny:
        return True
    for j in range(j0, j1 + 1):
        dy = geo[G_OY] + (j - 0.5) * res - cy
        lo1, hi1 = _interval(c, s * dy, a)
        lo2, hi2 = _interval(-s, c * dy, b)
        lo = max(lo1, lo2)
        hi = min(hi1, hi2)
        if lo > hi:
            continue
        i0 = int(math.ceil((cx + lo - geo[G_OX]) / res - 0.5)) + 1
        i1 = int(math.floor((cx + hi - geo[G_OX]) / res - 0.5)) + 1
        if i0 < 0 or i1 >= nx:
            return True
        i = i0
        while i <= i1:
            if occ[j, i]:
                return True
            i += max(1, int(math.ceil(edt[j, i] - 1e-6)))
    return False


@njit(cache=True)
def collides_one(occ, edt, geo, x, y, psi):  # pragma: no cover - compiled
    """Does the car at rear-axle pose (x, y, psi) come within the margin of an occupied cell?"""
    c = math.cos(psi)
    s = math.sin(psi)
    cx = x + geo[G_OFF] * c
    cy = y + geo[G_OFF] * s
    res = geo[G_RES]
    slack = geo[G_SLACK]  # [cells] cell-centre vs point
    d0 = _edt_at(edt, geo, cx, cy)
    if (d0 + slack) * res < geo[G_B]:
        return True
    if (d0 - slack) * res > geo[G_RCIRC]:
        return False
    clear = True
    step = 2.0 * geo[G_A] / N_DISKS
    for k in range(N_DISKS):
        t = -geo[G_A] + (k + 0.5) * step
        if (_edt_at(edt, geo, cx + t * c, cy + t * s) - slack) * res <= geo[G_RDISK]:
            clear = False
            break
    if clear:
        return False
    return _scan(occ, edt, geo, cx, cy, c, s)


@njit(cache=True)
def collides_many(occ, edt, geo, poses):  # pragma: no cover - compiled
    """collides_one for each pose (n, 3) -> bool (n,)."""
    out = np.empty(poses.shape[0], dtype=np.bool_)
    for k in range(poses.shape[0]):
        out[k] = collides_one(occ, edt, geo, poses[k, 0], poses[k, 1], poses[k, 2])
    return out


@njit(cache=True)
def any_collision(occ, edt, geo, poses):  # pragma: no cover - compiled
    """Does any of the poses (n, 3) collide? Stops at the first that does."""
    for k in range(poses.shape[0]):
        if collides_one(occ, edt, geo, poses[k, 0], poses[k, 1], poses[k, 2]):
            return True
    return False


@njit(cache=True)
def _clearance(occ, edt, geo, poses, length, width, off, geo0):  # pragma: no cover - compiled
    """Distance [m] from each bare rectangle to the nearest occupied cell (its square's centre)."""
    res = geo[G_RES]
    n_l = int(math.ceil(length / res)) + 1
    n_w = int(math.ceil(width / res)) + 1
    out = np.empty(poses.shape[0])
    for k in range(poses.shape[0]):
        x, y, psi = poses[k, 0], poses[k, 1], poses[k, 2]
        c = math.cos(psi)
        s = math.sin(psi)
        cx = x + off * c
        cy = y + off * s
        if _scan(occ, edt, geo0, cx, cy, c, s):
            out[k] = 0.0
            continue
        best = 1e18
        for q in range(2 * (n_l + n_w)):  # points round the boundary
            if q < n_l:
                u, v = -length / 2 + length * q / (n_l - 1), -width / 2
            elif q < 2 * n_l:
                u, v = -length / 2 + length * (q - n_l) / (n_l - 1), width / 2
            elif q < 2 * n_l + n_w:
                u, v = -length / 2, -width / 2 + width * (q - 2 * n_l) / (n_w - 1)
            else:
                u, v = length / 2, -width / 2 + width * (q - 2 * n_l - n_w) / (n_w - 1)
            d = _edt_at(edt, geo, cx + c * u - s * v, cy + s * u + c * v)
            if d < best:
                best = d
        out[k] = max(0.0, (best - 0.5) * res)
    return out


class FootprintChecker:
    """The car's rectangle (+ ``margin`` [m]) against ``grid`` (true obstacles, not inflated).

    Occupied cells are obstacles or outside the drivable area; everything beyond the grid counts
    as occupied. The compiled arrays (``occ``, ``edt``: the grid padded by one occupied cell, and
    its distance transform in cells) and ``geo`` are what the search uses directly.
    """

    def __init__(self, grid: OccupancyGrid, car: CarShape, margin: float = 0.1) -> None:
        if not isinstance(grid, OccupancyGrid):
            raise PlannerError(f"grid must be a planner.OccupancyGrid, got {type(grid).__name__}")
        if not isinstance(car, CarShape):
            raise PlannerError(f"car must be a planner.CarShape, got {type(car).__name__}")
        margin = float(margin)
        if not math.isfinite(margin) or margin < 0.0:
            raise PlannerError(f"margin must be a finite clearance >= 0 [m], got {margin!r}")
        self.grid = grid
        self.car = car
        self.margin = margin
        occ = np.pad(grid.occupied, 1, constant_values=True)
        self.occ = np.ascontiguousarray(occ)
        self.edt = np.ascontiguousarray(ndimage.distance_transform_edt(~occ), dtype=np.float64)
        self.geo = self._geometry(margin + grid.resolution * math.sqrt(0.5))
        self._geo_bare = self._geometry(grid.resolution * math.sqrt(0.5))

    def _geometry(self, grow: float) -> NDArray[np.float64]:
        car, res = self.car, self.grid.resolution
        a, b = car.length / 2 + grow, car.width / 2 + grow
        geo = np.zeros(9)
        geo[G_OX], geo[G_OY] = self.grid.origin
        geo[G_RES] = res
        geo[G_OFF] = car.centre_offset
        geo[G_A], geo[G_B] = a, b
        geo[G_RDISK] = math.hypot(a / N_DISKS, b)
        geo[G_RCIRC] = math.hypot(a, b)
        geo[G_SLACK] = math.sqrt(0.5)  # a point is within half a diagonal of its cell centre
        return geo

    @staticmethod
    def _poses(poses: ArrayLike) -> NDArray[np.float64]:
        arr = np.asarray(poses, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise PlannerError(f"poses must be (n, 3) rear-axle x, y, psi; got shape {arr.shape}")
        return np.ascontiguousarray(arr[:, :3])

    def collides(self, poses: ArrayLike) -> NDArray[np.bool_]:
        """Per pose (n, 3) [m, m, rad]: does the rectangle + margin touch an occupied cell?"""
        return collides_many(self.occ, self.edt, self.geo, self._poses(poses))

    def clearance(self, poses: ArrayLike) -> NDArray[np.float64]:
        """Per pose: distance [m] from the bare rectangle to the nearest obstacle (0 if touching).

        Measured to occupied cell centres minus half a cell, so it is good to about one cell.
        """
        car = self.car
        return _clearance(
            self.occ,
            self.edt,
            self.geo,
            self._poses(poses),
            car.length,
            car.width,
            car.centre_offset,
            self._geo_bare,
        )
