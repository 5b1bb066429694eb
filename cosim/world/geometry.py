"""Vectorised 2-D geometry for collision checks and clearances (oriented rectangles, segments)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def _axes(poly: np.ndarray) -> np.ndarray:
    """Unit edge normals of convex polygons (..., k, 2) → (..., k, 2)."""
    edges = np.roll(poly, -1, axis=-2) - poly
    normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
    return normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def overlaps(poly: np.ndarray, polys: np.ndarray) -> np.ndarray:
    """Separating-axis test of one convex polygon (k, 2) against many (n, m, 2) → bool (n,).

    Touching polygons (a shared edge, zero-width overlap) do not count as overlapping.
    """
    polys = np.asarray(polys, dtype=float)
    if polys.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    n = polys.shape[0]
    axes = np.concatenate(
        [np.broadcast_to(_axes(poly), (n, poly.shape[0], 2)), _axes(polys)], axis=1
    )  # (n, a, 2)
    pa = np.einsum("kd,nad->nak", poly, axes)  # (n, a, k)
    pb = np.einsum("nmd,nad->nam", polys, axes)  # (n, a, m)
    separated = (pa.max(axis=2) <= pb.min(axis=2)) | (pb.max(axis=2) <= pa.min(axis=2))
    return ~separated.any(axis=1)


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances between points (p, 2) and segments a→b (s, 2) → (p, s)."""
    ab = b - a  # (s, 2)
    ap = points[:, None, :] - a[None, :, :]  # (p, s, 2)
    denom = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip((ap * ab[None]).sum(axis=2) / denom[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def polygon_distances(poly: np.ndarray, polys: np.ndarray) -> np.ndarray:
    """Smallest distance between a convex polygon (k, 2) and each of (n, m, 2) → (n,).

    Zero where they overlap. For disjoint convex polygons the distance is attained between a
    vertex of one and an edge of the other, which is what is computed.
    """
    polys = np.asarray(polys, dtype=float)
    n = polys.shape[0]
    if n == 0:
        return np.zeros(0)
    m = polys.shape[1]
    k = poly.shape[0]
    # vertices of poly against edges of polys
    a = polys.reshape(-1, 2)
    b = np.roll(polys, -1, axis=1).reshape(-1, 2)
    d1 = point_segment_distance(poly, a, b).reshape(k, n, m).min(axis=(0, 2))
    # vertices of polys against edges of poly
    d2 = point_segment_distance(polys.reshape(-1, 2), poly, np.roll(poly, -1, axis=0))
    d2 = d2.reshape(n, m, k).min(axis=(1, 2))
    dist = np.minimum(d1, d2)
    dist[overlaps(poly, polys)] = 0.0
    return dist


def polygon_segments_distance(poly: np.ndarray, segments: np.ndarray) -> float:
    """Smallest distance [m] between a convex polygon (k, 2) and segments (s, 2, 2)."""
    if len(segments) == 0:
        return float("inf")
    a, b = segments[:, 0], segments[:, 1]
    d1 = point_segment_distance(poly, a, b).min()
    d2 = point_segment_distance(segments.reshape(-1, 2), poly, np.roll(poly, -1, axis=0)).min()
    crossing = _segments_cross(poly, a, b)
    return 0.0 if crossing else float(min(d1, d2))


def _segments_cross(poly: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether any polygon edge properly crosses any of the segments a→b."""
    p, q = poly, np.roll(poly, -1, axis=0)

    def orient(o: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return (u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1]) - (u[..., 1] - o[..., 1]) * (
            v[..., 0] - o[..., 0]
        )

    P, Q = p[:, None, :], q[:, None, :]
    A, B = a[None, :, :], b[None, :, :]
    d1, d2 = orient(P, Q, A), orient(P, Q, B)
    d3, d4 = orient(A, B, P), orient(A, B, Q)
    return bool((((d1 > 0) != (d2 > 0)) & ((d3 > 0) != (d4 > 0))).any())


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule: which points (p, 2) lie inside a simple polygon (k, 2) → bool (p,)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = polygon[None, :, 0], polygon[None, :, 1]
    x2, y2 = np.roll(polygon[:, 0], -1)[None], np.roll(polygon[:, 1], -1)[None]
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return ((crosses & (x < xi)).sum(axis=1) % 2) == 1


def path_progress(
    path: np.ndarray, point: np.ndarray, start: int, window: int
) -> tuple[int, float]:
    """Nearest path vertex index at or after ``start`` (within ``window``) and the cross-track
    distance [m] from ``point`` to the path segments around it."""
    hi = min(len(path), start + window)
    seg = path[start:hi]
    d = np.linalg.norm(seg - point, axis=1)
    idx = start + int(np.argmin(d))
    lo = max(0, idx - 1)
    top = min(len(path) - 1, idx + 1)
    if top == lo:
        return idx, float(np.linalg.norm(path[idx] - point))
    dist = point_segment_distance(point[None], path[lo:top], path[lo + 1 : top + 1]).min()
    return idx, float(dist)


# -- compiled per-step checks ----------------------------------------------------------------------
# The world runs these every SUMO step. They compute what polygon_distances,
# polygon_segments_distance and points_in_polygon compute, with the same formulas in the same
# order (one scalar loop instead of numpy temporaries; numba adds no fast-math), so the step
# logs stay the same, about 50 times faster for the few dozen cars of a car park.


@njit(cache=True)
def _seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance [m] from point p to segment a→b (as :func:`point_segment_distance`)."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    denom = max(abx * abx + aby * aby, 1e-18)
    t = min(max((apx * abx + apy * aby) / denom, 0.0), 1.0)
    dx, dy = px - (ax + t * abx), py - (ay + t * aby)
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _separated(p: np.ndarray, q: np.ndarray) -> bool:
    """Separating-axis test of two convex polygons (touching counts as separated)."""
    for poly in (p, q):
        k = poly.shape[0]
        for j in range(k):
            ex = poly[(j + 1) % k, 0] - poly[j, 0]
            ey = poly[(j + 1) % k, 1] - poly[j, 1]
            nx, ny = -ey, ex
            length = math.sqrt(nx * nx + ny * ny)
            nx, ny = nx / length, ny / length
            pmin, pmax = math.inf, -math.inf
            for i in range(p.shape[0]):
                v = p[i, 0] * nx + p[i, 1] * ny
                pmin, pmax = min(pmin, v), max(pmax, v)
            qmin, qmax = math.inf, -math.inf
            for i in range(q.shape[0]):
                v = q[i, 0] * nx + q[i, 1] * ny
                qmin, qmax = min(qmin, v), max(qmax, v)
            if pmax <= qmin or qmax <= pmin:
                return True
    return False


@njit(cache=True)
def _overlaps_nb(poly: np.ndarray, polys: np.ndarray) -> np.ndarray:
    out = np.empty(polys.shape[0], dtype=np.bool_)
    for c in range(polys.shape[0]):
        out[c] = not _separated(poly, polys[c])
    return out


def overlaps_compiled(poly: np.ndarray, polys: np.ndarray) -> np.ndarray:
    """:func:`overlaps`, compiled (the same answers; for the world's per-step yielding test)."""
    polys = np.ascontiguousarray(polys, dtype=float)
    if polys.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return _overlaps_nb(np.ascontiguousarray(poly, dtype=float), polys)


@njit(cache=True)
def _polygon_distances_nb(poly: np.ndarray, polys: np.ndarray) -> np.ndarray:
    n, m, k = polys.shape[0], polys.shape[1], poly.shape[0]
    out = np.empty(n)
    for c in range(n):
        q = polys[c]
        best = math.inf
        for j in range(k):  # vertices of poly against edges of q
            for e in range(m):
                d = _seg_dist(
                    poly[j, 0], poly[j, 1], q[e, 0], q[e, 1], q[(e + 1) % m, 0], q[(e + 1) % m, 1]
                )
                best = min(best, d)
        for e in range(m):  # vertices of q against edges of poly
            for j in range(k):
                d = _seg_dist(
                    q[e, 0],
                    q[e, 1],
                    poly[j, 0],
                    poly[j, 1],
                    poly[(j + 1) % k, 0],
                    poly[(j + 1) % k, 1],
                )
                best = min(best, d)
        out[c] = best if _separated(poly, q) else 0.0
    return out


@njit(cache=True)
def _orient(ox: float, oy: float, ux: float, uy: float, vx: float, vy: float) -> float:
    return (ux - ox) * (vy - oy) - (uy - oy) * (vx - ox)


@njit(cache=True)
def _segments_distance_nb(poly: np.ndarray, segments: np.ndarray) -> float:
    k = poly.shape[0]
    best = math.inf
    for s in range(segments.shape[0]):
        ax, ay = segments[s, 0, 0], segments[s, 0, 1]
        bx, by = segments[s, 1, 0], segments[s, 1, 1]
        for j in range(k):
            px, py = poly[j, 0], poly[j, 1]
            qx, qy = poly[(j + 1) % k, 0], poly[(j + 1) % k, 1]
            best = min(best, _seg_dist(px, py, ax, ay, bx, by))
            best = min(best, _seg_dist(ax, ay, px, py, qx, qy))
            best = min(best, _seg_dist(bx, by, px, py, qx, qy))
            d1, d2 = _orient(px, py, qx, qy, ax, ay), _orient(px, py, qx, qy, bx, by)
            d3, d4 = _orient(ax, ay, bx, by, px, py), _orient(ax, ay, bx, by, qx, qy)
            if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)):
                return 0.0
    return best


@njit(cache=True)
def _any_outside_nb(points: np.ndarray, polygon: np.ndarray) -> bool:
    k = polygon.shape[0]
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        inside = False
        for j in range(k):
            x1, y1 = polygon[j, 0], polygon[j, 1]
            x2, y2 = polygon[(j + 1) % k, 0], polygon[(j + 1) % k, 1]
            if (y1 > y) != (y2 > y):
                xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
                if x < xi:
                    inside = not inside
        if not inside:
            return True
    return False


def ego_checks(
    ego: np.ndarray, rects: np.ndarray, boundary: np.ndarray, segments: np.ndarray
) -> tuple[np.ndarray, float, bool]:
    """The world's per-step checks of the ego's body ``ego`` (4, 2) in one call.

    Returns the distances [m] to each car rectangle of ``rects`` (n, 4, 2) (0 where they
    overlap; as :func:`polygon_distances`), the distance to the lot outline's ``segments``
    (s, 2, 2) (as :func:`polygon_segments_distance`), and whether a corner of the ego lies outside
    the ``boundary`` polygon (k, 2) (as ``~points_in_polygon(ego, boundary).any()``).
    """
    ego = np.ascontiguousarray(ego, dtype=float)
    rects = np.ascontiguousarray(rects, dtype=float)
    clear = _polygon_distances_nb(ego, rects) if len(rects) else np.zeros(0)
    if len(segments):
        to_boundary = float(_segments_distance_nb(ego, np.ascontiguousarray(segments, dtype=float)))
    else:
        to_boundary = math.inf
    outside = bool(_any_outside_nb(ego, np.ascontiguousarray(boundary, dtype=float)))
    return clear, to_boundary, outside


def near_rects(centre: np.ndarray, rects: np.ndarray, reach: float) -> np.ndarray:
    """Mask (n,) of the rectangles (n, 4, 2) that may come within ``reach`` [m] of ``centre``
    (by their circumcircles, so a rectangle left out is certainly farther)."""
    if not len(rects):
        return np.zeros(0, dtype=bool)
    mid = rects.mean(axis=1)
    radius = np.sqrt(((rects - mid[:, None, :]) ** 2).sum(axis=2)).max(axis=1)
    gap = np.sqrt(((mid - centre) ** 2).sum(axis=1)) - radius
    return gap <= reach
