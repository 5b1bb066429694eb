"""Shortcutting a searched manoeuvre with Reeds-Shepp pieces (the search's "smoother" block).

Hybrid A* paths wiggle: the primitives are full lock or straight, and the lattice makes the
search zig-zag where one gentle arc would do. Walking along the path, each stretch between two
waypoints (every primitive's end, every cusp) is replaced by the Reeds-Shepp path between its
ends, as far ahead as that is collision-free and no dearer under the search's own costs. A
Reeds-Shepp piece keeps the minimum turning radius, so the result is as drivable as the search's,
never longer in cost, and re-checked with the same footprint test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planner import hybrid_astar as H
from planner import reeds_shepp as rs

#: Consecutive failed extensions before a stretch is closed.
MAX_FAILS = 3


@njit(cache=True)
def path_costs(poses, gear, P):  # pragma: no cover - compiled
    """Cumulative search cost [m] along a sampled path (arrival gears), as the search counts it."""
    n = poses.shape[0]
    cum = np.zeros(n)
    for k in range(1, n):
        d = math.hypot(poses[k, 0] - poses[k - 1, 0], poses[k, 1] - poses[k - 1, 1])
        c = d * (P[H.P_REV] if gear[k] < 0 else 1.0)
        dpsi = (poses[k, 2] - poses[k - 1, 2] + math.pi) % (2.0 * math.pi) - math.pi
        if d > 0.0:
            c += P[H.P_STEER] * d * min(1.0, abs(dpsi) / d / P[H.P_KMAX])
        if k >= 2 and gear[k] != gear[k - 1]:
            c += P[H.P_GEAR]
        cum[k] = cum[k - 1] + c
    return cum


@njit(cache=True)
def _waypoints(gear, stride):  # pragma: no cover - compiled
    """Indices: the start, every ``stride``-th pose, every cusp, the end."""
    n = gear.shape[0]
    out = [0]
    for k in range(1, n - 1):
        if k % stride == 0 or gear[k + 1] != gear[k]:
            out.append(k)
    if n > 1:
        out.append(n - 1)
    return out


@njit(cache=True)
def _local_rs(poses, a, b, radius):  # pragma: no cover - compiled
    x, y, phi = rs.to_local(
        poses[a, 0], poses[a, 1], poses[a, 2], poses[b, 0], poses[b, 1], poses[b, 2], radius
    )
    return rs.rs_normalized(x, y, phi)


@njit(cache=True)
def _append(out, og, k, src, sg, lo, hi):  # pragma: no cover - compiled
    for q in range(lo, hi):
        out[k, 0], out[k, 1], out[k, 2] = src[q, 0], src[q, 1], src[q, 2]
        og[k] = sg[q]
        k += 1
    return k


@njit(cache=True)
def shortcut(poses, gear, occ, edt, geo, P, stride):  # pragma: no cover - compiled
    """Shortcut ``poses`` (k, 3) / ``gear`` (k,) (arrival gears); returns (poses, gear, cost)."""
    n = poses.shape[0]
    if n < 3:
        return poses.copy(), gear.copy(), 0.0
    cum = path_costs(poses, gear, P)
    wp = _waypoints(gear, stride)
    cap = int(cum[n - 1] / P[H.P_SAMPLE]) + 12 * len(wp) + 16
    out = np.empty((cap, 3))
    og = np.zeros(cap, dtype=np.int64)
    out[0] = poses[0]
    k = 1
    total = 0.0
    g_arr = 0  # arrival gear at the current waypoint (0 at the start: no gear to change)
    i = 0
    while i < len(wp) - 1:
        a = wp[i]
        best_j = -1
        best_word = -1
        best_segs = np.zeros(5)
        best_cost = 0.0
        fails = 0
        for j in range(i + 1, len(wp)):
            b = wp[j]
            word, segs, _length = _local_rs(poses, a, b, P[H.P_RADIUS])
            cost = H._rs_cost(segs, word, g_arr, P)
            if cost <= cum[b] - cum[a] + 1e-9 and H._rs_free(
                occ, edt, geo, poses[a, 0], poses[a, 1], poses[a, 2], word, segs, P
            ):
                best_j, best_word, best_segs, best_cost = j, word, segs, cost
                fails = 0
            else:
                fails += 1
                if fails >= MAX_FAILS:
                    break
        if best_j < 0:  # keep the searched stretch to the next waypoint
            b = wp[i + 1]
            k = _append(out, og, k, poses, gear, a + 1, b + 1)
            total += cum[b] - cum[a]
            g_arr = gear[b]
            i += 1
            continue
        piece, pg = rs.rs_sample(
            poses[a, 0],
            poses[a, 1],
            poses[a, 2],
            best_word,
            best_segs,
            P[H.P_RADIUS],
            P[H.P_SAMPLE],
        )
        k = _append(out, og, k, piece, pg, 1, piece.shape[0])
        total += best_cost
        g_arr = pg[piece.shape[0] - 1]
        i = best_j
    og[0] = og[1]
    return out[:k], og[:k], total
