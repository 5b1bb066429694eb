"""Manoeuvres for a car: Hybrid A* over (x, y, psi), forward and reverse, into one of a few goals.

``plan_manoeuvre`` is the entry point. It checks its input, builds the search's arrays
(window, lattice, parameters), runs the compiled search (planner.hybrid_astar) in chunks so that
a wall-clock limit can stop it, and turns the result into a ``Manoeuvre``: densely sampled
poses with their gear, ready to be tracked segment by segment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import hybrid_astar as H
from planner.errors import NoPathError, PlannerError
from planner.field import Field
from planner.footprint import CarShape, FootprintChecker
from planner.grid import OccupancyGrid
from planner.heuristic import _descent_lengths, field_cost_to_go
from planner.shortcut import shortcut

_CHUNK = 512  # expansions between two looks at the clock
_COMPILED = {"done": False}  # the kernels are compiled (or loaded from numba's cache)


@dataclass(frozen=True)
class SearchConfig:
    """Knobs of the manoeuvre search; lengths [m], angles [rad], costs in metres of driving.

    ``margin`` is the clearance kept round the car's rectangle (FootprintChecker's; the checker
    passed to plan_manoeuvre carries its own, this one is used by callers that build one).
    A goal counts as reached exactly by a Reeds-Shepp expansion, or by a search state within
    ``pos_tol`` and ``heading_tol`` of it. ``step`` is the arc length of one motion primitive,
    ``steer_samples`` (odd) the curvatures per gear; ``cell`` and ``heading_bins`` the lattice of
    the closed set. Costs: reverse length is multiplied by ``reverse_cost``, each gear change adds
    ``gear_change_cost``, turning adds ``steer_cost`` per metre at full lock and changing the
    steering ``steer_change_cost`` per full-lock change. ``heuristic_weight`` > 1 trades length
    for speed. The search stops at ``max_expansions`` or ``max_seconds`` (None: no limit), and
    after a first solution goes on for up to ``extra_expansions`` looking for a cheaper one. It
    stays within ``window`` of the box round start and goals. A Reeds-Shepp expansion is tried
    every expansion within twice ``analytic_distance`` of a goal, less often further away; it
    tries the shortest word, and the ``rs_tries`` shortest within ``analytic_distance``. With
    ``shortcut`` the found path is straightened by Reeds-Shepp pieces (planner.shortcut) where
    they are free and no dearer. With ``separate_goals`` several goals get a search each (the
    others bounded by the best cost so far and by ``rival_factor`` times the winner's expansions)
    and the cheapest wins; otherwise one search takes the first goal it reaches (faster, often
    not the cheaper one).
    """

    margin: float = 0.1  # [m] (0.2 does not fit 45- and 60-degree bays: 0.13-0.17 m gaps)
    pos_tol: float = 0.1  # [m]
    heading_tol: float = 0.05  # [rad]
    max_expansions: int = 100_000
    max_seconds: float | None = 5.0  # [s]
    step: float = 0.6  # [m]
    steer_samples: int = 3
    cell: float = 0.3  # [m]
    heading_bins: int = 72
    sample_step: float = 0.1  # [m] spacing of collision checks and of the output poses
    reverse_cost: float = 1.5
    gear_change_cost: float = 3.0  # [m]
    steer_cost: float = 0.05
    steer_change_cost: float = 0.1  # [m]
    heuristic_weight: float = 1.0
    extra_expansions: int = 200
    window: float = 12.0  # [m]
    rs_tries: int = 3
    analytic_distance: float = 3.0  # [m]
    shortcut: bool = True
    separate_goals: bool = True
    rival_factor: float = 8.0

    def __post_init__(self) -> None:
        positive: tuple[str, ...] = ("pos_tol", "heading_tol", "step", "cell", "sample_step")
        positive += ("window", "heuristic_weight", "analytic_distance")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise PlannerError(f"SearchConfig.{name} must be a finite number > 0, got {v!r}")
        for name in ("margin", "gear_change_cost", "steer_cost", "steer_change_cost"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise PlannerError(f"SearchConfig.{name} must be a finite number >= 0, got {v!r}")
        if not (math.isfinite(self.reverse_cost) and self.reverse_cost >= 1.0):
            raise PlannerError(f"SearchConfig.reverse_cost must be >= 1, got {self.reverse_cost!r}")
        if self.steer_samples < 1 or self.steer_samples % 2 == 0:
            raise PlannerError(
                f"SearchConfig.steer_samples must be odd (straight ahead included), "
                f"got {self.steer_samples!r}"
            )
        for name in ("max_expansions", "heading_bins", "rs_tries"):
            if int(getattr(self, name)) < 1:
                raise PlannerError(f"SearchConfig.{name} must be >= 1, got {getattr(self, name)!r}")
        if not self.rival_factor >= 0:
            raise PlannerError(f"SearchConfig.rival_factor must be >= 0, got {self.rival_factor!r}")
        if self.extra_expansions < 0:
            raise PlannerError("SearchConfig.extra_expansions must be >= 0")
        if self.max_seconds is not None and not self.max_seconds > 0:
            raise PlannerError(
                f"SearchConfig.max_seconds must be > 0 or None, got {self.max_seconds!r}"
            )
        if self.step < math.sqrt(2.0) * self.cell:
            raise PlannerError(
                f"SearchConfig.step ({self.step} m) must be >= sqrt(2) * cell ({self.cell} m) "
                "so that every primitive leaves its lattice cell"
            )


@dataclass(frozen=True)
class Manoeuvre:
    """A planned manoeuvre: poses (k, 3) [m, m, rad] of the rear axle, <= sample_step apart.

    ``gear[i]`` (+1 forward, -1 reverse) is the gear in which the car drives from pose i-1 into
    pose i (``gear[0]`` repeats ``gear[1]``), as control's orientation marks take it: poses and
    gear stack into marks (k, 4). ``cusps`` are the indices i where the car stops and changes gear
    (``gear[i + 1] != gear[i]``): the last pose of one gear, the first of the next; ``length``
    [m] is the distance driven, ``seconds`` the planning wall time, ``expansions`` the search's
    node expansions, ``goal_index`` which of the goals was reached, ``cost`` the search cost.
    """

    poses: NDArray[np.float64]
    gear: NDArray[np.int64]
    cusps: NDArray[np.int64]
    length: float  # [m]
    seconds: float  # [s]
    expansions: int
    goal_index: int
    cost: float = 0.0  # [m]

    def __post_init__(self) -> None:
        for name in ("poses", "gear", "cusps"):
            arr = np.array(getattr(self, name), copy=True)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def reverse_length(self) -> float:
        """Distance [m] driven in reverse."""
        d = np.hypot(*np.diff(self.poses[:, :2], axis=0).T)
        return float(d[self.gear[1:] < 0].sum())

    def marks(self) -> NDArray[np.float64]:
        """Poses and gear as orientation marks (k, 4): x, y, heading [rad], gear."""
        return np.column_stack([self.poses, self.gear.astype(float)])

    def segments(self) -> list[tuple[NDArray[np.float64], int]]:
        """Single-gear pieces (poses, gear); neighbours share the cusp pose."""
        bounds = [0, *[int(c) for c in self.cusps], len(self.poses) - 1]
        out = []
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            if b > a:
                out.append((self.poses[a : b + 1].copy(), int(self.gear[a + 1])))
        return out


def _pose(p: ArrayLike, what: str) -> NDArray[np.float64]:
    arr = np.asarray(p, dtype=float).ravel()
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise PlannerError(f"{what} must be a finite pose (x [m], y [m], psi [rad]), got {p!r}")
    return arr


def _goals(goals: ArrayLike | Sequence[ArrayLike]) -> NDArray[np.float64]:
    arr = np.asarray(goals, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0 or not np.isfinite(arr).all():
        raise PlannerError(
            f"goals must be one pose (x, y, psi) or a sequence of them, got shape {arr.shape}"
        )
    return np.ascontiguousarray(arr)


def _window(start: NDArray, goals: NDArray, checker: FootprintChecker, cfg: SearchConfig):
    """Lower-left corner (x0, y0) and lattice size (nbx, nby) of the search window."""
    lo, n = _window_box(start, goals, checker, cfg)
    if n[0] * n[1] * cfg.heading_bins > 60_000_000:
        hi = lo + n * cfg.cell
        raise PlannerError(
            f"search window of {hi[0] - lo[0]:.0f} x {hi[1] - lo[1]:.0f} m is too large for "
            f"cell={cfg.cell} m; plan between nearer poses or use a coarser cell"
        )
    return lo, n


def _window_box(start: NDArray, goals: NDArray, checker: FootprintChecker, cfg: SearchConfig):
    """Lower-left corner and cells (nbx, nby) of the box ``cfg.window`` round start and goals,
    within the grid."""
    pts = np.vstack([start[None, :2], goals[:, :2]])
    xmin, xmax, ymin, ymax = checker.grid.extent
    lo = np.maximum(pts.min(axis=0) - cfg.window, (xmin, ymin))
    hi = np.minimum(pts.max(axis=0) + cfg.window, (xmax, ymax))
    return lo, np.maximum(np.ceil((hi - lo) / cfg.cell).astype(int), 1)


def _parameters(car: CarShape, cfg: SearchConfig, lo, n, use_field: bool):
    P = np.zeros(H.N_P)
    P[H.P_STEP], P[H.P_SAMPLE] = cfg.step, cfg.sample_step
    P[H.P_RADIUS] = car.min_radius
    P[H.P_KMAX] = 1.0 / car.min_radius
    P[H.P_REV], P[H.P_GEAR] = cfg.reverse_cost, cfg.gear_change_cost
    P[H.P_STEER], P[H.P_STEER_CHANGE] = cfg.steer_cost, cfg.steer_change_cost
    P[H.P_POS_TOL], P[H.P_HEAD_TOL] = cfg.pos_tol, cfg.heading_tol
    P[H.P_CELL], P[H.P_WX0], P[H.P_WY0] = cfg.cell, lo[0], lo[1]
    P[H.P_HW], P[H.P_ANALYTIC_DIST] = cfg.heuristic_weight, cfg.analytic_distance
    Q = np.zeros(H.N_Q, dtype=np.int64)
    Q[H.Q_NBX], Q[H.Q_NBY], Q[H.Q_NH] = n[0], n[1], cfg.heading_bins
    Q[H.Q_NSTEER], Q[H.Q_MAX_EXP] = cfg.steer_samples, cfg.max_expansions
    Q[H.Q_EXTRA], Q[H.Q_RS_TRIES] = cfg.extra_expansions, cfg.rs_tries
    Q[H.Q_USE_FIELD] = int(use_field)
    return P, Q


def _field_terms(field: Field | None, cost_to_go, goals: NDArray, checker: FootprintChecker):
    """Cost-to-go array, its grid (x0, y0, res) and each goal's distance from the field's goal."""
    if field is None:
        return np.full((1, 1), np.inf), np.array([0.0, 0.0, 1.0]), np.zeros(len(goals))
    if not isinstance(field, Field):
        raise PlannerError(f"field must be a planner.Field or None, got {type(field).__name__}")
    fc = field_cost_to_go(field) if cost_to_go is None else np.asarray(cost_to_go, dtype=float)
    if fc.shape != field.grid.shape:
        raise PlannerError(f"cost_to_go has shape {fc.shape}, the field's grid {field.grid.shape}")
    fgeo = np.array([*field.grid.origin, field.grid.resolution])
    goff = np.hypot(goals[:, 0] - field.goal[0], goals[:, 1] - field.goal[1])
    return np.ascontiguousarray(fc), fgeo, goff


def plan_manoeuvre(
    start: ArrayLike,
    goals: ArrayLike | Sequence[ArrayLike],
    checker: FootprintChecker,
    car: CarShape,
    config: SearchConfig | None = None,
    field: Field | None = None,
    *,
    cost_to_go: NDArray[np.float64] | None = None,
) -> Manoeuvre:
    """Plan a drivable manoeuvre from ``start`` to the cheapest reachable of ``goals``.

    Hybrid A* over rear-axle poses (x, y, psi) [m, m, rad], forward and reverse arcs at radii >=
    ``car.min_radius``, the car's rectangle checked by ``checker``, closed by a Reeds-Shepp
    expansion. Heuristic: the Reeds-Shepp distance, and with ``field`` also the field's
    cost-to-go (``cost_to_go``, precomputed by field_cost_to_go, saves that pass when planning
    often on one field). Where that finds nothing and the start or a goal is shut in a pocket
    the primitives cannot leave (``_shut_in``), the search runs again on ``FINER_LATTICES``.
    Raises NoPathError (start or every goal in collision, expansions exhausted, time or
    expansion limit) and PlannerError for bad input.
    """
    warm_up()
    t0 = time.perf_counter()
    cfg = config or SearchConfig()
    if not isinstance(checker, FootprintChecker):
        raise PlannerError(f"checker must be a FootprintChecker, got {type(checker).__name__}")
    s = _pose(start, "start")
    goal_arr = _goals(goals)
    if checker.collides(s)[0]:
        raise NoPathError(
            f"start ({s[0]:.2f}, {s[1]:.2f}, {s[2]:.2f}) is in collision: the car's rectangle "
            f"+ {checker.margin} m margin touches an obstacle; start from a free pose"
        )
    free_goals = ~checker.collides(goal_arr)
    if not free_goals.any():
        raise NoPathError(
            f"every goal is in collision ({len(goal_arr)} given): the car's rectangle + "
            f"{checker.margin} m margin touches an obstacle there; the bay is too tight or blocked"
        )
    use = goal_arr[free_goals]
    index = np.flatnonzero(free_goals)
    fc, fgeo, goff = _field_terms(field, cost_to_go, use, checker)
    fterms = (fc, fgeo)
    try:
        return _search(s, use, index, goff, fterms, checker, car, cfg, t0, field is not None)
    except NoPathError as exc:
        failed = exc
    # an end shut in a pocket the primitives cannot leave: the lattice is too coarse for the room
    if not (
        _shut_in(s, use[0], checker, car, cfg)
        or any(_shut_in(g, s, checker, car, cfg) for g in use)
    ):
        raise failed
    for finer in FINER_LATTICES:
        fine = replace(cfg, **finer)
        _lo, n = _window_box(s, use, checker, fine)
        if n[0] * n[1] * fine.heading_bins > MAX_LATTICE:
            continue
        try:
            return _search(s, use, index, goff, fterms, checker, car, fine, t0, field is not None)
        except NoPathError as exc:
            failed = exc
    raise failed


_NO_FIELD = (np.full((1, 1), np.inf), np.array([0.0, 0.0, 1.0]))  # no cost-to-go array
POCKET = 1000  # expansions: a search that exhausts its lattice within these is shut in


def _shut_in(a: NDArray, b: NDArray, checker, car, cfg: SearchConfig) -> bool:
    """Does a search from pose ``a`` (towards ``b``, unguided) exhaust its lattice within
    ``POCKET`` expansions? Then ``a`` stands in a pocket a few primitives wide: closer to
    obstacles than the primitives' length lets them turn (TPCAP Case20 starts 0.15 m from an
    obstacle; tests/planner/test_shut_in.py)."""
    probe = replace(cfg, max_expansions=POCKET, separate_goals=False)
    state = _setup(a, b[None], np.zeros(1), _NO_FIELD, checker, car, probe, False)
    while (status := _advance(state, checker, POCKET)) == H.RUNNING:
        pass
    return status == H.EXHAUSTED


def _search(s, use, index, goff, fterms, checker, car, cfg, t0, use_field) -> Manoeuvre:
    """The lattice search to the goals ``use`` (one search, or one per goal)."""
    if not cfg.separate_goals or len(use) == 1:
        state = _setup(s, use, goff, fterms, checker, car, cfg, use_field)
        _run(state, checker, cfg, t0)
        return state.result(index, checker, t0)
    return _each_goal(s, use, index, goff, fterms, checker, car, cfg, t0, use_field)


#: Finer lattices, coarse to fine, for a manoeuvre one of whose ends is shut in a pocket the
#: search's primitives cannot leave (a start closer to an obstacle than a primitive's length lets
#: it turn, a slot barely longer than the car): shorter primitives on smaller cells and heading
#: bins. The finest searches a smaller window; a lattice of more than ``MAX_LATTICE`` bins is
#: skipped.
FINER_LATTICES: tuple[dict[str, Any], ...] = (
    {"step": 0.3, "cell": 0.15, "heading_bins": 144},  # [m], [m]
    {"step": 0.1, "cell": 0.05, "heading_bins": 360, "window": 2.0},  # [m], [m], [m]
)
MAX_LATTICE = 40_000_000  # bins of a finer lattice (an int32 and a bool each)


def _each_goal(s, use, index, goff, fterms, checker, car, cfg, t0, use_field) -> Manoeuvre:
    """One search per goal, run side by side in turns; the cheapest manoeuvre wins.

    Once one search has found its manoeuvre, the others go on only for a cheaper one: they stop
    when their frontier is no cheaper (its cost is their bound) or after ``rival_factor`` times
    as many expansions more as the winner needed (at least ``extra_expansions``), so an
    impossible or dear goal costs a few times the easy one, not an exhaustive search.
    """
    states = {int(g): _setup(s, use[g : g + 1], goff[g : g + 1], fterms, checker, car, cfg,
                             use_field) for g in range(len(use))}  # fmt: skip
    active = sorted(states, key=lambda g: float(states[g].hf[0]))
    caps: dict[int, int] = {}
    best: Manoeuvre | None = None
    bound = np.inf
    errors: list[str] = []
    while active:
        for g in list(active):
            st = states[g]
            status = _advance(st, checker, _CHUNK // 2)
            if status == H.RUNNING and st.C[H.C_EXP] < caps.get(g, cfg.max_expansions + 1):
                continue
            active.remove(g)
            if st.inc_i[0] < 0:
                if status in (H.EXHAUSTED, H.LIMIT):
                    errors.append(f"goal {int(index[g])}: {_failure(st, status, cfg)}")
                continue
            bound = min(bound, float(st.inc_f[0]))  # search cost, before the shortcut
            m = st.result(index[g : g + 1], checker, t0)
            best = m if best is None or m.cost < best.cost else best
            for o in active:
                other = states[o]
                if other.inc_i[0] < 0:
                    other.inc_f[0] = min(other.inc_f[0], bound)
                more = max(cfg.rival_factor * int(st.C[H.C_EXP]), cfg.extra_expansions)
                more = int(min(more, cfg.max_expansions + 1))
                caps[o] = min(caps.get(o, cfg.max_expansions + 1), int(other.C[H.C_EXP]) + more)
        if active and _time_up(cfg, t0):
            if best is not None:
                break
            raise NoPathError(_time_message(cfg, sum(int(x.C[H.C_EXP]) for x in states.values())))
    if best is None:
        raise NoPathError("no manoeuvre to any goal; " + "; ".join(errors))
    total = sum(int(x.C[H.C_EXP]) for x in states.values())
    return replace(best, expansions=total, seconds=time.perf_counter() - t0)


def _setup(s, goals, goff, fterms, checker, car, cfg, use_field) -> _State:
    """The arrays of one search from ``s`` to ``goals``, its start node on the heap."""
    lo, n = _window(s, goals, checker, cfg)
    P, Q = _parameters(car, cfg, lo, n, use_field)
    return _State(cfg, n, s, goals, goff, fterms[0], fterms[1], P, Q)


def _advance(state: _State, checker: FootprintChecker, budget: int) -> int:
    """Up to ``budget`` expansions (growing the arrays when the search asks); its status."""
    search: Any = H.search_chunk
    while True:
        status = int(search(checker.occ, checker.edt, checker.geo, *state.arrays(), budget))
        if status != H.GROW:
            return status
        state.grow()


def _time_up(cfg: SearchConfig, t0: float) -> bool:
    return cfg.max_seconds is not None and time.perf_counter() - t0 > cfg.max_seconds


def _time_message(cfg: SearchConfig, expansions: int) -> str:
    return (
        f"time limit: no manoeuvre within max_seconds={cfg.max_seconds} s "
        f"({expansions} expansions); raise the limit or check the goal"
    )


def _failure(state: _State, status: int, cfg: SearchConfig) -> str:
    reason = "expansions exhausted" if status == H.EXHAUSTED else "expansion limit"
    return (
        f"{reason}: no manoeuvre found after {int(state.C[H.C_EXP])} expansions "
        f"(max_expansions={cfg.max_expansions}); the goal cannot be reached by this car "
        "within the search window, or needs a larger limit"
    )


def _run(state: _State, checker: FootprintChecker, cfg: SearchConfig, t0: float) -> None:
    """Run one search in chunks until it ends; NoPathError when nothing was found."""
    while True:
        status = _advance(state, checker, _CHUNK)
        if status != H.RUNNING:
            break
        if _time_up(cfg, t0):
            if state.inc_i[0] >= 0:
                return
            raise NoPathError(_time_message(cfg, int(state.C[H.C_EXP])))
    if state.inc_i[0] < 0:
        raise NoPathError(_failure(state, status, cfg))


class _State:
    """The search's arrays (nodes, heap, lattice, counters, best solution)."""

    def __init__(self, cfg, n, start, goals, goff, fc, fgeo, P, Q) -> None:
        cap = min(cfg.max_expansions * 2 * cfg.steer_samples + 1, 50_000)
        self.nf = np.zeros((cap, 4))
        self.ni = np.zeros((cap, 4), dtype=np.int64)
        self.hf = np.zeros(cap)
        self.hi = np.zeros(cap, dtype=np.int64)
        size = int(n[0] * n[1] * cfg.heading_bins)
        self.best = np.full(size, -1, dtype=np.int32)  # node per lattice bin
        self.closed = np.zeros(size, dtype=np.bool_)
        self.goals, self.goff, self.fc, self.fgeo, self.P, self.Q = goals, goff, fc, fgeo, P, Q
        self.shortcut = cfg.shortcut
        self.C = np.zeros(H.N_C, dtype=np.int64)
        self.inc_f = np.zeros(6)
        self.inc_f[0] = np.inf
        self.inc_i = np.array([-1, -1, -1], dtype=np.int64)
        b = H._bin(start[0], start[1], start[2], P, Q)
        self.nf[0, :3] = start
        self.ni[0] = (-1, 0, (cfg.steer_samples - 1) // 2, b)
        self.best[b] = 0
        self.C[H.C_NODES] = 1
        h = H.heuristic(start[0], start[1], start[2], goals, goff, fc, fgeo, P, Q)
        self.C[H.C_HEAP] = H._heap_push(self.hf, self.hi, 0, h, 0)

    def grow(self) -> None:
        """Double the node and heap arrays (the search asked for room)."""
        for name in ("nf", "ni", "hf", "hi"):
            old = getattr(self, name)
            new = np.zeros((2 * old.shape[0], *old.shape[1:]), dtype=old.dtype)
            new[: old.shape[0]] = old
            setattr(self, name, new)

    def arrays(self) -> tuple:
        """The arguments of hybrid_astar.search_chunk after the checker's three."""
        return (
            self.nf, self.ni, self.hf, self.hi, self.best, self.closed, self.goals, self.goff,
            self.fc, self.fgeo, self.P, self.Q, self.C, self.inc_f, self.inc_i,
        )  # fmt: skip

    def result(self, index: NDArray[np.int64], checker: FootprintChecker, t0: float) -> Manoeuvre:
        """The best solution traced back (and shortcut) into a Manoeuvre; ``index``: goal numbers
        as given, ``t0`` the planning start (perf_counter)."""
        poses, gear = H.trace(self.nf, self.ni, self.inc_f, self.inc_i, self.goals, self.P, self.Q)
        cost = float(self.inc_f[0])
        if self.shortcut:
            stride = max(1, round(self.P[H.P_STEP] / self.P[H.P_SAMPLE]))
            poses, gear, cost = shortcut(
                poses, gear, checker.occ, checker.edt, checker.geo, self.P, stride
            )
        cusps = np.flatnonzero(gear[2:] != gear[1:-1]) + 1 if len(gear) > 2 else np.zeros(0, int)
        length = float(np.hypot(*np.diff(poses[:, :2], axis=0).T).sum()) if len(poses) > 1 else 0.0
        return Manoeuvre(
            poses=poses,
            gear=gear,
            cusps=cusps.astype(np.int64),
            length=length,
            seconds=time.perf_counter() - t0,
            expansions=int(self.C[H.C_EXP]),
            goal_index=int(index[self.inc_i[1]]),
            cost=float(cost),
        )


def warm_up() -> None:
    """Compile the search's kernels (or load them from numba's cache) once per process.

    plan_manoeuvre calls it first, so that neither ``max_seconds`` nor ``Manoeuvre.seconds``
    counts compilation (about 20 s without a cache, a fraction of a second with one).
    """
    if _COMPILED["done"]:
        return
    occ = np.zeros((40, 60), dtype=bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    grid = OccupancyGrid(occupied=occ, resolution=0.25)
    car = CarShape()
    checker = FootprintChecker(grid, car, 0.1)
    checker.clearance(np.array([[4.0, 5.0, 0.0]]))
    _COMPILED["done"] = True  # before the plan below, which comes back here
    cfg = SearchConfig(max_seconds=None, window=3.0)
    fc = np.ones(grid.shape)
    pad = np.pad(np.zeros(grid.shape), 1)
    _descent_lengths(pad, pad > 0, pad > 0, np.zeros(0, dtype=np.int64), 0.1)
    state_goals = np.array([[9.0, 5.0, 0.5]])
    lo, n = _window(np.array([4.0, 5.0, 0.0]), state_goals, checker, cfg)
    P, Q = _parameters(car, cfg, lo, n, True)
    state = _State(cfg, n, np.array([4.0, 5.0, 0.0]), state_goals, np.zeros(1), fc,
                   np.array([0.0, 0.0, 0.25]), P, Q)  # fmt: skip
    _run(state, checker, cfg, time.perf_counter())
    state.result(np.zeros(1, dtype=np.int64), checker, time.perf_counter())


def approach_start(path: ArrayLike, distance: float = 12.0) -> tuple[float, float, float]:
    """The pose ``distance`` [m] of arc length before the end of ``path`` (k, 2) [m].

    Heading [rad] along the path there (the chord over about a metre round that point). Where the
    path is shorter than ``distance``, its first point.
    """
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2 or len(pts) < 2 or not np.isfinite(pts).all():
        raise PlannerError(f"path must be (k >= 2, 2) finite points [m], got shape {pts.shape}")
    if not (math.isfinite(distance) and distance >= 0):
        raise PlannerError(f"distance must be a finite arc length >= 0 [m], got {distance!r}")
    pts = pts[:, :2]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        raise PlannerError("path has zero length; give at least two distinct points")
    at = max(0.0, s[-1] - distance)
    x = float(np.interp(at, s, pts[:, 0]))
    y = float(np.interp(at, s, pts[:, 1]))
    a, b = max(0.0, at - 0.5), min(s[-1], at + 0.5)
    dx = np.interp(b, s, pts[:, 0]) - np.interp(a, s, pts[:, 0])
    dy = np.interp(b, s, pts[:, 1]) - np.interp(a, s, pts[:, 1])
    return x, y, float(math.atan2(dy, dx))
