"""The dense table on two lot families side by side, and where the default's time goes.

Run ``python bench/dense_families.py`` (``--seeds FIRST-LAST``, ``--occupancies``, ``--repeat``,
``--size``; ``--profile`` adds the breakdown). Families: ``bench`` is
:func:`planner.synthetic.car_park` (the lots of ``bench/planner.py --dense-seeds``), ``walled``
is :func:`bench.walled_lot.walled_lot` (walls, kerbs with pillars between back-to-back rows,
2.6 m pitch, cars of mixed sizes off-centre). Per family and occupancy, best of ``--repeat`` per
lot: the default (``multigrid-log``: banded peeling) and the unbanded peeling it falls back to
(``multigrid-log-peeled``, the default before banding) in the same run, mean and slowest lot,
their ratio, and the lowest share of free cells from which steepest descent reaches the goal.

``--profile`` times, for the default on every lot, the coarse estimate, the banded rounds, the
strict-descent check and the unbanded peeling (the fallback, or the whole solve where the lot is
not banded), and every compiled V-cycle/CG solve (``planner._mgpcg.solve``) apart: a banded
region's or an unbanded peeling round's, its box, iterations and time, by wrapping those
functions (the values are untouched).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from functools import partial
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from bench.walled_lot import walled_lot  # noqa: E402
from planner import _kernels as K  # noqa: E402
from planner import _mgpcg as M  # noqa: E402
from planner import bandpeel as B  # noqa: E402
from planner import descent_success, solve_field  # noqa: E402
from planner import solvers as S  # noqa: E402
from planner.synthetic import car_park  # noqa: E402

FAMILIES = {"bench": car_park, "walled": walled_lot}
SIZES = {"400x240": 0.25, "1000x600": 0.1}  # [m] cell size per grid
DEFAULT, BASELINE = "multigrid-log", "multigrid-log-peeled"


def best_of(fn: Any, repeat: int) -> tuple[Any, float]:
    """(result, best wall time [s]) of ``repeat`` calls."""
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


class Profile:
    """Time spent in the default's parts, by wrapping them (module docstring)."""

    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        # one row per compiled V-cycle/CG solve: box cells, iterations, time [s], where
        # ("band": a banded region, "peel": a round of the unbanded peeling)
        self.solves: list[tuple[int, int, float, str]] = []
        self._where = "peel"
        self._orig: list[tuple[Any, str, Any]] = []

    def wrap(self, owner: Any, name: str, key: str) -> None:
        fn = getattr(owner, name)
        self._orig.append((owner, name, fn))

        def timed(*a: Any, **k: Any) -> Any:
            outer, t = self._where, time.perf_counter()
            if key == "banded rounds":
                self._where = "band"
            try:
                out = fn(*a, **k)
            finally:
                self._where = outer
            dt = time.perf_counter() - t
            self.t[key] += dt
            if key == "solve":
                self.solves.append((int(a[0].size), int(out[0]), dt, self._where))
            return out

        setattr(owner, name, timed)

    def __enter__(self) -> Profile:
        self.wrap(B, "coarse_estimate", "coarse estimate")
        self.wrap(B._Rounds, "run", "banded rounds")
        self.wrap(M, "solve", "solve")
        self.wrap(K, "descent_defects", "strict-descent check")
        self.wrap(S, "solve_peeled", "unbanded peeling")
        return self

    def __exit__(self, *exc: object) -> None:
        for owner, name, fn in reversed(self._orig):
            setattr(owner, name, fn)

    def row(self, lots: int) -> str:
        """Mean per lot [ms] of each part; the solves of the banded regions and of the
        unbanded peeling rounds: count, time, and the largest one's cells, iterations, time."""
        cells = [f"{1e3 * self.t[k] / lots:.0f}" for k in PARTS]
        for where in ("band", "peel"):
            mine = [r for r in self.solves if r[3] == where]
            big = max(mine, key=lambda r: r[2]) if mine else (0, 0, 0.0, where)
            cells += [
                f"{len(mine) / lots:.1f}",
                f"{1e3 * sum(r[2] for r in mine) / lots:.0f}",
                f"{big[0]} / {big[1]} / {1e3 * big[2]:.0f}",
            ]
        return " | ".join(cells)


PARTS = ("coarse estimate", "banded rounds", "strict-descent check", "unbanded peeling")
HEAD = (
    "coarse estimate [ms] | banded rounds [ms] | strict-descent check [ms] | unbanded peeling "
    "[ms] | band solves per lot | their time [ms] | slowest: cells / its / ms | peeling rounds "
    "per lot | their time [ms] | slowest: cells / its / ms"
)


def parse_seeds(text: str) -> range:
    a, _, b = text.partition("-")
    return range(int(a), int(b or a) + 1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--occupancies", default="0.7,0.9")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--size", choices=list(SIZES), default="1000x600")
    ap.add_argument("--families", default="bench,walled")
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds)
    res = SIZES[a.size]
    print(f"{a.size} cells ({res} m), seeds {a.seeds}, best of {a.repeat} per lot")
    print(
        f"| family | bays taken | {DEFAULT} mean [ms] | slowest [ms] (seed) | {BASELINE} mean [ms] "
        "| slowest [ms] | mean ratio baseline / default | lowest descent success |"
    )
    print("|---|---|---|---|---|---|---|---|")
    profiles = {}
    for fam in a.families.split(","):
        make = FAMILIES[fam]
        for occ in (float(x) for x in a.occupancies.split(",")):
            t_new, t_old, ok = [], [], 1.0
            prof = Profile()
            for seed in seeds:
                lot = make(res, np.random.default_rng(seed), occupancy=occ)
                solve = partial(solve_field, lot.grid, lot.goal)
                field, t = best_of(partial(solve, method=DEFAULT), a.repeat)
                _, t0 = best_of(partial(solve, method=BASELINE), a.repeat)
                if a.profile:
                    with prof:
                        solve(method=DEFAULT)
                t_new.append(t)
                t_old.append(t0)
                ok = min(ok, float(descent_success(field)[field.reachable].mean()))
            k = int(np.argmax(t_new))
            print(
                f"| {fam} | {occ:.0%} | {1e3 * np.mean(t_new):.0f} | {1e3 * t_new[k]:.0f} "
                f"({seeds[k]}) | {1e3 * np.mean(t_old):.0f} | {1e3 * max(t_old):.0f} "
                f"| {np.mean(t_old) / np.mean(t_new):.2f} | {ok:.4%} |"
            )
            sys.stdout.flush()
            profiles[(fam, occ)] = prof
    if not a.profile:
        return
    lots = len(seeds)
    print("\n## where the default's time goes (one profiled solve per lot, mean per lot)")
    print("| family | bays taken | " + HEAD + " |")
    print("|---|---|" + "---|" * HEAD.count("|") + "---|")
    for (fam, occ), p in profiles.items():
        print(f"| {fam} | {occ:.0%} | {p.row(lots)} |")


if __name__ == "__main__":
    main()
