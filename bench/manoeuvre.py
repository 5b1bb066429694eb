"""Benchmark of the bay manoeuvre planner on random scenarios: field heuristic vs none.

Run ``python bench/manoeuvre.py --seeds 0-49``. Per seed: the scenario from
``sumo_net.random_scenario``, its geometry without SUMO (``analytic_geometry``), the parked cars'
rectangles; the field solved as ``cosim`` does it (grid inflated by half the ego's width + the
safety margin, the goal bay's back edge closed, goal at the nose-in rear-axle target) and
descended from the ego start; the manoeuvre starts at ``approach_start(route, 12 m)`` and ends
nose-in or backed-in (the cheaper, ``park="any"``), on the grid of true obstacles.

Each manoeuvre is planned twice, side by side: with the field's cost-to-go in the heuristic and
with the Reeds-Shepp distance alone. Printed: per seed time and expansions of both, then median
and max of each, their ratios, and how many found a path. Numba compilation is done once before
timing (JIT warm-up excluded); the field solve and the cost-to-go pass are timed apart. Times are
the best of ``--repeat`` plans (default 3: the machine is shared); ``--margin`` is the clearance
round the car (default 0.1 m; 0.2 m does not fit the 45/60-degree bays, whose neighbours stand
0.13-0.17 m from a centred car); ``--fill`` takes every bay but the goal (a stress case).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sumo_net  # noqa: E402
from planner import (  # noqa: E402
    CarShape,
    FootprintChecker,
    NoPathError,
    SearchConfig,
    approach_start,
    field_cost_to_go,
    plan_manoeuvre,
    solve_field,
)

SAFETY = 0.15  # [m] field inflation beyond the half-width (cosim RunConfig.safety_margin)
BACK_WALL = 0.2  # [m] planner-only wall behind the goal bay (cosim.loop.BACK_WALL)
RESOLUTION = 0.1  # [m]
APPROACH = 12.0  # [m] arc length before the route's end where the manoeuvre starts


def parse_seeds(text: str) -> list[int]:
    """``"0-49"`` or ``"1,5,9"`` (or a mix) into a list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def bay_goals(bay, car: CarShape) -> np.ndarray:
    """Nose-in and backed-in rear-axle poses (2, 3) of ``car`` centred in ``bay``."""
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    c = np.asarray(bay.centre, dtype=float)
    nose = c - car.centre_offset * u
    back = c + car.centre_offset * u
    psi_b = math.atan2(-u[1], -u[0])
    return np.array([[nose[0], nose[1], bay.heading], [back[0], back[1], psi_b]])


def back_wall(bay) -> np.ndarray:
    """The planner-only wall rectangle (1, 4, 2) across the back edge of ``bay``."""
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    lat = np.array([-u[1], u[0]])
    back = 2.0 * np.asarray(bay.centre, dtype=float) - np.asarray(bay.entry, dtype=float)
    back = back + (BACK_WALL / 2) * u
    width = 2.0 * float(np.max(np.abs((bay.polygon - bay.centre) @ lat)))
    corners = [
        back - u * BACK_WALL / 2 - lat * width / 2,
        back + u * BACK_WALL / 2 - lat * width / 2,
    ]
    corners += [
        back + u * BACK_WALL / 2 + lat * width / 2,
        back - u * BACK_WALL / 2 + lat * width / 2,
    ]
    return np.array(corners)[None]


def setup(seed: int, car: CarShape, margin: float, fill: bool = False) -> dict:
    """Field, route, manoeuvre start, goals and checker of ``random:seed``.

    ``fill``: every bay but the goal taken (a stress case beyond what the generator draws).
    """
    sc = sumo_net.random_scenario(seed)
    geo = sumo_net.analytic_geometry(sc.lot)
    occupied = [b.id for b in geo.bays if b.id != sc.goal_bay] if fill else sc.occupied
    parked = sumo_net.parked_footprints(geo, occupied)
    bay = geo.bay(sc.goal_bay)
    goals = bay_goals(bay, car)
    obstacles = np.concatenate([parked, back_wall(bay)])
    inflated = sumo_net.occupancy_grid(geo, RESOLUTION, obstacles, car.width / 2 + SAFETY)
    t0 = time.perf_counter()
    fld = solve_field(inflated, goal=(float(goals[0, 0]), float(goals[0, 1])))
    t_field = time.perf_counter() - t0
    route = fld.descend((sc.ego_start.x, sc.ego_start.y))
    t0 = time.perf_counter()
    ctg = field_cost_to_go(fld)
    t_ctg = time.perf_counter() - t0
    true_grid = sumo_net.occupancy_grid(geo, RESOLUTION, parked, 0.0)
    checker = FootprintChecker(true_grid, car, margin)
    start = approach_start(route, APPROACH)
    return dict(
        seed=seed, field=fld, ctg=ctg, checker=checker, start=start, goals=goals,
        t_field=t_field, t_ctg=t_ctg, occupancy=len(occupied) / max(1, len(geo.bays) - 1),
    )  # fmt: skip


def plan(case: dict, car: CarShape, cfg: SearchConfig, with_field: bool, repeat: int = 1) -> dict:
    """Timed plan (best wall time of ``repeat``); time [s], expansions, found, goal, lengths."""
    kw = dict(field=case["field"], cost_to_go=case["ctg"]) if with_field else {}
    dt = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        try:
            m = plan_manoeuvre(case["start"], case["goals"], case["checker"], car, cfg, **kw)
        except NoPathError as exc:
            dt = min(dt, time.perf_counter() - t0)
            why = str(exc)[:70]
            return dict(t=dt, exp=-1, ok=False, goal=-1, length=0.0, rev=0.0, cusps=0, why=why)
        dt = min(dt, time.perf_counter() - t0)
    return dict(
        t=dt, exp=m.expansions, ok=True, goal=m.goal_index, length=m.length,
        rev=m.reverse_length, cusps=len(m.cusps), why="",
    )  # fmt: skip


def warm_up(car: CarShape, cfg: SearchConfig) -> None:
    """Compile every numba function once (excluded from the timings)."""
    case = setup(0, car, cfg.margin)
    plan(case, car, cfg, True)
    plan(case, car, cfg, False)


def stats(rows: list[dict], key: str) -> tuple[float, float, float]:
    """(median, max, mean) of ``key`` over the rows that found a path."""
    vals = np.array([r[key] for r in rows if r["ok"]], dtype=float)
    if len(vals) == 0:
        return math.nan, math.nan, math.nan
    return float(np.median(vals)), float(vals.max()), float(vals.mean())


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-49", help="e.g. 0-49 or 1,4,7")
    ap.add_argument("--max-seconds", type=float, default=5.0, help="per plan limit [s]")
    ap.add_argument("--margin", type=float, default=0.1, help="clearance round the car [m]")
    ap.add_argument("--repeat", type=int, default=3, help="best wall time of N plans")
    ap.add_argument("--fill", action="store_true", help="every bay but the goal taken")
    args = ap.parse_args(argv)
    car = CarShape()
    cfg = SearchConfig(max_seconds=args.max_seconds, margin=args.margin)
    warm_up(car, cfg)
    print(f"random:{args.seeds}{' (all bays but the goal taken)' if args.fill else ''}, "
          f"resolution {RESOLUTION} m, margin {cfg.margin} m, car {car.length} x {car.width} m, "
          f"R_min {car.min_radius:.2f} m; best of {args.repeat}; JIT warm-up excluded")  # fmt: skip
    print("| seed | occ | field [ms] | cost-to-go [ms] | field-h [ms] | exp | RS-only [ms] | exp "
          "| goal (f/r) | length [m] | reverse [m] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with_f, without = [], []
    for seed in parse_seeds(args.seeds):
        case = setup(seed, car, cfg.margin, args.fill)
        a = plan(case, car, cfg, True, args.repeat)
        b = plan(case, car, cfg, False, args.repeat)
        with_f.append(a)
        without.append(b)
        goal = {0: "nose", 1: "back", -1: "-"}
        print(
            f"| {seed} | {case['occupancy']:.2f} | {case['t_field'] * 1e3:.0f} "
            f"| {case['t_ctg'] * 1e3:.0f} | {a['t'] * 1e3:.1f} | {a['exp']} | {b['t'] * 1e3:.1f} "
            f"| {b['exp']} | {goal[a['goal']]}/{goal[b['goal']]} | {a['length']:.1f} "
            f"| {a['rev']:.1f} |" + (f" field: {a['why']}" if a["why"] else "")
            + (f" RS: {b['why']}" if b["why"] else "")
        )  # fmt: skip
        sys.stdout.flush()
    summarise(with_f, without)
    return 0


def summarise(with_f: list[dict], without: list[dict]) -> None:
    """Median / max of time and expansions for both heuristics, and their ratios."""
    n = len(with_f)
    print()
    print("| heuristic | found | median [ms] | max [ms] | mean [ms] | median exp | max exp |")
    print("|---|---|---|---|---|---|---|")
    res = {}
    for name, rows in (("field + RS", with_f), ("RS only", without)):
        tm, tx, ta = stats(rows, "t")
        em, ex, _ = stats(rows, "exp")
        res[name] = (tm, tx, em, ex)
        found = sum(r["ok"] for r in rows)
        print(f"| {name} | {found}/{n} | {tm * 1e3:.1f} | {tx * 1e3:.1f} | {ta * 1e3:.1f} "
              f"| {em:.0f} | {ex:.0f} |")  # fmt: skip
    (a, b) = res["field + RS"], res["RS only"]
    print(
        f"\nratio RS-only / field: median time {b[0] / a[0]:.2f}, max time {b[1] / a[1]:.2f}, "
        f"median expansions {b[2] / a[2]:.2f}, max expansions {b[3] / a[3]:.2f}"
    )
    both = [i for i in range(n) if with_f[i]["ok"] and without[i]["ok"]]
    if both:
        r = [without[i]["t"] / with_f[i]["t"] for i in both]
        print(f"per-seed time ratio RS-only / field (both found, {len(both)}): "
              f"median {np.median(r):.2f}")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
