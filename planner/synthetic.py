"""Synthetic rasters for tests and benchmarks: a 100 x 60 m car park and a maze (no SUMO).

The car park: access road on the left (6.5 m), aisles 6.5 m, double rows of 2.5 x 5.0 m bays,
a share of bays with a 4.5 x 1.8 m car, obstacles and the lot wall inflated by 1.0 m (the ego's
half-width 0.9 m + a 0.1 m margin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner import _kernels as K
from planner.grid import OccupancyGrid

LOT_W = 100.0  # [m] lot extent in x
LOT_H = 60.0  # [m] lot extent in y
ROAD = 6.5  # [m] access road width (left side) and aisle width
BAY_W = 2.5  # [m] bay width (along the aisle)
BAY_L = 5.0  # [m] bay length
CAR_L = 4.5  # [m] parked car length
CAR_W = 1.8  # [m] parked car width
INFLATION = 1.0  # [m] ego half-width 0.9 m + margin 0.1 m


@dataclass(frozen=True)
class Lot:
    """A rasterised car park: inflated grid, start and goal [m], and the raw (uninflated) mask."""

    grid: OccupancyGrid
    start: tuple[float, float]  # [m]
    goal: tuple[float, float]  # [m]
    raw: NDArray[np.bool_]
    cars: NDArray[np.float64]  # (n, 4): xmin, ymin, xmax, ymax [m]


def _bays() -> list[tuple[float, float, int]]:
    """(x_left, y_bottom, facing) of every bay; facing +1 opens to the aisle below, -1 above."""
    bays = []
    n_per_row = int((LOT_W - ROAD) // BAY_W)
    # bottom aisle y 0..6.5; double rows of bays (back to back) between aisles
    y = ROAD
    while y + 2 * BAY_L + ROAD <= LOT_H + 1e-9:
        for k in range(n_per_row):
            x = ROAD + k * BAY_W
            bays.append((x, y, +1))  # opens down to the aisle below
            bays.append((x, y + BAY_L, -1))  # opens up to the aisle above
        y += 2 * BAY_L + ROAD
    return bays


def car_park(
    resolution: float,
    rng: np.random.Generator,
    occupancy: float = 0.35,
    inflation: float = INFLATION,
) -> Lot:
    """The 100 x 60 m car park at ``resolution`` [m] with a share ``occupancy`` of bays taken."""
    bays = _bays()
    n = len(bays)
    order = rng.permutation(n)
    goal_bay = int(order[0])
    taken = order[1 : 1 + int(round(occupancy * n))]
    cars = []
    for b in taken:
        x, y, _ = bays[b]
        cx, cy = x + 0.5 * BAY_W, y + 0.5 * BAY_L
        cars.append((cx - 0.5 * CAR_W, cy - 0.5 * CAR_L, cx + 0.5 * CAR_W, cy + 0.5 * CAR_L))
    car_arr = np.array(cars, dtype=float).reshape(-1, 4)
    nx = int(round(LOT_W / resolution))
    ny = int(round(LOT_H / resolution))
    xc = (np.arange(nx) + 0.5) * resolution
    yc = (np.arange(ny) + 0.5) * resolution
    raw = np.zeros((ny, nx), dtype=bool)
    for x0, y0, x1, y1 in car_arr:
        ci = (xc >= x0) & (xc <= x1)
        cj = (yc >= y0) & (yc <= y1)
        raw[np.ix_(cj, ci)] = True
    # lot wall: a one-cell rim, so the inflation also keeps the ego off the boundary
    walled = np.pad(raw, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~walled) * resolution
    inflated = (dist <= inflation)[1:-1, 1:-1]
    grid = OccupancyGrid(occupied=inflated, resolution=resolution, origin=(0.0, 0.0))
    gx, gy, facing = bays[goal_bay]
    goal = (gx + 0.5 * BAY_W, gy + 0.5 * BAY_L)
    start = (0.5 * ROAD, LOT_H - 0.5 * ROAD - 2.0)
    _ = facing
    return Lot(grid=grid, start=start, goal=goal, raw=raw, cars=car_arr)


def maze(
    n_cells: int, corridor: int, wall: int, rng: np.random.Generator
) -> tuple[OccupancyGrid, tuple[float, float], tuple[float, float], int]:
    """A perfect maze (randomised DFS) of n_cells x n_cells rooms, unit resolution.

    Returns (grid, start, goal, path_cells): start in the first room, goal at the free cell
    farthest from it by 4-neighbour BFS (path_cells steps).
    """
    pitch = corridor + wall
    size = n_cells * pitch + wall
    occ = np.ones((size, size), dtype=bool)
    seen = np.zeros((n_cells, n_cells), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True

    def room(ci: int, cj: int) -> tuple[slice, slice]:
        return (
            slice(wall + cj * pitch, wall + cj * pitch + corridor),
            slice(wall + ci * pitch, wall + ci * pitch + corridor),
        )

    occ[room(0, 0)] = False
    while stack:
        ci, cj = stack[-1]
        nbrs = [
            (ci + di, cj + dj)
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= ci + di < n_cells and 0 <= cj + dj < n_cells and not seen[cj + dj, ci + di]
        ]
        if not nbrs:
            stack.pop()
            continue
        ni, nj = nbrs[int(rng.integers(len(nbrs)))]
        seen[nj, ni] = True
        occ[room(ni, nj)] = False
        rs, cs = room(ci, cj)
        rn, cn = room(ni, nj)
        occ[
            min(rs.start, rn.start) : max(rs.stop, rn.stop),
            min(cs.start, cn.start) : max(cs.stop, cn.stop),
        ] = False  # noqa: E501
        stack.append((ni, nj))
    grid = OccupancyGrid(occupied=occ, resolution=1.0, origin=(0.0, 0.0))
    s = (wall + 0.5, wall + 0.5)
    d = K.bfs_distance(~occ, wall, wall)
    j, i = np.unravel_index(int(np.argmax(d)), d.shape)
    goal = (float(i) + 0.5, float(j) + 0.5)
    return grid, s, goal, int(d[j, i])
