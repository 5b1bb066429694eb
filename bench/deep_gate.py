"""Where banding pays: banded against unbanded solves by the coarse estimate's maximum.

``planner.bandpeel.solve_banded`` bands a large field only where the coarse estimate of
W = -log V reaches ``bandpeel.DEEP``; below that it solves unbanded (``solvers.solve_peeled``
with compiled V solves). Banding pays where the unbanded solve has to peel and costs where it
needs none, and the estimate does not tell the two apart. This bench measures it on many lots:
per lot of ``planner.synthetic.car_park`` at 0.1 m (1000 x 600) it prints the estimate's
maximum, whether the unbanded solve peeled, and where the estimate lies in ``--timed`` both
solves side by side (best of ``--repeat``); then per band of estimates how many lots peeled and
the time ranges, and for each threshold the summed and the slowest time of the timed lots.

``python bench/deep_gate.py 0.35:0-19 0.5:0-19 0.6:0-19 0.7:0-19 0.7:100-129 0.75:100-129
0.8:0-9`` (occupancy:first-last seed) is the run that chose ``DEEP``.
"""

from __future__ import annotations

import argparse
import math
import sys
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.planner import copy_bandwidth, side_by_side  # noqa: E402
from planner import bandpeel as B  # noqa: E402
from planner import fastsolve as F  # noqa: E402
from planner import solvers as S  # noqa: E402
from planner.field import dirichlet_problem  # noqa: E402
from planner.synthetic import car_park  # noqa: E402

TOL = 1e-13  # the default's tolerance on V (planner.field)
MAX_ITER = 200  # and its iteration cap


def peels(problem: S.Problem) -> bool:
    """Whether the unbanded solve of ``problem`` needs peeling rounds."""
    called = []
    peel = S.peel

    def counting(*args, **kwargs):  # type: ignore[no-untyped-def]
        called.append(1)
        return peel(*args, **kwargs)

    S.peel = counting
    try:
        S.solve_peeled(problem, TOL, MAX_ITER, pcg=F.mg_pcg_fast)
    finally:
        S.peel = peel
    return bool(called)


def measure(occupancy: float, seed: int, timed: tuple[float, float], repeat: int) -> dict:
    """One lot: estimate maximum, peeling, and (estimate within ``timed``) both times [ms]."""
    lot = car_park(0.1, np.random.default_rng(seed), occupancy=occupancy)
    problem, _, _ = dirichlet_problem(lot.grid, lot.grid.world_to_cell(*lot.goal))
    factor = B.factor_for(lot.grid.resolution)
    est = float(B.coarse_estimate(problem, factor, TOL)[problem.unknown].max())
    row = {"occupancy": occupancy, "seed": seed, "estimate": est, "peels": peels(problem)}
    row["banded_ms"] = row["unbanded_ms"] = math.nan
    if timed[0] <= est < timed[1]:
        res = side_by_side(
            {
                "banded": partial(B.solve_banded, problem, TOL, MAX_ITER, factor=factor, deep=0.0),
                "unbanded": partial(S.solve_peeled, problem, TOL, MAX_ITER, pcg=F.mg_pcg_fast),
            },
            repeat,
        )
        row["banded_ms"] = 1e3 * res["banded"][1]
        row["unbanded_ms"] = 1e3 * res["unbanded"][1]
    return row


def _span(values: list[float]) -> str:
    v = [x for x in values if not math.isnan(x)]
    return f"{min(v):.0f}-{max(v):.0f}" if v else "-"


def report(rows: list[dict], timed: tuple[float, float], thresholds: list[float]) -> None:
    """Per band of estimates: lots, how many peeled, times; per threshold: sum and worst."""
    print(
        "\n| estimate | lots | peeled | peeled: banded / unbanded [ms] "
        "| not: banded / unbanded [ms] |"
    )
    print("|---|---|---|---|---|")
    edges = [-math.inf, *np.arange(timed[0], timed[1] + 1e-9, 5.0), math.inf]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = [r for r in rows if lo <= r["estimate"] < hi]
        if not sel:
            continue
        yes = [r for r in sel if r["peels"]]
        no = [r for r in sel if not r["peels"]]
        print(
            f"| [{lo:.0f}, {hi:.0f}) | {len(sel)} | {len(yes)} "
            f"| {_span([r['banded_ms'] for r in yes])} / {_span([r['unbanded_ms'] for r in yes])} "
            f"| {_span([r['banded_ms'] for r in no])} / {_span([r['unbanded_ms'] for r in no])} |"
        )
    timed_rows = [r for r in rows if not math.isnan(r["banded_ms"])]
    print(f"\n{len(timed_rows)} timed lots (estimate in [{timed[0]:.0f}, {timed[1]:.0f}))")
    print("| DEEP | summed time [s] | slowest lot [ms] |")
    print("|---|---|---|")
    for th in thresholds:
        t = [r["banded_ms"] if r["estimate"] >= th else r["unbanded_ms"] for r in timed_rows]
        mark = " (default)" if th == B.DEEP else ""
        print(f"| {th:.0f}{mark} | {sum(t) / 1e3:.2f} | {max(t, default=math.nan):.0f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="+", help="occupancy:first-last seed, e.g. 0.7:0-19")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for the timed lots")
    ap.add_argument("--timed", type=float, nargs=2, default=(40.0, 65.0), help="estimate range")
    ap.add_argument("--thresholds", type=float, nargs="+", default=[40, 45, 50, 55, 60, 65])
    args = ap.parse_args(argv)
    timed = (float(args.timed[0]), float(args.timed[1]))
    print(f"memory copy bandwidth before: {copy_bandwidth():.1f} GB/s")
    rows = []
    for spec in args.sets:
        occ, seeds = spec.split(":")
        first, last = (int(x) for x in seeds.split("-"))
        for seed in range(first, last + 1):
            row = measure(float(occ), seed, timed, args.repeat)
            rows.append(row)
            print(
                f"{row['occupancy']:.2f} seed {seed}: estimate {row['estimate']:.1f}, "
                f"peels {row['peels']}, banded {row['banded_ms']:.0f} ms, "
                f"unbanded {row['unbanded_ms']:.0f} ms",
                flush=True,
            )
    report(rows, timed, [float(t) for t in args.thresholds])
    print(f"\nmemory copy bandwidth after: {copy_bandwidth():.1f} GB/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
