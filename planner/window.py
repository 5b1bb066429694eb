"""Windowed field for large lots: the fine field only in a band round the route, plus the goal.

Why: on a 12 x 60 bay lot (178 x 100 m, 1.8 M cells at 0.1 m) the full solve is the largest cost of
a run, yet descent from the car only ever visits cells along its route. ``solve_window``:

1. coarsens the grid by ``factor`` (a coarse cell is free when all its children are, see
   ``free_share``; the goal's coarse cell is kept free) and solves the field there (cheap:
   factor**2 fewer cells);
2. descends the coarse field from ``start``: the coarse route;
3. takes the free fine cells within ``band`` [m] of that route or of the goal and connected to the
   goal: the window;
4. solves the fine field in the window only, with the goal at V = 1, obstacles at 0 and, on the
   free cells just outside the window, V = exp(-W) of the coarse field (the coarse W of the coarse
   cell that contains them). The solve is the peeled log-space solve of the default method, so V
   may fall as deep as it likes.

Error: the window's W differs from the full fine solve because its boundary values come from a
coarser raster (and where a boundary cell has no coarse value it is held at V = 0), not because of
the solve. In the window, (V_window - V_full) / V_full is the average of the same ratio on the
boundary over where the random walk conditioned to reach the goal leaves the window (Doob's
h-transform; the goal's ratio is 0), so it lies between the boundary's extremes:

    max (W_full - W_window) <= max over the boundary of (W_full - W_coarse)^+, always;
    max (W_window - W_full) <= max over the boundary of (W_coarse - W_full)^+, if no boundary
    cell is held at 0 (else V_window may be smaller, never larger),

up to the solver's tolerance. ``window_error`` measures both sides and the bounds against a full
solve; ``bench/planner.py --window`` prints them. Measured on a 12 x 60 bay lot at 0.1 m (70 %
taken, 1900 x 990 cells): band 8 m, coarse x4: 5.3 x faster than the full solve, W off by at
most 0.36 on the route and 3.2 in the window (at its edge), the two descent paths at most
0.22 m apart.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner import _kernels as K
from planner import fastsolve as F
from planner import solvers as S
from planner.errors import NoPathError, PlannerError
from planner.field import _DEFAULT_TOL, Field, solve_field
from planner.grid import OccupancyGrid

#: Smallest V kept before the next peeling round (as in the default method).
FLOOR = 1e-8


@dataclass(frozen=True)
class WindowField:
    """A windowed solve: ``field`` (a Field, reachable only inside the window), the coarse field
    it took its boundary values from, the window mask and the wall time of each part [s]."""

    field: Field
    coarse: Field
    window: NDArray[np.bool_]
    route: NDArray[np.float64]  # (k, 2) [m] the coarse route the window follows
    seconds_coarse: float  # [s]
    seconds_fine: float  # [s]


def coarsen_grid(grid: OccupancyGrid, factor: int, free_share: float = 0.5) -> OccupancyGrid:
    """The grid with ``factor`` x ``factor`` cells merged: free where at least ``free_share`` of
    them are free."""
    if not isinstance(factor, int) or factor < 2:
        raise PlannerError(f"factor must be an integer >= 2, got {factor!r}")
    ny, nx = grid.shape
    nyc, nxc = -(-ny // factor), -(-nx // factor)
    occ = np.ones((nyc * factor, nxc * factor), dtype=bool)  # outside the grid counts occupied
    occ[:ny, :nx] = grid.occupied
    share = occ.reshape(nyc, factor, nxc, factor).mean(axis=(1, 3))
    if min(nyc, nxc) < 3:
        raise PlannerError(f"factor {factor} leaves fewer than 3 x 3 coarse cells; use less")
    return OccupancyGrid(share > 1.0 - free_share + 1e-9, grid.resolution * factor, grid.origin)


def _coarse_field(
    grid: OccupancyGrid,
    goal: tuple[float, float],
    factor: int,
    method: str | None,
    free_share: float = 0.5,
) -> Field:
    coarse = coarsen_grid(grid, factor, free_share)
    gi, gj = coarse.world_to_cell(*goal)
    if coarse.occupied[gj, gi]:
        occ = np.array(coarse.occupied)
        occ[gj, gi] = False
        coarse = OccupancyGrid(occ, coarse.resolution, coarse.origin)
    return solve_field(coarse, goal, method=method)


def _coarse_route(coarse: Field, start: tuple[float, float]) -> NDArray[np.float64]:
    """Descent of the coarse field from the reachable coarse cell nearest to ``start``."""
    si, sj = coarse.grid.world_to_cell(*start)
    if not coarse.reachable[sj, si]:
        dist, (jj, ii) = ndimage.distance_transform_edt(~coarse.reachable, return_indices=True)
        sj, si = int(jj[sj, si]), int(ii[sj, si])
        _ = dist
    x, y = coarse.grid.cell_to_world(si, sj)
    cells = coarse.descend_cells((x, y))
    rx, ry = coarse.grid.cell_to_world(cells[:, 0], cells[:, 1])
    pts = np.column_stack([np.atleast_1d(rx), np.atleast_1d(ry)])
    return np.vstack([np.asarray(start, dtype=float)[None], pts, np.asarray(coarse.goal)[None]])


def _window_mask(
    grid: OccupancyGrid, route: NDArray[np.float64], band: float, cell: tuple[int, int]
) -> NDArray[np.bool_]:
    """Free fine cells within ``band`` [m] of the route polyline, connected to the goal cell."""
    ny, nx = grid.shape
    h = grid.resolution
    seeds = np.zeros((ny, nx), dtype=bool)
    for a, b in zip(route[:-1], route[1:], strict=True):  # rasterise each segment densely
        n = max(2, int(math.ceil(float(np.hypot(*(b - a))) / (0.5 * h))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        p = a[None] * (1 - t) + b[None] * t
        i = np.clip(np.floor((p[:, 0] - grid.origin[0]) / h).astype(int), 0, nx - 1)
        j = np.clip(np.floor((p[:, 1] - grid.origin[1]) / h).astype(int), 0, ny - 1)
        seeds[j, i] = True
    near = ndimage.distance_transform_edt(~seeds) * h <= band
    inside = near & ~grid.occupied
    labels, _ = ndimage.label(inside)
    gi, gj = cell
    return labels == labels[gj, gi]


def solve_window(
    grid: OccupancyGrid,
    goal: tuple[float, float],
    start: tuple[float, float],
    *,
    band: float = 6.0,  # [m]
    factor: int = 4,
    free_share: float = 1.0,
    method: str | None = None,
    tol: float | None = None,
) -> WindowField:
    """Field in a window of ``band`` [m] round the coarse route from ``start`` to ``goal``.

    ``factor``: coarsening of the boundary-value solve; ``free_share``: the share of its fine
    cells that must be free for a coarse cell to be free (1.0: all; a looser rule widens the
    aisles and lets the coarse V decay too slowly, by 2.6 in W at W = 40 for factor 2 and half
    free on a 4 x 20 bay lot, against 0.3 for all free); ``method``: the coarse solve's method
    (None: the default); ``tol``: the fine solve's tolerance (None: that of "multigrid-log").
    The returned ``field`` descends like a full one from cells in the window; other cells are
    unreachable in it. Raises NoPathError when the goal or start is blocked or outside the grid.
    """
    if not isinstance(grid, OccupancyGrid):
        raise PlannerError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    if not (math.isfinite(band) and band > 0.0):
        raise PlannerError(f"band must be a positive half-width [m], got {band!r}")
    tol_v = _DEFAULT_TOL["multigrid-log"] if tol is None else float(tol)
    try:
        gi, gj = grid.world_to_cell(*goal)
        grid.world_to_cell(*start)
    except PlannerError as exc:
        raise NoPathError(f"goal or start outside the grid: {exc}") from exc
    if grid.occupied[gj, gi]:
        raise NoPathError(f"goal {tuple(goal)} lies in an occupied cell; choose a free goal")
    t0 = time.perf_counter()
    coarse = _coarse_field(grid, goal, factor, method, free_share)
    route = _coarse_route(coarse, start)
    t1 = time.perf_counter()
    window = _window_mask(grid, route, band, (gi, gj))
    goal_mask = np.zeros(grid.shape, dtype=bool)
    goal_mask[gj, gi] = True
    w, est = _boundary_values(grid, coarse, window, goal_mask)
    deep = np.pad(window & ~goal_mask, 1)
    its, ok, peeled_res = S.peel(w, est, deep, tol_v, 200, FLOOR, 400, F.mg_pcg_fast)
    res = 0.0 if peeled_res is None else peeled_res
    w = w[1:-1, 1:-1]
    reachable = _descending_cells(w, (window | goal_mask) & np.isfinite(w), goal_mask)
    si, sj = grid.world_to_cell(*start)
    if not reachable[sj, si]:
        raise NoPathError(
            f"descent from start {tuple(start)} leaves the window of band {band} m (its boundary "
            "values pull it out, or the start is blocked); widen band, lower factor or use "
            "free_share=1.0"
        )
    top = float(w[reachable].max()) + 1.0
    pot = np.where(reachable, w, top)
    t2 = time.perf_counter()
    for a in (pot, reachable, goal_mask, window):
        a.setflags(write=False)
    field = Field(  # reachable: the window cells that descend to the goal
        grid=grid,
        goal=(float(goal[0]), float(goal[1])),
        goal_cell=(gi, gj),
        potential=pot,
        transform="-log V",
        method=f"window:{coarse.method}",
        iterations=its,
        seconds=t2 - t0,
        converged=bool(ok and res < tol_v),
        reachable=reachable,
        goal_mask=goal_mask,
        tol=tol_v,
        max_iter=200,
    )
    return WindowField(field, coarse, window, route, t1 - t0, t2 - t1)


def _descending_cells(
    w: NDArray[np.float64], cells: NDArray[np.bool_], goal_mask: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """The cells of ``cells`` from which steepest descent on ``w`` reaches the goal.

    Near the window's edge the boundary values can pull descent out of the window; such cells
    are dropped (made unreachable), until every cell left descends to the goal (dropping cells
    can forbid a diagonal step of another cell, hence the repeat).
    """
    ok = cells
    for _ in range(10):
        blocked = np.pad(~ok, 1, constant_values=True)
        pot = np.pad(np.where(ok, w, np.inf), 1, constant_values=np.inf)
        good = K.descent_success_all(pot, blocked, np.pad(goal_mask & ok, 1))[1:-1, 1:-1] & ok
        if (good == ok).all():
            break
        ok = good
    return ok


def _boundary_values(
    grid: OccupancyGrid, coarse: Field, window: NDArray[np.bool_], goal_mask: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Padded W: 0 at the goal, the coarse W on free cells just outside the window, inf else;
    and the coarse W on every fine cell (the warm start of the window solve)."""
    ny, nx = grid.shape
    f = coarse.grid.resolution / grid.resolution
    jc = np.minimum((np.arange(ny) / f).astype(int), coarse.grid.shape[0] - 1)
    ic = np.minimum((np.arange(nx) / f).astype(int), coarse.grid.shape[1] - 1)
    wc = coarse.w()[np.ix_(jc, ic)]
    ring = ndimage.binary_dilation(window) & ~window & ~grid.occupied
    w = np.full((ny + 2, nx + 2), np.inf)
    w[1:-1, 1:-1][ring] = wc[ring]
    w[1:-1, 1:-1][goal_mask] = 0.0
    est = np.pad(np.where(window, wc, np.inf), 1, constant_values=np.inf)
    return w, est


def window_error(win: WindowField, full: Field) -> dict[str, float]:
    """The window's error against a full fine solve ``full`` of the same grid and goal.

    Returns max |W_window - W_full| over the window ("max_dw"), the same relative to W_full
    ("max_rel_dw"), the median, the largest such error on the cells the window's descent from
    the route's start visits ("route_max_dw"), how far [m] the window's descent path strays
    from the full field's (largest distance of a point of one to the other path, "path_m"),
    and the two sides of the error with their bounds on the boundary ring: "over_dw" = max
    (W_window - W_full) <= "ring_over" = max (W_coarse - W_full) over ring cells with a coarse
    value, when "ring_blocked" (the share of ring cells without one, held at V = 0) is 0; and
    "under_dw" = max (W_full - W_window) <= "ring_under" = max (W_full - W_coarse) always
    (module docstring).
    """
    m = win.field.reachable & full.reachable
    dw = np.abs(win.field.potential - full.potential)[m]
    rel = dw / np.maximum(full.potential[m], 1.0)
    cells = win.field.descend_cells(tuple(win.route[0]))
    on = np.abs(win.field.potential - full.potential)[cells[:, 1], cells[:, 0]]
    a = win.field.descend(tuple(win.route[0]), smooth=False)
    b = full.descend(tuple(win.route[0]), smooth=False)
    gap = max(_farthest(a, b), _farthest(b, a))
    grid = win.field.grid
    goal_mask = np.zeros(grid.shape, dtype=bool)
    goal_mask[win.field.goal_cell[1], win.field.goal_cell[0]] = True
    w, _ = _boundary_values(grid, win.coarse, win.window, goal_mask)
    ring = ndimage.binary_dilation(win.window) & ~win.window & full.reachable
    wr = w[1:-1, 1:-1][ring]
    fin = np.isfinite(wr)
    diff = (wr - full.potential[ring])[fin]
    signed = (win.field.potential - full.potential)[m]
    return {
        "max_dw": float(dw.max()),
        "median_dw": float(np.median(dw)),
        "max_rel_dw": float(rel.max()),
        "route_max_dw": float(on.max()),
        "path_m": gap,
        "over_dw": float(max(0.0, signed.max())),
        "under_dw": float(max(0.0, -signed.min())),
        "ring_over": float(max(0.0, diff.max())) if diff.size else 0.0,
        "ring_under": float(max(0.0, -diff.min())) if diff.size else 0.0,
        "ring_blocked": float(1.0 - fin.mean()) if ring.any() else 0.0,
    }


def _farthest(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Largest distance [m] from a point of path ``a`` to its nearest point of path ``b``."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(b).query(a)
    return float(np.max(d))
