"""Compiled core of the Hybrid A* manoeuvre search (no Python objects; see planner.manoeuvre).

States are continuous poses (x, y, psi) of the rear axle; the closed set is a lattice of
``cell`` x ``cell`` x ``2 pi / heading_bins`` bins over a window of the grid, one state per bin
(a cheaper arrival replaces the bin's state, as in Dolgov et al. 2008 and Nav2's Smac planner).
Successors are arcs of fixed length at ``steer_samples`` curvatures in [-1/R, 1/R], forward and
reverse. Every so often (more often near a goal) a Reeds-Shepp path to each goal is tried: if
one of the shortest few is free, it closes the search (the analytic expansion).

The search runs in chunks of expansions and keeps all its state in arrays, so that the Python
side can stop it at a wall-clock limit and resume it otherwise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planner import reeds_shepp as rs
from planner.footprint import collides_one

# ---- float parameters (vector P) ----
(
    P_STEP,
    P_SAMPLE,
    P_KMAX,
    P_RADIUS,
    P_REV,
    P_GEAR,
    P_STEER,
    P_STEER_CHANGE,
    P_POS_TOL,
    P_HEAD_TOL,
    P_CELL,
    P_WX0,
    P_WY0,
    P_HW,
    P_ANALYTIC_DIST,
) = range(15)
N_P = 15
# ---- integer parameters (vector Q) ----
Q_NBX, Q_NBY, Q_NH, Q_NSTEER, Q_MAX_EXP, Q_EXTRA, Q_RS_TRIES, Q_USE_FIELD = range(8)
N_Q = 8
# ---- counters (vector C) ----
C_HEAP, C_NODES, C_EXP, C_FIRST, C_STATUS = range(5)
N_C = 5
#: status codes
RUNNING, FOUND, EXHAUSTED, LIMIT, GROW, BOUNDED = 0, 1, 2, 3, 4, 5
_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _heap_push(hf, hi, n, f, node):  # pragma: no cover - compiled
    k = n
    hf[k] = f
    hi[k] = node
    while k > 0:
        p = (k - 1) // 2
        if hf[p] <= hf[k]:
            break
        hf[p], hf[k] = hf[k], hf[p]
        hi[p], hi[k] = hi[k], hi[p]
        k = p
    return n + 1


@njit(cache=True)
def _heap_pop(hf, hi, n):  # pragma: no cover - compiled
    f = hf[0]
    node = hi[0]
    n -= 1
    hf[0] = hf[n]
    hi[0] = hi[n]
    k = 0
    while True:
        a = 2 * k + 1
        if a >= n:
            break
        b = a + 1
        m = b if (b < n and hf[b] < hf[a]) else a
        if hf[k] <= hf[m]:
            break
        hf[m], hf[k] = hf[k], hf[m]
        hi[m], hi[k] = hi[k], hi[m]
        k = m
    return f, node, n


@njit(cache=True)
def arc(x, y, psi, kappa, d):  # pragma: no cover - compiled
    """Pose after driving signed distance ``d`` [m] at curvature ``kappa`` [1/m]."""
    if abs(kappa) < 1e-12:
        return x + d * math.cos(psi), y + d * math.sin(psi), psi
    p1 = psi + kappa * d
    return (
        x + (math.sin(p1) - math.sin(psi)) / kappa,
        y + (math.cos(psi) - math.cos(p1)) / kappa,
        p1,
    )


@njit(cache=True)
def _bin(x, y, psi, P, Q):  # pragma: no cover - compiled
    bx = int(math.floor((x - P[P_WX0]) / P[P_CELL]))
    by = int(math.floor((y - P[P_WY0]) / P[P_CELL]))
    if bx < 0 or by < 0 or bx >= Q[Q_NBX] or by >= Q[Q_NBY]:
        return -1
    nh = Q[Q_NH]
    a = psi % _TWO_PI
    bh = int(a / _TWO_PI * nh + 0.5) % nh
    return (bx * Q[Q_NBY] + by) * nh + bh


@njit(cache=True)
def _field_h(fc, fgeo, x, y):  # pragma: no cover - compiled
    """Field cost-to-go [m] at (x, y); inf outside the grid or where the field has none."""
    i = int(math.floor((x - fgeo[0]) / fgeo[2]))
    j = int(math.floor((y - fgeo[1]) / fgeo[2]))
    if i < 0 or j < 0 or j >= fc.shape[0] or i >= fc.shape[1]:
        return np.inf
    return fc[j, i]


@njit(cache=True)
def heuristic(x, y, psi, goals, goff, fc, fgeo, P, Q):  # pragma: no cover - compiled
    """min over goals of max(Reeds-Shepp length, field cost-to-go less the goal's offset) [m]."""
    fh = _field_h(fc, fgeo, x, y) if Q[Q_USE_FIELD] else np.inf
    best = np.inf
    for g in range(goals.shape[0]):
        h = rs.rs_distance(x, y, psi, goals[g, 0], goals[g, 1], goals[g, 2], P[P_RADIUS])
        if math.isfinite(fh):
            h = max(h, fh - goff[g])
        if h < best:
            best = h
    return best * P[P_HW]


@njit(cache=True)
def _rs_cost(segs, word, gear0, P):  # pragma: no cover - compiled
    """Cost [m] of a Reeds-Shepp path (normalised ``segs``) driven on from a node in ``gear0``."""
    r = P[P_RADIUS]
    cost = 0.0
    prev = gear0
    for m in range(5):
        kind = rs.WORDS[word, m]
        s = segs[m] * r
        if kind == rs.NOP or abs(s) < 1e-9:
            continue
        g = 1 if s > 0 else -1
        ln = abs(s)
        cost += ln * (P[P_REV] if g < 0 else 1.0)
        if kind != rs.STRAIGHT:
            cost += P[P_STEER] * ln
        if prev != 0 and g != prev:
            cost += P[P_GEAR]
        prev = g
    return cost


@njit(cache=True)
def _rs_free(occ, edt, geo, x, y, psi, word, segs, P):  # pragma: no cover - compiled
    """Is the Reeds-Shepp path free? Coarse pass (every 8th pose, most paths fail there), then
    the poses in between."""
    poses, _gear = rs.rs_sample(x, y, psi, word, segs, P[P_RADIUS], P[P_SAMPLE])
    n = poses.shape[0]
    for k in range(n - 1, 0, -8):
        if collides_one(occ, edt, geo, poses[k, 0], poses[k, 1], poses[k, 2]):
            return False
    for k in range(1, n):
        if (n - 1 - k) % 8 != 0 and collides_one(
            occ, edt, geo, poses[k, 0], poses[k, 1], poses[k, 2]
        ):
            return False
    return True


@njit(cache=True)
def _analytic(occ, edt, geo, node, nf, ni, goals, P, Q, inc_f, inc_i):  # pragma: no cover
    """Try the shortest Reeds-Shepp path (a few near a goal) from ``node`` to every goal; keep a
    cheaper one that is free."""
    x, y, psi, g0 = nf[node, 0], nf[node, 1], nf[node, 2], nf[node, 3]
    found = False
    for gi in range(goals.shape[0]):
        lx, ly, lphi = rs.to_local(x, y, psi, goals[gi, 0], goals[gi, 1], goals[gi, 2], P[P_RADIUS])
        words, segs, lengths = rs.rs_candidates(lx, ly, lphi)
        order = np.argsort(lengths)
        # near a goal the shortest word often grazes a neighbour: try a few more there
        tries = Q[Q_RS_TRIES] if lengths[order[0]] * P[P_RADIUS] < P[P_ANALYTIC_DIST] else 1
        for t in range(min(tries, len(order))):
            k = order[t]
            cost = g0 + _rs_cost(segs[k], words[k], ni[node, 1], P)
            if cost >= inc_f[0]:
                continue
            if _rs_free(occ, edt, geo, x, y, psi, words[k], segs[k], P):
                inc_f[0] = cost
                inc_f[1:6] = segs[k]
                inc_i[0] = node
                inc_i[1] = gi
                inc_i[2] = words[k]
                found = True
                break
    return found


@njit(cache=True)
def _at_goal(nf, ni, node, goals, P, inc_f, inc_i):  # pragma: no cover - compiled
    """A node within the tolerances of a goal is a solution as it stands."""
    for gi in range(goals.shape[0]):
        dx = nf[node, 0] - goals[gi, 0]
        dy = nf[node, 1] - goals[gi, 1]
        dpsi = (nf[node, 2] - goals[gi, 2] + math.pi) % _TWO_PI - math.pi
        if dx * dx + dy * dy <= P[P_POS_TOL] ** 2 and abs(dpsi) <= P[P_HEAD_TOL]:
            if nf[node, 3] < inc_f[0]:
                inc_f[0] = nf[node, 3]
                inc_i[0] = node
                inc_i[1] = gi
                inc_i[2] = -1


@njit(cache=True)
def _primitive_free(occ, edt, geo, x, y, psi, kappa, d, n_sub):  # pragma: no cover - compiled
    """Is the arc from (x, y, psi) free at its end and at ``n_sub`` - 1 points before it?"""
    ex, ey, ep = arc(x, y, psi, kappa, d)
    if collides_one(occ, edt, geo, ex, ey, ep):
        return False
    for q in range(1, n_sub):
        px, py, pp = arc(x, y, psi, kappa, d * q / n_sub)
        if collides_one(occ, edt, geo, px, py, pp):
            return False
    return True


@njit(cache=True)
def _expand(
    occ, edt, geo, node, nf, ni, hf, hi, best, closed, goals, goff, fc, fgeo, P, Q, C
):  # pragma: no cover
    """Push the free successors of ``node`` (forward and reverse arcs)."""
    x, y, psi, g0 = nf[node, 0], nf[node, 1], nf[node, 2], nf[node, 3]
    gear0 = ni[node, 1]
    s0 = ni[node, 2]
    ns = Q[Q_NSTEER]
    mid = (ns - 1) // 2
    n_sub = max(1, int(math.ceil(P[P_STEP] / P[P_SAMPLE])))
    for gear in (1, -1):
        for s in range(ns):
            frac = (s - mid) / mid if mid > 0 else 0.0
            kappa = frac * P[P_KMAX]
            d = gear * P[P_STEP]
            ex, ey, ep = arc(x, y, psi, kappa, d)
            b = _bin(ex, ey, ep, P, Q)
            if b < 0 or closed[b]:
                continue
            cost = P[P_STEP] * (P[P_REV] if gear < 0 else 1.0) + P[P_STEER] * P[P_STEP] * abs(frac)
            if gear0 != 0:
                cost += P[P_STEER_CHANGE] * abs(frac - ((s0 - mid) / mid if mid > 0 else 0.0))
                if gear != gear0:
                    cost += P[P_GEAR]
            g = g0 + cost
            old = best[b]
            if old >= 0 and nf[old, 3] <= g:
                continue
            if not _primitive_free(occ, edt, geo, x, y, psi, kappa, d, n_sub):
                continue
            n = C[C_NODES]
            if n >= nf.shape[0]:
                return
            nf[n, 0] = ex
            nf[n, 1] = ey
            nf[n, 2] = ep
            nf[n, 3] = g
            ni[n, 0] = node
            ni[n, 1] = gear
            ni[n, 2] = s
            ni[n, 3] = b
            C[C_NODES] = n + 1
            best[b] = n
            h = heuristic(ex, ey, ep, goals, goff, fc, fgeo, P, Q)
            C[C_HEAP] = _heap_push(hf, hi, C[C_HEAP], g + h, n)


@njit(cache=True)
def search_chunk(
    occ,
    edt,
    geo,
    nf,
    ni,
    hf,
    hi,
    best,
    closed,
    goals,
    goff,
    fc,
    fgeo,
    P,
    Q,
    C,
    inc_f,
    inc_i,
    budget,
):  # pragma: no cover
    """Run up to ``budget`` expansions; returns the status (C[C_STATUS] too)."""
    done = 0
    while done < budget:
        if C[C_NODES] + 2 * Q[Q_NSTEER] > nf.shape[0]:
            return GROW
        if C[C_HEAP] == 0:
            C[C_STATUS] = FOUND if inc_i[0] >= 0 else EXHAUSTED
            return C[C_STATUS]
        f, node, C[C_HEAP] = _heap_pop(hf, hi, C[C_HEAP])
        if f >= inc_f[0]:  # nothing cheaper left: the best solution, or none under the bound
            C[C_STATUS] = FOUND if inc_i[0] >= 0 else BOUNDED
            return C[C_STATUS]
        if inc_i[0] >= 0 and C[C_EXP] - C[C_FIRST] >= Q[Q_EXTRA]:
            C[C_STATUS] = FOUND
            return FOUND
        b = ni[node, 3]
        if closed[b] or best[b] != node:
            continue
        closed[b] = True
        C[C_EXP] += 1
        done += 1
        had = inc_i[0] >= 0
        _at_goal(nf, ni, node, goals, P, inc_f, inc_i)
        h = f - nf[node, 3]
        interval = max(1, min(20, int(h / P[P_HW] / P[P_ANALYTIC_DIST])))
        if C[C_EXP] % interval == 0 or C[C_EXP] == 1:
            _analytic(occ, edt, geo, node, nf, ni, goals, P, Q, inc_f, inc_i)
        if not had and inc_i[0] >= 0:
            C[C_FIRST] = C[C_EXP]
        if C[C_EXP] >= Q[Q_MAX_EXP]:
            C[C_STATUS] = FOUND if inc_i[0] >= 0 else LIMIT
            return C[C_STATUS]
        _expand(occ, edt, geo, node, nf, ni, hf, hi, best, closed, goals, goff, fc, fgeo, P, Q, C)
    return RUNNING


@njit(cache=True)
def trace(nf, ni, inc_f, inc_i, goals, P, Q):  # pragma: no cover - compiled
    """Poses (k, 3) and arrival gears (k,) from the start to the goal of the incumbent solution."""
    chain = []
    node = inc_i[0]
    while node >= 0:
        chain.append(node)
        node = ni[node, 0]
    ns = Q[Q_NSTEER]
    mid = (ns - 1) // 2
    n_sub = max(1, int(math.ceil(P[P_STEP] / P[P_SAMPLE])))
    cap = len(chain) * n_sub + 4
    word = inc_i[2]
    if word >= 0:
        total = 0.0
        for m in range(5):
            total += abs(inc_f[1 + m]) * P[P_RADIUS]
        cap += int(total / P[P_SAMPLE]) + 12
    out = np.empty((cap, 3))
    gear = np.zeros(cap, dtype=np.int64)
    first = chain[len(chain) - 1]
    out[0, 0], out[0, 1], out[0, 2] = nf[first, 0], nf[first, 1], nf[first, 2]
    k = 1
    for c in range(len(chain) - 2, -1, -1):
        child = chain[c]
        par = ni[child, 0]
        g = ni[child, 1]
        frac = (ni[child, 2] - mid) / mid if mid > 0 else 0.0
        for q in range(1, n_sub + 1):
            px, py, pp = arc(
                nf[par, 0], nf[par, 1], nf[par, 2], frac * P[P_KMAX], g * P[P_STEP] * q / n_sub
            )
            out[k, 0], out[k, 1], out[k, 2] = px, py, pp
            gear[k] = g
            k += 1
    if word >= 0:
        node = inc_i[0]
        poses, gr = rs.rs_sample(
            nf[node, 0], nf[node, 1], nf[node, 2], word, inc_f[1:6].copy(), P[P_RADIUS], P[P_SAMPLE]
        )
        if poses.shape[0] > 1:
            for q in range(1, poses.shape[0]):
                out[k, 0], out[k, 1], out[k, 2] = poses[q, 0], poses[q, 1], poses[q, 2]
                gear[k] = gr[q]
                k += 1
    gear[0] = gear[1] if k > 1 else 1
    return out[:k], gear[:k]
