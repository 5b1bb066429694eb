"""A second family of dense car parks for the solver benchmarks, made unlike
:func:`planner.synthetic.car_park`: a walled 100 x 60 m lot with three double rows whose
back-to-back bays are split by a thin kerb, structural pillars on the kerbs, a 2.6 m bay pitch
and parked cars of mixed sizes standing off-centre in their bays.

Every obstacle and the wall are inflated by :data:`planner.synthetic.INFLATION` (the ego's
half-width plus a margin), as in the first family, so both families pose the same problem to
the solver on grids of the same size.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from planner.grid import OccupancyGrid
from planner.synthetic import INFLATION, Lot

LOT_W = 100.0  # [m] lot extent in x, walls included
LOT_H = 60.0  # [m] lot extent in y, walls included
WALL = 0.3  # [m] thickness of the wall round the lot
ROAD = 6.0  # [m] access roads along the west and the east wall
AISLE = 6.6  # [m] aisle width
BAY_D = 5.0  # [m] bay depth (along the car)
PITCH = 2.6  # [m] bay width along the aisle
KERB = 0.2  # [m] kerb between back-to-back bays
PILLAR = 0.6  # [m] side of a square pillar on the kerb
PILLAR_EVERY = 6  # a pillar at every 6th bay boundary
CAR_W = (1.75, 1.95)  # [m] range of parked car widths
CAR_L = (4.2, 4.9)  # [m] range of parked car lengths
JITTER = 0.2  # [m] largest offset of a car from its bay's centre, each axis


def _rows() -> list[tuple[float, int]]:
    """(y of the bay's aisle-side edge, facing): facing +1 opens to the aisle below, -1 above."""
    rows = []
    y = WALL + AISLE
    while y + 2 * BAY_D + KERB + AISLE <= LOT_H - WALL + 1e-9:
        rows.append((y, +1))
        rows.append((y + 2 * BAY_D + KERB, -1))
        y += 2 * BAY_D + KERB + AISLE
    return rows


def walled_lot(
    resolution: float,
    rng: np.random.Generator,
    occupancy: float = 0.8,
    inflation: float = INFLATION,
) -> Lot:
    """The walled lot at ``resolution`` [m] with a share ``occupancy`` of its bays taken."""
    n_per_row = int((LOT_W - 2 * WALL - 2 * ROAD) // PITCH)
    x0 = WALL + ROAD
    bays = [(x0 + k * PITCH, y, f) for y, f in _rows() for k in range(n_per_row)]
    order = rng.permutation(len(bays))
    goal_bay = int(order[0])
    taken = order[1 : 1 + int(round(occupancy * len(bays)))]
    boxes = []  # xmin, ymin, xmax, ymax [m]
    for b in taken:
        x, y, f = bays[b]
        w, length = rng.uniform(*CAR_W), rng.uniform(*CAR_L)
        dx, dy = rng.uniform(-JITTER, JITTER, size=2)
        cx = x + 0.5 * PITCH + dx
        cy = (y + 0.5 * BAY_D if f > 0 else y - 0.5 * BAY_D) + dy
        boxes.append((cx - 0.5 * w, cy - 0.5 * length, cx + 0.5 * w, cy + 0.5 * length))
    cars = np.array(boxes, dtype=float).reshape(-1, 4)
    fixed = []
    for y, f in _rows():
        if f < 0:  # one kerb per double row, between its back-to-back bays
            ky = y - BAY_D - KERB
            fixed.append((x0, ky, x0 + n_per_row * PITCH, ky + KERB))
            for k in range(0, n_per_row + 1, PILLAR_EVERY):
                px, py = x0 + k * PITCH, ky + 0.5 * KERB
                fixed.append(
                    (px - 0.5 * PILLAR, py - 0.5 * PILLAR, px + 0.5 * PILLAR, py + 0.5 * PILLAR)
                )
    nx, ny = int(round(LOT_W / resolution)), int(round(LOT_H / resolution))
    xc = (np.arange(nx) + 0.5) * resolution
    yc = (np.arange(ny) + 0.5) * resolution
    raw = np.zeros((ny, nx), dtype=bool)
    for bx0, by0, bx1, by1 in [*map(tuple, cars), *fixed]:
        raw[np.ix_((yc >= by0) & (yc <= by1), (xc >= bx0) & (xc <= bx1))] = True
    wall = (
        (xc[None, :] < WALL)
        | (xc[None, :] > LOT_W - WALL)
        | (yc[:, None] < WALL)
        | (yc[:, None] > LOT_H - WALL)
    )
    raw |= wall
    dist = ndimage.distance_transform_edt(~np.pad(raw, 1, constant_values=True)) * resolution
    grid = OccupancyGrid(
        occupied=(dist <= inflation)[1:-1, 1:-1], resolution=resolution, origin=(0.0, 0.0)
    )
    gx, gy, f = bays[goal_bay]
    goal = (gx + 0.5 * PITCH, gy + 0.5 * BAY_D if f > 0 else gy - 0.5 * BAY_D)
    start = (WALL + 0.5 * ROAD, LOT_H - WALL - 0.5 * AISLE)
    return Lot(grid=grid, start=start, goal=goal, raw=raw, cars=cars)
