"""An elastic band that moves the field's path to the middle of the free space.

The field's steepest-descent path is a path for a *point*: it hugs inner corners (harmonic
potentials bend the flow round them). The band resamples it every ``SPACING`` and relaxes it for a
fixed number of iterations under two forces, smoothing (towards the midpoint of its neighbours)
and clearance (up the gradient of the distance to the nearest obstacle, while closer than
``target_clearance``). It keeps the route the field chose and moves it to the middle of aisles.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from planner.grid import OccupancyGrid

SPACING = 0.25  # [m] resampling step of refined paths
TARGET_CLEARANCE = 3.2  # [m] the band pushes the path off obstacles closer than this
BAND_ITERATIONS = 300
TAPER_LENGTH = 6.0  # [m] the band's clearance push fades to zero over this before a fixed tail


def resample(path: np.ndarray, spacing: float = SPACING) -> np.ndarray:
    """Points every ``spacing`` [m] of arc length, first and last kept."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    path, seg = path[keep], seg[seg > 1e-9]
    if len(path) < 2:
        return path.copy()
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(math.ceil(s[-1] / spacing)), 1)
    t = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(t, s, path[:, 0]), np.interp(t, s, path[:, 1])])


def centre_path(
    path: np.ndarray,
    clearance: np.ndarray,
    origin: tuple[float, float],
    resolution: float,
    free: np.ndarray,
    target_clearance: float = TARGET_CLEARANCE,
    iterations: int = BAND_ITERATIONS,
    fixed_tail: int = 0,
) -> np.ndarray:
    """Elastic-band centring of ``path`` (k, 2) in a clearance map [m] (ny, nx).

    ``free`` (ny, nx) is where the reference point may go (the inflated grid's free cells); a move
    into a non-free cell is undone. The first point and the last ``max(fixed_tail, 1)`` points stay
    where they are (``path`` is then used as given, not resampled).
    """
    p = path.copy() if fixed_tail else resample(path)
    stop = len(p) - max(fixed_tail, 1)
    if len(p) < 3:
        return p
    gy, gx = np.gradient(clearance, resolution)
    x0, y0 = origin

    def sample(field: np.ndarray, pts: np.ndarray, order: int = 1) -> np.ndarray:
        ci = (pts[:, 0] - x0) / resolution - 0.5
        cj = (pts[:, 1] - y0) / resolution - 0.5
        return ndimage.map_coordinates(field, [cj, ci], order=order, mode="nearest")

    # the clearance push fades out over the last TAPER_LENGTH before a fixed tail, so the band
    # joins the tail smoothly instead of pushing its last free points off it (a kink the car's
    # body cannot follow)
    weight = np.ones(stop - 1)
    if fixed_tail and TAPER_LENGTH > 0:
        to_tail = (stop - 1 - np.arange(1, stop)) * SPACING  # [m] before the tail's first point
        weight = np.clip(to_tail / TAPER_LENGTH, 0.0, 1.0)
    for _ in range(iterations):
        inner = p[1:stop]
        smooth = 0.5 * (p[: stop - 1] + p[2 : stop + 1]) - inner
        d = sample(clearance, inner)
        push = (weight * np.clip(target_clearance - d, 0.0, None))[:, None] * np.column_stack(
            [sample(gx, inner), sample(gy, inner)]
        )
        moved = inner + 0.4 * smooth + 0.15 * push
        ok = sample(free.astype(float), moved, order=0) > 0.5
        inner[ok] = moved[ok]
        p[1:stop] = inner
    return resample(p)


class Band:
    """The band of one plan: clearance map and free mask computed once, applied to many paths.

    ``obstacles`` is the grid of true obstacles (its distance transform is the clearance map);
    ``inflated`` the planner's inflated grid (where the reference point may go).
    """

    def __init__(self, obstacles: OccupancyGrid, inflated: OccupancyGrid) -> None:
        self.origin = obstacles.origin
        self.resolution = obstacles.resolution
        self.clearance = ndimage.distance_transform_edt(~obstacles.occupied) * self.resolution
        self.free = ~inflated.occupied

    def __call__(self, path: np.ndarray, fixed_tail: int = 0) -> np.ndarray:
        """``path`` (k, 2) centred (see :func:`centre_path`)."""
        return centre_path(
            path, self.clearance, self.origin, self.resolution, self.free, fixed_tail=fixed_tail
        )
