"""Our manoeuvre search side by side with OMPL's planners on the twenty TPCAP cases.

Run ``python bench/ompl_compare.py`` (all twenty cases in ``/work/shared/tpcap``; ``--cases 1,7``
for some, ``--budget`` seconds per planner and case, default 5). Every planner gets the same
problem: the case's start and goal (rear-axle poses), the benchmark's vehicle with the steering
limit the co-simulation plans with (``--steer-share`` of its 0.75 rad lock, default 0.85, as
``RunConfig.plan_steer_share``; minimum radius of the rear axle R = wheelbase / tan(lock)), and
one collision check: our ``FootprintChecker`` on the 0.1 m grid of the case's true obstacles
(``--margin``, default 0.1 m, made smaller where start or goal leave less room, as
``cosim.drivers.plan.route_checker`` does). No SUMO run; the case's lot is built by netconvert
as the co-simulation builds it.

Planners:

- ``ours``: ``planner.plan_manoeuvre`` from start to goal alone (no harmonic field), our Hybrid
  A* with Reeds-Shepp expansion and shortcut, limited by the same wall-clock budget;
- ``route``: what ``parkcosim run`` plans for the case (``cosim.drivers.plan.make_plan``: the
  field, its route and the manoeuvres, on the ladder of margins and steering shares), timed whole;
- OMPL on its ``ReedsSheppStateSpace(R)`` (Reeds-Shepp steering between states, so every edge is
  drivable by the same car), our checker as its ``StateValidityChecker`` at every 0.05 m of an
  edge: ``RRTConnect`` (bidirectional, the usual first choice for feasibility; its path then
  shortened by OMPL's ``PathSimplifier``), ``RRTstar`` (the asymptotically optimal baseline, uses
  the whole budget) and ``BITstar`` (informed batch search, asymptotically optimal, usually the
  best of OMPL's optimal planners on path length for a given time). RRT* and BIT* minimise the
  Reeds-Shepp path length; their time is the budget they are given.

Printed per case and planner: success, planning time [s], path length [m], cusps (gear
changes), steering reversals (the sign of curvature flipping between two turns) and the
trajectory's duration [s] under the TPCAP limits (|v| <= 2.5 m/s, |a| <= 1 m/s^2, steering rate
<= 0.5 rad/s, a stop at each cusp; see ``duration``); then per OMPL planner its successes and
its medians beside ours over the cases both solved. ``--markdown`` prints the tables as
markdown; ``--seed`` is OMPL's seed (the sampling planners' results vary with it; our search has
no randomness, but a search cut by the clock on a busy machine can differ).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.config import RunConfig  # noqa: E402
from cosim.drivers.plan import car_shape, make_plan, route_checker  # noqa: E402
from cosim.world.sim import with_scenario_vehicle  # noqa: E402
from planner import (  # noqa: E402
    CarShape,
    FootprintChecker,
    NoPathError,
    SearchConfig,
    plan_manoeuvre,  # noqa: E402
)
from sumo_net import build, import_tpcap, occupancy_grid  # noqa: E402

CASES = Path("/work/shared/tpcap")
V_MAX = 2.5  # [m/s] TPCAP speed limit
A_MAX = 1.0  # [m/s^2] TPCAP acceleration limit
STEER_RATE = 0.5  # [rad/s] TPCAP steering-rate limit
EDGE_CHECK = 0.05  # [m] spacing of OMPL's state checks along an edge
SAMPLE = 0.05  # [m] spacing of the poses every path is measured on
TURNING = 0.02  # [1/m] |curvature| below this counts as straight (steering reversals)


@dataclass
class Result:
    """One planner on one case."""

    ok: bool
    seconds: float  # [s]
    length: float = math.nan  # [m]
    cusps: int = 0
    reversals: int = 0
    duration: float = math.nan  # [s]


def gears(poses: np.ndarray) -> np.ndarray:
    """Gear (+1/-1) of each step between consecutive poses (n-1,): the sign of the motion
    along the heading."""
    d = np.diff(poses[:, :2], axis=0)
    along = d[:, 0] * np.cos(poses[:-1, 2]) + d[:, 1] * np.sin(poses[:-1, 2])
    g = np.where(np.abs(along) > 1e-6, np.sign(along), 0).astype(int)
    for k in range(len(g)):  # a step that does not move keeps the gear it is in
        if g[k] == 0:
            g[k] = g[k - 1] if k else 1
    return g


def curvature(poses: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step lengths ds (n-1,) [m] and signed path curvature (n-1,) [1/m] of each step (as the
    front wheels are turned: the heading's change per metre driven, times the gear)."""
    ds = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    dpsi = (np.diff(poses[:, 2]) + math.pi) % (2 * math.pi) - math.pi
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(ds > 1e-9, dpsi / ds * g, 0.0)
    return ds, k


def count_cusps(g: np.ndarray) -> int:
    """Gear changes."""
    return int(np.count_nonzero(np.diff(g)))


def steering_reversals(poses: np.ndarray, g: np.ndarray) -> int:
    """Times the steering goes from one side to the other between turns (straights in between
    do not count as a side); in one gear or across a cusp alike."""
    _ds, k = curvature(poses, g)
    side = np.sign(k[np.abs(k) > TURNING])
    return int(np.count_nonzero(np.diff(side))) if len(side) > 1 else 0


def duration(poses: np.ndarray, g: np.ndarray, wheelbase: float) -> float:
    """Shortest time [s] to drive ``poses`` under the TPCAP limits: |v| <= V_MAX, |a| <= A_MAX,
    steering rate <= STEER_RATE, standing still at each cusp and at both ends.

    Per step, the speed is capped by V_MAX and by the steering rate: turning the wheels from
    the step's steering angle atan(wheelbase * curvature) to the next one's over its length ds
    at speed v takes ds / v >= |change| / STEER_RATE. A forward and a backward pass with A_MAX
    then give the fastest profile; each step takes 2 ds / (v_i + v_i+1)."""
    ds, k = curvature(poses, g)
    n = len(ds)
    if n == 0:
        return 0.0
    steer = np.arctan(wheelbase * k)
    change = np.abs(np.diff(steer, append=steer[-1]))
    cap = np.minimum(
        V_MAX, np.where(change > 1e-12, STEER_RATE * ds / np.maximum(change, 1e-12), V_MAX)
    )
    v = np.zeros(n + 1)  # speed at each pose
    lim = np.full(n + 1, V_MAX)
    lim[1:] = np.minimum(lim[1:], cap)
    lim[:-1] = np.minimum(lim[:-1], cap)
    stops = np.flatnonzero(np.diff(g)) + 1
    lim[[0, n, *stops]] = 0.0
    for i in range(1, n + 1):
        v[i] = min(lim[i], math.sqrt(v[i - 1] ** 2 + 2 * A_MAX * ds[i - 1]))
    for i in range(n - 1, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * A_MAX * ds[i]))
    mean = v[:-1] + v[1:]
    # a step that starts and ends at standstill (a jump of the steering between two stops)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(mean > 1e-12, 2 * ds / mean, 2 * np.sqrt(ds / A_MAX))
    turn_still = change[stops - 1].sum() / STEER_RATE if len(stops) else 0.0
    return float(t.sum() + turn_still)


def measure(
    poses: np.ndarray, wheelbase: float, gear: np.ndarray | None = None
) -> tuple[float, int, int, float]:
    """Length [m], cusps, steering reversals and TPCAP duration [s] of a path of poses; the gear
    of each step is ``gear`` (the planner's, (n,) arrival gears) or read from the motion."""
    g = gears(poses) if gear is None else np.asarray(gear[1:], dtype=int)
    length = float(np.hypot(*np.diff(poses[:, :2], axis=0).T).sum())
    return length, count_cusps(g), steering_reversals(poses, g), duration(poses, g, wheelbase)


def resample(poses: np.ndarray, gear: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses at most ``step`` [m] apart (straight-line interpolation of x, y; heading wrapped)
    and their arrival gears; a repeated pose (where two pieces of a route meet) is dropped."""
    out, g = [poses[:1]], [gear[:1]]
    for k in range(1, len(poses)):
        a, b = poses[k - 1], poses[k]
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        if d < 1e-9:
            continue
        m = max(1, math.ceil(d / step))
        t = np.arange(1, m + 1)[:, None] / m
        dpsi = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
        out.append(np.column_stack([a[:2] + t * (b[:2] - a[:2]), a[2] + t[:, 0] * dpsi]))
        g.append(np.full(m, gear[k]))
    return np.vstack(out), np.concatenate(g)


def ompl_plan(name: str, start, goal, checker: FootprintChecker, car: CarShape, budget: float):
    """Poses (k, 3) of OMPL planner ``name`` and its planning time [s], or (None, time)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)  # OMPL's progress lines would fill the tables
    space = ob.ReedsSheppStateSpace(car.min_radius)
    xmin, xmax, ymin, ymax = checker.grid.extent
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, xmin), bounds.setHigh(0, xmax), bounds.setLow(1, ymin), bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    pose = np.zeros((1, 3))

    def valid(state) -> bool:
        pose[0] = state.getX(), state.getY(), state.getYaw()
        return not bool(checker.collides(pose)[0])

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(EDGE_CHECK / space.getMaximumExtent())
    ss.setStartAndGoalStates(_state(space, start), _state(space, goal), 1e-3)
    ss.getProblemDefinition().setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = {"RRTConnect": og.RRTConnect, "RRTstar": og.RRTstar, "BITstar": og.BITstar}[name](si)
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    solved = ss.solve(budget)
    if not (solved and ss.haveExactSolutionPath()):
        return None, time.perf_counter() - t0
    if name == "RRTConnect":
        ss.simplifySolution(min(1.0, budget))
    seconds = time.perf_counter() - t0
    path = ss.getSolutionPath()
    path.interpolate(max(2, int(path.length() / SAMPLE) + 1))
    poses = np.array([[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()])
    return poses, seconds


def _state(space, p):
    """An OMPL state at pose ``p``, its yaw wrapped into OMPL's bounds [-pi, pi)."""
    s = space.allocState()
    yaw = (float(p[2]) + math.pi) % (2 * math.pi) - math.pi
    s.setX(float(p[0])), s.setY(float(p[1])), s.setYaw(yaw)
    return s


PLANNERS = ("route", "ours", "RRTConnect", "RRTstar", "BITstar")


def run_case(path: Path, args: argparse.Namespace, tmp: Path) -> dict[str, Result]:
    """Every planner on one case."""
    scenario = import_tpcap(path)
    config = with_scenario_vehicle(RunConfig(), scenario)
    geometry = build(scenario, tmp / path.stem).geometry
    start = np.array([scenario.ego_start.x, scenario.ego_start.y, scenario.ego_start.psi])
    goal = np.array([scenario.goal.x, scenario.goal.y, scenario.goal.psi])
    wheelbase = config.vehicle.wheelbase
    out: dict[str, Result] = {}

    t0 = time.perf_counter()
    plan = make_plan(geometry, scenario, np.zeros((0, 4, 2)), config)
    seconds = time.perf_counter() - t0
    if plan.route is None:
        out["route"] = Result(False, seconds)
    else:
        poses, gear = resample(plan.route.poses, plan.route.gear, SAMPLE)
        out["route"] = Result(True, seconds, *measure(poses, wheelbase, gear))

    obstacles = occupancy_grid(
        geometry, config.resolution, obstacles=np.zeros((0, 4, 2)), inflation=0.0
    )
    car = car_shape(config, args.steer_share)
    checker = route_checker(obstacles, car, goal[None], tuple(start), args.margin)
    cfg = SearchConfig(margin=checker.margin, max_seconds=args.budget)
    t0 = time.perf_counter()
    try:
        m = plan_manoeuvre(start, goal, checker, car, cfg)
        poses, gear = resample(m.poses, m.gear, SAMPLE)
        out["ours"] = Result(True, m.seconds, *measure(poses, wheelbase, gear))
    except NoPathError as exc:
        out["ours"] = Result(False, time.perf_counter() - t0)
        print(f"Case{path.stem[4:]} ours: {exc}", file=sys.stderr)
    for name in PLANNERS[2:]:
        poses, seconds = ompl_plan(name, start, goal, checker, car, args.budget)
        if poses is None:
            out[name] = Result(False, seconds)
        else:
            out[name] = Result(True, seconds, *measure(poses, wheelbase))
    return out


def _row(case: str, name: str, r: Result) -> list[str]:
    if not r.ok:
        return [case, name, "no", f"{r.seconds:.2f}", "", "", "", ""]
    return [case, name, "yes", f"{r.seconds:.2f}", f"{r.length:.1f}", str(r.cusps),
            str(r.reversals), f"{r.duration:.1f}"]  # fmt: skip


HEAD = ["case", "planner", "found", "time [s]", "length [m]", "cusps", "steer rev.", "duration [s]"]


def _medians(rs: list[Result]) -> list[str]:
    """Medians of time, length, cusps, steering reversals and duration over ``rs``."""
    if not rs:
        return ["", "", "", "", ""]
    med = [statistics.median(getattr(r, f) for r in rs)
           for f in ("seconds", "length", "cusps", "reversals", "duration")]  # fmt: skip
    return [f"{med[0]:.2f}", f"{med[1]:.1f}", f"{med[2]:.1f}", f"{med[3]:.1f}", f"{med[4]:.1f}"]


def print_table(rows: list[list[str]], markdown: bool, head: list[str] | None = None) -> None:
    """Rows as aligned text or as a markdown table (columns ``head``, default HEAD)."""
    head = head or HEAD
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "|".join("---" for _ in head) + "|")
        for r in rows:
            print("| " + " | ".join(r) + " |")
        return
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    for r in [head, *rows]:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and print its tables."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", default="1-20", help="case numbers, e.g. 1-20 or 1,7,20")
    p.add_argument("--budget", type=float, default=5.0, help="seconds per planner and case")
    p.add_argument("--margin", type=float, default=0.1, help="clearance round the car [m]")
    p.add_argument("--steer-share", type=float, default=1.0, help="share of the 0.75 rad lock")
    p.add_argument("--seed", type=int, default=1, help="OMPL's random seed (> 0)")
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args(argv)
    from ompl import util as ou

    ou.RNG.setSeed(args.seed)  # before OMPL makes its first generator: runs repeat
    numbers: list[int] = []
    for part in args.cases.split(","):
        a, _, b = part.partition("-")
        numbers += list(range(int(a), int(b or a) + 1))
    results: dict[int, dict[str, Result]] = {}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in numbers:
            results[n] = run_case(CASES / f"Case{n}.csv", args, Path(tmp))
            for name, r in results[n].items():
                rows.append(_row(str(n), name, r))
                if not args.markdown:
                    print("  ".join(rows[-1]), flush=True)
    print()
    print_table(rows, args.markdown)
    print()
    head = ["planner", "found", "both found", "time [s]", "length [m]", "cusps", "steer rev.",
            "duration [s]"]  # fmt: skip
    summary = []
    for name in PLANNERS[2:]:
        both = [n for n in numbers if results[n][name].ok and results[n]["ours"].ok]
        for who in ("ours", name):
            ok = sum(results[n][who].ok for n in numbers)
            label = f"{who} (vs {name})" if who == "ours" else who
            meds = _medians([results[n][who] for n in both])
            summary.append([label, f"{ok}/{len(numbers)}", str(len(both)), *meds])
    for name in PLANNERS[:2]:
        ok = [results[n][name] for n in numbers if results[n][name].ok]
        summary.append([f"{name} (all it found)", f"{len(ok)}/{len(numbers)}", "", *_medians(ok)])
    print("medians: each OMPL planner beside ours over the cases both found")
    print_table(summary, args.markdown, head)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
