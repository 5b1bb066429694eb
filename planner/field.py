"""solve_field and the Field result: potential, vector field and steepest descent."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner import _kernels as K
from planner import bandpeel as B
from planner import fastsolve as F
from planner import solvers as S
from planner.errors import DescentError, NoPathError, PlannerError
from planner.grid import OccupancyGrid

#: Every method name ``solve_field`` accepts.
METHODS: tuple[str, ...] = (
    "gauss-seidel",
    "sor",
    "direct",
    "multigrid",
    "multigrid-log",
    "log-newton",
    "log-gauss-seidel",
    "multigrid-log-fast",
    "multigrid-log-peeled",
)
#: The method used when ``method=None``.
DEFAULT_METHOD = "multigrid-log"

_DEFAULT_TOL: dict[str, float] = {
    "gauss-seidel": 1e-6,
    "sor": 1e-12,
    "direct": 0.0,
    "multigrid": 1e-11,
    "multigrid-log": 1e-13,
    "log-newton": 1e-10,
    "log-gauss-seidel": 1e-10,
    "multigrid-log-fast": 1e-13,
    "multigrid-log-peeled": 1e-13,
}
_DEFAULT_MAX_ITER: dict[str, int] = {
    "gauss-seidel": 10_000_000,
    "sor": 1_000_000,
    "direct": 1,
    "multigrid": 200,
    "multigrid-log": 200,
    "log-newton": 200,
    "log-gauss-seidel": 10_000_000,
    "multigrid-log-fast": 200,
    "multigrid-log-peeled": 200,
}
#: The peeled methods: ``Field.update`` warm-starts them from the old field.
_PEELED = ("multigrid-log", "multigrid-log-fast", "multigrid-log-peeled")
#: What ``Field.potential`` holds for each solver variable.
TRANSFORMS = {"U": "U", "V": "-V", "W": "-log V"}


@dataclass(frozen=True)
class Field:
    """A solved harmonic potential field on ``grid``.

    ``potential`` (ny, nx) is lowest at the goal and highest at obstacles; ``transform`` says what
    it holds: ``"U"`` (the paper's potential), ``"-V"`` (V = 1 - U) or ``"-log V"``; every
    transform keeps the strict order of U between cells. Obstacles and cells not connected to the
    goal hold the highest value. ``reachable`` marks the free cells connected to the goal.
    """

    grid: OccupancyGrid
    goal: tuple[float, float]  # [m]
    goal_cell: tuple[int, int]  # (i, j)
    potential: NDArray[np.float64]
    transform: str
    method: str
    iterations: int
    seconds: float  # [s] wall time of the solve
    converged: bool
    reachable: NDArray[np.bool_]
    goal_mask: NDArray[np.bool_]
    tol: float = math.nan  # the stopping tolerance the solve used
    max_iter: int = 0  # its iteration cap

    def v(self) -> NDArray[np.float64]:
        """V = 1 - U (goal 1, obstacles and unreachable cells 0); may underflow to 0 on mazes."""
        p = self.potential
        if self.transform == "U":
            v = 1.0 - p
        elif self.transform == "-V":
            v = -p
        else:
            v = np.exp(-p)
        return np.where(self.reachable, v, 0.0)

    def u(self) -> NDArray[np.float64]:
        """The paper's U = 1 - V (goal 0, obstacles 1), e.g. for plots; rounds to 1.0 far away."""
        return 1.0 - self.v()

    def vector_field(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """F = -grad(potential) in world axes [1/m], (fx, fy) each (ny, nx); 0 at blocked cells.

        Central differences, one-sided next to blocked cells. For the "-log V" transform this is
        grad V / V: the same directions as -grad U, with magnitudes that do not vanish far away.
        """
        pot = np.where(self.reachable, self.potential, np.nan)
        # one-sided differences next to blocked cells: replace blocked by the cell's own value
        h = self.grid.resolution
        p = np.pad(pot, 1, constant_values=np.nan)
        c = p[1:-1, 1:-1]

        def side(a: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.where(np.isnan(a), c, a)

        east, west = side(p[1:-1, 2:]), side(p[1:-1, :-2])
        north, south = side(p[2:, 1:-1]), side(p[:-2, 1:-1])
        n_x = np.where(np.isnan(p[1:-1, 2:]), 0, 1) + np.where(np.isnan(p[1:-1, :-2]), 0, 1)
        n_y = np.where(np.isnan(p[2:, 1:-1]), 0, 1) + np.where(np.isnan(p[:-2, 1:-1]), 0, 1)
        fx = -(east - west) / (np.maximum(n_x, 1) * h)
        fy = -(north - south) / (np.maximum(n_y, 1) * h)
        fx = np.where(self.reachable, fx, 0.0)
        fy = np.where(self.reachable, fy, 0.0)
        return fx, fy

    def descend_cells(self, start: tuple[float, float]) -> NDArray[np.int64]:
        """Cells (k, 2) of (i, j) visited by steepest descent from ``start`` to the goal cell."""
        grid = self.grid
        try:
            si, sj = grid.world_to_cell(*start)
        except PlannerError as exc:
            raise NoPathError(f"start {tuple(start)} is outside the grid: {exc}") from exc
        if grid.occupied[sj, si]:
            raise NoPathError(
                f"start ({start[0]:.3f}, {start[1]:.3f}) m lies in an occupied cell ({si}, {sj}); "
                "move the start into free space (obstacles are inflated by the safety range)"
            )
        if not self.reachable[sj, si]:
            raise NoPathError(
                f"start ({start[0]:.3f}, {start[1]:.3f}) m is not connected to the goal "
                f"({self.goal[0]:.3f}, {self.goal[1]:.3f}) m through free cells; "
                "there is no path (check obstacles and inflation)"
            )
        blocked = np.pad(~self.reachable, 1, constant_values=True)
        pot = np.pad(self.potential, 1, constant_values=np.inf)
        goal = np.pad(self.goal_mask, 1)
        cells, ok = K.descend_cells(pot, blocked, si + 1, sj + 1, goal, pot.size)
        if not ok:
            ci, cj = cells[-1] - 1
            raise DescentError(
                f"steepest descent from ({start[0]:.3f}, {start[1]:.3f}) m stalled at cell "
                f"({ci}, {cj}): no strictly lower neighbour in the '{self.method}' field "
                "(flat potential from lost precision); use method='log-newton' or 'direct'"
            )
        return cells - 1

    def descend(self, start: tuple[float, float], smooth: bool = True) -> NDArray[np.float64]:
        """World path (k, 2) [m] from ``start`` to the goal by steepest descent.

        The 8-neighbour descent visits strictly decreasing cells (no corner cutting). With
        ``smooth`` a moving average is applied where the smoothed points stay in free cells.
        """
        cells = self.descend_cells(start)
        x, y = self.grid.cell_to_world(cells[:, 0], cells[:, 1])
        pts = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
        pts[0] = start
        pts = np.vstack([pts, np.asarray(self.goal, dtype=float)[None, :]])
        if smooth and len(pts) > 4:
            pts = _smooth_in_free(pts, self.grid, self.reachable)
        return pts

    def update(self, grid: OccupancyGrid) -> Field:
        """The field on ``grid`` after some cells changed (cars moved), reusing this field.

        ``grid`` must be the same raster (shape, resolution, origin) with any cells occupied or
        freed, e.g. this field's grid plus moving cars' footprints and sweeps. Same goal cells
        (those now occupied are dropped), method and tolerance as this field. For the peeled
        methods (``"multigrid-log"``, ``"multigrid-log-fast"``, ``"multigrid-log-peeled"``; all
        three refresh by the fast method's unbanded solve, except the default on large deep
        grids, which solves banded afresh: ``bandpeel.refresh_banded``) this field's W = -log V
        is the warm start of the V solve and of every peeling round, so the result is the fresh
        solve's fixed point to the same tolerance (the stopping rule is the same: largest
        residual below ``tol``, strict descent verified and peeled where it fails). That one
        car changes V far away by large factors does not matter: nothing is kept that is not
        re-verified. Other methods solve afresh. Measured (``python bench/planner.py
        --refresh``, this shared 2-core machine under a load of 3 to 4): on e2's grid at 0.1 m,
        the leaving car backing out 0.1 m per period and each period refreshed from the last,
        22 to 34 ms per refresh (mean)
        against 36 to 53 ms for a fresh solve (1.4 to 1.6 x; 10 V iterations against 16), V
        within 7e-13 of the fresh solve; on dense lots, where the peeling rounds dominate and
        are solved again, about as fast as a fresh solve (the unbanded one: 1.0 to 1.3 x; the
        default's refresh there is its banded fresh solve). Raises PlannerError for
        another raster, NoPathError if the goal cell is now occupied.
        """
        if not isinstance(grid, OccupancyGrid):
            raise PlannerError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
        old = self.grid
        if (grid.shape, grid.resolution, grid.origin) != (old.shape, old.resolution, old.origin):
            raise PlannerError(
                f"update needs the same raster: got shape {grid.shape}, resolution "
                f"{grid.resolution} m, origin {grid.origin}; this field has {old.shape}, "
                f"{old.resolution} m, {old.origin}; call solve_field for a new raster"
            )
        gi, gj = self.goal_cell
        if grid.occupied[gj, gi]:
            raise NoPathError(
                f"goal ({self.goal[0]:.3f}, {self.goal[1]:.3f}) m lies in an occupied cell "
                f"({gi}, {gj}) of the updated grid; an obstacle now covers the goal"
            )
        goal_mask = self.goal_mask & ~grid.occupied
        warm = None
        if self.method in _PEELED:
            warm = np.pad(self.w(), 1, constant_values=np.inf)
        tol = _DEFAULT_TOL[self.method] if math.isnan(self.tol) else self.tol
        iters = self.max_iter or _DEFAULT_MAX_ITER[self.method]
        return _solve(grid, self.goal, self.goal_cell, goal_mask, self.method, tol, iters, warm)

    def w(self) -> NDArray[np.float64]:
        """W = -log V (goal 0; inf at obstacles and unreachable cells), exact for "-log V"."""
        if self.transform == "-log V":
            return np.where(self.reachable, self.potential, np.inf)
        v = self.v()
        with np.errstate(divide="ignore"):
            return np.where(self.reachable & (v > 0.0), -np.log(np.maximum(v, 1e-320)), np.inf)

    def success_share(self) -> float:
        """Share of the reachable free cells from which descent reaches the goal (0..1)."""
        return float(descent_success(self).mean()) if self.reachable.any() else 1.0


def _smooth_in_free(
    pts: NDArray[np.float64], grid: OccupancyGrid, free: NDArray[np.bool_], half: int = 3
) -> NDArray[np.float64]:
    """Moving average over 2*half+1 points; a point stays put if its new place is blocked."""
    k = len(pts)
    c = np.cumsum(np.vstack([np.zeros((1, 2)), pts]), axis=0)
    lo = np.clip(np.arange(k) - half, 0, k)
    hi = np.clip(np.arange(k) + half + 1, 0, k)
    avg = (c[hi] - c[lo]) / (hi - lo)[:, None]
    ok = grid.sample(free, avg)
    out = np.where(ok[:, None], avg, pts)
    out[0] = pts[0]
    out[-1] = pts[-1]
    return out


def descent_success(field: Field) -> NDArray[np.bool_]:
    """Per reachable cell: does 8-neighbour steepest descent from it reach the goal? (ny, nx)."""
    blocked = np.pad(~field.reachable, 1, constant_values=True)
    pot = np.pad(field.potential, 1, constant_values=np.inf)
    ok = K.descent_success_all(pot, blocked, np.pad(field.goal_mask, 1))
    return ok[1:-1, 1:-1] & field.reachable


def _goal_cells(grid: OccupancyGrid, goal: tuple[float, float], radius: float) -> NDArray:
    ny, nx = grid.shape
    gx, gy = grid.cell_to_world(np.arange(nx)[None, :], np.arange(ny)[:, None])
    return np.asarray((gx - goal[0]) ** 2 + (gy - goal[1]) ** 2 <= radius**2)


def solve_field(
    grid: OccupancyGrid,
    goal: tuple[float, float],
    method: str | None = None,
    tol: float | None = None,
    *,
    max_iter: int | None = None,
    goal_radius: float = 0.0,  # [m]
) -> Field:
    """Solve the discrete Laplace equation (5-point) with the goal at the minimum.

    Cells outside the grid count as obstacles. ``method`` (None: ``DEFAULT_METHOD``):

    - ``"gauss-seidel"``: the paper's eq. (10) on U, lexicographic, obstacles 1, goal 0, others 0,
      until the largest change in a sweep < tol (default 1e-6). Compiled, slow, flat far away.
    - ``"sor"``: red-black SOR on V = 1 - U with the optimal factor (largest change < tol).
    - ``"direct"``: sparse LU (SuperLU) of the system for V; exact, no tolerance.
    - ``"multigrid"``: conjugate gradients with a multigrid V-cycle on V, until the largest
      residual < tol (default 1e-11); the fast one, within 1e-8 of ``direct``.
    - ``"multigrid-log"`` (default): the same to 1e-13, then verified and "peeled" so that every
      cell has a strictly lower neighbour; stores -log V, never underflows. On grids of
      ``bandpeel.MIN_CELLS`` or more unknown cells each peeling round solves only the band it
      can resolve (``planner.bandpeel``; verified, else solved as ``"multigrid-log-peeled"``).
    - ``"multigrid-log-peeled"``: the default as it was before banding (every round solves the
      whole region left), kept as the reference the banded default is measured against.
    - ``"log-newton"``: Newton's method on the log-space equations with sparse LU steps, from
      log(4) * BFS distance; exact -log V on mazes where V < 1e-308.
    - ``"log-gauss-seidel"``: red-black Gauss-Seidel in log space (a slow monotone reference).
    - ``"multigrid-log-fast"``: ``"multigrid-log"`` with the residual fused into the restriction
      and without the extra V iterations that cannot resolve defects deeper than tol (on dense
      lots they only cost time); same tolerance, same verification (``planner.fastsolve``).

    Precision of the peeled methods: V is within about tol of the exact discrete solution
    everywhere, W = -log V to about 1e-5 where V > 1e-8 and in every peeled region; where V is
    below ~1e-8 and descent needed no peeling, W is only as good as an absolute V error of tol
    allows (up to 0.9 off at V ~ 1e-20 on the 35 % car park at 0.1 m), but strictly descending.
    ``Field.update`` refreshes a field after obstacles moved, to the same tolerance.

    ``tol``: the method's stopping tolerance (None: its default); ``max_iter``: iteration cap (the
    field comes back with ``converged=False`` if it is hit); ``goal_radius`` [m] makes every cell
    centre within that distance of ``goal`` a goal cell (0: only the goal's cell).
    Raises NoPathError if the goal is occupied or outside the grid, PlannerError for bad arguments.
    """
    if not isinstance(grid, OccupancyGrid):
        raise PlannerError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    name = DEFAULT_METHOD if method is None else method
    if name not in METHODS:
        raise PlannerError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    try:
        gx, gy = (float(v) for v in goal)
    except (TypeError, ValueError) as exc:
        raise PlannerError(f"goal must be a world (x, y) pair [m], got {goal!r}") from exc
    if not (math.isfinite(gx) and math.isfinite(gy)):
        raise PlannerError(f"goal must be finite, got {goal!r}")
    tol_v = _DEFAULT_TOL[name] if tol is None else float(tol)
    if not math.isfinite(tol_v) or tol_v < 0.0:
        raise PlannerError(f"tol must be a finite number >= 0, got {tol!r}")
    if name in ("gauss-seidel", "log-gauss-seidel") and tol_v <= 0.0:
        raise PlannerError(f"method {name!r} needs tol > 0 (largest change per sweep), got {tol!r}")
    iters = _DEFAULT_MAX_ITER[name] if max_iter is None else int(max_iter)
    if iters < 1:
        raise PlannerError(f"max_iter must be >= 1, got {max_iter!r}")
    if not math.isfinite(goal_radius) or goal_radius < 0.0:
        raise PlannerError(f"goal_radius must be >= 0 [m], got {goal_radius!r}")
    try:
        gi, gj = grid.world_to_cell(gx, gy)
    except PlannerError as exc:
        raise NoPathError(f"goal is outside the grid: {exc}") from exc
    if grid.occupied[gj, gi]:
        raise NoPathError(
            f"goal ({gx:.3f}, {gy:.3f}) m lies in an occupied cell ({gi}, {gj}); "
            "choose a goal in free space (obstacles are inflated by the safety range)"
        )
    free = ~grid.occupied
    if goal_radius > 0.0:
        goal_mask = _goal_cells(grid, (gx, gy), goal_radius) & free
    else:
        goal_mask = np.zeros(grid.shape, dtype=bool)
    goal_mask[gj, gi] = True
    return _solve(grid, (gx, gy), (gi, gj), goal_mask, name, tol_v, iters, None)


def dirichlet_problem(
    grid: OccupancyGrid, cell: tuple[int, int], goal_mask: NDArray[np.bool_] | None = None
) -> tuple[S.Problem, NDArray[np.bool_], NDArray[np.bool_]]:
    """The padded problem the field solves for ``grid`` with the goal in ``cell`` (i, j) and
    ``goal_mask`` (None: that cell alone); the cells (ny, nx) connected to the goal; the goal
    cells among them (ny, nx)."""
    gi, gj = cell
    labels, _ = ndimage.label(~grid.occupied)
    reachable = labels == labels[gj, gi]
    if goal_mask is None:
        goal_mask = np.zeros(grid.shape, dtype=bool)
        goal_mask[gj, gi] = True
    goal_mask = goal_mask & reachable
    unknown = reachable & ~goal_mask
    problem = S.Problem(unknown=np.pad(unknown, 1), goal=np.pad(goal_mask, 1), gi=gi + 1, gj=gj + 1)
    return problem, reachable, goal_mask


def _solve(
    grid: OccupancyGrid,
    goal: tuple[float, float],
    cell: tuple[int, int],
    goal_mask: NDArray[np.bool_],
    name: str,
    tol_v: float,
    iters: int,
    warm: NDArray[np.float64] | None,
) -> Field:
    """The solve behind ``solve_field`` and ``Field.update`` (arguments already validated).

    ``warm`` (padded W = -log V, inf where unknown) seeds the peeled solvers; other methods
    ignore it.
    """
    t0 = time.perf_counter()
    problem, reachable, goal_mask = dirichlet_problem(grid, cell, goal_mask)
    solver: Callable[[], S.Solution] = {
        "gauss-seidel": lambda: S.solve_gauss_seidel(problem, tol_v, iters),
        "sor": lambda: S.solve_sor(problem, tol_v, iters),
        "direct": lambda: S.solve_direct(problem),
        "multigrid": lambda: S.solve_multigrid(problem, tol_v, iters),
        "multigrid-log": lambda: (
            B.solve_banded(problem, tol_v, iters, factor=B.factor_for(grid.resolution))
            if warm is None
            else B.refresh_banded(problem, tol_v, iters, warm, B.factor_for(grid.resolution))
        ),
        "multigrid-log-peeled": lambda: (
            S.solve_peeled(problem, tol_v, iters)
            if warm is None
            else F.solve_peeled_fast(problem, tol_v, iters, w0=warm)
        ),
        "log-newton": lambda: S.solve_log_newton(problem, tol_v, iters),
        "log-gauss-seidel": lambda: S.solve_log_gauss_seidel(problem, tol_v, iters),
        "multigrid-log-fast": lambda: F.solve_peeled_fast(problem, tol_v, iters, w0=warm),
    }[name]
    sol = solver()
    pot = _to_potential(sol, reachable)
    seconds = time.perf_counter() - t0
    pot.setflags(write=False)
    reachable.setflags(write=False)
    goal_mask.setflags(write=False)
    return Field(
        grid=grid,
        goal=goal,
        goal_cell=cell,
        potential=pot,
        transform=TRANSFORMS[sol.variable],
        method=name,
        iterations=sol.iterations,
        seconds=seconds,
        converged=sol.converged,
        reachable=reachable,
        goal_mask=goal_mask,
        tol=tol_v,
        max_iter=iters,
    )


def _to_potential(sol: S.Solution, reachable: NDArray[np.bool_]) -> NDArray[np.float64]:
    vals = sol.values[1:-1, 1:-1]
    if sol.variable == "U":
        return np.where(reachable, vals, 1.0)
    if sol.variable == "V":
        return np.where(reachable, -vals, 0.0)
    w = np.where(reachable, vals, np.nan)
    top = float(np.nanmax(w)) if reachable.any() else 0.0
    return np.where(reachable & np.isfinite(w), w, top + 1.0)
