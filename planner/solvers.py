"""Harmonic field solvers. Each works on a padded problem and returns (potential, transform, its).

Conventions: U is the paper's potential (obstacles 1, goal 0); V = 1 - U (goal 1, obstacles 0)
keeps the tiny values far from the goal that U rounds to exactly 1.0; W = -log V never underflows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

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
        lu = spla.splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A")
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


def solve_sor(problem: Problem, tol: float, max_iter: int, v0=None) -> Solution:
    """Red-black SOR on V with the optimal factor, stopped when the largest change < tol."""
    v = np.zeros(problem.unknown.shape) if v0 is None else v0.copy()
    v[problem.fixed] = 0.0
    v[problem.goal] = 1.0
    omega = optimal_omega((v.shape[0] - 2, v.shape[1] - 2))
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
        delta = spla.splu(jac, permc_spec="MMD_AT_PLUS_A").solve(-f)
        w[jj, ii] = wc + delta
        change = float(np.abs(delta).max()) if n else 0.0
        if change < tol:
            break
    return Solution(w, "W", its, bool(change < tol), change)


def solve_log_gauss_seidel(problem: Problem, tol: float, max_iter: int, w0=None) -> Solution:
    """Red-black Gauss-Seidel in log space from a subsolution (monotone, never underflows)."""
    w = bfs_log_start(problem) if w0 is None else w0.copy()
    w[problem.goal] = 0.0
    w[~(problem.unknown | problem.goal)] = np.inf
    its, change = K.log_gauss_seidel(w, problem.fixed, tol, max_iter)
    return Solution(w, "W", int(its), bool(change < tol), float(change))
