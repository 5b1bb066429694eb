"""Harmonic field solvers. Each works on a padded problem and returns (potential, transform, its).

Conventions: U is the paper's potential (obstacles 1, goal 0); V = 1 - U (goal 1, obstacles 0)
keeps the tiny values far from the goal that U rounds to exactly 1.0; W = -log V never underflows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy import ndimage

from planner import _kernels as K

LOG4 = math.log(4.0)


@dataclass(frozen=True)
class Problem:
    """A padded Dirichlet problem: ``unknown`` cells free (reachable, not goal), ``goal`` cells."""

    unknown: NDArray[np.bool_]  # (ny+2, nx+2)
    goal: NDArray[np.bool_]  # (ny+2, nx+2)
    gi: int  # padded column of the goal cell
    gj: int  # padded row of the goal cell

    @property
    def fixed(self) -> NDArray[np.bool_]:
        """Cells whose value is prescribed (obstacles, unreachable cells, the goal)."""
        return ~self.unknown


@dataclass(frozen=True)
class Solution:
    """A solver's raw result on the padded problem."""

    values: NDArray[np.float64]  # padded, in the solver's variable
    variable: str  # "U", "V" or "W"
    iterations: int
    converged: bool
    last_change: float


def _index(problem: Problem) -> tuple[NDArray[np.int64], int]:
    idx = -np.ones(problem.unknown.shape, dtype=np.int64)
    n = int(problem.unknown.sum())
    idx[problem.unknown] = np.arange(n)
    return idx, n


_SHIFTS = ((0, 1), (0, -1), (1, 0), (-1, 0))


def laplace_system(problem: Problem) -> tuple[sp.csr_matrix, NDArray[np.float64], NDArray]:
    """Sparse system A v = b for V on the unknown cells (5-point, goal 1, obstacles 0)."""
    idx, n = _index(problem)
    jj, ii = np.nonzero(problem.unknown)
    rows = [np.arange(n)]
    cols = [np.arange(n)]
    vals = [np.full(n, 4.0)]
    b = np.zeros(n)
    for dj, di in _SHIFTS:
        nb = idx[jj + dj, ii + di]
        m = nb >= 0
        rows.append(idx[jj[m], ii[m]])
        cols.append(nb[m])
        vals.append(-np.ones(int(m.sum())))
        b += problem.goal[jj + dj, ii + di]
    a = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    return a, b, idx


def solve_direct(problem: Problem) -> Solution:
    """V by a sparse LU (SuperLU) solve of the 5-point system over the unknown cells."""
    a, b, idx = laplace_system(problem)
    v = np.zeros(problem.unknown.shape)
    v[problem.goal] = 1.0
    if b.size:
        lu = spla.splu(a.tocsc(), permc_spec="COLAMD")
        v[problem.unknown] = lu.solve(b)
    return Solution(v, "V", 1, True, 0.0)


def solve_gauss_seidel(problem: Problem, tol: float, max_iter: int) -> Solution:
    """The paper's eq. (10) on U: obstacles 1 (max), goal 0 (min), others 0 at the start."""
    u = np.where(problem.fixed, 1.0, 0.0)
    u[problem.goal] = 0.0
    its, change = K.gauss_seidel_paper(u, problem.fixed, tol, max_iter)
    return Solution(u, "U", int(its), bool(change < tol), float(change))


def optimal_omega(shape: tuple[int, int]) -> float:
    """Optimal SOR factor for the 5-point Laplacian on a rectangle of this many cells."""
    ny, nx = shape
    rho = 0.5 * (math.cos(math.pi / nx) + math.cos(math.pi / ny))
    return 2.0 / (1.0 + math.sqrt(1.0 - rho * rho))


def solve_sor(problem: Problem, tol: float, max_iter: int) -> Solution:
    """Red-black SOR on V with the optimal factor, stopped when the largest change < tol."""
    v = np.zeros(problem.unknown.shape)
    v[problem.goal] = 1.0
    ny, nx = problem.unknown.shape
    omega = optimal_omega((ny - 2, nx - 2))
    its, change = K.sor_red_black(v, problem.fixed, omega, tol, max_iter)
    return Solution(v, "V", int(its), bool(change < tol), float(change))


def bfs_log_start(problem: Problem) -> NDArray[np.float64]:
    """W0 = log(4) * BFS distance: a V-subsolution (V0 <= V everywhere), finite where reachable."""
    free = problem.unknown | problem.goal
    d = K.bfs_distance(free, problem.gi, problem.gj)
    w = np.where(d >= 0, LOG4 * d, np.inf)
    return w


def solve_log_newton(problem: Problem, tol: float, max_iter: int) -> Solution:
    """Newton on F(W) = W - log 4 + logsumexp(-W_neighbours) = 0, W = -log V, sparse LU steps.

    F is convex and its Jacobian an M-matrix; from the subsolution W0 = log(4) * BFS distance the
    iterates decrease monotonically to the solution (Ortega-Rheinboldt), never underflow, and every
    iterate keeps a strictly ascending V-neighbour at every cell.
    """
    idx, n = _index(problem)
    w = bfs_log_start(problem)
    w[problem.goal] = 0.0
    jj, ii = np.nonzero(problem.unknown)
    nbr_w = np.empty((4, n))
    nbr_idx = np.empty((4, n), dtype=np.int64)
    for k, (dj, di) in enumerate(_SHIFTS):
        nbr_idx[k] = idx[jj + dj, ii + di]
    its = 0
    change = np.inf
    for its in range(1, max_iter + 1):  # noqa: B007
        for k, (dj, di) in enumerate(_SHIFTS):
            nbr_w[k] = w[jj + dj, ii + di]
        m = nbr_w.min(axis=0)
        e = np.exp(m[None, :] - nbr_w)  # obstacle (inf) -> 0
        s = e.sum(axis=0)
        wc = w[jj, ii]
        f = wc - LOG4 - m + np.log(s)
        p = e / s[None, :]  # d(logsumexp)/d(-W_n)
        rows = [np.arange(n)]
        cols = [np.arange(n)]
        vals = [np.ones(n)]
        for k in range(4):
            mk = nbr_idx[k] >= 0
            rows.append(np.nonzero(mk)[0])
            cols.append(nbr_idx[k][mk])
            vals.append(-p[k][mk])
        jac = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        )
        delta = spla.splu(jac, permc_spec="COLAMD").solve(-f)
        w[jj, ii] = wc + delta
        change = float(np.abs(delta).max()) if n else 0.0
        if change < tol:
            break
    return Solution(w, "W", its, bool(change < tol), change)


def solve_log_gauss_seidel(problem: Problem, tol: float, max_iter: int) -> Solution:
    """Red-black Gauss-Seidel in log space from a subsolution (monotone, never underflows)."""
    w = bfs_log_start(problem)
    w[problem.goal] = 0.0
    w[~(problem.unknown | problem.goal)] = np.inf
    its, change = K.log_gauss_seidel(w, problem.fixed, tol, max_iter)
    return Solution(w, "W", int(its), bool(change < tol), float(change))


class Multigrid:
    """Cell-centred geometric multigrid V-cycle for A = I - N/4 on the unknown cells.

    A coarse cell is unknown if at least ``need`` of its 4 children are; residuals are restricted by
    ``scale`` times the sum of the children, corrections prolonged piecewise constant (aggregation);
    red-black Gauss-Seidel smoothing before, black-red after: a symmetric preconditioner for
    conjugate gradients. need=3, scale=1 were the fastest on the car park (14 PCG iterations to a
    residual of 1e-12 at 1000 x 600, against 32 for need=1, scale=0.7). The kernels visit only
    each row's runs of unknown cells, and each level's sweeps are one compiled call: the same
    arithmetic in the same order as cell by cell (the field is bit for bit that of commit
    0343bf1), 1.2 to 2 x faster on the dense lots (``bench/planner.py --dense``, under load).
    """

    def __init__(
        self,
        fixed: NDArray[np.bool_],
        pre: int = 2,
        post: int = 2,
        coarse: int = 8,
        scale: float = 1.0,
        need: int = 3,
    ):
        self.fixed = [np.ascontiguousarray(fixed)]
        while min(self.fixed[-1].shape) - 2 > coarse:
            ny, nx = (s - 2 for s in self.fixed[-1].shape)
            fc = np.empty(((ny + 1) // 2 + 2, (nx + 1) // 2 + 2), dtype=bool)
            K.coarsen_fixed(self.fixed[-1], fc, need)
            self.fixed.append(fc)
        self.pre = pre
        self.post = post
        self.scale = scale
        self.x = [np.zeros(f.shape) for f in self.fixed]
        self.b = [np.zeros(f.shape) for f in self.fixed]
        self.r = [np.zeros(f.shape) for f in self.fixed]
        self.spans = [K.unknown_spans(f) for f in self.fixed]  # runs of unknown cells per row

    def apply(self, rhs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """out = V-cycle(rhs) starting from zero (rhs and out are used in place, not copied;
        out must be 0 on fixed cells, which the cycle never writes)."""
        self.b[0] = rhs
        self.x[0] = out
        self._cycle(0)

    def _cycle(self, lev: int) -> None:
        x, b = self.x[lev], self.b[lev]
        ptr, st, so = self.spans[lev]  # the kernels skip fixed cells (same arithmetic, order)
        K.zero_spans(x, ptr, st, so)  # x is 0 on fixed cells: nothing writes there
        if lev == len(self.fixed) - 1:  # many sweeps of a tiny grid: one compiled call each
            K.rb_sweeps_spans(x, b, ptr, st, so, 0, 4 * max(x.shape))
            K.rb_sweeps_spans(x, b, ptr, st, so, 1, 4 * max(x.shape))
            return
        K.rb_sweeps_spans(x, b, ptr, st, so, 0, self.pre)
        K.residual_spans(x, b, ptr, st, so, self.r[lev])
        pc, sc, oc = self.spans[lev + 1]
        K.restrict_sum_spans(self.r[lev], pc, sc, oc, self.b[lev + 1], self.scale)
        self._cycle(lev + 1)
        K.prolong_add_spans(x, self.x[lev + 1], ptr, st, so)
        K.rb_sweeps_spans(x, b, ptr, st, so, 1, self.post)


def mg_pcg(
    v: NDArray[np.float64], fixed: NDArray[np.bool_], tol: float, max_iter: int
) -> tuple[int, float]:
    """Conjugate gradients preconditioned by a multigrid V-cycle, in place on v (fixed cells
    keep their values); stops when the largest residual |mean of neighbours - v| < tol."""
    mg = Multigrid(fixed)
    zero = np.zeros_like(v)
    r = np.zeros_like(v)
    K.residual(v, zero, fixed, r)
    e = np.zeros_like(v)
    z = np.zeros_like(v)
    q = np.zeros_like(v)
    res = float(np.abs(r).max())
    if res < tol:
        return 0, res
    ptr, st, so = mg.spans[0]  # p, q, r, z and e are 0 on fixed cells: skipped
    mg.apply(r, z)
    p = z.copy()
    rz = K.dot_spans(r, z, ptr, st, so)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        pq = K.apply_a_dot_spans(p, ptr, st, so, q)
        alpha = rz / pq
        res = K.cg_step_spans(e, r, p, q, alpha, ptr, st, so)
        if res < tol:
            break
        mg.apply(r, z)
        rz_new = K.dot_spans(r, z, ptr, st, so)
        K.cg_direction_spans(p, z, rz_new / rz, ptr, st, so)
        rz = rz_new
    v += e
    return it, res


def solve_multigrid(problem: Problem, tol: float, max_iter: int) -> Solution:
    """V by multigrid-preconditioned CG, to a largest residual below tol."""
    v = np.zeros(problem.unknown.shape)
    v[problem.goal] = 1.0
    its, res = mg_pcg(v, problem.fixed, tol, max_iter)
    return Solution(v, "V", its, bool(res < tol), res)


def solve_peeled(
    problem: Problem,
    tol: float,
    max_iter: int,
    floor: float = 1e-8,
    max_levels: int = 400,
    pcg: Callable[..., tuple[int, float]] | None = None,
) -> Solution:
    """W = -log V by multigrid-CG on V, verified, then "peeling" where it is not resolved.

    After the V solve every unknown cell must have a strictly lower 4-neighbour in W (then steepest
    descent reaches the goal from every cell, as a strictly decreasing walk ends only at the goal).
    If some cells do not, the V solve is continued to tol / 100, then tol / 1e4; if that is not
    enough, each connected region where V is below ``floor`` (or 10 x the largest V of a
    defective cell if that is more) is
    solved again as its own Dirichlet problem in its bounding box, scaled so that its largest
    boundary value is 1; cells that come out below ``floor`` go to the next round, until no cell
    is left (accepting every cell without a defect instead was faster but its values were off by
    up to 5 % in -log V). An absolute
    tolerance cannot resolve V << tol; each round starts again at V ~ 1, so the relative
    error stays about tol / floor and nothing underflows (mazes: V < 1e-308 is fine).
    ``pcg``: the solver of each V solve (default :func:`mg_pcg`; ``fastsolve.mg_pcg_fast``
    gives the same values bit for bit, compiled in one call, with its V-cycle in float64).
    """
    pcg = mg_pcg if pcg is None else pcg
    shape = problem.unknown.shape
    v = np.zeros(shape)
    v[problem.goal] = 1.0
    its, res = pcg(v, problem.fixed, tol, max_iter)
    total_its = its
    converged = res < tol
    w = np.full(shape, np.inf)
    pos = problem.goal | (problem.unknown & (v > 0.0))
    w[pos] = -np.log(v[pos])
    bad = K.descent_defects(w, problem.unknown)
    for k in (1, 2):  # cheap first: a few more iterations usually resolve the deepest cells
        if not bad.any():
            break
        its, res = pcg(v, problem.fixed, tol * 1e-2**k, min(max_iter, 25))
        total_its += its
        pos = problem.goal | (problem.unknown & (v > 0.0))
        w[:] = np.inf
        w[pos] = -np.log(v[pos])
        bad = K.descent_defects(w, problem.unknown)
    if not bad.any():
        return Solution(w, "W", total_its, bool(converged), float(res))
    first = min(max(10.0 * float(v[bad].max()), floor), 1e-3)
    good = problem.goal | (problem.unknown & (v >= first))
    est = w.copy()  # estimates of W below the floor: the warm start of the next round
    w[~good] = np.inf
    deep = problem.unknown & ~good
    its, peeled_ok, peeled_res = peel(w, est, deep, tol, max_iter, floor, max_levels, pcg)
    total_its += its
    converged = converged and peeled_ok
    res = res if peeled_res is None else peeled_res
    bad = K.descent_defects(w, problem.unknown)
    return Solution(w, "W", total_its, bool(converged and not bad.any()), float(res))


def peel(
    w: NDArray[np.float64],
    est: NDArray[np.float64],
    deep: NDArray[np.bool_],
    tol: float,
    max_iter: int,
    floor: float,
    max_levels: int,
    pcg: Callable[..., tuple[int, float]] | None = None,
) -> tuple[int, bool, float | None]:
    """Peeling rounds in place on ``w`` (inf on ``deep`` cells on entry, all finite on exit).

    Each connected deep region is solved in its bounding box plus a ring as a Dirichlet problem
    with boundary values scaled so that the largest is 1, warm-started from ``est``, by ``pcg``
    (default :func:`mg_pcg`); its cells with V >= ``floor`` are accepted, the rest go to the next
    round. Returns (iterations, converged, the last residual or None where nothing was solved).
    """
    pcg = mg_pcg if pcg is None else pcg
    total_its = 0
    converged = True
    res: float | None = None
    rounds = 0
    while deep.any() and rounds < max_levels:
        rounds += 1
        last = rounds == max_levels
        labels, _ = ndimage.label(deep)
        new_deep = np.zeros_like(deep)
        for k, (sj, si) in enumerate(ndimage.find_objects(labels), start=1):
            # one connected deep region in its bounding box plus a ring (never the padding)
            j0, j1, i0, i1 = sj.start - 1, sj.stop + 1, si.start - 1, si.stop + 1
            sub_deep = labels[j0:j1, i0:i1] == k
            sub_w = w[j0:j1, i0:i1]
            fixed = ~sub_deep
            pd = np.pad(sub_deep, 1)
            near = pd[2:, 1:-1] | pd[:-2, 1:-1] | pd[1:-1, 2:] | pd[1:-1, :-2]
            b = near & fixed & np.isfinite(sub_w)
            if not b.any():
                continue
            # boundary values scaled so that the largest is 1
            w_ref = float(sub_w[b].min())
            sv = np.zeros(sub_deep.shape)
            sv[b] = np.exp(w_ref - sub_w[b])
            sub_est = est[j0:j1, i0:i1]
            warm = sub_deep & np.isfinite(sub_est)
            sv[warm] = np.exp(np.minimum(w_ref - sub_est[warm], 0.0))
            its, res = pcg(sv, fixed, tol, max_iter)
            total_its += its
            converged = converged and res < tol
            ok = sub_deep & ((sv > 0.0) if last else (sv >= floor))
            sub_w[ok] = w_ref - np.log(sv[ok])
            positive = sub_deep & (sv > 0.0)
            sub_est[positive] = w_ref - np.log(sv[positive])
            new_deep[j0:j1, i0:i1] |= sub_deep & ~ok
        deep = new_deep
    return total_its, converged, res
