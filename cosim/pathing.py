"""From the harmonic field's path to a path a car can follow.

The field's steepest-descent path is a path for a *point*: it hugs inner corners (harmonic
potentials bend the flow round them) and, near a bay, enters along the middle of the free space
without regard to the car's turning radius. A car is a 4.5 m rectangle with a 4 m minimum turning
radius, so two steps follow the field (both beyond the paper):

1. **Centring** (an elastic band): the path is resampled every 0.25 m and relaxed for a fixed
   number of iterations under two forces — smoothing (towards the midpoint of its neighbours) and
   clearance (up the gradient of the distance to the nearest obstacle, while closer than
   ``target_clearance``). It keeps the route the field chose and moves it to the middle of aisles.
2. **Bay entry**: the last part is replaced by a drivable entry manoeuvre (straight along the
   aisle, one arc of radius R >= the car's minimum, straight into the bay): of a small family of
   such manoeuvres that keep the car's rectangle in the drivable area, the one with the largest
   clearance to the parked cars, joined to the centred path by a cubic Hermite blend.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from control import VehicleParams
from sumo_net import occupancy_grid

SPACING = 0.25  # [m] resampling step of refined paths
TARGET_CLEARANCE = 3.2  # [m] the band pushes the path off obstacles closer than this
BAND_ITERATIONS = 300
APPROACH_RUN = 5.0  # [m] straight run along the aisle before the entry arc
BLEND_LENGTH = 7.0  # [m] Hermite blend from the centred path onto the approach run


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
) -> np.ndarray:
    """Elastic-band centring of ``path`` (k, 2) in a clearance map [m] (ny, nx).

    ``free`` (ny, nx) is where the reference point may go (the inflated grid's free cells); a move
    into a non-free cell is undone. The first and last points stay where they are.
    """
    p = resample(path)
    if len(p) < 3:
        return p
    gy, gx = np.gradient(clearance, resolution)
    x0, y0 = origin

    def sample(field: np.ndarray, pts: np.ndarray, order: int = 1) -> np.ndarray:
        ci = (pts[:, 0] - x0) / resolution - 0.5
        cj = (pts[:, 1] - y0) / resolution - 0.5
        return ndimage.map_coordinates(field, [cj, ci], order=order, mode="nearest")

    for _ in range(iterations):
        inner = p[1:-1]
        smooth = 0.5 * (p[:-2] + p[2:]) - inner
        d = sample(clearance, inner)
        push = np.clip(target_clearance - d, 0.0, None)[:, None] * np.column_stack(
            [sample(gx, inner), sample(gy, inner)]
        )
        moved = inner + 0.4 * smooth + 0.15 * push
        ok = sample(free.astype(float), moved, order=0) > 0.5
        inner[ok] = moved[ok]
        p[1:-1] = inner
    return resample(p)


def _hermite(p0: np.ndarray, t0: np.ndarray, p1: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """Cubic Hermite curve from p0 (tangent t0) to p1 (tangent t1), sampled at 0.1 m-ish."""
    length = float(np.linalg.norm(p1 - p0))
    n = max(int(length / 0.1), 4)
    s = np.linspace(0.0, 1.0, n)[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * length * t0 + h01 * p1 + h11 * length * t1


def _outline(rects: np.ndarray, step: float = 0.1) -> np.ndarray:
    """Points every ~``step`` [m] along the edges of rectangles (n, 4, 2) → (n * k, 2)."""
    a = rects
    b = np.roll(rects, -1, axis=1)
    k = max(int(math.ceil(float(np.linalg.norm(a[0, 1] - a[0, 0])) / step)), 2)
    t = np.linspace(0.0, 1.0, k, endpoint=False)[None, None, :, None]
    pts = a[:, :, None, :] + t * (b - a)[:, :, None, :]
    return pts.reshape(-1, 2)


def _arc_poses(goal: np.ndarray, h: float, approach: float, radius: float, s0: float) -> np.ndarray:
    """Rear-axle poses (k, 3): approach run, one arc onto heading ``h``, ``s0`` m straight in."""
    delta = (h - approach + math.pi) % (2 * math.pi) - math.pi
    sig = 1.0 if delta > 0 else -1.0
    hdir = np.array([math.cos(h), math.sin(h)])
    q = goal - s0 * hdir
    ctr = q + sig * radius * np.array([-math.sin(h), math.cos(h)])
    phis = np.linspace(approach, approach + delta, max(int(abs(delta) * radius / 0.1), 2))
    arc = ctr - sig * radius * np.column_stack([-np.sin(phis), np.cos(phis)])
    a_dir = np.array([math.cos(approach), math.sin(approach)])
    run = arc[0] - np.outer(np.linspace(APPROACH_RUN, 0.0, int(APPROACH_RUN / 0.1) + 1), a_dir)
    fwd = q + np.outer(np.linspace(0.0, s0, max(int(s0 / 0.1), 2)), hdir)
    return np.vstack(
        [
            np.column_stack([run[:-1], np.full(len(run) - 1, approach)]),
            np.column_stack([arc, phis]),
            np.column_stack([fwd[1:], np.full(len(fwd) - 1, h)]),
        ]
    )


def entry_tail(
    geometry: object,
    bay_id: str,
    obstacles: np.ndarray,
    clearance: np.ndarray,
    drivable: np.ndarray,
    origin: tuple[float, float],
    resolution: float,
    params: VehicleParams,
    arrival_heading: float,
) -> tuple[np.ndarray, float] | None:
    """Rear-axle points of the forward bay entry that keeps the most clearance, and that clearance.

    Candidates: approach along the aisle in the direction the path arrives (``arrival_heading``,
    rounded to the aisle axis), arc radius from the car's minimum + 0.2 m up, 0-4 m straight into
    the bay. A candidate is admissible when the car's rectangle stays inside the drivable mask at
    every pose; the one with the largest smallest distance to ``obstacles`` (n, 4, 2), read from the
    ``clearance`` map [m], wins; its clearance is then computed exactly.
    None when none is admissible.
    """
    from cosim.adapter import rectangles
    from cosim.geometry import polygon_distances

    bay = geometry.bay(bay_id)  # type: ignore[attr-defined]
    goal_pose_ = bay.parked_pose(params.length, params.rear_overhang)
    goal = np.array([goal_pose_.x, goal_pose_.y])
    h = goal_pose_.psi
    # the aisle axis is perpendicular to the bay's row (for angled bays too): the row direction
    row = np.asarray(bay.polygon[1]) - np.asarray(bay.polygon[0])
    aisle = math.atan2(row[1], row[0])
    approach = aisle if math.cos(aisle - arrival_heading) >= 0 else aisle + math.pi
    approach = math.atan2(math.sin(approach), math.cos(approach))
    if math.cos(h - approach) < -1e-6:
        return None  # the bay leans the other way: not enterable forward from this side
    ny, nx = drivable.shape
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    r_min = params.min_turning_radius + 0.2
    for radius in (r_min, r_min + 0.5, r_min + 1.0, r_min + 2.0):
        for s0 in np.arange(0.0, 4.01, 0.25):
            poses = _arc_poses(goal, h, approach, radius, float(s0))
            c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
            centres = poses[:, :2] + params.rear_to_centre * np.column_stack([c, s])
            n = len(poses)
            rects = rectangles(
                centres, poses[:, 2], np.full(n, params.length), np.full(n, params.width)
            )
            outline = _outline(rects)  # (n * k, 2) points on the car outlines
            i = np.floor((outline[:, 0] - origin[0]) / resolution).astype(int)
            j = np.floor((outline[:, 1] - origin[1]) / resolution).astype(int)
            inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
            if not inside.all() or not drivable[j, i].all():
                continue
            clear = float(clearance[j, i].min())  # cell-accurate; the winner is refined below
            if best is None or clear > best[0] + 1e-9:
                best = (clear, poses[:, :2], rects)
    if best is None:
        return None
    exact = (
        min(float(polygon_distances(r, obstacles).min()) for r in best[2])
        if len(obstacles)
        else math.inf
    )
    return np.vstack([best[1], goal[None]]), exact


def refine(
    field_path: np.ndarray,
    geometry: object,
    obstacles: np.ndarray,
    inflated_free: np.ndarray,
    bay_id: str,
    params: VehicleParams,
    resolution: float,
) -> tuple[np.ndarray, dict[str, float | bool]]:
    """Centre the field's path and give it a drivable bay entry; returns the path and facts."""
    raw = occupancy_grid(geometry, resolution, obstacles=obstacles, inflation=0.0)  # type: ignore[arg-type]
    clearance = ndimage.distance_transform_edt(~raw.occupied) * resolution
    info: dict[str, float | bool] = {"entry_manoeuvre": False}
    centred = centre_path(field_path, clearance, raw.origin, resolution, inflated_free)
    # how the centred path arrives near the bay: heading over its last 4 m before the entry
    bay = geometry.bay(bay_id)  # type: ignore[attr-defined]
    d_entry = np.linalg.norm(centred - np.asarray(bay.entry), axis=1)
    near = int(np.argmin(d_entry))
    back = max(near - int(6.0 / SPACING), 0)
    arrival = centred[near] - centred[back]
    arrival_heading = math.atan2(arrival[1], arrival[0]) if np.any(arrival) else 0.0
    drivable = ~occupancy_grid(geometry, resolution, obstacles=None, inflation=0.0).occupied  # type: ignore[arg-type]
    found = entry_tail(
        geometry,
        bay_id,
        obstacles,
        clearance,
        drivable,
        raw.origin,
        resolution,
        params,
        arrival_heading,
    )
    if found is None:
        return centred, info
    tail, margin = found
    # join: last centred point at least BLEND_LENGTH before the tail's start, going towards it
    start = tail[0]
    d = np.linalg.norm(centred - start, axis=1)
    k_near = int(np.argmin(d))
    cut = k_near
    while cut > 0 and np.linalg.norm(centred[cut] - start) < BLEND_LENGTH:
        cut -= 1
    if cut <= 0:
        return centred, info
    t0 = centred[cut] - centred[cut - 1]
    t0 = t0 / np.linalg.norm(t0)
    t1 = tail[1] - tail[0]
    t1 = t1 / np.linalg.norm(t1)
    blend = _hermite(centred[cut], t0, start, t1)
    path = np.vstack([centred[:cut], blend[:-1], tail])
    info.update({"entry_manoeuvre": True, "entry_clearance_m": margin})
    return resample(path, 0.1), info
