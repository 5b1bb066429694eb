"""Exact log-space solve with a warm start, and peeling that skips wasted work.

The algorithm is the one of ``solvers.solve_peeled`` (the ``"multigrid-log"`` method): V by
multigrid-preconditioned conjugate gradients to an absolute residual below ``tol``, then every
region where V is below a floor solved again as its own Dirichlet problem scaled to 1, until every
cell has a strictly lower 4-neighbour in W = -log V. What differs:

- residual and restriction are fused (one pass less per V-cycle level); like the default since
  issue 11, every kernel runs over each row's runs of unknown cells (never visiting the fixed
  ones, 70 % of e2's grid) and each level's sweeps are one compiled call;
- the two "continue the V solve to tol / 100, tol / 1e4" rounds are skipped where they do not
  help: when over 5 % of the cells are defective and all of them lie below 1e3 tol (on the dense
  1000 x 600 lots 30 % are, and the extra iterations leave most of them to the peeling anyway;
  a few defects in noise far below tol, as on the 200 x 120 lot, they do clean up);
- an optional warm start ``w0`` (an earlier W, see ``Field.update``) seeds the V solve;
- :func:`mg_pcg_fast` is one compiled call (``planner._mgpcg``), the same values bit for bit as
  the kernel-by-kernel :func:`mg_pcg_stepwise` it replaced when its V-cycle runs in float64
  (``_mgpcg.LEVELS``; the default is float32, the same field within the solve's tolerance).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner import _kernels as K
from planner import _mgpcg as M
from planner.solvers import Problem, Solution, peel


class FastMultigrid:
    """The V-cycle of ``solvers.Multigrid`` (need 3 of 4 children, piecewise-constant transfers,
    2 + 2 red-black sweeps) with the residual fused into the restriction, over unknown spans."""

    def __init__(self, fixed: NDArray[np.bool_], coarse: int = 8, need: int = 3):
        self.fixed = [np.ascontiguousarray(fixed)]
        while min(self.fixed[-1].shape) - 2 > coarse:
            ny, nx = (s - 2 for s in self.fixed[-1].shape)
            fc = np.empty(((ny + 1) // 2 + 2, (nx + 1) // 2 + 2), dtype=bool)
            K.coarsen_fixed(self.fixed[-1], fc, need)
            self.fixed.append(fc)
        self.x = [np.zeros(f.shape) for f in self.fixed]
        self.b = [np.zeros(f.shape) for f in self.fixed]
        self.spans = [K.unknown_spans(f) for f in self.fixed]

    def apply(self, rhs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """out = V-cycle(rhs) from zero (both used in place; out must be 0 on fixed cells)."""
        self.b[0] = rhs
        self.x[0] = out
        self._cycle(0)

    def _cycle(self, lev: int) -> None:
        x, b, fixed = self.x[lev], self.b[lev], self.fixed[lev]
        ptr, st, so = self.spans[lev]
        K.zero_spans(x, ptr, st, so)  # x is 0 on fixed cells: nothing writes there
        if lev == len(self.fixed) - 1:
            for first in (0, 1):
                K.rb_sweeps_spans(x, b, ptr, st, so, first, 4 * max(x.shape))
            return
        K.rb_sweeps_spans(x, b, ptr, st, so, 0, 2)
        pc, sc, oc = self.spans[lev + 1]
        K.residual_restrict_spans(x, b, fixed, pc, sc, oc, self.b[lev + 1], 1.0)
        self._cycle(lev + 1)
        K.prolong_add_spans(x, self.x[lev + 1], ptr, st, so)
        K.rb_sweeps_spans(x, b, ptr, st, so, 1, 2)


def mg_pcg_fast(
    v: NDArray[np.float64], fixed: NDArray[np.bool_], tol: float, max_iter: int
) -> tuple[int, float]:
    """``solvers.mg_pcg`` with the fused V-cycle (in place on v; fixed cells keep their values);
    stops when the largest residual |mean of neighbours - v| < tol. One compiled call
    (``planner._mgpcg``), the same bit for bit as :func:`mg_pcg_stepwise` with float64 levels."""
    return M.solve(v, fixed, tol, max_iter)


def mg_pcg_stepwise(
    v: NDArray[np.float64], fixed: NDArray[np.bool_], tol: float, max_iter: int
) -> tuple[int, float]:
    """:func:`mg_pcg_fast` kernel by kernel from Python (``FastMultigrid``): the reference the
    compiled solve is tested against."""
    mg = FastMultigrid(fixed)
    r = np.empty_like(v)  # residual writes every cell
    K.residual(v, mg.b[0], fixed, r)  # b = 0: mg.b[0] is still the zero array here
    res = float(np.abs(r).max())
    if res < tol:
        return 0, res
    e = np.zeros_like(v)
    z = np.zeros_like(v)  # the V-cycle zeroes its output's unknown cells only
    q = np.zeros_like(v)
    ptr, st, so = mg.spans[0]
    mg.apply(r, z)
    p = z.copy()
    rz = K.dot_spans(r, z, ptr, st, so)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        alpha = rz / K.apply_a_dot_spans(p, ptr, st, so, q)
        res = K.cg_step_spans(e, r, p, q, alpha, ptr, st, so)
        if res < tol:
            break
        mg.apply(r, z)
        rz_new = K.dot_spans(r, z, ptr, st, so)
        K.cg_direction_spans(p, z, rz_new / rz, ptr, st, so)
        rz = rz_new
    v += e
    return it, float(res)


def _w_of(v: NDArray[np.float64], problem: Problem) -> NDArray[np.float64]:
    w = np.full(v.shape, np.inf)
    pos = problem.goal | (problem.unknown & (v > 0.0))
    w[pos] = -np.log(v[pos])
    return w


def solve_peeled_fast(
    problem: Problem,
    tol: float,
    max_iter: int,
    floor: float = 1e-8,
    max_levels: int = 400,
    w0: NDArray[np.float64] | None = None,
) -> Solution:
    """W = -log V, as ``solvers.solve_peeled``, with the savings listed in the module docstring.

    ``w0`` (padded, like the solution) is a warm start: V starts at exp(-w0) on unknown cells;
    after one car moved only the cells near it carry a large residual, so the V solve needs
    fewer iterations (10 against 16 on e2's grid).
    """
    shape = problem.unknown.shape
    v = np.zeros(shape)
    if w0 is not None:  # only where the solve resolves V: an old value far below tol stays
        ok = problem.unknown & (w0 < -np.log(1e3 * tol))  # as it was and can leave a defect
        v[ok] = np.exp(-w0[ok])
    v[problem.goal] = 1.0
    its, res = mg_pcg_fast(v, problem.fixed, tol, max_iter)
    total_its = its
    converged = bool(res < tol)
    w = _w_of(v, problem)
    bad = K.descent_defects(w, problem.unknown)
    n_unknown = max(int(problem.unknown.sum()), 1)
    for k in (1, 2):  # more V iterations: worth it unless many defects lie far below tol
        if not bad.any() or (bad.sum() > 0.05 * n_unknown and float(v[bad].max()) < 1e3 * tol):
            break
        its, res = mg_pcg_fast(v, problem.fixed, tol * 1e-2**k, min(max_iter, 25))
        total_its += its
        w = _w_of(v, problem)
        bad = K.descent_defects(w, problem.unknown)
    if not bad.any():
        return Solution(w, "W", total_its, bool(converged), float(res))
    first = min(max(10.0 * float(v[bad].max()), floor), 1e-3)
    good = problem.goal | (problem.unknown & (v >= first))
    # the peeling rounds start from this solve's estimates, not from the warm start: seeding them
    # with the old field (even shifted by the change of scale on each region's boundary) took
    # more iterations, 12 to 16 against 8 to 10, on the dense lot after one car moved
    est = w.copy()
    w[~good] = np.inf
    deep = problem.unknown & ~good
    its, peeled_ok, peeled_res = peel(w, est, deep, tol, max_iter, floor, max_levels, mg_pcg_fast)
    res = 0.0 if peeled_res is None else peeled_res
    total_its += its
    left = K.descent_defects(w, problem.unknown)
    return Solution(w, "W", total_its, bool(converged and peeled_ok and not left.any()), res)
