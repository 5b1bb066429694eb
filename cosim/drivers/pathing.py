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
   such manoeuvres that keep the car's rectangle in the drivable area, one with enough clearance
   to the parked cars (``CLEAR_ENOUGH``, else the most there is) and then the longest straight run
   into the bay, so the car arrives aligned with the bay axis. The field's path is cut where it
   starts bending towards the bay, the manoeuvre appended, and the band relaxes the join with the
   manoeuvre held fixed (its clearance push fading out over ``TAPER_LENGTH`` before the join).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from scipy import ndimage

from control import VehicleParams
from sumo_net import Bay, LotGeometry, occupancy_grid

SPACING = 0.25  # [m] resampling step of refined paths
TARGET_CLEARANCE = 3.2  # [m] the band pushes the path off obstacles closer than this
BAND_ITERATIONS = 300
APPROACH_RUN = 5.0  # [m] straight run along the aisle before the entry arc
APPROACH_BAND = 3.5  # [m] half-width of the strip along the approach line the cut may lie in
BLEND_LENGTH = 8.0  # [m] the field path is cut this far before the approach run starts
CLEAR_ENOUGH = 0.8  # [m] entry clearance beyond which a longer straight run into the bay wins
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


def aisle_heading(geometry: LotGeometry, bay: Bay) -> float:
    """Heading [rad] of the aisle lane serving ``bay``, at the lane point nearest its entry."""
    edge = bay.lane.rsplit("_", 1)[0]  # lane "a1e_0" of edge "a1e"
    lane = np.asarray(geometry.lanes[edge], dtype=float)
    entry = np.asarray(bay.entry, dtype=float)
    i = int(np.argmin(np.linalg.norm(lane - entry, axis=1)))
    i = min(max(i, 1), len(lane) - 1)
    d = lane[i] - lane[i - 1]
    return math.atan2(d[1], d[0])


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
    geometry: LotGeometry,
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
    every pose. Preferred: the smallest distance to ``obstacles`` (n, 4, 2), read from the
    ``clearance`` map [m], up to ``CLEAR_ENOUGH``; then the longest straight run into the bay; then
    the most clearance. The winner's clearance is then computed exactly.
    None when none is admissible.
    """
    from cosim.world.adapter import rectangles
    from cosim.world.geometry import polygon_distances

    bay = geometry.bay(bay_id)
    goal_pose_ = bay.parked_pose(params.length, params.rear_overhang)
    goal = np.array([goal_pose_.x, goal_pose_.y])
    h = goal_pose_.psi
    aisle = aisle_heading(geometry, bay)
    approach = aisle if math.cos(aisle - arrival_heading) >= 0 else aisle + math.pi
    approach = math.atan2(math.sin(approach), math.cos(approach))
    if math.cos(h - approach) < -1e-6:
        return None  # the bay leans the other way: not enterable forward from this side
    ny, nx = drivable.shape
    best: tuple[tuple[float, float, float], np.ndarray, np.ndarray] | None = None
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
            # enough clearance first, then the longest straight run into the bay (the car
            # arrives aligned with the bay axis), then the most clearance
            score = (min(clear, CLEAR_ENOUGH), float(s0), clear)
            if best is None or score > best[0]:
                best = (score, poses[:, :2], rects)
    if best is None:
        return None
    exact = (
        min(float(polygon_distances(r, obstacles).min()) for r in best[2])
        if len(obstacles)
        else math.inf
    )
    return np.vstack([best[1], goal[None]]), exact


class PathRefiner:
    """Turns steepest-descent paths of one field into drivable paths (centring + bay entry).

    Built once per plan; the clearance map, the drivable mask and the entry manoeuvre (per
    approach direction) are computed once and reused when the co-simulation replans from a new
    position on the same field.
    """

    def __init__(
        self,
        geometry: LotGeometry,
        obstacles: np.ndarray,
        inflated_free: np.ndarray,
        bay_id: str,
        params: VehicleParams,
        resolution: float,
    ) -> None:
        self.geometry = geometry
        self.obstacles = obstacles
        self.inflated_free = inflated_free
        self.bay_id = bay_id
        self.params = params
        self.resolution = resolution
        raw = occupancy_grid(geometry, resolution, obstacles=obstacles, inflation=0.0)
        self.origin = raw.origin
        self.clearance = ndimage.distance_transform_edt(~raw.occupied) * resolution
        self.drivable = ~occupancy_grid(
            geometry, resolution, obstacles=None, inflation=0.0
        ).occupied
        self._tails: dict[int, tuple[np.ndarray, float] | None] = {}

    def _tail(self, arrival_heading: float) -> tuple[np.ndarray, float] | None:
        bay = self.geometry.bay(self.bay_id)
        key = 1 if math.cos(aisle_heading(self.geometry, bay) - arrival_heading) >= 0 else -1
        if key not in self._tails:
            self._tails[key] = entry_tail(
                self.geometry,
                self.bay_id,
                self.obstacles,
                self.clearance,
                self.drivable,
                self.origin,
                self.resolution,
                self.params,
                arrival_heading,
            )
        return self._tails[key]

    def __call__(self, field_path: np.ndarray) -> tuple[np.ndarray, dict[str, float | bool]]:
        """Centre ``field_path`` and give it a drivable bay entry; the path and facts about it."""
        info: dict[str, float | bool] = {"entry_manoeuvre": False}
        centre = partial(
            centre_path,
            clearance=self.clearance,
            origin=self.origin,
            resolution=self.resolution,
            free=self.inflated_free,
        )
        # how the field's path arrives near the bay: its heading over the 6 m before the entry
        bay = self.geometry.bay(self.bay_id)
        near = int(np.argmin(np.linalg.norm(field_path - np.asarray(bay.entry), axis=1)))
        arrival = field_path[near] - field_path[max(near - int(6.0 / self.resolution), 0)]
        arrival_heading = math.atan2(arrival[1], arrival[0]) if np.any(arrival) else 0.0
        found = self._tail(arrival_heading)
        if found is not None:
            tail, margin = found
            # keep the field's path up to BLEND_LENGTH before the tail's start (measured along the
            # approach; after that the field's path already bends towards the bay), then the
            # tail; the band relaxes the join while the tail stays fixed
            a_dir = tail[1] - tail[0]
            a_dir = a_dir / np.linalg.norm(a_dir)
            rel = field_path - tail[0]
            along = rel @ a_dir  # [m] along the approach, negative before the tail's start
            lateral = rel @ np.array([-a_dir[1], a_dir[0]])  # [m] off the approach line
            # the cut must lie in the approach aisle, not on an earlier leg of the route
            before = np.nonzero((along <= -BLEND_LENGTH) & (np.abs(lateral) <= APPROACH_BAND))[0]
            if len(before) == 0 and along[0] < -1.0 and abs(lateral[0]) <= APPROACH_BAND:
                before = np.array([0])  # the start itself is on the approach, close to its start
            if len(before):
                prefix = resample(field_path[: int(before[-1]) + 1])
                fixed = resample(tail)
                centred = centre(np.vstack([prefix, fixed]), fixed_tail=len(fixed))
                info.update({"entry_manoeuvre": True, "entry_clearance_m": margin})
                return centred, info
        return centre(field_path), info
