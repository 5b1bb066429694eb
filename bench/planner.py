"""Benchmark of the harmonic field solvers on the synthetic 100 x 60 m car park and a maze.

Run ``python bench/planner.py`` (full: 200x120 ... 2000x1200) or ``python bench/planner.py
--quick`` (200x120 and 400x240). Prints, per grid and method: wall time (best of --repeat), its
ratio to the paper's Gauss-Seidel measured in the same run and to ``multigrid-log-peeled`` (the
unbanded default with its V solves in Python-level CG, which the default used on these lots until
2026-12-21), iterations, the share of free cells from
which steepest descent reaches the goal, and the max-abs error of V = 1 - U against the sparse
direct solve. Slow methods are skipped where their predicted time exceeds --limit seconds.

Tables of the field-follows-traffic issue (any of these flags runs only the tables named):

- ``--dense``: dense lots (70 % and 90 % of bays taken, ``--dense-size``, default 1000x600): the
  default (banded peeling, one compiled call per region, its V-cycle in float32), the same on
  one thread and with the V-cycle in float64 (the default as of e83565e: ratio "f64 levels /
  time"), against the banded default before it
  (b2acfee, verbatim below; ratio "b2acfee / time"), the default before banding
  (``multigrid-log-peeled``, the baseline of dV and dW), the fast method, the kernels of 0343bf1
  and the paper's Gauss-Seidel, side by side.
  Gauss-Seidel takes about a minute per lot at 1000x600; ``--gs-size 400x240`` runs it on a
  smaller grid instead (its ratio is then marked) and ``--no-gs`` skips it.
- ``--refresh``: ``Field.update`` after one car moved against a fresh solve of the same grid, on
  the e2 scenario's grid at 0.1 m (needs ``sumo_net``, no SUMO run) and on the dense lot.
- ``--window``: ``planner.window.solve_window`` against a full solve on a 12 x 60 bay lot.
- ``--dense-seeds FIRST-LAST`` (with ``--occupancies``, default 0.7,0.8,0.9): the default alone
  on the dense lots of those seeds, best of ``--repeat`` per lot; per occupancy the mean, the
  slowest lot and the lowest descent success (the issue's target is a time per lot).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import METHODS, Field, OccupancyGrid, descent_success, solve_field  # noqa: E402
from planner import _kernels as K  # noqa: E402
from planner import _mgpcg as M  # noqa: E402
from planner import bandpeel as B  # noqa: E402
from planner import fastsolve as F  # noqa: E402
from planner import solvers as S  # noqa: E402
from planner.field import dirichlet_problem  # noqa: E402
from planner.synthetic import INFLATION, car_park, maze  # noqa: E402
from planner.window import solve_window, window_error  # noqa: E402

NEW = "multigrid-log"  # the default: banded peeling on large deep fields (planner.bandpeel)
FAST = "multigrid-log-fast"  # the unbanded peeling with fused kernels
TODAY = "multigrid-log-peeled"  # the default before banding: the baseline of the ratios
BEFORE = "multigrid-log @0343bf1"  # TODAY with the kernels as before issue 11 (same values)
BANDED = "multigrid-log @b2acfee"  # the banded default before the compiled solve (same values)
SERIAL = "multigrid-log, 1 thread"  # the default with numba's threads set to 1 (same values)
F64 = "multigrid-log, float64 levels"  # the default with its V-cycle in float64, as of e83565e


# --- solvers.Multigrid and solvers.mg_pcg verbatim as of commit 0343bf1 (the baseline) ---


class Multigrid0343:
    """Cell-centred geometric multigrid V-cycle for A = I - N/4 on the unknown cells.

    A coarse cell is unknown if at least ``need`` of its 4 children are; residuals are restricted by
    ``scale`` times the sum of the children, corrections prolonged piecewise constant (aggregation);
    red-black Gauss-Seidel smoothing before, black-red after: a symmetric preconditioner for
    conjugate gradients. need=3, scale=1 were the fastest on the car park (14 PCG iterations to a
    residual of 1e-12 at 1000 x 600, against 32 for need=1, scale=0.7).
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

    def apply(self, rhs: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """out = V-cycle(rhs) starting from zero (rhs and out are used in place, not copied)."""
        self.b[0] = rhs
        self.x[0] = out
        self._cycle(0)

    def _cycle(self, lev: int) -> None:
        x, b, fixed = self.x[lev], self.b[lev], self.fixed[lev]
        x[...] = 0.0
        if lev == len(self.fixed) - 1:
            for _ in range(4 * max(x.shape)):
                K.rb_sweep(x, b, fixed, 0)
            for _ in range(4 * max(x.shape)):
                K.rb_sweep(x, b, fixed, 1)
            return
        for _ in range(self.pre):
            K.rb_sweep(x, b, fixed, 0)
        K.residual(x, b, fixed, self.r[lev])
        K.restrict_sum(self.r[lev], self.fixed[lev + 1], self.b[lev + 1], self.scale)
        self._cycle(lev + 1)
        K.prolong_add(x, self.x[lev + 1], fixed)
        for _ in range(self.post):
            K.rb_sweep(x, b, fixed, 1)


def mg_pcg_0343(
    v: NDArray[np.float64], fixed: NDArray[np.bool_], tol: float, max_iter: int
) -> tuple[int, float]:
    """Conjugate gradients preconditioned by a multigrid V-cycle, in place on v (fixed cells
    keep their values); stops when the largest residual |mean of neighbours - v| < tol."""
    mg = Multigrid0343(fixed)
    zero = np.zeros_like(v)
    r = np.zeros_like(v)
    K.residual(v, zero, fixed, r)
    e = np.zeros_like(v)
    z = np.zeros_like(v)
    q = np.zeros_like(v)
    res = float(np.abs(r).max())
    if res < tol:
        return 0, res
    mg.apply(r, z)
    p = z.copy()
    rz = K.dot(r, z)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        pq = K.apply_a_dot(p, fixed, q)
        alpha = rz / pq
        res = K.cg_update(e, r, p, q, alpha)
        if res < tol:
            break
        mg.apply(r, z)
        rz_new = K.dot(r, z)
        K.cg_direction(p, z, rz_new / rz)
        rz = rz_new
    v += e
    return it, res


def solve_before(grid, goal) -> Field:
    """The unbanded default with the V-cycle and CG of 0343bf1 (bitwise its field, slower)."""
    now = S.mg_pcg
    S.mg_pcg = mg_pcg_0343
    try:
        return solve_field(grid, goal, method=TODAY)
    finally:
        S.mg_pcg = now


# --- the banded default verbatim as of commit b2acfee (the "before" of the compiled solve) ---


def coarse_estimate_b2ac(problem: S.Problem, factor: int, tol: float) -> NDArray[np.float64]:
    """``bandpeel.coarse_estimate`` verbatim as of b2acfee: W on ``problem``'s padded raster
    from the problem coarsened ``factor`` times (a coarse cell is free when at least half of
    its children are free; the goal's cell always is), solved by ``solvers.solve_peeled``; fine
    cells whose coarse cell is not connected to the goal take the value of the nearest coarse
    cell that is."""
    free = (problem.unknown | problem.goal)[1:-1, 1:-1]
    ny, nx = free.shape
    cy, cx = -(-ny // factor), -(-nx // factor)
    padded = np.zeros((cy * factor, cx * factor), dtype=bool)
    padded[:ny, :nx] = free
    count = padded.reshape(cy, factor, cx, factor).sum(axis=(1, 3))
    coarse_free = count * 2 >= factor * factor
    gj, gi = (problem.gj - 1) // factor, (problem.gi - 1) // factor
    coarse_free[gj, gi] = True
    labels, _ = ndimage.label(coarse_free)
    reach = labels == labels[gj, gi]
    goal = np.zeros_like(reach)
    goal[gj, gi] = True
    cp = S.Problem(np.pad(reach & ~goal, 1), np.pad(goal, 1), gi + 1, gj + 1)
    wc = S.solve_peeled(cp, tol, 200).values[1:-1, 1:-1]
    known = reach & np.isfinite(wc)
    if not known.all():
        idx = ndimage.distance_transform_edt(~known, return_distances=False, return_indices=True)
        wc = wc[idx[0], idx[1]]
    fine = np.repeat(np.repeat(wc, factor, axis=0), factor, axis=1)[:ny, :nx]
    return np.pad(fine, 1, constant_values=np.inf)


def solve_banded_b2ac(problem: S.Problem, tol: float, max_iter: int, factor: int = 8) -> S.Solution:
    """``bandpeel.solve_banded`` as of b2acfee (defaults, fresh solves): the banded default
    before the compiled solve, the run labelling and the reused scratch memory."""
    fallback = lambda: S.solve_peeled(problem, tol, max_iter)  # noqa: E731
    n = int(problem.unknown.sum())
    if n < B.MIN_CELLS or n == 0:
        return fallback()
    w_est = coarse_estimate_b2ac(problem, factor, tol)
    if float(w_est[problem.unknown].max()) < 60.0:  # bandpeel.DEEP as of b2acfee
        return fallback()
    w = np.full(problem.unknown.shape, np.inf)
    w[problem.goal] = 0.0
    rounds = RoundsB2ac(w, w_est, tol, max_iter, 1e-8, B.MARGIN)
    rounds.run(problem.unknown.copy())
    bad = K.descent_defects(w, problem.unknown)
    if bad.any() or not rounds.converged or rounds.min_gap(w) < B.VERIFY:
        sol = fallback()
        return S.Solution(
            sol.values, sol.variable, sol.iterations + rounds.its, sol.converged, sol.last_change
        )
    return S.Solution(w, "W", rounds.its, True, rounds.res)


def solve_banded_before(grid, goal) -> Field:
    """The default as of b2acfee (``solve_banded_b2ac`` in place of ``bandpeel.solve_banded``)."""
    now = B.solve_banded
    B.solve_banded = lambda problem, tol, max_iter, factor=8, **_: solve_banded_b2ac(  # type: ignore[assignment]
        problem, tol, max_iter, factor
    )
    try:
        return solve_field(grid, goal)
    finally:
        B.solve_banded = now


class RoundsB2ac:
    """``bandpeel._Rounds`` verbatim as of b2acfee (the banded default before the compiled
    solve): every region solved by ``fastsolve.mg_pcg_stepwise`` (then ``mg_pcg_fast``)."""

    def __init__(self, w, w_est, tol: float, max_iter: int, floor: float, margin: float):
        self.w = w
        self.w_est = w_est
        self.est = np.full(w.shape, np.inf)  # this solve's own values, where resolved
        self.tol = tol
        self.max_iter = max_iter
        self.floor = floor
        self.reach = -math.log(floor) + margin
        self.its = 0
        self.res = 0.0
        self.converged = True
        self.cuts: list[tuple[NDArray[np.int64], NDArray[np.int64], float]] = []

    def run(self, deep: NDArray[np.bool_], max_regions: int = B.MAX_REGIONS) -> None:
        """Solve every connected region of ``deep`` (a mask with a ring of False cells), then
        what each leaves, until every cell is accepted. What one region leaves touches no other
        region's cells, so they need not go in rounds: a stack of (row, column, mask) boxes.
        More than ``max_regions`` regions: not converged (the caller falls back)."""
        stack = [(0, 0, deep)]
        count = 0
        while stack:
            j0, i0, mask = stack.pop()
            labels, _ = ndimage.label(mask)
            for k, (sj, si) in enumerate(ndimage.find_objects(labels), start=1):
                count += 1
                if count > max_regions:
                    self.converged = False
                    return
                a, b = sj.start - 1, si.start - 1
                sub = labels[a : sj.stop + 1, b : si.stop + 1] == k
                left = self._region(sub, j0 + a, i0 + b)
                if left is None:
                    continue
                rows, cols = np.flatnonzero(left.any(axis=1)), np.flatnonzero(left.any(axis=0))
                if rows.size:
                    r0, r1, c0, c1 = rows[0] - 1, rows[-1] + 2, cols[0] - 1, cols[-1] + 2
                    stack.append((j0 + a + r0, i0 + b + c0, left[r0:r1, c0:c1]))

    def _region(self, sub: NDArray[np.bool_], j0: int, i0: int) -> NDArray[np.bool_] | None:
        """Solve one connected region ``sub`` (its box at (j0, i0), a ring of False cells round
        it); returns what it leaves (None: no boundary value, the region stays unreached)."""
        h, wd = sub.shape
        sw = self.w[j0 : j0 + h, i0 : i0 + wd]
        se = self.w_est[j0 : j0 + h, i0 : i0 + wd]
        w_ref, shift, found = K.band_boundary(sub, sw, se)
        if not found:
            return None
        inside = np.empty_like(sub)  # the estimate, shifted to agree with the boundary, cuts
        a0, a1, c0, c1, n = K.band_inside(sub, se, w_ref + self.reach - shift, inside)
        if n == 0:
            inside, (a0, a1, c0, c1) = sub, (0, h, 0, wd)
        ins = inside[a0:a1, c0:c1]
        box = sub[a0:a1, c0:c1]
        bw = sw[a0:a1, c0:c1]
        own = self.est[j0 + a0 : j0 + a1, i0 + c0 : i0 + c1]
        sv = np.empty(ins.shape)
        K.band_start(ins, bw, own, w_ref, sv)
        its, res = F.mg_pcg_stepwise(sv, ~ins, self.tol, self.max_iter)
        self.its += its
        self.res = res
        self.converged = self.converged and res < self.tol
        left = sub.copy()
        top = K.band_accept(ins, box, sv, bw, own, w_ref, self.floor, left[a0:a1, c0:c1])
        if top > -math.inf and n and n < int(sub.sum()):
            ej, ei = K.band_cut_edge(ins, box)
            self.cuts.append((ej + j0 + a0, ei + i0 + c0, top))
        return left

    def min_gap(self, w: NDArray[np.float64]) -> float:
        """Smallest W of a cut cell minus the highest W its round kept (inf if none was cut)."""
        gaps = [float(w[ej, ei].min()) - top for ej, ei, top in self.cuts if ej.size]
        return min(gaps) if gaps else math.inf


HEADER = (
    f"| method | time [s] | GS time / time | {TODAY} / time | iterations | descent success "
    "| max-abs err vs direct |"
)
RESOLUTIONS = {"200x120": 0.5, "400x240": 0.25, "1000x600": 0.1, "2000x1200": 0.05}  # [m]
# predicted time grows like cells**p from the previous grid
GROWTH = {"gauss-seidel": 2.0, "log-gauss-seidel": 2.0, "direct": 1.5, "log-newton": 1.6}


def field_v(field: Field) -> np.ndarray:
    """V = 1 - U from any stored transform (0 where not reachable)."""
    return field.v()


def timed(grid, goal, method: str, repeat: int, tol: float | None) -> tuple[Field, float]:
    """Best wall time of ``repeat`` solves (one solve if the first takes over 2 s)."""
    best = np.inf
    field = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        field = solve_field(grid, goal, method=method, tol=tol)
        best = min(best, time.perf_counter() - t0)
        if best > 2.0:
            break
    assert field is not None
    return field, best


def run(
    sizes: list[str],
    methods: list[str],
    repeat: int,
    limit: float,
    limit_other: float,
    seed: int,
    occupancy: float = 0.35,
) -> list[dict]:
    """Benchmark rows (one per grid and method), printed as they come."""
    rows: list[dict] = []
    last: dict[str, tuple[float, int]] = {}
    for size in sizes:
        lot = car_park(RESOLUTIONS[size], np.random.default_rng(seed), occupancy=occupancy)
        cells = lot.grid.occupied.size
        free = 1 - lot.grid.occupied.mean()
        print(
            f"\n## car park {size} ({RESOLUTIONS[size]} m), {occupancy:.0%} of bays taken, "
            f"free cells {free:.0%}"
        )
        print(HEADER)
        print("|---|---|---|---|---|---|---|")
        results: dict[str, tuple[Field, float]] = {}
        order = ["direct", "gauss-seidel"] + [
            m for m in methods if m not in ("direct", "gauss-seidel")
        ]  # noqa: E501
        for method in order:
            if method not in methods and method != "direct":
                continue
            if method in last:
                t_prev, c_prev = last[method]
                predicted = t_prev * (cells / c_prev) ** GROWTH.get(method, 1.1)
                cap = limit if method in ("gauss-seidel", "direct") else limit_other
                if predicted > cap:
                    why = f"skipped (predicted {predicted:.0f} s > {cap:.0f} s)"
                    print(f"| {method} | {why} | | | | | |")
                    rows.append(
                        {"grid": size, "method": method, "skipped": True, "predicted_s": predicted}
                    )  # noqa: E501
                    continue
            tol = 1e-6 if method == "gauss-seidel" else None
            field, t = timed(lot.grid, lot.goal, method, 1 if method in GROWTH else repeat, tol)
            last[method] = (t, cells)
            results[method] = (field, t)
        ref = field_v(results["direct"][0]) if "direct" in results else None
        gs_t = results["gauss-seidel"][1] if "gauss-seidel" in results else None
        # the unbanded default's V solves in Python-level CG (solvers.mg_pcg): the baseline of
        # the default, which solves these lots unbanded with the compiled CG (the same bits)
        base_t = results[TODAY][1] if TODAY in results else None
        for method, (field, t) in results.items():
            share = float(descent_success(field)[field.reachable].mean())
            err = float(np.abs(field_v(field) - ref).max()) if ref is not None else float("nan")
            ratio = gs_t / t if gs_t else float("nan")
            r_txt = f"{ratio:.3g}x" if gs_t else "n/a (paper's GS not run)"
            its = field.iterations
            b_txt = f"{base_t / t:.2f}x" if base_t else "n/a"
            print(f"| {method} | {t:.3f} | {r_txt} | {b_txt} | {its} | {share:.4%} | {err:.1e} |")
            rows.append(
                {
                    "grid": size,
                    "method": method,
                    "seconds": t,
                    "gs_ratio": ratio,
                    "peeled_ratio": base_t / t if base_t else float("nan"),
                    "iterations": field.iterations,
                    "descent_success": share,
                    "max_abs_err_vs_direct": err,
                    "converged": field.converged,
                }
            )
        sys.stdout.flush()
    return rows


def run_maze(repeat: int, seed: int) -> list[dict]:
    """The 258 x 258 maze (corridors 6 cells, walls 2) where V underflows float64."""
    grid, start, goal, steps = maze(32, 6, 2, np.random.default_rng(seed))
    print(f"\n## maze {grid.shape[1]}x{grid.shape[0]}, corridors 6 cells, path {steps} cells")
    print("| method | time [s] | descent success | smallest V (or -log V max) |")
    print("|---|---|---|---|")
    rows = []
    for method in ("direct", "multigrid", "multigrid-log", "log-newton"):
        field, t = timed(grid, goal, method, repeat, None)
        share = float(descent_success(field)[field.reachable].mean())
        pot = field.potential[field.reachable]
        if field.transform == "-log V":
            small = f"V = exp(-{pot.max():.1f})"
        else:
            small = f"V = {-pot.max():.3g}"
        print(f"| {method} | {t:.3f} | {share:.4%} | {small} |")
        rows.append({"grid": "maze", "method": method, "seconds": t, "descent_success": share})
    return rows


def best_of(fn: Callable[[], Any], repeat: int) -> tuple[Any, float]:
    """(result, best wall time [s]) of ``repeat`` calls of ``fn``."""
    return side_by_side({"": fn}, repeat)[""]


def side_by_side(fns: dict, repeat: int) -> dict:
    """{name: (result, best wall time [s])}, the calls taking turns, so that load from others
    on this shared machine falls on each alike."""
    best = {k: np.inf for k in fns}
    out = {}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return {k: (out[k], best[k]) for k in fns}


def one_thread(fn: Callable[[], Field]) -> Field:
    """``fn()`` with numba's threads set to 1 (the compiled kernels give the same bits)."""
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return fn()
    finally:
        numba.set_num_threads(n)


def f64_levels(fn: Callable[[], Field]) -> Field:
    """``fn()`` with the compiled solve's V-cycle in float64 (``_mgpcg.LEVELS``): the default as
    of e83565e, the bits of b2acfee."""
    levels = M.LEVELS
    M.LEVELS = np.float64
    try:
        return fn()
    finally:
        M.LEVELS = levels


def copy_bandwidth() -> float:
    """Best of 5 rounds of copying 32 MB 10 times [GB/s]: how busy this shared machine's memory
    is (dense-lot times follow it: 18-20 GB/s on a quiet VM, 6-12 under neighbours' load)."""
    a = np.random.default_rng(0).random(4_000_000)
    b = np.empty_like(a)
    best = 0.0
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(10):
            np.copyto(b, a)
        best = max(best, 2 * a.nbytes * 10 / (time.perf_counter() - t0) / 1e9)
    return best


def run_dense(size: str, gs_size: str | None, repeat: int, seed: int) -> list[dict]:
    """Dense lots: the default, the banded default before the compiled solve (b2acfee), the
    unbanded default (the baseline of the first ratio), the fast method, the kernels of 0343bf1
    and the paper's Gauss-Seidel, side by side."""
    rows = []
    print(
        f"\nmemory copy bandwidth before the table: {copy_bandwidth():.1f} GB/s; "
        f"numba threads: {numba.get_num_threads()}"
    )
    print(
        f"\n## dense lots {size} ({RESOLUTIONS[size]} m): {NEW} (banded, compiled) against "
        f"{BANDED} (the default before), {TODAY} (the default before banding), {FAST}, "
        f"{TODAY} with the kernels of 0343bf1 and GS"
    )
    print(
        f"| bays taken | method | time [s] | f64 levels / time | b2acfee / time "
        f"| {TODAY} / time | GS time / time "
        "| 0343bf1 / time | iterations | descent success | max abs dV vs baseline "
        "| max abs dW (V > 1e-8) | bits as b2acfee |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for occ in (0.7, 0.9):
        lot = car_park(RESOLUTIONS[size], np.random.default_rng(seed), occupancy=occ)
        g, go = lot.grid, lot.goal
        fns: dict[str, Callable[[], Field]] = {NEW: partial(solve_field, g, go, method=NEW)}
        fns[SERIAL] = partial(one_thread, partial(solve_field, g, go, method=NEW))
        fns[F64] = partial(f64_levels, partial(solve_field, g, go, method=NEW))
        fns[BANDED] = partial(solve_banded_before, g, go)
        fns |= {m: partial(solve_field, g, go, method=m) for m in (TODAY, FAST)}
        fns[BEFORE] = partial(solve_before, g, go)
        res: dict[str, tuple[Field, float]] = side_by_side(fns, repeat)
        gs_t, gs_note = None, ""
        if gs_size is not None:
            gl = car_park(RESOLUTIONS[gs_size], np.random.default_rng(seed), occupancy=occ)
            gs, gs_t = best_of(partial(solve_field, gl.grid, gl.goal, "gauss-seidel", 1e-6), 1)
            gs_note = "" if gs_size == size else f" (GS on {gs_size})"
            if gs_size == size:
                res["gauss-seidel"] = (gs, gs_t)
        rows += _dense_rows(occ, res, gs_t, gs_note)
        sys.stdout.flush()
    return rows


def run_dense_seeds(size: str, occupancies: list[float], seeds: range, repeat: int) -> list[dict]:
    """The default alone on many dense lots (``car_park`` seeds ``seeds`` at each occupancy):
    per lot its best time of ``repeat`` and its descent success; per occupancy the mean and the
    slowest lot. The issue's target is a time per lot, so the slowest one is what counts."""
    rows = []
    print(f"\nmemory copy bandwidth before the table: {copy_bandwidth():.1f} GB/s")
    print(f"\n## the default ({NEW}) on {len(seeds)} lots per occupancy, {size}, best of {repeat}")
    print(
        "| bays taken | lots | mean time [ms] | slowest [ms] (seed) | banded lots "
        "| descent success |"
    )
    print("|---|---|---|---|---|---|")
    for occ in occupancies:
        times, banded, worst_ok = [], 0, 1.0
        for seed in seeds:
            lot = car_park(RESOLUTIONS[size], np.random.default_rng(seed), occupancy=occ)
            field, t = best_of(partial(solve_field, lot.grid, lot.goal, method=NEW), repeat)
            ok = descent_success(field)[field.reachable].mean()
            worst_ok = min(worst_ok, float(ok))
            banded += _was_banded(lot)
            times.append(t)
            rows.append({"table": "dense-seeds", "occupancy": occ, "seed": seed, "time_s": t,
                         "descent_success": float(ok)})  # fmt: skip
        k = int(np.argmax(times))
        print(
            f"| {occ:.0%} | {len(seeds)} | {1e3 * np.mean(times):.0f} "
            f"| {1e3 * times[k]:.0f} ({seeds[k]}) | {banded} | {worst_ok:.4%} (lowest) |"
        )
        sys.stdout.flush()
    print(f"memory copy bandwidth after the table: {copy_bandwidth():.1f} GB/s")
    return rows


def _was_banded(lot) -> bool:  # type: ignore[no-untyped-def]
    """Whether the default bands this lot's field (enough unknown cells, a deep estimate)."""
    problem, _, _ = dirichlet_problem(lot.grid, lot.grid.world_to_cell(*lot.goal))
    factor = B.factor_for(lot.grid.resolution)
    return B.banding_estimate(problem, factor, 1e-13) is not None  # the default's tol on V


def _dense_rows(occ: float, res: dict, gs_t: float | None, gs_note: str) -> list[dict]:
    """Print and return the dense table's rows of one lot."""
    rows = []
    base, t_base = res[TODAY]
    ref = base.v()
    resolved = base.reachable & (ref > 1e-8)
    banded, t_banded = res[BANDED]
    t_f64 = res[F64][1]
    for m, (f, t) in res.items():
        share = float(descent_success(f)[f.reachable].mean())
        gs_r = f"{gs_t / t:.3g}x{gs_note}" if gs_t else "not run"
        err = float(np.abs(f.v() - ref).max())
        dw = float(np.abs(f.potential - base.potential)[resolved].max())
        same = "yes" if np.array_equal(f.potential, banded.potential) else "no"
        print(
            f"| {occ:.0%} | {m} | {t:.3f} | {t_f64 / t:.2f}x | {t_banded / t:.2f}x "
            f"| {t_base / t:.2f}x | {gs_r} "
            f"| {res[BEFORE][1] / t:.2f}x | {f.iterations} | {share:.4%} | {err:.1e} "
            f"| {dw:.1e} | {same} |"
        )
        rows.append(
            {
                "table": "dense",
                "occupancy": occ,
                "method": m,
                "seconds": t,
                "f64_levels_ratio": t_f64 / t,
                "banded_before_ratio": t_banded / t,
                "baseline_ratio": t_base / t,
                "gs_seconds": gs_t,
                "before_ratio": res[BEFORE][1] / t,
                "descent_success": share,
                "dv_vs_baseline": err,
                "dw_vs_baseline": dw,
                "bits_as_banded_before": same == "yes",
            }
        )
    return rows


def _e2_grids(shifts: list[float]) -> tuple[OccupancyGrid, tuple[float, float], list]:
    """e2's grid at 0.1 m as cosim.loop.make_plan builds it (no SUMO run; without the goal bay's
    back wall) and the grids with the leaving car moved back out of its bay by each shift [m]."""
    import sumo_net

    sc = sumo_net.builtin_scenario("e2")
    if sc.lot is None or sc.goal_bay is None:
        raise SystemExit("the e2 scenario has no lot or goal bay; the refresh table needs both")
    geo = sumo_net.analytic_geometry(sc.lot)
    bays = list(sc.occupied) + [c.bay for c in sc.leaving]
    rects = sumo_net.parked_footprints(geo, bays)
    inflation = 0.9 + 0.15  # [m] ego half-width + safety margin, as cosim.loop

    def grid_of(r: np.ndarray) -> OccupancyGrid:
        return sumo_net.occupancy_grid(geo, 0.1, obstacles=r, inflation=inflation)

    k = bays.index(sc.leaving[0].bay)
    u = np.asarray(geo.bay(sc.leaving[0].bay).direction, dtype=float)
    moved = []
    for d in shifts:
        r = rects.copy()
        r[k] = r[k] - d * u[None, :]
        moved.append((d, grid_of(r)))
    centre = geo.bay(sc.goal_bay).centre
    return grid_of(rects), (float(centre[0]), float(centre[1])), moved


def _moved_car_grids(lot, shifts: list[float]) -> list:
    """The dense lot with the car nearest the goal moved along x by each shift [m] (the raw
    mask edited, then inflated like ``car_park``)."""
    h = lot.grid.resolution
    c = lot.cars[np.argmin(np.hypot(*(lot.cars[:, :2] - np.asarray(lot.goal)).T))]
    i0, i1 = int(c[0] / h), int(np.ceil(c[2] / h))
    j0, j1 = int(c[1] / h), int(np.ceil(c[3] / h))
    out = []
    for d in shifts:
        raw = np.array(lot.raw)
        raw[j0:j1, i0:i1] = False
        di = int(round(d / h))
        raw[j0:j1, max(0, i0 + di) : min(raw.shape[1], i1 + di)] = True
        walled = np.pad(raw, 1, constant_values=True)
        occ = (ndimage.distance_transform_edt(~walled) * h <= INFLATION)[1:-1, 1:-1]
        out.append((d, OccupancyGrid(occupied=occ, resolution=h)))
    return out


def run_refresh(repeat: int, seed: int, dense_size: str) -> list[dict]:
    """Field.update against a fresh solve, after one car moved by each shift."""
    rows = []
    shifts = [0.1, 0.3, 1.0]  # [m]
    cases = []
    grid, goal, moved = _e2_grids(shifts)
    cases.append(("e2 0.1 m", grid, goal, moved))
    lot = car_park(RESOLUTIONS[dense_size], np.random.default_rng(seed), occupancy=0.7)
    cases.append((f"dense 70 % {dense_size}", lot.grid, lot.goal, _moved_car_grids(lot, shifts)))
    print("\n## refresh: Field.update after one car moved, against a fresh solve of that grid")
    print(
        "| grid | method | car moved [m] | fresh [ms] | update [ms] | fresh / update "
        "| iterations fresh / update | max abs dV | max abs dW (V > 1e-8) | descent success |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, g0, gl, grids in cases:
        for m in (NEW, FAST):
            old = solve_field(g0, gl, method=m)
            for d, g in grids:
                both = side_by_side(
                    {
                        "fresh": partial(solve_field, g, gl, method=m),
                        "update": partial(old.update, g),
                    },
                    repeat,
                )
                (fresh, t_f), (new, t_u) = both["fresh"], both["update"]
                dv = float(np.abs(new.v() - fresh.v()).max())
                sel = fresh.reachable & (fresh.v() > 1e-8)
                dw = float(np.abs(new.potential - fresh.potential)[sel].max())
                share = float(descent_success(new)[new.reachable].mean())
                print(
                    f"| {name} | {m} | {d:g} | {t_f * 1e3:.1f} | {t_u * 1e3:.1f} | "
                    f"{t_f / t_u:.2f}x | {fresh.iterations} / {new.iterations} | {dv:.1e} "
                    f"| {dw:.1e} | {share:.4%} |"
                )
                rows.append(
                    {
                        "table": "refresh",
                        "grid": name,
                        "method": m,
                        "shift_m": d,
                        "fresh_s": t_f,
                        "update_s": t_u,
                        "dv": dv,
                        "dw": dw,
                        "descent": share,
                    }
                )
            sys.stdout.flush()
    return rows


def run_refresh_sequence(periods: int = 15, step: float = 0.1) -> list[dict]:
    """e2's leaving car backs out ``step`` [m] per control period; each period the field is
    refreshed from the previous period's refreshed field (as a driver would) and, side by side,
    solved afresh. Prints the mean and largest times and the largest disagreement."""
    grid, goal, moved = _e2_grids([step * (k + 1) for k in range(periods)])
    print(f"\n## refresh each period on e2: the leaving car backs out {step:g} m per period")
    print(
        "| method | periods | fresh mean / max [ms] | update mean / max [ms] | fresh / update "
        "| max abs dV | descent success (worst period) |"
    )
    print("|---|---|---|---|---|---|---|")
    rows = []
    for m in (NEW, FAST):
        field = solve_field(grid, goal, method=m)
        t_f, t_u, dv, share = [], [], 0.0, 1.0
        for _, g in moved:
            t0 = time.perf_counter()
            fresh = solve_field(g, goal, method=m)
            t_f.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            field = field.update(g)
            t_u.append(time.perf_counter() - t0)
            dv = max(dv, float(np.abs(field.v() - fresh.v()).max()))
            share = min(share, float(descent_success(field)[field.reachable].mean()))
        mf, mu = float(np.mean(t_f)), float(np.mean(t_u))
        print(
            f"| {m} | {periods} | {mf * 1e3:.1f} / {max(t_f) * 1e3:.1f} | {mu * 1e3:.1f} / "
            f"{max(t_u) * 1e3:.1f} | {mf / mu:.2f}x | {dv:.1e} | {share:.4%} |"
        )
        rows.append(
            {
                "table": "refresh-sequence",
                "method": m,
                "fresh_mean_s": mf,
                "update_mean_s": mu,
                "dv": dv,
                "descent": share,
            }
        )
    sys.stdout.flush()
    return rows


def run_window(seed: int) -> list[dict]:
    """solve_window against a full solve on a 12 x 60 bay lot at 0.1 m, 70 % of bays taken."""
    import sumo_net

    geo = sumo_net.analytic_geometry(sumo_net.LotSpec(rows=12, bays_per_row=60))
    rng = np.random.default_rng(seed)
    ids = [b.id for b in geo.bays]
    goal_bay = ids[-40]
    taken = [b for b in ids if b != goal_bay and rng.random() < 0.7]
    rects = sumo_net.parked_footprints(geo, taken)
    grid = sumo_net.occupancy_grid(geo, 0.1, obstacles=rects, inflation=0.9 + 0.15)
    centre = geo.bay(goal_bay).centre
    goal = (float(centre[0]), float(centre[1]))
    free = np.argwhere(~grid.occupied)
    j, i = free[np.argmin(free[:, 1] * 100_000 + free[:, 0])]  # the entrance corner
    start = grid.cell_to_world(int(i) + 15, int(j) + 15)
    print(f"\n## window on a 12 x 60 bay lot, {grid.shape[1]}x{grid.shape[0]} cells at 0.1 m")
    print(
        "| solve | time [s] | full / window | window cells | max abs dW on route | "
        "max abs dW in window | max (W_full - W_win) / bound | max (W_win - W_full) / bound "
        "| boundary cells held at 0 | path apart [m] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    # best of 2: the first call in a process may load or compile the kernels (16-24 s after a
    # kernel changed; on 2026-12-21 a single call timed that as the full solve: 14.2 s)
    full, t_full = best_of(lambda: solve_field(grid, goal), 2)
    n_full = int(full.reachable.sum())
    print(f"| full ({full.method}) | {t_full:.2f} | 1x | {n_full} | 0 | 0 | 0 | 0 | 0 | 0 |")
    rows = [{"table": "window", "solve": "full", "seconds": t_full}]
    for band, factor in ((6.0, 4), (8.0, 4), (8.0, 2)):
        win, t = best_of(partial(solve_window, grid, goal, start, band=band, factor=factor), 2)
        e = window_error(win, full)
        print(
            f"| band {band:g} m, coarse x{factor} | {t:.2f} | {t_full / t:.1f}x | "
            f"{int(win.field.reachable.sum())} | {e['route_max_dw']:.1e} | {e['max_dw']:.2f} | "
            f"{e['under_dw']:.2f} / {e['ring_under']:.2f} | {e['over_dw']:.2f} / "
            f"{e['ring_over']:.2f} | {e['ring_blocked']:.1%} | {e['path_m']:.2f} |"
        )
        rows.append({"table": "window", "band": band, "factor": factor, "seconds": t, **e})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only 200x120 and 400x240, no maze")
    ap.add_argument("--sizes", nargs="+", choices=list(RESOLUTIONS), help="grids to run")
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    ap.add_argument("--repeat", type=int, default=3, help="best of N for fast methods")
    ap.add_argument("--limit", type=float, default=240.0, help="skip GS/direct if predicted > s")
    ap.add_argument("--limit-other", type=float, default=60.0, help="same for other methods")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--occupancy", type=float, default=0.35, help="share of bays taken")
    ap.add_argument("--no-maze", action="store_true", help="skip the maze")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON here")
    ap.add_argument("--dense", action="store_true", help="dense-lot table (70 %% and 90 %%)")
    ap.add_argument("--dense-size", choices=list(RESOLUTIONS), default="1000x600")
    ap.add_argument("--gs-size", choices=list(RESOLUTIONS), help="run GS on this grid instead")
    ap.add_argument("--no-gs", action="store_true", help="dense table without Gauss-Seidel")
    ap.add_argument("--refresh", action="store_true", help="refresh-vs-fresh table")
    ap.add_argument("--window", action="store_true", help="window-vs-full table (12 x 60 lot)")
    ap.add_argument(
        "--dense-seeds", metavar="FIRST-LAST", help="the default alone on these lots' seeds"
    )
    ap.add_argument(
        "--occupancies", default="0.7,0.8,0.9", help="shares of bays taken for --dense-seeds"
    )
    args = ap.parse_args(argv)
    if args.dense or args.refresh or args.window or args.dense_seeds:
        warm = car_park(0.5, np.random.default_rng(0))
        for m in (NEW, TODAY, FAST):
            f = solve_field(warm.grid, warm.goal, method=m)
            f.update(warm.grid)
        solve_window(warm.grid, warm.goal, warm.start, factor=2)
        rows = []
        if args.dense:
            gs = None if args.no_gs else (args.gs_size or args.dense_size)
            rows += run_dense(args.dense_size, gs, args.repeat, args.seed)
        if args.refresh:
            rows += run_refresh(args.repeat, args.seed, args.dense_size)
            rows += run_refresh_sequence()
        if args.window:
            rows += run_window(args.seed)
        if args.dense_seeds:
            first, last = (int(x) for x in args.dense_seeds.split("-"))
            occs = [float(x) for x in args.occupancies.split(",")]
            rows += run_dense_seeds(args.dense_size, occs, range(first, last + 1), args.repeat)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1))
        return 0
    sizes = args.sizes or (["200x120", "400x240"] if args.quick else list(RESOLUTIONS))
    # compile (numba, cached on disk) outside the timings
    warm = car_park(0.5, np.random.default_rng(0))
    for m in args.methods:
        solve_field(warm.grid, warm.goal, method=m, tol=1e-3 if "gauss" in m else None)
    rows = run(
        sizes, args.methods, args.repeat, args.limit, args.limit_other, args.seed, args.occupancy
    )
    if not (args.quick or args.no_maze):
        rows += run_maze(args.repeat, 0)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
