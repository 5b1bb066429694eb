"""``fastsolve.mg_pcg_fast`` as one compiled call: hierarchy, V-cycles and CG iterations.

The Python version called about 30 compiled kernels per CG iteration (5 per multigrid level
plus the CG updates) from Python and allocated the level hierarchy and 7 arrays of the region's
box for every region; on this 2-core VM allocating and freeing several arrays of a few MB cost
2 to 3 ms each (pages mapped and unmapped each time). Here the same kernels run in the same order
on the same values (the same bit for bit, tested against ``fastsolve.mg_pcg_stepwise``), the
levels live in flat buffers, and the scratch memory is a :class:`Workspace` that the banded
rounds reuse from region to region. Fusing the passes of a level (zeroing, restriction,
prolongation, the CG updates into the smoother's row pipeline) gave the same values but no
speed (measured 5 % slower): the passes are bound by scalar arithmetic, not memory bandwidth.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from planner import _kernels as K

#: The V-cycle's levels stop when the smaller side (without the ring) is at most this.
COARSE = 8
#: A coarse cell is unknown when at least this many of its 4 children are.
NEED = 3


def level_shapes(shape: tuple[int, int], coarse: int = COARSE) -> list[tuple[int, int]]:
    """The padded shapes of the V-cycle's levels for a padded box of ``shape``."""
    shapes = [(int(shape[0]), int(shape[1]))]
    while min(shapes[-1]) - 2 > coarse:
        ny, nx = shapes[-1][0] - 2, shapes[-1][1] - 2
        shapes.append(((ny + 1) // 2 + 2, (nx + 1) // 2 + 2))
    return shapes


class Workspace:
    """Scratch memory that :func:`solve` reuses from call to call (one per field solve).

    Why: on this 2-core VM allocating and freeing a few boxes of a few MB per region cost
    2 to 3 ms per array (the pages are mapped and unmapped each time), about as much as the
    arithmetic of a region's solve on the dense lots."""

    def __init__(self) -> None:
        self.f = np.empty(0)
        self.b = np.empty(0, dtype=np.bool_)

    def take(self, n_float: int, n_bool: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Flat scratch arrays of at least these sizes (grown by a quarter beyond if needed)."""
        if self.f.size < n_float:
            self.f = np.empty(n_float + n_float // 4)
        if self.b.size < n_bool:
            self.b = np.empty(n_bool + n_bool // 4, dtype=np.bool_)
        return self.f, self.b


def solve(
    v: NDArray[np.float64],
    fixed: NDArray[np.bool_],
    tol: float,
    max_iter: int,
    ws: Workspace | None = None,
) -> tuple[int, float]:
    """``fastsolve.mg_pcg_fast`` in one compiled call, in place on ``v`` (C-contiguous):
    (iterations, largest residual). ``ws``: scratch memory to reuse (None: a fresh one)."""
    n_all = sum(a * b for a, b in level_shapes(v.shape))
    wf, wb = (ws or Workspace()).take(5 * v.size + 2 * n_all, n_all)
    its, res = mg_pcg(v, np.ascontiguousarray(fixed), tol, max_iter, wf, wb)
    return int(its), float(res)


@njit(cache=True)
def hierarchy(fixed, coarse, need, flat):  # pragma: no cover - compiled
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
    _level(flat, shp, offs, 0)[:, :] = fixed
    for k in range(1, n_lev):
        K.coarsen_fixed(_level(flat, shp, offs, k - 1), _level(flat, shp, offs, k), need)
    pofs = np.zeros(n_lev + 1, dtype=np.int64)
    sofs = np.zeros(n_lev + 1, dtype=np.int64)
    parts = []
    for k in range(n_lev):
        parts.append(K.unknown_spans(_level(flat, shp, offs, k)))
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
def _level(buf, shp, offs, k):  # pragma: no cover - compiled
    return buf[offs[k] : offs[k + 1]].reshape((shp[k, 0], shp[k, 1]))


@njit(cache=True)
def _spans(h, k):  # pragma: no cover - compiled
    shp, offs, flat, ptr, pofs, starts, stops, sofs = h
    return ptr[pofs[k] : pofs[k + 1]], starts[sofs[k] : sofs[k + 1]], stops[sofs[k] : sofs[k + 1]]


@njit(cache=True)
def vcycle(h, xs, bs, rhs, out):  # pragma: no cover - compiled
    """out = V-cycle(rhs) from zero, as ``FastMultigrid.apply`` (levels >= 1 in xs, bs): the
    same kernels in the same order."""
    shp, offs, flat = h[0], h[1], h[2]
    n_lev = shp.shape[0]
    for k in range(n_lev):
        x = out if k == 0 else _level(xs, shp, offs, k)
        b = rhs if k == 0 else _level(bs, shp, offs, k)
        ptr, st, so = _spans(h, k)
        K.zero_spans(x, ptr, st, so)
        if k == n_lev - 1:
            m = 4 * max(shp[k, 0], shp[k, 1])
            K.rb_sweeps_spans(x, b, ptr, st, so, 0, m)
            K.rb_sweeps_spans(x, b, ptr, st, so, 1, m)
            break
        K.rb_sweeps_spans(x, b, ptr, st, so, 0, 2)
        pc, sc, oc = _spans(h, k + 1)
        fx = _level(flat, shp, offs, k)
        K.residual_restrict_spans(x, b, fx, pc, sc, oc, _level(bs, shp, offs, k + 1), 1.0)
    for k in range(n_lev - 2, -1, -1):
        x = out if k == 0 else _level(xs, shp, offs, k)
        b = rhs if k == 0 else _level(bs, shp, offs, k)
        ptr, st, so = _spans(h, k)
        K.prolong_add_spans(x, _level(xs, shp, offs, k + 1), ptr, st, so)
        K.rb_sweeps_spans(x, b, ptr, st, so, 1, 2)


@njit(cache=True)
def _take(wf, k, shape):  # pragma: no cover - compiled
    n = shape[0] * shape[1]
    return wf[k * n : (k + 1) * n].reshape(shape)


@njit(cache=True)
def mg_pcg(v, fixed, tol, max_iter, wf, wb):  # pragma: no cover - compiled
    """``fastsolve.mg_pcg_fast`` in one call (in place on v; scratch memory wf, wb as
    :func:`solve` sizes them): (iterations, largest residual)."""
    h = hierarchy(fixed, COARSE, NEED, wb)
    shape = v.shape
    n_all = h[1][-1]
    base = 5 * v.size
    xs = wf[base : base + n_all]
    bs = wf[base + n_all : base + 2 * n_all]
    xs[:] = 0.0
    bs[:] = 0.0  # coarse right-hand sides: 0 on fixed cells, as the kernels need
    r, e, z = _take(wf, 0, shape), _take(wf, 1, shape), _take(wf, 2, shape)
    q, p = _take(wf, 3, shape), _take(wf, 4, shape)
    e[:, :] = 0.0  # b = 0 for the first residual
    K.residual(v, e, fixed, r)
    res = 0.0
    for j in range(shape[0]):
        for i in range(shape[1]):
            res = max(res, abs(r[j, i]))
    if res < tol:
        return 0, res
    z[:, :] = 0.0
    q[:, :] = 0.0
    ptr, st, so = _spans(h, 0)
    vcycle(h, xs, bs, r, z)
    p[:, :] = z
    rz = K.dot_spans(r, z, ptr, st, so)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        alpha = rz / K.apply_a_dot_spans(p, ptr, st, so, q)
        res = K.cg_step_spans(e, r, p, q, alpha, ptr, st, so)
        if res < tol:
            break
        vcycle(h, xs, bs, r, z)
        rz_new = K.dot_spans(r, z, ptr, st, so)
        K.cg_direction_spans(p, z, rz_new / rz, ptr, st, so)
        rz = rz_new
    for j in range(shape[0]):
        for i in range(shape[1]):
            v[j, i] += e[j, i]
    return it, res
