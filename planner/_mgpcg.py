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
Since then the V-cycle runs in a red/black split layout (``_kernels.split_*``: each colour's
cells of a row contiguous, so the sweeps, residuals and prolongation vectorise; the coarsest
level's many sweeps over per-colour cell lists), each cell's arithmetic unchanged, and the CG
vectors r, z handed to it and back in that layout (no full-box z, no zeroing of q, the full-box
zeroing skipped when the start is converged): the same field bit for bit, the dense lots'
region solves 1.30 / 1.39 x faster (124 / 98 ms, 70 / 90 %, load 0.75).
Since then (the same field bit for bit again): the largest boxes (``_kernels.THREAD_CELLS``)
run their finest level and CG vector updates on numba's threads in blocks of rows, with the
same bits for any number of threads (the dot products stay serial); the scratch memory is all
0 between solves (a solve zeroes only the spans it wrote, instead of zeroing whole boxes); the
first residual goes straight into the split r; and each thread keeps one workspace for the
process's life (:func:`shared_workspace`).
Since then the V-cycle's levels are float32 by default (:data:`LEVELS`): the V-cycle is only
the CG's preconditioner, so it reads the residual rounded to float32 and returns z in float32,
while x, r, p, q, the dot products and the stopping test stay float64 and the residual goes
below the same ``tol``. The V-cycle moves half the bytes and its loops run 8 lanes wide (its
literals typed to the levels' dtype: with a float64 0.25 every update ran in float64, and a
first version gave about 1.1x on the V-cycle instead of 1.6x). The field is no longer the same
bits: V within 1.3e-13 and W within 1.2e-11 where V > 1e-8 of the float64 solve on the test
lots; ``levels=np.float64`` gives the bits of :func:`fastsolve.mg_pcg_stepwise` again (the
bit-for-bit tests run that way).
The compiled functions live in ``planner._kernels`` (``mg_pcg_compiled`` and its helpers):
numba's disk cache is keyed on the file of each function, so code calling the kernels from
another file would keep running stale machine code after a kernel changed.
"""

from __future__ import annotations

import threading

import numba
import numpy as np
from numpy.typing import NDArray

from planner import _kernels as K

COARSE = K.MG_COARSE
#: The float type of the V-cycle's levels (the preconditioner): float32 halves the bytes the
#: V-cycle moves; the CG itself stays in float64 (see ``_kernels.mg_pcg_compiled``).
LEVELS: type = np.float32


def level_shapes(shape: tuple[int, int], coarse: int = COARSE) -> list[tuple[int, int]]:
    """The padded shapes of the V-cycle's levels for a padded box of ``shape``."""
    shapes = [(int(shape[0]), int(shape[1]))]
    while min(shapes[-1]) - 2 > coarse:
        ny, nx = shapes[-1][0] - 2, shapes[-1][1] - 2
        shapes.append(((ny + 1) // 2 + 2, (nx + 1) // 2 + 2))
    return shapes


class Workspace:
    """Scratch memory that :func:`solve` reuses from call to call.

    Why: on this 2-core VM allocating and freeing a few boxes of a few MB per region cost
    2 to 3 ms per array (the pages are mapped and unmapped each time), about as much as the
    arithmetic of a region's solve on the dense lots. Each thread keeps one for the life of
    the process (:func:`shared_workspace`): a fresh one per field cost the dense lots' largest
    region 41 ms against 28 ms (its 25 MB first touched inside the solve)."""

    def __init__(self) -> None:
        self.f = np.zeros(0)
        self.levels: dict[type, NDArray[np.floating]] = {}
        self.b = np.empty(0, dtype=np.bool_)
        self.v = np.empty(0)

    def values(self, n: int) -> NDArray[np.float64]:
        """Float scratch of at least ``n`` for a caller's own values (``bandpeel``'s boxes of
        V), apart from what :func:`solve` uses; not zeroed."""
        if self.v.size < n:
            self.v = np.empty(n + n // 4)
        return self.v

    def take(
        self, n_float: int, n_levels: int, levels: type, n_bool: int
    ) -> tuple[NDArray[np.float64], NDArray[np.floating], NDArray[np.bool_]]:
        """Flat scratch arrays of at least these sizes (grown by a quarter beyond if needed):
        float64, the levels' dtype ``levels``, bool. The float ones are all 0, and the compiled
        solve leaves them so (it zeroes what it wrote)."""
        if self.f.size < n_float:
            self.f = np.zeros(n_float + n_float // 4)
        lv = self.levels.get(levels)
        if lv is None or lv.size < n_levels:
            lv = self.levels[levels] = np.zeros(n_levels + n_levels // 4, dtype=levels)
        if self.b.size < n_bool:
            self.b = np.empty(n_bool + n_bool // 4, dtype=np.bool_)
        return self.f, lv, self.b


_LOCAL = threading.local()


def shared_workspace() -> Workspace:
    """This thread's workspace, kept for the process's life (it grows to the largest box
    solved: about 25 MB for a 1000 x 600 lot). Threads get their own: solves never share one."""
    ws = getattr(_LOCAL, "ws", None)
    if ws is None:
        ws = _LOCAL.ws = Workspace()
    return ws


def solve(
    v: NDArray[np.float64],
    fixed: NDArray[np.bool_],
    tol: float,
    max_iter: int,
    ws: Workspace | None = None,
    n_threads: int | None = None,
    levels: type | None = None,
) -> tuple[int, float]:
    """``fastsolve.mg_pcg_fast`` in one compiled call, in place on ``v`` (C-contiguous):
    (iterations, largest residual). ``ws``: scratch memory to reuse (None: this thread's
    :func:`shared_workspace`).
    ``n_threads`` (None: numba's thread count) splits the kernels of boxes of at least
    ``_kernels.THREAD_CELLS`` cells into that many blocks of rows; the result is the same bit
    for bit for any count.
    ``levels`` (None: :data:`LEVELS`): the float type of the V-cycle's levels; np.float64 gives
    the bits of ``fastsolve.mg_pcg_stepwise``."""
    shapes = level_shapes(v.shape)
    n_all = sum(a * b for a, b in shapes)
    n_split = sum(2 * a * ((b + 1) // 2) for a, b in shapes)  # the split layout's levels
    n_r = 2 * shapes[0][0] * ((shapes[0][1] + 1) // 2)  # the CG's split residual (float64)
    lev = LEVELS if levels is None else levels
    wf, wl, wb = (ws or shared_workspace()).take(3 * v.size + n_r, 3 * n_split, lev, n_all)
    threads = numba.get_num_threads() if n_threads is None else max(1, int(n_threads))
    fx = np.ascontiguousarray(fixed)
    its, res = K.mg_pcg_compiled(v, fx, tol, max_iter, wf, wl, wb, threads)
    return int(its), float(res)
