"""Banded peeling: the default's log-space solve, each round cut to the band it can resolve.

Why: ``solvers.solve_peeled`` resolves W = -log V in rounds. Each round solves V on the whole
region not yet accepted (boundary values scaled so that the largest is 1) to an absolute residual
below ``tol`` and keeps the cells with V >= ``floor`` (W up to 18.4 above the round's boundary).
On the dense 1000 x 600 lots 80 % of the cells lie below the first floor (W reaches 130), the
regions are nested, and every cell is solved in about 3 rounds (and once in the first, full
solve) although only one round keeps it: most of each round's work lies in cells it cannot
resolve anyway.

Here every round solves only the cells whose W, by an estimate, lies less than ``-log(floor) +
margin`` above the round's boundary; the cells beyond are held at V = 0. By the maximum principle
that lowers V at a kept cell c by at most V(t) of the highest cut cell t, a relative error of at
most exp(W(c) - W(t)) = exp(-gap). The gap is verified after the solve (from the final W of every
cut cell next to a solved region): at least ``verify`` (11.5: 1e-5, the rounds' own relative
precision tol / floor), else the banded result is discarded and the unbanded default is solved.

The estimate: the same problem on a grid ``factor`` times coarser (a coarse cell is free when at
least half of its children are), solved by the unbanded default (about 11 ms at 1000 x 600),
each region's estimate shifted to agree with the accepted values on its boundary (a coarse W
mostly under-estimates the fine one, more the deeper it goes, so the shift errs on the safe
side: the verified gaps are 14 to 16 for a margin of 12 on the dense lots; where it does not,
the verification catches it). Each region warm-starts from
the values the regions before it computed there (seeding from the estimate took more
iterations), and the regions left by one region need no round of their own: they touch no other.

Measured (``python bench/planner.py --dense``, 1000 x 600 at 0.1 m, 70 and 90 % of bays taken,
load 2.6 to 3): the cells solved fall from about 3.2 to 1.8 per cell, 0.18 to 0.22 s against
0.38 to 0.47 s for the unbanded default (2.0 to 2.5 x; 2.3 to 2.6 x at 0.05 m, 2.7 x on a
12 x 60 bay lot); V within 3.5e-13 of it, W within 4e-5 where V > 1e-8, and where the
unbanded solve needed no peeling and left W coarse (0.75 off on the 70 % lot at 0.25 m) the
banded W is within 1.5e-5 of log-space Newton. Small or shallow fields (``MIN_CELLS``,
``DEEP``: e2's grid, most 35 % lots) are solved unbanded, bit for bit as before.

Since then each region's solve is one compiled call (``planner._mgpcg``: hierarchy, V-cycles
and CG iterations, the same values bit for bit), the regions are found from runs of cells
(``_kernels.label_runs``, the components ``ndimage.label`` finds, in its order) and every region
reuses the same scratch memory: 0.204 / 0.173 s against 0.234 / 0.191 s for the code before
(70 / 90 %, load 2.8; ``bench/planner.py --dense``, column "b2acfee / time"), the same field bit
for bit. What is left is the conjugate-gradient arithmetic itself (about 150 ms, 199
iterations over 545 000 solved cells at about 20 ns per cell and iteration, the red-black
sweeps at scalar speed). The V-cycle in a red/black split layout (``planner._mgpcg``) made the
sweeps vectorise and took that to about 124 / 98 ms (70 / 90 %), the same field bit for bit:
0.158 / 0.123 s for the whole solve (load 0.9). Then the largest regions' finest level and
CG updates on threads, no whole-box zeroing, one workspace per thread for the process's life,
and the band's exp / log on threads (``THREAD_BOX``), again the same field bit for bit: on
this shared VM the dense lots' times follow its memory bandwidth more than the code (see
``bench/planner.py --dense``, which prints it). Since then the V-cycle runs in float32 inside
the float64 CG (``planner._mgpcg.LEVELS``): 1.1 to 1.3 x on the dense lots, the field within
1e-11 in W of the float64 one (no longer the same bits).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner import _kernels as K
from planner import _mgpcg as M
from planner import fastsolve as F
from planner import solvers as S

# regions solved one by one before giving up (the caller then solves unbanded): 41-74 on the
# dense bench lots; a safety net against a region that keeps nothing and comes back unchanged
# round after round (see _Rounds._region)
MAX_REGIONS = 300
#: A region's box of at least this many cells has its exp / log passes (``band_start``,
#: ``band_accept``) on numba's threads, a row each (the same values).
THREAD_BOX = 50_000
#: Width [in W = -log V] beyond the kept band that each round also solves.
MARGIN = 12.0
#: Smallest verified gap [in W] between kept cells and the cut cells of their round.
VERIFY = 11.5
#: Below this many unknown cells banding does not pay: the unbanded default is solved.
MIN_CELLS = 100_000
#: Cell size [m] of the coarse estimate's grid: about a third of a bay's width. At 1.6 m (a
#: x8 estimate of a 0.2 m grid) aisles close and open on the coarse grid and the estimate cut
#: one region 3.8 too deep (caught by the verification, then solved again unbanded).
ESTIMATE_CELL = 0.8


def factor_for(resolution: float) -> int:
    """The coarsening of the estimate for a grid of ``resolution`` [m]: ESTIMATE_CELL / it."""
    return max(2, int(round(ESTIMATE_CELL / resolution)))


#: A refresh's estimate more than this above the old field's W somewhere [in W]: not banded.
OVER = 8.0

#: Banding only where the coarse estimate of W reaches this. Banding pays where the unbanded
#: solve has to peel and costs where it needs none, and between 45 and 65 the estimate cannot
#: tell the two apart. Over 150 lots at 0.1 m (``car_park`` at 35 to 80 % of bays taken,
#: ``python bench/deep_gate.py``, 2026-12-24): an estimate in [55, 60) peeled in 8 of 19 lots
#: (unbanded 99-183 ms against 69-136 banded; where none was needed 44-109 against 67-142), in
#: [50, 55) in 4 of 13, in [45, 50) in 4 of 11, below 45 in none of 24. Summed over the 74 lots
#: with an estimate in [40, 65) the solves took 7.25 s with 60 here, 7.28 s with 55, 7.49 s with
#: 50 (an earlier, quieter run: 6.13 / 6.10 / 6.26 s); the slowest lot 183 ms with 60 (unbanded,
#: peeling) and 152 ms with 55 (166 / 141 ms). e2's grid and the golden runs stay unbanded
#: (fewer than ``MIN_CELLS`` unknown cells), as do 19 of the 20 lots at 35 % (estimates 32-56).
DEEP = 55.0


def coarse_estimate(problem: S.Problem, factor: int, tol: float) -> NDArray[np.float64]:
    """W on ``problem``'s padded raster from the problem coarsened ``factor`` times (a coarse
    cell is free when at least half of its children are free; the goal's cell always is),
    solved by ``solvers.solve_peeled``; fine cells whose coarse cell is not connected to the goal
    take the value of the nearest coarse cell that is."""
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
    wc = S.solve_peeled(cp, tol, 200, pcg=F.mg_pcg_fast).values[1:-1, 1:-1]  # same bits
    known = reach & np.isfinite(wc)
    if not known.all():
        idx = ndimage.distance_transform_edt(~known, return_distances=False, return_indices=True)
        wc = wc[idx[0], idx[1]]
    fine = np.repeat(np.repeat(wc, factor, axis=0), factor, axis=1)[:ny, :nx]
    return np.pad(fine, 1, constant_values=np.inf)


def banding_estimate(
    problem: S.Problem,
    factor: int,
    tol: float,
    min_cells: int = MIN_CELLS,
    deep: float = DEEP,
    w_est: NDArray[np.float64] | None = None,
) -> NDArray[np.float64] | None:
    """The coarse estimate (``w_est`` if given) where :func:`solve_banded` bands ``problem``:
    at least ``min_cells`` unknown cells and an estimate reaching ``deep``; None where it
    solves it unbanded."""
    n = int(problem.unknown.sum())
    if n < min_cells or n == 0:
        return None
    if w_est is None:
        w_est = coarse_estimate(problem, factor, tol)
    return w_est if float(w_est[problem.unknown].max()) >= deep else None


def solve_banded(
    problem: S.Problem,
    tol: float,
    max_iter: int,
    floor: float = 1e-8,
    margin: float = MARGIN,
    verify: float = VERIFY,
    w_est: NDArray[np.float64] | None = None,
    factor: int = 8,
    min_cells: int = MIN_CELLS,
    deep: float = DEEP,
    fallback: Callable[[], S.Solution] | None = None,
) -> S.Solution:
    """W = -log V as ``solvers.solve_peeled`` (same tolerance, same strict-descent check), with
    the rounds cut to their bands (module docstring). ``w_est`` (padded) replaces the coarse
    estimate. Problems with fewer than ``min_cells`` unknown cells or an estimate below ``deep``
    everywhere, and any whose gaps or descent do not verify, are solved by ``fallback`` (default
    ``solvers.solve_peeled`` with each V solve one compiled call, ``fastsolve.mg_pcg_fast``: bit
    for bit the unbanded default ``"multigrid-log-peeled"``, 1.2 to 2.4 x faster than with its
    Python-level ``solvers.mg_pcg``, which the default used until 2026-12-21) instead."""
    if fallback is None:
        fallback = lambda: S.solve_peeled(problem, tol, max_iter, pcg=F.mg_pcg_fast)  # noqa: E731
    w_est = banding_estimate(problem, factor, tol, min_cells, deep, w_est)
    if w_est is None:
        return fallback()
    w = np.full(problem.unknown.shape, np.inf)
    w[problem.goal] = 0.0
    rounds = _Rounds(w, w_est, tol, max_iter, floor, margin)
    rounds.run(problem.unknown.copy())
    bad = K.descent_defects(w, problem.unknown)
    if bad.any() or not rounds.converged or rounds.min_gap(w) < verify:
        sol = fallback()
        return S.Solution(
            sol.values, sol.variable, sol.iterations + rounds.its, sol.converged, sol.last_change
        )
    return S.Solution(w, "W", rounds.its, True, rounds.res)


def refresh_banded(
    problem: S.Problem, tol: float, max_iter: int, w_old: NDArray[np.float64], factor: int = 8
) -> S.Solution:
    """``Field.update``'s solve: on large deep fields the banded solve (falling back to what
    follows), elsewhere ``fastsolve.solve_peeled_fast`` warm-started from ``w_old`` as before.

    The old field does not help the banded rounds: as their warm start it took more iterations
    (as it did for the unbanded rounds), and as the estimate of where to cut it saved only the
    coarse solve (0.19-0.20 s against 0.21 s on the dense lot after a car moved 0.1-1 m) while
    it needs a wider margin (a car moved by 1 m shifts W beyond it by up to 4).

    It does tell when the estimate cannot be trusted: cars only ever raise W where they were
    added, so an estimate more than ``OVER`` above the old W somewhere over-estimates the new W
    there or the field changed too much for the cut; then the unbanded solve runs at once. (Where
    a car's sweep narrows an aisle that the coarse grid then closes, the estimate can lie far
    above the new W, and every banded refresh would fail its verification after its rounds; on
    the dense bench lots the estimate lies at most 0.8 above W.)"""

    def unbanded() -> S.Solution:
        return F.solve_peeled_fast(problem, tol, max_iter, w0=w_old)

    reach = problem.unknown & np.isfinite(w_old)
    if int(problem.unknown.sum()) < MIN_CELLS or not reach.any():
        return unbanded()
    if float(w_old[reach].max()) < DEEP:  # the coarse estimate lies below the fine W
        return unbanded()
    w_est = coarse_estimate(problem, factor, tol)
    if float((w_est[reach] - w_old[reach]).max()) > OVER:
        return unbanded()
    return solve_banded(problem, tol, max_iter, w_est=w_est, factor=factor, fallback=unbanded)


class _Rounds:
    """The banded peeling rounds in place on ``w`` (inf where not yet accepted)."""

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
        # scratch memory reused by every region (allocating it per region cost more than the
        # arithmetic of the small ones; see planner._mgpcg.Workspace)
        self._ws = M.shared_workspace()
        self._sv = self._ws.values(w.size)

    def run(self, deep: NDArray[np.bool_], max_regions: int = MAX_REGIONS) -> None:
        """Solve every connected region of ``deep`` (a mask with a ring of False cells), then
        what each leaves, until every cell is accepted. What one region leaves touches no other
        region's cells, so they need not go in rounds: a stack of (row, column, mask) boxes.
        More than ``max_regions`` regions: not converged (the caller falls back)."""
        stack = [(0, 0, deep)]
        count = 0
        while stack:
            j0, i0, mask = stack.pop()
            boxes, runs = K.label_runs(mask)  # the components of ndimage.label, in order
            for k, (ja, jb, ia, ib) in enumerate(boxes.tolist()):
                count += 1
                if count > max_regions:
                    self.converged = False
                    return
                a, b = ja - 1, ia - 1
                sub = np.empty((jb - ja + 2, ib - ia + 2), dtype=np.bool_)
                K.component_mask(runs, k, a, b, sub)
                left = self._region(sub, j0 + a, i0 + b)
                if left is None:
                    continue
                rows, cols = np.flatnonzero(left.any(axis=1)), np.flatnonzero(left.any(axis=0))
                if rows.size:
                    r0, r1, c0, c1 = rows[0] - 1, rows[-1] + 2, cols[0] - 1, cols[-1] + 2
                    stack.append((j0 + a + r0, i0 + b + c0, left[r0:r1, c0:c1].copy()))

    def _region(
        self, sub: NDArray[np.bool_], j0: int, i0: int, cut: bool = True
    ) -> NDArray[np.bool_] | None:
        """Solve one connected region ``sub`` (its box at (j0, i0), a ring of False cells round
        it); returns what it leaves (None: no boundary value, the region stays unreached).

        A cut that leaves no cell to keep is dropped and the region solved whole (``cut``
        False): where the estimate jumps (its coarse grid closes a passage the fine grid has:
        a fine cell next to the region's highest boundary value can be estimated 33 deeper than
        that value) it can cut off every cell near the highest boundary values; the region then
        keeps nothing and comes back unchanged, round after round. Uncut, the cell next to the
        highest boundary value has V >= 1/4: every region keeps at least one cell."""
        h, wd = sub.shape
        sw = self.w[j0 : j0 + h, i0 : i0 + wd]
        se = self.w_est[j0 : j0 + h, i0 : i0 + wd]
        w_ref, shift, found = K.band_boundary(sub, sw, se)
        if not found:
            return None
        inside = np.empty_like(sub)  # the estimate, shifted to agree with the boundary, cuts
        a0, a1, c0, c1, n = K.band_inside(sub, se, w_ref + self.reach - shift, inside)
        if n == 0 or not cut:
            inside, (a0, a1, c0, c1), n = sub, (0, h, 0, wd), 0
        ins = inside[a0:a1, c0:c1]
        box = sub[a0:a1, c0:c1]
        bw = sw[a0:a1, c0:c1]
        own = self.est[j0 + a0 : j0 + a1, i0 + c0 : i0 + c1]
        sv = self._sv[: ins.size].reshape(ins.shape)
        threads = ins.size >= THREAD_BOX and numba.get_num_threads() > 1
        (K.band_start_threads if threads else K.band_start)(ins, bw, own, w_ref, sv)
        its, res = M.solve(sv, ~ins, self.tol, self.max_iter, self._ws)
        self.its += its
        self.res = res
        self.converged = self.converged and res < self.tol
        left = sub.copy()
        accept = K.band_accept_threads if threads else K.band_accept
        top = accept(ins, box, sv, bw, own, w_ref, self.floor, left[a0:a1, c0:c1])
        if top == -math.inf and n:
            return self._region(sub, j0, i0, cut=False)
        if top > -math.inf and n and n < int(sub.sum()):
            ej, ei = K.band_cut_edge(ins, box)
            self.cuts.append((ej + j0 + a0, ei + i0 + c0, top))
        return left

    def min_gap(self, w: NDArray[np.float64]) -> float:
        """Smallest W of a cut cell minus the highest W its round kept (inf if none was cut)."""
        gaps = [float(w[ej, ei].min()) - top for ej, ei, top in self.cuts if ej.size]
        return min(gaps) if gaps else math.inf
