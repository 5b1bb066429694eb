"""Occupancy grid: a boolean raster of the car park in world coordinates."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.errors import GridError


@dataclass(frozen=True)
class OccupancyGrid:
    """Boolean occupancy raster.

    ``occupied[j, i]`` is the cell in column ``i`` (x) and row ``j`` (y); ``resolution`` is the cell
    size [m]; ``origin`` is the world (x, y) [m] of the lower-left corner of cell (0, 0); y grows
    with j. Everything outside the raster counts as occupied.
    """

    occupied: NDArray[np.bool_]
    resolution: float  # [m]
    origin: tuple[float, float] = (0.0, 0.0)  # [m]

    def __post_init__(self) -> None:
        mask = np.asarray(self.occupied)
        if mask.ndim != 2:
            raise GridError(
                f"occupied must be a 2-D array (ny, nx), got shape {mask.shape}; "
                "pass mask[j, i] with row j (y) and column i (x)"
            )
        if mask.shape[0] < 3 or mask.shape[1] < 3:
            raise GridError(f"occupied must be at least 3 x 3 cells, got shape {mask.shape}")
        if mask.dtype != np.bool_:
            if not np.issubdtype(mask.dtype, np.integer) or not np.isin(mask, (0, 1)).all():
                raise GridError(
                    f"occupied must be a boolean array (or 0/1 integers), got dtype {mask.dtype}"
                )
            mask = mask.astype(bool)
        res = float(self.resolution)
        if not math.isfinite(res) or res <= 0.0:
            raise GridError(f"resolution must be a positive finite cell size [m], got {res!r}")
        try:
            ox, oy = (float(v) for v in self.origin)
        except (TypeError, ValueError) as exc:
            raise GridError(f"origin must be a world (x, y) pair [m], got {self.origin!r}") from exc
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise GridError(f"origin must be finite, got {self.origin!r}")
        mask = np.array(mask, dtype=bool, copy=True)
        mask.setflags(write=False)
        object.__setattr__(self, "occupied", mask)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "origin", (ox, oy))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): rows and columns."""
        ny, nx = self.occupied.shape
        return int(ny), int(nx)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) [m] for ``imshow(..., origin="lower", extent=grid.extent)``."""
        ny, nx = self.shape
        x0, y0 = self.origin
        return (x0, x0 + nx * self.resolution, y0, y0 + ny * self.resolution)

    def sample(self, values: NDArray, points: ArrayLike) -> NDArray:
        """``values`` (ny, nx) on this grid's raster at the cells holding ``points`` (k, 2) [m];
        points outside the grid give ``values``' zero (False for a mask)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        i = np.floor((pts[:, 0] - self.origin[0]) / self.resolution).astype(np.intp)
        j = np.floor((pts[:, 1] - self.origin[1]) / self.resolution).astype(np.intp)
        ny, nx = self.shape
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        out = np.zeros(len(pts), dtype=values.dtype)
        out[inside] = values[j[inside], i[inside]]
        return out

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """The (i, j) cell containing world point (x, y) [m]; GridError if outside the grid."""
        i = math.floor((float(x) - self.origin[0]) / self.resolution)
        j = math.floor((float(y) - self.origin[1]) / self.resolution)
        ny, nx = self.shape
        if not (0 <= i < nx and 0 <= j < ny):
            xmin, xmax, ymin, ymax = self.extent
            raise GridError(
                f"point ({x:.3f}, {y:.3f}) m is outside the grid "
                f"x in [{xmin:.3f}, {xmax:.3f}), y in [{ymin:.3f}, {ymax:.3f}); "
                "choose a point inside the car park or enlarge the grid"
            )
        return int(i), int(j)

    def cell_to_world(self, i: ArrayLike, j: ArrayLike) -> tuple[Any, Any]:
        """World (x, y) [m] of the centre of cell (i, j) (arrays broadcast too)."""
        x = self.origin[0] + (np.asarray(i, dtype=float) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(j, dtype=float) + 0.5) * self.resolution
        if np.ndim(x) == 0 and np.ndim(y) == 0:
            return float(x), float(y)
        return x, y

    def is_free(self, i: int, j: int) -> bool:
        """True if (i, j) is inside the grid and not occupied."""
        ny, nx = self.shape
        return 0 <= i < nx and 0 <= j < ny and not bool(self.occupied[j, i])

    def with_occupied(self, mask: ArrayLike) -> OccupancyGrid:
        """This grid with the cells of ``mask`` (ny, nx, bool) occupied too, e.g. moving cars'
        inflated footprints and sweeps added to the parked lot each control period (then
        ``field.update(grid.with_occupied(cars))``)."""
        extra = np.asarray(mask)
        if extra.shape != self.occupied.shape:
            raise GridError(
                f"mask has shape {extra.shape}; it must match the grid's {self.occupied.shape}"
            )
        if extra.dtype != np.bool_:
            raise GridError(f"mask must be boolean, got dtype {extra.dtype}")
        return OccupancyGrid(self.occupied | extra, self.resolution, self.origin)
