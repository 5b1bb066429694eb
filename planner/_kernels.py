"""Compiled (numba) inner loops of the field solvers and of steepest descent.

All arrays are padded with a one-cell ring of fixed obstacle cells, so no bounds checks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from planner import _notice

_notice.install()  # a line on stderr while the kernels below compile (first use, no cache)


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
def lowest_neighbour(pot, blocked, i, j):  # pragma: no cover - compiled
    """The 8-neighbour of cell (i, j) with the lowest potential strictly below its own, never
    cutting a blocked corner; (-1, -1) where there is none (a flat spot or a local minimum)."""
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
    return bi, bj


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
        bi, bj = lowest_neighbour(pot, blocked, i, j)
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
                bi, bj = lowest_neighbour(pot, blocked, i, j)
                if bi < 0:
                    result = 2
                    break
                i = bi
                j = bj
            for k in range(n):
                state[path_j[k], path_i[k]] = result
    return state == 1


# --- multigrid-preconditioned conjugate gradients on A x = b, A = I - N/4 over unknown cells ---


@njit(cache=True)
def _rb_row(x, b, fixed, j, colour):  # pragma: no cover - compiled
    nx = x.shape[1]
    start = 1 + ((j + 1 + colour) & 1)
    for i in range(start, nx - 1, 2):
        if not fixed[j, i]:
            s = x[j, i + 1] + x[j, i - 1] + x[j + 1, i] + x[j - 1, i]
            x[j, i] = b[j, i] + 0.25 * s


@njit(cache=True)
def rb_sweep(x, b, fixed, first):  # pragma: no cover - compiled
    """One red-black Gauss-Seidel sweep of x_c = b_c + (sum of 4 neighbours) / 4; colour first.

    The second colour trails the first by one row (one pass over memory, same result as two).
    """
    ny = x.shape[0]
    second = 1 - first
    for j in range(1, ny - 1):
        _rb_row(x, b, fixed, j, first)
        if j > 1:
            _rb_row(x, b, fixed, j - 1, second)
    if ny > 2:
        _rb_row(x, b, fixed, ny - 2, second)


@njit(cache=True)
def residual(x, b, fixed, r):  # pragma: no cover - compiled
    """r = b - A x on unknown cells, 0 elsewhere."""
    ny, nx = x.shape
    for j in range(ny):
        for i in range(nx):
            if fixed[j, i]:
                r[j, i] = 0.0
            else:
                r[j, i] = (
                    b[j, i]
                    - x[j, i]
                    + 0.25 * (x[j, i + 1] + x[j, i - 1] + x[j + 1, i] + x[j - 1, i])
                )


@njit(cache=True)
def restrict_sum(r, fixed_c, out, scale):  # pragma: no cover - compiled
    """Coarse right-hand side: scale * sum of the 2 x 2 children (padded index K <-> 2K-1, 2K)."""
    nyc, nxc = out.shape
    for jc in range(nyc):
        for ic in range(nxc):
            if fixed_c[jc, ic]:
                out[jc, ic] = 0.0
            else:
                j = 2 * jc - 1
                i = 2 * ic - 1
                out[jc, ic] = scale * (r[j, i] + r[j, i + 1] + r[j + 1, i] + r[j + 1, i + 1])


@njit(cache=True)
def prolong_add(x, e_c, fixed):  # pragma: no cover - compiled
    """x += piecewise-constant interpolation of the coarse correction e_c (unknown cells only)."""
    ny, nx = x.shape
    for j in range(1, ny - 1):
        for i in range(1, nx - 1):
            if not fixed[j, i]:
                x[j, i] += e_c[(j + 1) // 2, (i + 1) // 2]


@njit(cache=True)
def coarsen_fixed(fixed, fixed_c, need):  # pragma: no cover - compiled
    """A coarse cell is unknown if at least ``need`` of its 4 children are; the ring stays fixed."""
    nyc, nxc = fixed_c.shape
    ny, nx = fixed.shape
    for jc in range(nyc):
        for ic in range(nxc):
            if jc == 0 or ic == 0 or jc == nyc - 1 or ic == nxc - 1:
                fixed_c[jc, ic] = True
                continue
            j = 2 * jc - 1
            i = 2 * ic - 1
            n = 0
            for dj in range(2):
                for di in range(2):
                    if j + dj < ny and i + di < nx and not fixed[j + dj, i + di]:
                        n += 1
            fixed_c[jc, ic] = n < need


@njit(cache=True)
def apply_a_dot(p, fixed, q):  # pragma: no cover - compiled
    """q = A p (unknown cells; p is 0 on fixed cells); returns (p, q)."""
    ny, nx = p.shape
    s = 0.0
    for j in range(1, ny - 1):
        for i in range(1, nx - 1):
            if fixed[j, i]:
                q[j, i] = 0.0
            else:
                v = p[j, i] - 0.25 * (p[j, i + 1] + p[j, i - 1] + p[j + 1, i] + p[j - 1, i])
                q[j, i] = v
                s += p[j, i] * v
    return s


@njit(cache=True)
def cg_update(x, r, p, q, alpha):  # pragma: no cover - compiled
    """x += alpha p, r -= alpha q; returns max |r|."""
    ny, nx = x.shape
    m = 0.0
    for j in range(ny):
        for i in range(nx):
            x[j, i] += alpha * p[j, i]
            r[j, i] -= alpha * q[j, i]
            a = abs(r[j, i])
            if a > m:
                m = a
    return m


@njit(cache=True)
def dot(a, b):  # pragma: no cover - compiled
    """Sum of a * b."""
    ny, nx = a.shape
    s = 0.0
    for j in range(ny):
        for i in range(nx):
            s += a[j, i] * b[j, i]
    return s


@njit(cache=True)
def cg_direction(p, z, beta):  # pragma: no cover - compiled
    """p = z + beta p."""
    ny, nx = p.shape
    for j in range(ny):
        for i in range(nx):
            p[j, i] = z[j, i] + beta * p[j, i]


@njit(cache=True)
def descent_defects(pot, unknown):  # pragma: no cover - compiled
    """Mask of unknown cells with no strictly lower 4-neighbour in pot (descent could stall)."""
    ny, nx = pot.shape
    bad = np.zeros((ny, nx), dtype=np.bool_)
    for j in range(1, ny - 1):
        for i in range(1, nx - 1):
            if not unknown[j, i]:
                continue
            c = pot[j, i]
            if not (
                pot[j, i + 1] < c or pot[j, i - 1] < c or pot[j + 1, i] < c or pot[j - 1, i] < c
            ) or not (c < np.inf):
                bad[j, i] = True
    return bad


# --- the same kernels over runs of unknown cells ("spans"), skipping fixed cells entirely ---
# On e2's grid 70 % of the cells are fixed and a sweep spent about 40 % of its time on them.


@njit(cache=True)
def unknown_spans(fixed):  # pragma: no cover - compiled
    """Runs [start, stop) of unknown cells per row: (row_ptr (ny+1), starts, stops)."""
    ny, nx = fixed.shape
    ptr = np.zeros(ny + 1, dtype=np.int64)
    n = 0  # count first: no scratch arrays of half the grid (allocating them cost more)
    for j in range(ny):
        for i in range(nx):
            if not fixed[j, i] and (i == 0 or fixed[j, i - 1]):
                n += 1
    starts = np.empty(n, dtype=np.int64)
    stops = np.empty(n, dtype=np.int64)
    n = 0
    for j in range(ny):
        i = 0
        while i < nx:
            if fixed[j, i]:
                i += 1
                continue
            k = i
            while k < nx and not fixed[j, k]:
                k += 1
            starts[n] = i
            stops[n] = k
            n += 1
            i = k
        ptr[j + 1] = n
    return ptr, starts, stops


@njit(cache=True)
def _rb_row_spans(x, b, ptr, starts, stops, j, colour):  # pragma: no cover - compiled
    par = (1 + ((j + 1 + colour) & 1)) & 1  # the parity of i that rb_sweep visits in row j
    for r in range(ptr[j], ptr[j + 1]):
        i0 = starts[r]
        first = i0 if (i0 & 1) == par else i0 + 1
        for i in range(first, stops[r], 2):
            s = x[j, i + 1] + x[j, i - 1] + x[j + 1, i] + x[j - 1, i]
            x[j, i] = b[j, i] + 0.25 * s


@njit(cache=True)
def rb_sweeps_spans(x, b, ptr, starts, stops, first, n):  # pragma: no cover - compiled
    """``n`` calls of ``rb_sweep`` over the spans of ``unknown_spans(fixed)``: the same updates
    in the same order, fixed cells not visited, and one compiled call (the coarsest level's many
    sweeps cost more in dispatch than in arithmetic)."""
    ny = x.shape[0]
    second = 1 - first
    if n <= 4 and ny > 2:  # all n sweeps in one pass over the rows (the smoothers' 2 sweeps)
        _rb_sweeps_pipelined(x, b, ptr, starts, stops, first, n)
        return
    for _ in range(n):
        for j in range(1, ny - 1):
            _rb_row_spans(x, b, ptr, starts, stops, j, first)
            if j > 1:
                _rb_row_spans(x, b, ptr, starts, stops, j - 1, second)
        if ny > 2:
            _rb_row_spans(x, b, ptr, starts, stops, ny - 2, second)


@njit(cache=True)
def _rb_sweeps_pipelined(x, b, ptr, starts, stops, first, n):  # pragma: no cover - compiled
    """``n`` red-black sweeps in one pass: at row j, sweep s updates its first colour in row
    j - 2s and its second in row j - 2s - 1. Every update reads the neighbours it reads in n
    sweeps one after the other (sweep s - 1 has finished the rows round j - 2s, sweep s has
    not reached them), so the result is the same bit for bit, with one pass over memory."""
    ny = x.shape[0]
    second = 1 - first
    for j in range(1, ny - 1 + 2 * n):
        for s in range(n):
            r = j - 2 * s
            if 1 <= r <= ny - 2:
                _rb_row_spans(x, b, ptr, starts, stops, r, first)
            r -= 1
            if 1 <= r <= ny - 2:
                _rb_row_spans(x, b, ptr, starts, stops, r, second)


@njit(cache=True)
def prolong_add_spans(x, e_c, ptr, starts, stops):  # pragma: no cover - compiled
    """``prolong_add`` over spans."""
    ny = x.shape[0]
    for j in range(1, ny - 1):
        jc = (j + 1) // 2
        for r in range(ptr[j], ptr[j + 1]):
            for i in range(starts[r], stops[r]):
                x[j, i] += e_c[jc, (i + 1) // 2]


@njit(cache=True)
def apply_a_dot_spans(p, ptr, starts, stops, q):  # pragma: no cover - compiled
    """``apply_a_dot`` over spans (q must be 0 on fixed cells already); returns p . q. Per run
    q first (slices from 0: no negative-index wrap-around, so the loop vectorises), then the
    sum in the same order."""
    ny = p.shape[0]
    s = 0.0
    for j in range(1, ny - 1):
        pj, pm, pp, qj = p[j], p[j - 1], p[j + 1], q[j]
        for r in range(ptr[j], ptr[j + 1]):
            a0, a1 = starts[r], stops[r]
            c, o, u, d = pj[a0:a1], qj[a0:a1], pp[a0:a1], pm[a0:a1]
            e, w = pj[a0 + 1 : a1 + 1], pj[a0 - 1 : a1 - 1]
            for t in range(a1 - a0):
                o[t] = c[t] - 0.25 * (((e[t] + w[t]) + u[t]) + d[t])
            for t in range(a1 - a0):
                s += c[t] * o[t]
    return s


@njit(cache=True)
def cg_step_spans(x, r, p, q, alpha, ptr, starts, stops):  # pragma: no cover - compiled
    """``cg_update`` over spans (p, q, r are 0 on fixed cells): returns max |r|."""
    ny = x.shape[0]
    m = 0.0
    for j in range(ny):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                x[j, i] += alpha * p[j, i]
                r[j, i] -= alpha * q[j, i]
                a = abs(r[j, i])
                if a > m:
                    m = a
    return m


@njit(cache=True)
def dot_spans(a, b, ptr, starts, stops):  # pragma: no cover - compiled
    """Sum of a * b over spans."""
    ny = a.shape[0]
    s = 0.0
    for j in range(ny):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                s += a[j, i] * b[j, i]
    return s


@njit(cache=True)
def cg_direction_spans(p, z, beta, ptr, starts, stops):  # pragma: no cover - compiled
    """p = z + beta p over spans (both 0 on fixed cells)."""
    ny = p.shape[0]
    for j in range(ny):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                p[j, i] = z[j, i] + beta * p[j, i]


@njit(cache=True)
def residual_spans(x, b, ptr, starts, stops, r):  # pragma: no cover - compiled
    """``residual`` over spans (r must be 0 on fixed cells already)."""
    ny = x.shape[0]
    for j in range(1, ny - 1):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                r[j, i] = (
                    b[j, i]
                    - x[j, i]
                    + 0.25 * (x[j, i + 1] + x[j, i - 1] + x[j + 1, i] + x[j - 1, i])
                )


@njit(cache=True)
def restrict_sum_spans(r, ptr_c, starts_c, stops_c, out, scale):  # pragma: no cover - compiled
    """``restrict_sum`` over the coarse spans (out must be 0 on fixed coarse cells already)."""
    nyc = out.shape[0]
    for jc in range(nyc):
        j = 2 * jc - 1
        for k in range(ptr_c[jc], ptr_c[jc + 1]):
            for ic in range(starts_c[k], stops_c[k]):
                i = 2 * ic - 1
                out[jc, ic] = scale * (r[j, i] + r[j, i + 1] + r[j + 1, i] + r[j + 1, i + 1])


@njit(cache=True)
def residual_restrict_spans(x, b, fixed, ptr_c, starts_c, stops_c, out, scale):  # pragma: no cover
    """``residual_restrict`` over the coarse spans (out must be 0 on fixed coarse cells)."""
    ny, nx = x.shape
    nyc = out.shape[0]
    for jc in range(nyc):
        for k in range(ptr_c[jc], ptr_c[jc + 1]):
            for ic in range(starts_c[k], stops_c[k]):
                s = 0.0
                for dj in range(2):
                    j = 2 * jc - 1 + dj
                    if j < 1 or j > ny - 2:
                        continue
                    for di in range(2):
                        i = 2 * ic - 1 + di
                        if i < 1 or i > nx - 2 or fixed[j, i]:
                            continue
                        s += (
                            b[j, i]
                            - x[j, i]
                            + 0.25 * (x[j, i + 1] + x[j, i - 1] + x[j + 1, i] + x[j - 1, i])
                        )
                out[jc, ic] = scale * s


@njit(cache=True)
def zero_spans(x, ptr, starts, stops):  # pragma: no cover - compiled
    """x = 0 on the spans (fixed cells are never written by the span kernels: they stay 0)."""
    ny = x.shape[0]
    for j in range(ny):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                x[j, i] = 0.0


# --- banded peeling (planner.bandpeel): one region's set-up and acceptance in one pass each ---


@njit(cache=True)
def band_boundary(sub, w, est):  # pragma: no cover - compiled
    """Over the cells next to ``sub`` (not in it) with finite w: (min w, min (w - est), found)."""
    ny, nx = sub.shape
    w_ref = np.inf
    shift = np.inf
    found = False
    for j in range(ny):
        for i in range(nx):
            if sub[j, i] or not (w[j, i] < np.inf):
                continue
            near = (
                (j > 0 and sub[j - 1, i])
                or (j < ny - 1 and sub[j + 1, i])
                or (i > 0 and sub[j, i - 1])
                or (i < nx - 1 and sub[j, i + 1])
            )
            if near:
                found = True
                if w[j, i] < w_ref:
                    w_ref = w[j, i]
                d = w[j, i] - est[j, i]
                if d < shift:
                    shift = d
    return w_ref, shift, found


@njit(cache=True)
def band_inside(sub, est, limit, inside):  # pragma: no cover - compiled
    """inside = sub & (est < limit); returns its box (j0, j1, i0, i1) widened by one cell and
    its cell count (0: inside is empty)."""
    ny, nx = sub.shape
    j0, j1, i0, i1 = ny, -1, nx, -1
    n = 0
    for j in range(ny):
        for i in range(nx):
            v = sub[j, i] and est[j, i] < limit
            inside[j, i] = v
            if v:
                n += 1
                j0 = min(j0, j)
                j1 = max(j1, j)
                i0 = min(i0, i)
                i1 = max(i1, i)
    return j0 - 1, j1 + 2, i0 - 1, i1 + 2, n


@njit(cache=True)
def band_start(ins, w, own, w_ref, sv):  # pragma: no cover - compiled
    """Scaled Dirichlet values and warm start: sv = exp(min(w_ref - w, 0)) on finite cells
    outside ``ins``, exp(min(w_ref - own, 0)) inside where own is finite, 0 elsewhere; only
    on the cells of ``ins`` and their 4 neighbours (the solve reads no other), 0 on the rest."""
    for j in range(ins.shape[0]):
        _band_start_row(ins, w, own, w_ref, sv, j)


@njit(cache=True)
def _band_start_row(ins, w, own, w_ref, sv, j):  # pragma: no cover - compiled
    ny, nx = ins.shape
    for i in range(nx):
        g = np.inf
        if ins[j, i]:
            g = own[j, i]
        elif (
            (j > 0 and ins[j - 1, i])
            or (j < ny - 1 and ins[j + 1, i])
            or (i > 0 and ins[j, i - 1])
            or (i < nx - 1 and ins[j, i + 1])
        ):
            g = w[j, i]
        sv[j, i] = math.exp(min(w_ref - g, 0.0)) if g < np.inf else 0.0


@njit(cache=True, parallel=True)
def band_start_threads(ins, w, own, w_ref, sv):  # pragma: no cover - compiled
    """``band_start`` on numba's threads, a row each (the same values)."""
    for j in prange(ins.shape[0]):
        _band_start_row(ins, w, own, w_ref, sv, j)


@njit(cache=True)
def band_accept(ins, sub, sv, w, own, w_ref, floor, left):  # pragma: no cover - compiled
    """Accept the cells of ``ins`` with sv >= floor into w (W = w_ref - log sv), record every
    positive value in own; left = sub without the accepted cells. Returns the highest W kept
    (-inf if none)."""
    top = -np.inf
    for j in range(ins.shape[0]):
        top = max(top, _band_accept_row(ins, sub, sv, w, own, w_ref, floor, left, j))
    return top


@njit(cache=True)
def _band_accept_row(ins, sub, sv, w, own, w_ref, floor, left, j):  # pragma: no cover
    top = -np.inf
    for i in range(ins.shape[1]):
        keep = False
        if ins[j, i] and sv[j, i] > 0.0:
            x = w_ref - math.log(sv[j, i])
            own[j, i] = x
            if sv[j, i] >= floor:
                w[j, i] = x
                keep = True
                if x > top:
                    top = x
        left[j, i] = sub[j, i] and not keep
    return top


@njit(cache=True, parallel=True)
def band_accept_threads(ins, sub, sv, w, own, w_ref, floor, left):  # pragma: no cover
    """``band_accept`` on numba's threads, a row each: the highest W of each row, then of
    the rows (the largest of the same numbers in any order is the same number)."""
    tops = np.empty(ins.shape[0])
    for j in prange(ins.shape[0]):
        tops[j] = _band_accept_row(ins, sub, sv, w, own, w_ref, floor, left, j)
    return tops.max() if tops.size else -np.inf


@njit(cache=True)
def band_cut_edge(ins, sub):  # pragma: no cover - compiled
    """(j, i) of the cells of sub outside ins next to a cell of ins: the cut's edge."""
    ny, nx = ins.shape
    n = 0
    out_j = np.empty(ny * nx, dtype=np.int64)
    out_i = np.empty(ny * nx, dtype=np.int64)
    for j in range(ny):
        for i in range(nx):
            if not sub[j, i] or ins[j, i]:
                continue
            if (
                (j > 0 and ins[j - 1, i])
                or (j < ny - 1 and ins[j + 1, i])
                or (i > 0 and ins[j, i - 1])
                or (i < nx - 1 and ins[j, i + 1])
            ):
                out_j[n] = j
                out_i[n] = i
                n += 1
    return out_j[:n].copy(), out_i[:n].copy()


@njit(cache=True)
def _root(parent, k):  # pragma: no cover - compiled
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@njit(cache=True)
def label_runs(mask):  # pragma: no cover - compiled
    """4-connected components of ``mask`` from its runs of True cells per row (union-find of
    runs that share a column with a run of the row above): (boxes (n, 4) as (j0, j1, i0, i1),
    ends exclusive, runs (m, 4) as (row, start, stop, component 0..n-1)). Components are
    numbered as ``scipy.ndimage.label`` numbers them (by their first cell in row-major order),
    so the boxes are ``find_objects``'s; the work grows with the cells read and the runs, not
    with the cells of each component (a flood fill or ``ndimage.label`` plus ``find_objects``
    took 2 to 3 ms per mask of the 1000 x 600 grid)."""
    ny, nx = mask.shape
    m = 0
    for j in range(ny):
        for i in range(nx):
            if mask[j, i] and (i == 0 or not mask[j, i - 1]):
                m += 1
    runs = np.empty((m, 4), dtype=np.int64)
    parent = np.arange(m)
    m = 0
    prev0 = prev1 = 0  # the runs of the row above: [prev0, prev1)
    for j in range(ny):
        row0 = m
        i = 0
        p = prev0
        while i < nx:
            if not mask[j, i]:
                i += 1
                continue
            k = i
            while k < nx and mask[j, k]:
                k += 1
            runs[m, 0], runs[m, 1], runs[m, 2] = j, i, k
            while p < prev1 and runs[p, 2] <= i:  # runs above that end before this one
                p += 1
            q = p
            while q < prev1 and runs[q, 1] < k:  # overlapping: the same component
                ra, rb = _root(parent, q), _root(parent, m)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
                q += 1
            m += 1
            i = k
        prev0, prev1 = row0, m
    number = -np.ones(m, dtype=np.int64)
    n = 0
    for r in range(m):  # a root is its component's first run: number by first run
        t = _root(parent, r)
        if number[t] < 0:
            number[t] = n
            n += 1
        runs[r, 3] = number[t]
    boxes = np.empty((n, 4), dtype=np.int64)
    boxes[:, 0] = ny
    boxes[:, 1] = -1
    boxes[:, 2] = nx
    boxes[:, 3] = -1
    for r in range(m):
        c = runs[r, 3]
        boxes[c, 0] = min(boxes[c, 0], runs[r, 0])
        boxes[c, 1] = max(boxes[c, 1], runs[r, 0] + 1)
        boxes[c, 2] = min(boxes[c, 2], runs[r, 1])
        boxes[c, 3] = max(boxes[c, 3], runs[r, 2])
    return boxes, runs


@njit(cache=True)
def component_mask(runs, c, j0, i0, out):  # pragma: no cover - compiled
    """out = the cells of component ``c`` of ``label_runs``'s runs, in a box at (j0, i0)."""
    out[:, :] = False
    for r in range(runs.shape[0]):
        if runs[r, 3] == c:
            for i in range(runs[r, 1], runs[r, 2]):
                out[runs[r, 0] - j0, i - i0] = True


# --- the V-cycle in a red/black split layout: cell (j, i) lies at [(i + j) & 1, j, i >> 1] of a
# (2, ny, (nx + 1) // 2) array, so one colour's cells of a row are contiguous and its four
# neighbours are contiguous rows of the other colour (row j at k + p and k + p - 1, p = (c + j) & 1,
# rows j - 1 and j + 1 at k). Each cell's update is the same operations in the same order as in
# ``_rb_row_spans`` (the same values bit for bit), but the loops vectorise (the row updates of
# the normal layout stride by 2 and ran at scalar speed): the smoothing sweeps take half the time.


@njit(cache=True)
def _split_row(x, b, ptr, starts, stops, j, c):  # pragma: no cover - compiled
    p = (c + j) & 1
    xo, bo = x[c, j], b[c, j]
    qt = x.dtype.type(0.25)
    x0, xm, xp = x[1 - c, j], x[1 - c, j - 1], x[1 - c, j + 1]
    for r in range(ptr[j], ptr[j + 1]):
        k0 = (starts[r] - p + 1) >> 1
        k1 = (stops[r] - p + 1) >> 1
        if k1 - k0 < 4:  # short runs: index directly (slicing costs more than it saves)
            for k in range(k0, k1):
                xo[k] = bo[k] + qt * (((x0[k + p] + x0[k + p - 1]) + xp[k]) + xm[k])
            continue
        # slices indexed from 0: no negative-index wrap-around, so LLVM vectorises the loop
        o, bb, d, u = xo[k0:k1], bo[k0:k1], xm[k0:k1], xp[k0:k1]
        e, w = x0[k0 + p : k1 + p], x0[k0 + p - 1 : k1 + p - 1]
        for t in range(k1 - k0):
            o[t] = bb[t] + qt * (((e[t] + w[t]) + u[t]) + d[t])


@njit(cache=True)
def split_sweeps(x, b, ptr, starts, stops, first, n):  # pragma: no cover - compiled
    """``rb_sweeps_spans`` on split arrays (the same updates in the same order per colour)."""
    ny = x.shape[1]
    second = 1 - first
    if n <= 4 and ny > 2:  # pipelined as _rb_sweeps_pipelined
        for j in range(1, ny - 1 + 2 * n):
            for s in range(n):
                r = j - 2 * s
                if 1 <= r <= ny - 2:
                    _split_row(x, b, ptr, starts, stops, r, first)
                r -= 1
                if 1 <= r <= ny - 2:
                    _split_row(x, b, ptr, starts, stops, r, second)
        return
    for _ in range(n):
        for j in range(1, ny - 1):
            _split_row(x, b, ptr, starts, stops, j, first)
            if j > 1:
                _split_row(x, b, ptr, starts, stops, j - 1, second)
        if ny > 2:
            _split_row(x, b, ptr, starts, stops, ny - 2, second)


@njit(cache=True)
def _split_row_from_zero(x, b, ptr, starts, stops, j, c):  # pragma: no cover - compiled
    """``_split_row`` when every cell of colour 1 - c is +0.0: each sum of neighbours is +0.0,
    so x = b + 0.25 * 0.0 = b + 0.0 (the same bits, -0.0 in b included)."""
    p = (c + j) & 1
    xo, bo = x[c, j], b[c, j]
    zero = x.dtype.type(0.0)
    for r in range(ptr[j], ptr[j + 1]):
        k0 = (starts[r] - p + 1) >> 1
        k1 = (stops[r] - p + 1) >> 1
        o, bb = xo[k0:k1], bo[k0:k1]
        for t in range(k1 - k0):
            o[t] = bb[t] + zero


@njit(cache=True)
def split_sweeps_from_zero(x, b, ptr, starts, stops, first, n):  # pragma: no cover - compiled
    """``split_zero`` then ``split_sweeps``, without the zeroing: the first colour's first
    update reads only the other colour (0 after zeroing: ``_split_row_from_zero``), and no
    update reads its own cell's old value, so the old values in x are never read."""
    ny = x.shape[1]
    second = 1 - first
    if n > 4 or ny <= 2:
        split_zero(x, ptr, starts, stops)
        split_sweeps(x, b, ptr, starts, stops, first, n)
        return
    for j in range(1, ny - 1 + 2 * n):  # pipelined as split_sweeps
        for s in range(n):
            r = j - 2 * s
            if 1 <= r <= ny - 2:
                if s == 0:
                    _split_row_from_zero(x, b, ptr, starts, stops, r, first)
                else:
                    _split_row(x, b, ptr, starts, stops, r, first)
            r -= 1
            if 1 <= r <= ny - 2:
                _split_row(x, b, ptr, starts, stops, r, second)


@njit(cache=True)
def rb_sweeps_listed(x, b, ptr, starts, stops, first, n):  # pragma: no cover - compiled
    """``rb_sweeps_spans`` for the coarsest level (a few hundred cells, hundreds of sweeps:
    3.5 ns per cell update there, the rows and runs short): each colour's cells listed once,
    then every sweep updates the first colour's cells, then the second's, each cell as in
    ``_rb_row_spans`` (a colour's updates read only the other colour: the order within one
    does not matter; the second colour trailing by a row there is the same as after)."""
    ny, nx = x.shape
    cells = np.empty((2, x.size), dtype=np.int64)
    cnt = np.zeros(2, dtype=np.int64)
    for j in range(ny):
        for r in range(ptr[j], ptr[j + 1]):
            for i in range(starts[r], stops[r]):
                c = (i + j) & 1
                cells[c, cnt[c]] = j * nx + i
                cnt[c] += 1
    xf, bf = x.reshape(x.size), b.reshape(b.size)
    for _ in range(n):
        for c in (first, 1 - first):
            for t in range(cnt[c]):
                q = cells[c, t]
                s = xf[q + 1] + xf[q - 1] + xf[q + nx] + xf[q - nx]
                xf[q] = bf[q] + 0.25 * s


@njit(cache=True)
def split_zero(x, ptr, starts, stops):  # pragma: no cover - compiled
    """``zero_spans`` on a split array."""
    ny = x.shape[1]
    for j in range(ny):
        for c in range(2):
            p = (c + j) & 1
            xo = x[c, j]
            for r in range(ptr[j], ptr[j + 1]):
                xo[(starts[r] - p + 1) >> 1 : (stops[r] - p + 1) >> 1] = 0.0


@njit(cache=True)
def split_gather(a, x, ptr, starts, stops):  # pragma: no cover - compiled
    """x = a on the spans (x split, a in the normal layout)."""
    ny = a.shape[0]
    for j in range(ny):
        for r in range(ptr[j], ptr[j + 1]):
            for i in range(starts[r], stops[r]):
                x[(i + j) & 1, j, i >> 1] = a[j, i]


@njit(cache=True)
def split_scatter(x, a, ptr, starts, stops):  # pragma: no cover - compiled
    """a = x on the spans (x split, a in the normal layout)."""
    ny = a.shape[0]
    for j in range(ny):
        for r in range(ptr[j], ptr[j + 1]):
            for i in range(starts[r], stops[r]):
                a[j, i] = x[(i + j) & 1, j, i >> 1]


@njit(cache=True)
def _split_residual_row(x, b, ptr, starts, stops, r, j):  # pragma: no cover - compiled
    for c in range(2):
        p = (c + j) & 1
        xo, bo, ro = x[c, j], b[c, j], r[c, j]
        qt = x.dtype.type(0.25)
        x0, xm, xp = x[1 - c, j], x[1 - c, j - 1], x[1 - c, j + 1]
        for q in range(ptr[j], ptr[j + 1]):
            k0 = (starts[q] - p + 1) >> 1
            k1 = (stops[q] - p + 1) >> 1
            if k1 <= k0:
                continue
            o, bb, xx, d, u = ro[k0:k1], bo[k0:k1], xo[k0:k1], xm[k0:k1], xp[k0:k1]
            e, w = x0[k0 + p : k1 + p], x0[k0 + p - 1 : k1 + p - 1]
            for t in range(k1 - k0):
                o[t] = bb[t] - xx[t] + qt * (((e[t] + w[t]) + u[t]) + d[t])


@njit(cache=True)
def split_residual(x, b, ptr, starts, stops, r):  # pragma: no cover - compiled
    """r = b - A x on the unknown cells (split arrays; the arithmetic of ``residual``)."""
    for j in range(1, x.shape[1] - 1):
        _split_residual_row(x, b, ptr, starts, stops, r, j)


@njit(cache=True)
def split_restrict(r, ptr_c, starts_c, stops_c, out, scale, row):  # pragma: no cover - compiled
    """The sums of ``residual_restrict_spans`` from the residual r of ``split_residual``, r 0
    on every fixed cell: a fixed child adds +0.0 where that kernel skips it, the same bits (a
    sum begun at +0.0 is never -0.0, and s + 0.0 = s for any other s). The children of coarse
    cell ic in rows 2 jc - 1 (odd) and 2 jc are at compact ic - 1 and ic, in that kernel's
    order; per run the sums go into ``row`` (the loop vectorises), then into ``out``."""
    for jc in range(1, out.shape[1] - 1):
        _split_restrict_row(r, ptr_c, starts_c, stops_c, out, scale, row, jc)


@njit(cache=True)
def _split_restrict_row(r, ptr_c, starts_c, stops_c, out, scale, row, jc):  # pragma: no cover
    j0, j1 = 2 * jc - 1, 2 * jc
    a0, a1, b1, b0 = r[0, j0], r[1, j0], r[1, j1], r[0, j1]
    o0, o1 = out[jc & 1, jc], out[1 - (jc & 1), jc]  # coarse colours of even ic, odd ic
    sc, zero = out.dtype.type(scale), out.dtype.type(0.0)
    for k in range(ptr_c[jc], ptr_c[jc + 1]):
        c0, c1 = starts_c[k], stops_c[k]
        t0, t1, u1, u0 = a0[c0 - 1 : c1 - 1], a1[c0:c1], b1[c0 - 1 : c1 - 1], b0[c0:c1]
        for t in range(c1 - c0):
            row[t] = sc * ((((zero + t0[t]) + t1[t]) + u1[t]) + u0[t])
        for ic in range(c0, c1):
            if ic & 1:
                o1[ic >> 1] = row[ic - c0]
            else:
                o0[ic >> 1] = row[ic - c0]


@njit(cache=True)
def split_prolong_add(x, e_c, ptr, starts, stops):  # pragma: no cover - compiled
    """``prolong_add_spans`` on split arrays: fine cell k of colour c in row j (i = 2k + p)
    takes coarse cell ic = (i + 1) // 2 = k + p of row jc = (j + 1) // 2, read from the coarse
    row unpacked into the normal layout (then the loop vectorises)."""
    row = np.empty(2 * e_c.shape[2], e_c.dtype)
    _split_prolong_rows(x, e_c, ptr, starts, stops, 1, x.shape[1] - 1, row)


@njit(cache=True)
def _split_prolong_rows(x, e_c, ptr, starts, stops, j_lo, j_hi, row):  # pragma: no cover
    """``split_prolong_add`` on rows j_lo .. j_hi - 1 (``row``: scratch of 2 e_c.shape[2])."""
    for j in range(j_lo, j_hi):
        jc = (j + 1) // 2
        if j & 1 or j == j_lo:  # rows 2 jc - 1 and 2 jc read coarse row jc
            e0, e1 = e_c[0, jc], e_c[1, jc]
            for ic in range(row.size):
                row[ic] = e1[ic >> 1] if (ic + jc) & 1 else e0[ic >> 1]
        for c in range(2):
            p = (c + j) & 1
            xo = x[c, j]
            for r in range(ptr[j], ptr[j + 1]):
                k0 = (starts[r] - p + 1) >> 1
                k1 = (stops[r] - p + 1) >> 1
                if k1 <= k0:
                    continue
                o, ee = xo[k0:k1], row[k0 + p : k1 + p]
                for t in range(k1 - k0):
                    o[t] += ee[t]


@njit(cache=True, fastmath={"nnan"})
def _abs_max(a, m):  # pragma: no cover - compiled
    """max(m, max |a|): the largest of the same values in any order is the same number, and the
    no-NaN flag lets the loop vectorise (a NaN residual is not a case the CG handles anyway)."""
    for t in range(a.size):
        b = abs(a[t])
        m = b if b > m else m
    return m


@njit(cache=True)
def cg_step_rs(x, rs, p, q, alpha, ptr, starts, stops, rb):  # pragma: no cover - compiled
    """``cg_step_spans`` with r kept in the split array rs only: no full-box r (the CG's
    vector updates are bound by memory traffic on the large regions). Returns max |r|.
    The new r also goes into ``rb`` (split, of the V-cycle levels' dtype): the right-hand side
    of the next V-cycle, rounded to float32 where the levels are float32."""
    return _cg_step_rows(x, rs, p, q, alpha, ptr, starts, stops, rb, 0, x.shape[0])


@njit(cache=True)
def _cg_step_rows(x, rs, p, q, alpha, ptr, starts, stops, rb, j_lo, j_hi):  # pragma: no cover
    m = 0.0
    for j in range(j_lo, j_hi):
        xj, pj, qj = x[j], p[j], q[j]
        for k in range(ptr[j], ptr[j + 1]):
            a0, a1 = starts[k], stops[k]
            xx, pp = xj[a0:a1], pj[a0:a1]
            for t in range(a1 - a0):  # slices from 0: this loop vectorises
                xx[t] += alpha * pp[t]
            for c in range(2):  # colour c's cells of the run: i = 2 kk + par
                par = (c + j) & 1
                ro, rbo = rs[c, j], rb[c, j]
                for kk in range((a0 - par + 1) >> 1, (a1 - par + 1) >> 1):
                    ro[kk] -= alpha * qj[2 * kk + par]
                    rbo[kk] = ro[kk]
                    a = abs(ro[kk])
                    if a > m:
                        m = a
    return m


@njit(cache=True)
def dot_rs(rs, zs, ptr, starts, stops):  # pragma: no cover - compiled
    """``dot_spans(r, z)`` with r and z in the split arrays rs, zs (the same order)."""
    ny = rs.shape[1]
    s = 0.0
    for j in range(ny):
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                c, h = (i + j) & 1, i >> 1
                s += rs[c, j, h] * zs[c, j, h]
    return s


@njit(cache=True)
def cg_direction_split(p, zs, beta, ptr, starts, stops):  # pragma: no cover - compiled
    """``cg_direction_spans(p, z, beta)`` with z in the split array zs: per run and colour a
    loop of stride 2 in p (constant stride: it vectorises, where indexing by colour did not)."""
    _cg_direction_rows(p, zs, beta, ptr, starts, stops, 0, p.shape[0])


@njit(cache=True)
def _cg_direction_rows(p, zs, beta, ptr, starts, stops, j_lo, j_hi):  # pragma: no cover
    for j in range(j_lo, j_hi):
        pj = p[j]
        for k in range(ptr[j], ptr[j + 1]):
            a0, a1 = starts[k], stops[k]
            for c in range(2):  # colour c's cells of the run: i = 2 kk + par
                par = (c + j) & 1
                k0, k1 = (a0 - par + 1) >> 1, (a1 - par + 1) >> 1
                pv, zz = pj[2 * k0 + par :], zs[c, j, k0:k1]
                for t in range(k1 - k0):
                    pv[2 * t] = zz[t] + beta * pv[2 * t]


# --- the same kernels on threads: each thread takes a block of rows. Every cell's arithmetic
# is the one of the serial kernel and no value a thread reads is written by another in the
# same pass, so the results are the same bit for bit for any number of threads; the dot
# products stay serial (their order of additions is part of the result) ---

#: Levels and CG vectors whose box holds at least this many cells run on threads; below it
#: starting the threads costs more than the second core saves (measured on 2 cores: a V-cycle
#: level of 571 000 cells 2.3 x faster, of 143 000 1.1 x, of 36 000 slower).
THREAD_CELLS = 200_000


@njit(cache=True)
def _rows_of(k, n_blocks, lo, hi):  # pragma: no cover - compiled
    """Rows [a, b) of block k of n_blocks over rows [lo, hi)."""
    return lo + ((hi - lo) * k) // n_blocks, lo + ((hi - lo) * (k + 1)) // n_blocks


@njit(cache=True)
def _tile_sweeps(x, b, ptr, st, so, first, n, lo, hi, top, bottom, from_zero):  # pragma: no cover
    """The pipelined sweeps of ``split_sweeps`` (half-sweep h = 0 .. 2n - 1 of row r at step
    r + h, h in order within a step) on rows [lo, hi), leaving out the updates within h rows
    of an open edge (``top``, ``bottom``: one shared with another block): those need the
    other block's rows."""
    for t in range(lo, hi + 2 * n - 1):
        for h in range(2 * n):
            r = t - h
            if r < lo or r >= hi or (top and r < lo + h) or (bottom and r >= hi - h):
                continue
            c = first if (h & 1) == 0 else 1 - first
            if from_zero and h == 0:
                _split_row_from_zero(x, b, ptr, st, so, r, c)
            else:
                _split_row(x, b, ptr, st, so, r, c)


@njit(cache=True, parallel=True)
def _tiles_sweeps(x, b, ptr, st, so, first, n, from_zero, n_blocks):  # pragma: no cover
    for k in prange(n_blocks):
        lo, hi = _rows_of(k, n_blocks, 1, x.shape[1] - 1)
        _tile_sweeps(x, b, ptr, st, so, first, n, lo, hi, k > 0, k < n_blocks - 1, from_zero)


@njit(cache=True)
def split_sweeps_threads(x, b, ptr, st, so, first, n, from_zero, n_threads):  # pragma: no cover
    """``split_sweeps`` (``split_sweeps_from_zero`` if ``from_zero``) for n <= 4 on threads.

    Each block of rows runs the pipelined sweeps except, at an edge shared with the next
    block (row m), half-sweep h of rows m - h .. m + h - 1 (a triangle each side); after
    the blocks those are done in order of h. Every update then reads what it reads in the
    serial sweeps: an update the blocks left out reads only rows they finished to the level
    before its own, and left out the rows' next updates (which would have overwritten them)."""
    rows = x.shape[1] - 2
    n_blocks = min(n_threads, rows // (4 * n))
    if n_blocks < 2 or n > 4:
        if from_zero:
            split_sweeps_from_zero(x, b, ptr, st, so, first, n)
        else:
            split_sweeps(x, b, ptr, st, so, first, n)
        return
    _tiles_sweeps(x, b, ptr, st, so, first, n, from_zero, n_blocks)
    for k in range(1, n_blocks):
        m = _rows_of(k, n_blocks, 1, rows + 1)[0]
        for h in range(1, 2 * n):
            c = first if (h & 1) == 0 else 1 - first
            for r in range(m - h, m + h):
                _split_row(x, b, ptr, st, so, r, c)


@njit(cache=True, parallel=True)
def split_residual_threads(x, b, ptr, st, so, r, n_blocks):  # pragma: no cover - compiled
    """``split_residual`` on threads."""
    for k in prange(n_blocks):
        lo, hi = _rows_of(k, n_blocks, 1, x.shape[1] - 1)
        for j in range(lo, hi):
            _split_residual_row(x, b, ptr, st, so, r, j)


@njit(cache=True, parallel=True)
def split_restrict_threads(r, ptr_c, st_c, so_c, out, scale, n_blocks):  # pragma: no cover
    """``split_restrict`` on threads (a scratch row per block)."""
    for k in prange(n_blocks):
        row = np.empty(r.shape[2] + 2, r.dtype)
        lo, hi = _rows_of(k, n_blocks, 1, out.shape[1] - 1)
        for jc in range(lo, hi):
            _split_restrict_row(r, ptr_c, st_c, so_c, out, scale, row, jc)


@njit(cache=True, parallel=True)
def split_prolong_add_threads(x, e_c, ptr, st, so, n_blocks):  # pragma: no cover - compiled
    """``split_prolong_add`` on threads (a scratch row per block)."""
    for k in prange(n_blocks):
        row = np.empty(2 * e_c.shape[2], e_c.dtype)
        lo, hi = _rows_of(k, n_blocks, 1, x.shape[1] - 1)
        _split_prolong_rows(x, e_c, ptr, st, so, lo, hi, row)


@njit(cache=True, parallel=True)
def cg_step_rs_threads(x, rs, p, q, alpha, ptr, st, so, rb, n_blocks):  # pragma: no cover
    """``cg_step_rs`` on threads: the largest |r| of each block, then of the blocks (the
    largest of the same numbers in any order is the same number)."""
    top = np.zeros(n_blocks)
    for k in prange(n_blocks):
        lo, hi = _rows_of(k, n_blocks, 0, x.shape[0])
        top[k] = _cg_step_rows(x, rs, p, q, alpha, ptr, st, so, rb, lo, hi)
    return top.max()


@njit(cache=True, parallel=True)
def cg_direction_split_threads(p, zs, beta, ptr, st, so, n_blocks):  # pragma: no cover - compiled
    """``cg_direction_split`` on threads."""
    for k in prange(n_blocks):
        lo, hi = _rows_of(k, n_blocks, 0, p.shape[0])
        _cg_direction_rows(p, zs, beta, ptr, st, so, lo, hi)


# --- fastsolve.mg_pcg_fast in one call (planner._mgpcg): here, with the kernels it calls, so that
# numba's disk cache (keyed on this file) is never stale after a kernel changes ---

#: The V-cycle's levels stop when the smaller side (without the ring) is at most this.
MG_COARSE = 8
#: A coarse cell is unknown when at least this many of its 4 children are.
MG_NEED = 3


@njit(cache=True)
def mg_hierarchy(fixed, coarse, need, flat):  # pragma: no cover - compiled
    """The levels of ``fastsolve.FastMultigrid(fixed)``: shapes (L, 2), offsets (L + 1) into
    ``flat`` (the levels' fixed masks, written here) and into every flat level buffer, and each
    level's unknown spans concatenated: row pointers (offsets pofs), starts and stops (sofs)."""
    shapes = [(fixed.shape[0], fixed.shape[1])]
    while min(shapes[-1][0], shapes[-1][1]) - 2 > coarse:
        ny, nx = shapes[-1][0] - 2, shapes[-1][1] - 2
        shapes.append(((ny + 1) // 2 + 2, (nx + 1) // 2 + 2))
    n_lev = len(shapes)
    shp = np.empty((n_lev, 2), dtype=np.int64)
    offs = np.zeros(n_lev + 1, dtype=np.int64)
    for k in range(n_lev):
        shp[k, 0], shp[k, 1] = shapes[k]
        offs[k + 1] = offs[k] + shapes[k][0] * shapes[k][1]
    _mg_level(flat, shp, offs, 0)[:, :] = fixed
    for k in range(1, n_lev):
        coarsen_fixed(_mg_level(flat, shp, offs, k - 1), _mg_level(flat, shp, offs, k), need)
    pofs = np.zeros(n_lev + 1, dtype=np.int64)
    sofs = np.zeros(n_lev + 1, dtype=np.int64)
    parts = []
    for k in range(n_lev):
        parts.append(unknown_spans(_mg_level(flat, shp, offs, k)))
        pofs[k + 1] = pofs[k] + shp[k, 0] + 1
        sofs[k + 1] = sofs[k] + parts[k][1].size
    ptr = np.empty(pofs[n_lev], dtype=np.int64)
    starts = np.empty(sofs[n_lev], dtype=np.int64)
    stops = np.empty(sofs[n_lev], dtype=np.int64)
    for k in range(n_lev):
        ptr[pofs[k] : pofs[k + 1]] = parts[k][0]
        starts[sofs[k] : sofs[k + 1]] = parts[k][1]
        stops[sofs[k] : sofs[k + 1]] = parts[k][2]
    return shp, offs, flat, ptr, pofs, starts, stops, sofs


@njit(cache=True)
def _mg_level(buf, shp, offs, k):  # pragma: no cover - compiled
    return buf[offs[k] : offs[k + 1]].reshape((shp[k, 0], shp[k, 1]))


@njit(cache=True)
def _mg_spans(h, k):  # pragma: no cover - compiled
    shp, offs, flat, ptr, pofs, starts, stops, sofs = h
    return ptr[pofs[k] : pofs[k + 1]], starts[sofs[k] : sofs[k + 1]], stops[sofs[k] : sofs[k + 1]]


@njit(cache=True)
def split_offsets(shp):  # pragma: no cover - compiled
    """Offsets (L + 1) of the levels' split arrays (2, ny, (nx + 1) // 2) in a flat buffer."""
    n_lev = shp.shape[0]
    out = np.zeros(n_lev + 1, dtype=np.int64)
    for k in range(n_lev):
        out[k + 1] = out[k] + 2 * shp[k, 0] * ((shp[k, 1] + 1) // 2)
    return out


@njit(cache=True)
def _split_level(buf, shp, sofs, k):  # pragma: no cover - compiled
    return buf[sofs[k] : sofs[k + 1]].reshape((2, shp[k, 0], (shp[k, 1] + 1) // 2))


@njit(cache=True)
def mg_vcycle(h, sofs, xs, bs, ws, n_threads=1):  # pragma: no cover - compiled
    """Level 0 of xs = V-cycle(level 0 of bs) from zero, as ``FastMultigrid.apply``: the same
    kernels in the same order on the same values, every level in the split layout (offsets
    ``sofs``; the buffers xs, bs and ws, the residuals' scratch, are 0 on fixed cells)."""
    shp = h[0]
    n_lev = shp.shape[0]
    row = np.empty(shp[0, 1], xs.dtype)
    for k in range(n_lev):
        x, b = _split_level(xs, shp, sofs, k), _split_level(bs, shp, sofs, k)
        ptr, st, so = _mg_spans(h, k)
        if k == n_lev - 1:  # a few cells and many sweeps: in the normal layout (less per row)
            split_zero(x, ptr, st, so)
            xn, bn = np.zeros((shp[k, 0], shp[k, 1])), np.zeros((shp[k, 0], shp[k, 1]))
            split_scatter(b, bn, ptr, st, so)
            m = 4 * max(shp[k, 0], shp[k, 1])
            rb_sweeps_listed(xn, bn, ptr, st, so, 0, m)
            rb_sweeps_listed(xn, bn, ptr, st, so, 1, m)
            split_gather(xn, x, ptr, st, so)
            break
        pc, sc, oc = _mg_spans(h, k + 1)
        r, bc = _split_level(ws, shp, sofs, k), _split_level(bs, shp, sofs, k + 1)
        if _on_threads(x, n_threads):
            # x = 0 first, as in apply
            split_sweeps_threads(x, b, ptr, st, so, 0, 2, True, n_threads)
            split_residual_threads(x, b, ptr, st, so, r, n_threads)
            split_restrict_threads(r, pc, sc, oc, bc, 1.0, n_threads)
        else:
            split_sweeps_from_zero(x, b, ptr, st, so, 0, 2)  # x = 0 first, as in apply
            split_residual(x, b, ptr, st, so, r)
            split_restrict(r, pc, sc, oc, bc, 1.0, row)
    for k in range(n_lev - 2, -1, -1):
        x, b = _split_level(xs, shp, sofs, k), _split_level(bs, shp, sofs, k)
        ptr, st, so = _mg_spans(h, k)
        if _on_threads(x, n_threads):
            split_prolong_add_threads(x, _split_level(xs, shp, sofs, k + 1), ptr, st, so, n_threads)
            split_sweeps_threads(x, b, ptr, st, so, 1, 2, False, n_threads)
        else:
            split_prolong_add(x, _split_level(xs, shp, sofs, k + 1), ptr, st, so)
            split_sweeps(x, b, ptr, st, so, 1, 2)


@njit(cache=True)
def _on_threads(a, n_threads):  # pragma: no cover - compiled
    """Whether the kernels on ``a`` (a level or CG vector) run on threads: THREAD_CELLS."""
    return a.size >= THREAD_CELLS and n_threads > 1


@njit(cache=True)
def _mg_take(wf, k, shape):  # pragma: no cover - compiled
    n = shape[0] * shape[1]
    return wf[k * n : (k + 1) * n].reshape(shape)


@njit(cache=True)
def first_residual_split(v, ptr, starts, stops, rs, rb):  # pragma: no cover - compiled
    """rs = -A v on the spans, split (``residual(v, 0, fixed, r)`` then ``split_gather``: the
    same arithmetic, 0.0 - v + 0.25 * (...)), and into rb (the first V-cycle's right-hand side,
    rounded to the levels' dtype) in the same pass; returns max |rs| (0 if there are no spans)."""
    ny = v.shape[0]
    m = 0.0
    for j in range(1, ny - 1):
        vj, vm, vp = v[j], v[j - 1], v[j + 1]
        for k in range(ptr[j], ptr[j + 1]):
            for i in range(starts[k], stops[k]):
                a = 0.0 - vj[i] + 0.25 * (vj[i + 1] + vj[i - 1] + vp[i] + vm[i])
                rs[(i + j) & 1, j, i >> 1] = a
                rb[(i + j) & 1, j, i >> 1] = a  # the V-cycle's copy, in the levels' dtype
                m = max(m, abs(a))
    return m


@njit(cache=True)
def _zero_spans_all(h, sofs, bufs, e, p, q):  # pragma: no cover - compiled
    """Zero what a solve wrote: every level's spans of the split buffers, the finest level's
    spans of e, p and q. Nothing else is ever written, so the workspace is all 0 again."""
    shp = h[0]
    for k in range(shp.shape[0]):
        ptr, st, so = _mg_spans(h, k)
        for buf in bufs:
            split_zero(_split_level(buf, shp, sofs, k), ptr, st, so)
    ptr, st, so = _mg_spans(h, 0)
    for a in (e, p, q):
        zero_spans(a, ptr, st, so)


@njit(cache=True)
def mg_pcg_compiled(v, fixed, tol, max_iter, wf, wl, wb, n_threads=1):  # pragma: no cover
    """``fastsolve.mg_pcg_fast`` in one call (in place on v): (iterations, largest residual).

    The scratch memory (``_mgpcg.solve`` sizes it) is all 0 on entry and is left all 0: wf
    (float64) holds the CG's vectors e, p, q and the split residual r; wl the V-cycle's levels
    (x, b and the residuals of each), float64 or float32. The kernels need 0 on the fixed cells
    next to the unknown ones (the levels' x, b and residuals, the CG's p), and a solve writes
    only its spans, so zeroing those at the end (in proportion to the unknown cells) replaces
    zeroing the whole box at the start (4 boxes and 3 hierarchies: 18 MB for the 582 x 982 box
    of the dense lots' largest region).

    With float32 levels the V-cycle is the preconditioner in float32 (it reads r rounded to
    float32 and gives z in float32); x, r, p, q, the dot products and the stopping test stay in
    float64, so the residual still goes below ``tol`` (the recurrence r = r - alpha A p is
    float64). The V-cycle then moves half the bytes and its loops run 8 lanes wide."""
    h = mg_hierarchy(fixed, MG_COARSE, MG_NEED, wb)
    shape = v.shape
    sofs = split_offsets(h[0])
    n_all = sofs[-1]
    xs, bs, res_s = wl[:n_all], wl[n_all : 2 * n_all], wl[2 * n_all : 3 * n_all]
    e, p, q = _mg_take(wf, 0, shape), _mg_take(wf, 1, shape), _mg_take(wf, 2, shape)
    ptr, st, so = _mg_spans(h, 0)
    rs = _split_level(wf[3 * v.size : 3 * v.size + sofs[1]], h[0], sofs, 0)
    rb, zs = _split_level(bs, h[0], sofs, 0), _split_level(xs, h[0], sofs, 0)
    res = first_residual_split(v, ptr, st, so, rs, rb)  # b = 0 for the first residual
    it = 0
    if res >= tol:
        mg_vcycle(h, sofs, xs, bs, res_s, n_threads)  # z = M r: r in rb, z in zs
        split_scatter(zs, p, ptr, st, so)  # p = z
        rz = dot_rs(rs, zs, ptr, st, so)
        threads = _on_threads(v, n_threads)
        for it in range(1, max_iter + 1):  # noqa: B007
            alpha = rz / apply_a_dot_spans(p, ptr, st, so, q)
            if threads:  # r in rs (and rb for the V-cycle) only from here
                res = cg_step_rs_threads(e, rs, p, q, alpha, ptr, st, so, rb, n_threads)
            else:
                res = cg_step_rs(e, rs, p, q, alpha, ptr, st, so, rb)
            if res < tol:
                break
            mg_vcycle(h, sofs, xs, bs, res_s, n_threads)  # z = M r: r in rb, z in zs
            rz_new = dot_rs(rs, zs, ptr, st, so)
            if threads:
                cg_direction_split_threads(p, zs, rz_new / rz, ptr, st, so, n_threads)
            else:
                cg_direction_split(p, zs, rz_new / rz, ptr, st, so)
            rz = rz_new
        for j in range(shape[0]):  # e is 0 off the spans (v + 0.0 would turn -0.0 into +0.0)
            for k in range(ptr[j], ptr[j + 1]):
                vj, ej = v[j, st[k] : so[k]], e[j, st[k] : so[k]]
                for t in range(so[k] - st[k]):
                    vj[t] += ej[t]
    _zero_spans_all(h, sofs, (xs, bs, res_s), e, p, q)
    split_zero(rs, ptr, st, so)
    return it, res
