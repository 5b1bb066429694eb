"""Vectorised 2-D geometry for collision checks and clearances (oriented rectangles, segments)."""

from __future__ import annotations

import numpy as np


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
