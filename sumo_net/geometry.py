"""Lot geometry (bays, drivable polygons, boundary), rasterisation and occupancy grids."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from sumo_net.errors import ScenarioError
from sumo_net.lot import EGO_LENGTH, EGO_WIDTH, Bay, LotSpec

if TYPE_CHECKING:
    from planner import OccupancyGrid


SEAM_TOL = 0.02  # [m] gaps narrower than this between drivable polygons are closed


@dataclass(frozen=True, eq=False)
class LotGeometry:
    """Geometry of a built car park or free area, in world coordinates [m].

    A generated lot has bays, lanes, junctions and aprons as ``drivable`` polygons; a free area
    has no bays and its ``boundary`` polygon is its one drivable polygon. ``obstacles`` are
    static polygons that are not drivable: a free area's ``[[obstacle]]`` polygons, and a lot's
    kerbed islands (``LotSpec.islands``) and ``[[obstacle]]`` polygons.
    """

    bays: tuple[Bay, ...]
    drivable: tuple[np.ndarray, ...]  # polygons (k, 2): lanes, junctions, bays, aprons
    boundary: np.ndarray  # (k, 2) lot outline, counter-clockwise
    bounds: tuple[float, float, float, float]  # (xmin, ymin, xmax, ymax)
    lanes: dict[str, np.ndarray] = field(default_factory=dict)  # edge id -> lane centre line
    lot: LotSpec | None = None
    obstacles: tuple[np.ndarray, ...] = ()  # (k, 2) polygons, counter-clockwise

    @cached_property
    def _by_id(self) -> dict[str, Bay]:
        return {b.id: b for b in self.bays}

    def bay(self, bay_id: str) -> Bay:
        """The bay ``bay_id``; ScenarioError if there is none."""
        try:
            return self._by_id[bay_id]
        except KeyError:
            if not self.bays:
                raise ScenarioError(
                    f"bay {bay_id!r} does not exist; this area has no bays "
                    "(give ego.goal as a pose)"
                ) from None
            raise ScenarioError(
                f"bay {bay_id!r} does not exist; this lot has {self.bays[0].id}..{self.bays[-1].id}"
            ) from None

    def boundary_segments(self) -> np.ndarray:
        """The lot outline as wall segments, shape (m, 2, 2)."""
        b = self.boundary
        return np.stack([b, np.roll(b, -1, axis=0)], axis=1)

    def contains(self, points: np.ndarray, tol: float = SEAM_TOL) -> np.ndarray:
        """Which points (n, 2) lie inside the drivable area and outside every obstacle.

        A point within ``tol`` [m] (along x or y) of a drivable polygon counts as inside: SUMO's
        lane shapes leave ~1 cm seams between neighbouring lanes, and an aisle's centre line
        runs exactly along one.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        inside = np.zeros(len(pts), dtype=bool)
        for dx, dy in ((0.0, 0.0), (tol, 0.0), (-tol, 0.0), (0.0, tol), (0.0, -tol)):
            shifted = pts + np.array([dx, dy])
            for poly in self.drivable:
                inside |= points_in_polygon(shifted, poly)
        for poly in self.obstacles:
            inside &= ~points_in_polygon(pts, poly)
        return inside


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing-number test (half-open rule), vectorised over ``points`` (n, 2)."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    px, py = poly[:, 0], poly[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    for ax, ay, bx, by in zip(px, py, qx, qy, strict=True):
        if ay == by:
            continue
        cond = (ay > y) != (by > y)
        xc = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= cond & (x < xc)
    return inside


def _rasterise(mask: np.ndarray, poly: np.ndarray, origin: tuple[float, float], res: float) -> None:
    """Set ``mask`` cells whose centre lies in ``poly`` (bounding-box window only)."""
    ny, nx = mask.shape
    i0 = max(int(math.floor((poly[:, 0].min() - origin[0]) / res)), 0)
    i1 = min(int(math.ceil((poly[:, 0].max() - origin[0]) / res)) + 1, nx)
    j0 = max(int(math.floor((poly[:, 1].min() - origin[1]) / res)), 0)
    j1 = min(int(math.ceil((poly[:, 1].max() - origin[1]) / res)) + 1, ny)
    if i1 <= i0 or j1 <= j0:
        return
    xs = origin[0] + (np.arange(i0, i1) + 0.5) * res
    ys = origin[1] + (np.arange(j0, j1) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    inside = points_in_polygon(pts, poly).reshape(gy.shape)
    mask[j0:j1, i0:i1] |= inside


def rasterise(
    polygons: Iterable[np.ndarray], shape: tuple[int, int], origin: tuple[float, float], res: float
) -> np.ndarray:
    """Boolean mask (ny, nx) of cells whose centre lies in any of ``polygons``."""
    mask = np.zeros(shape, dtype=bool)
    for poly in polygons:
        _rasterise(mask, np.asarray(poly, dtype=float), origin, res)
    return mask


def grid_shape(
    bounds: Sequence[float], resolution: float
) -> tuple[tuple[int, int], tuple[float, float]]:
    """(ny, nx) and origin of a grid at ``resolution`` [m] covering ``bounds``."""
    xmin, ymin, xmax, ymax = bounds
    nx = int(math.ceil((xmax - xmin) / resolution - 1e-9))
    ny = int(math.ceil((ymax - ymin) / resolution - 1e-9))
    return (ny, nx), (float(xmin), float(ymin))


def occupancy_mask(
    geometry: LotGeometry,
    resolution: float,
    obstacles: np.ndarray | None = None,
    inflation: float = 0.0,
) -> tuple[np.ndarray, tuple[float, float]]:
    """The occupied mask (ny, nx) and its origin; see `occupancy_grid`."""
    if not (isinstance(resolution, int | float) and 0.005 <= resolution <= 5.0):
        raise ScenarioError(f"resolution = {resolution!r} m; allowed 0.005..5.0 m")
    if not (isinstance(inflation, int | float) and 0.0 <= inflation <= 10.0):
        raise ScenarioError(f"inflation = {inflation!r} m; allowed 0..10 m")
    shape, origin = grid_shape(geometry.bounds, float(resolution))
    drivable = rasterise(geometry.drivable, shape, origin, resolution)
    # SUMO's lane shapes leave ~1 cm seams between neighbouring lanes of one edge; cell centres
    # on such a seam would read as a wall across the aisle. Close gaps narrower than one cell.
    drivable = ndimage.binary_closing(drivable, structure=np.ones((3, 3), bool), border_value=1)
    occupied = ~drivable
    # netconvert's junction shapes can overhang the lot's outline at the gates; the outline is
    # what bounds the cars (the co-simulation's collision check uses it), so it bounds the grid too
    occupied |= ~rasterise((np.asarray(geometry.boundary, dtype=float),), shape, origin, resolution)
    if geometry.obstacles:
        occupied |= rasterise(geometry.obstacles, shape, origin, resolution)
    if obstacles is not None:
        obs = np.asarray(obstacles, dtype=float)
        if obs.ndim != 3 or obs.shape[1:] != (4, 2):
            raise ScenarioError(f"obstacles has shape {obs.shape}; expected (n, 4, 2) rectangles")
        occupied |= rasterise(obs, shape, origin, resolution)
    if inflation > 0.0 and occupied.any():
        dist = ndimage.distance_transform_edt(~occupied) * resolution
        occupied |= dist <= inflation
    return occupied, origin


def occupancy_grid(
    geometry: LotGeometry,
    resolution: float,
    obstacles: np.ndarray | None = None,
    inflation: float = 0.0,
) -> OccupancyGrid:
    """Rasterise the lot into a ``planner.OccupancyGrid`` covering ``geometry.bounds``.

    A cell is occupied when its centre lies outside every drivable polygon, inside any of the
    geometry's obstacle polygons (``geometry.obstacles``) or inside any of the ``obstacles``
    rectangles (n, 4, 2), e.g. parked cars; then every cell within ``inflation`` [m] (centre
    to centre) of an occupied cell is occupied too.
    """
    from planner import OccupancyGrid  # lazy: planner pulls in numba

    occupied, origin = occupancy_mask(geometry, resolution, obstacles, inflation)
    return OccupancyGrid(occupied=occupied, resolution=float(resolution), origin=origin)


def car_rectangle(
    centre: np.ndarray, heading: float, length: float = EGO_LENGTH, width: float = EGO_WIDTH
) -> np.ndarray:
    """Corners (4, 2), counter-clockwise, of a car rectangle centred at ``centre``."""
    c, s = math.cos(heading), math.sin(heading)
    f = np.array([c, s]) * length / 2
    lat = np.array([-s, c]) * width / 2
    return np.array([centre - f - lat, centre + f - lat, centre + f + lat, centre - f + lat])


def parked_footprints(
    geometry: LotGeometry,
    bay_ids: Iterable[str],
    length: float = EGO_LENGTH,
    width: float = EGO_WIDTH,
) -> np.ndarray:
    """Rectangles (n, 4, 2) of cars parked nose-in, as SUMO places them.

    SUMO puts the front-bumper centre at the bay's ``space`` point and extends the body
    ``length`` backwards along the bay heading.
    """
    out = []
    for bid in bay_ids:
        bay = geometry.bay(bid)
        u = bay.direction
        front = np.array(bay.space[:2])
        out.append(car_rectangle(front - u * length / 2, bay.heading, length, width))
    return np.array(out, dtype=float).reshape(-1, 4, 2)


def analytic_geometry(spec: LotSpec, obstacles: Sequence[np.ndarray] = ()) -> LotGeometry:
    """Lot geometry without SUMO: roads as rectangles (junction squares included).

    ``obstacles``: extra static polygons (a scenario's ``[[obstacle]]``), added to the lot's
    islands.
    """
    lay = spec.layout
    b = lay.boundary
    bounds = (
        float(b[:, 0].min()),
        float(b[:, 1].min()),
        float(b[:, 0].max()),
        float(b[:, 1].max()),
    )
    return LotGeometry(
        bays=lay.bays,
        drivable=(*lay.roads, *(bay.polygon for bay in lay.bays), *lay.aprons),
        boundary=b,
        bounds=bounds,
        lanes=dict(lay.lanes),
        lot=spec,
        obstacles=(*lay.islands, *obstacles),
    )
