"""Compiled (numba) inner loops of the field solvers and of steepest descent.

All arrays are padded with a one-cell ring of fixed obstacle cells, so no bounds checks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def gauss_seidel_paper(u, fixed, tol, max_iter):  # pragma: no cover - compiled
    """The paper's eq. (10): lexicographic Gauss-Seidel sweeps until the largest change < tol."""
    ny, nx = u.shape
    change = np.inf
    for it in range(1, max_iter + 1):
        change = 0.0
        for j in range(1, ny - 1):
            for i in range(1, nx - 1):
                if fixed[j, i]:
                    continue
                new = 0.25 * (u[j, i + 1] + u[j, i - 1] + u[j + 1, i] + u[j - 1, i])
                d = abs(new - u[j, i])
                if d > change:
                    change = d
                u[j, i] = new
        if change < tol:
            return it, change
    return max_iter, change


@njit(cache=True)
def sor_red_black(v, fixed, omega, tol, max_iter):  # pragma: no cover - compiled
    """Red-black SOR sweeps on the 5-point Laplacian until the largest change < tol."""
    ny, nx = v.shape
    change = np.inf
    for it in range(1, max_iter + 1):
        change = 0.0
        for colour in range(2):
            for j in range(1, ny - 1):
                start = 1 + ((j + 1 + colour) & 1)
                for i in range(start, nx - 1, 2):
                    if fixed[j, i]:
                        continue
                    d = omega * (
                        0.25 * (v[j, i + 1] + v[j, i - 1] + v[j + 1, i] + v[j - 1, i]) - v[j, i]
                    )
                    v[j, i] += d
                    if abs(d) > change:
                        change = abs(d)
        if change < tol:
            return it, change
    return max_iter, change


@njit(cache=True)
def log_gauss_seidel(w, fixed, tol, max_iter):  # pragma: no cover - compiled
    """Gauss-Seidel on W = -log V: V_c = mean of 4 neighbours, as log-sum-exp; inf = obstacle."""
    ny, nx = w.shape
    log4 = math.log(4.0)
    change = np.inf
    for it in range(1, max_iter + 1):
        change = 0.0
        for colour in range(2):
            for j in range(1, ny - 1):
                start = 1 + ((j + 1 + colour) & 1)
                for i in range(start, nx - 1, 2):
                    if fixed[j, i]:
                        continue
                    a = w[j, i + 1]
                    b = w[j, i - 1]
                    c = w[j + 1, i]
                    e = w[j - 1, i]
                    m = min(min(a, b), min(c, e))
                    if m == np.inf:
                        continue
                    s = math.exp(m - a) + math.exp(m - b) + math.exp(m - c) + math.exp(m - e)
                    new = m + log4 - math.log(s)
                    d = abs(new - w[j, i])
                    if d > change:
                        change = d
                    w[j, i] = new
        if change < tol:
            return it, change
    return max_iter, change


@njit(cache=True)
def ascent_defects(v, free):  # pragma: no cover - compiled
    """Count free cells (not fixed) with no strictly larger 4-neighbour in v (or v <= 0)."""
    ny, nx = v.shape
    bad = 0
    for j in range(1, ny - 1):
        for i in range(1, nx - 1):
            if not free[j, i]:
                continue
            c = v[j, i]
            if not (c > 0.0) or not (
                v[j, i + 1] > c or v[j, i - 1] > c or v[j + 1, i] > c or v[j - 1, i] > c
            ):
                bad += 1
    return bad


@njit(cache=True)
def descend_cells(pot, blocked, si, sj, goal, max_steps):  # pragma: no cover - compiled
    """Steepest descent on pot over 8 neighbours, strictly decreasing, no corner cutting.

    Returns (cells (k, 2) of (i, j) padded indices, reached_goal).
    """
    out = np.empty((max_steps, 2), dtype=np.int64)
    i = si
    j = sj
    k = 0
    out[0, 0] = i
    out[0, 1] = j
    k = 1
    while k < max_steps:
        if goal[j, i]:
            return out[:k], True
        best = pot[j, i]
        bi = -1
        bj = -1
        for dj in range(-1, 2):
            for di in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                ni = i + di
                nj = j + dj
                if blocked[nj, ni]:
                    continue
                if di != 0 and dj != 0 and (blocked[j, ni] or blocked[nj, i]):
                    continue
                p = pot[nj, ni]
                if p < best:
                    best = p
                    bi = ni
                    bj = nj
        if bi < 0:
            return out[:k], False
        i = bi
        j = bj
        out[k, 0] = i
        out[k, 1] = j
        k += 1
    return out[:k], goal[j, i]


@njit(cache=True)
def bfs_distance(free, gi, gj):  # pragma: no cover - compiled
    """4-neighbour BFS distance (cells) from (gi, gj) over free cells; -1 where unreachable."""
    ny, nx = free.shape
    dist = -np.ones((ny, nx), dtype=np.int64)
    qi = np.empty(ny * nx, dtype=np.int64)
    qj = np.empty(ny * nx, dtype=np.int64)
    head = 0
    tail = 0
    dist[gj, gi] = 0
    qi[0] = gi
    qj[0] = gj
    tail = 1
    while head < tail:
        i = qi[head]
        j = qj[head]
        head += 1
        d = dist[j, i] + 1
        for k in range(4):
            ni = i + (1 if k == 0 else (-1 if k == 1 else 0))
            nj = j + (1 if k == 2 else (-1 if k == 3 else 0))
            if 0 <= ni < nx and 0 <= nj < ny and free[nj, ni] and dist[nj, ni] < 0:
                dist[nj, ni] = d
                qi[tail] = ni
                qj[tail] = nj
                tail += 1
    return dist


@njit(cache=True)
def descent_success_all(pot, blocked, goal):  # pragma: no cover - compiled
    """For every unblocked cell: does steepest descent (as descend_cells) reach (gi, gj)?

    Memoised: 1 reaches, 2 fails, 0 unknown; each cell's next cell is followed once.
    """
    ny, nx = pot.shape
    state = np.zeros((ny, nx), dtype=np.int8)
    for j in range(ny):
        for i in range(nx):
            if goal[j, i]:
                state[j, i] = 1
    path_i = np.empty(ny * nx, dtype=np.int64)
    path_j = np.empty(ny * nx, dtype=np.int64)
    for j0 in range(1, ny - 1):
        for i0 in range(1, nx - 1):
            if blocked[j0, i0] or state[j0, i0] != 0:
                continue
            i = i0
            j = j0
            n = 0
            result = 2
            while True:
                if state[j, i] != 0:
                    result = state[j, i]
                    break
                path_i[n] = i
                path_j[n] = j
                n += 1
                best = pot[j, i]
                bi = -1
                bj = -1
                for dj in range(-1, 2):
                    for di in range(-1, 2):
                        if di == 0 and dj == 0:
                            continue
                        ni = i + di
                        nj = j + dj
                        if blocked[nj, ni]:
                            continue
                        if di != 0 and dj != 0 and (blocked[j, ni] or blocked[nj, i]):
                            continue
                        p = pot[nj, ni]
                        if p < best:
                            best = p
                            bi = ni
                            bj = nj
                if bi < 0:
                    result = 2
                    break
                i = bi
                j = bj
            for k in range(n):
                state[path_j[k], path_i[k]] = result
    return state == 1
