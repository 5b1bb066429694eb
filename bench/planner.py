"""Benchmark of the harmonic field solvers on the synthetic 100 x 60 m car park and a maze.

Run ``python bench/planner.py`` (full: 200x120 ... 2000x1200) or ``python bench/planner.py
--quick`` (200x120 and 400x240). Prints, per grid and method: wall time (best of --repeat), its
ratio to the paper's Gauss-Seidel measured in the same run, iterations, the share of free cells from
which steepest descent reaches the goal, and the max-abs error of V = 1 - U against the sparse
direct solve. Slow methods are skipped where their predicted time exceeds --limit seconds.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import METHODS, Field, descent_success, solve_field  # noqa: E402
from planner.synthetic import car_park, maze  # noqa: E402

HEADER = (
    "| method | time [s] | GS time / time | iterations | descent success | max-abs err vs direct |"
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
        print("|---|---|---|---|---|---|")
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
                    print(f"| {method} | {why} | | | | |")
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
        for method, (field, t) in results.items():
            share = float(descent_success(field)[field.reachable].mean())
            err = float(np.abs(field_v(field) - ref).max()) if ref is not None else float("nan")
            ratio = gs_t / t if gs_t else float("nan")
            r_txt = f"{ratio:.3g}x" if gs_t else "n/a (paper's GS not run)"
            its = field.iterations
            print(f"| {method} | {t:.3f} | {r_txt} | {its} | {share:.4%} | {err:.1e} |")
            rows.append(
                {
                    "grid": size,
                    "method": method,
                    "seconds": t,
                    "gs_ratio": ratio,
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
    args = ap.parse_args(argv)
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
