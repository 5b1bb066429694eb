"""The busy car park as a curve: success, collisions, switches and time to the goal against
demand, for every policy.

Each level is a rate of movements per hour per 100 bays (arrivals, departures and cars driving
through in the shares of ``busy:SEED``) and of people on foot per hour. A lot of level L and
seed S is ``random:S``'s lot, occupancy, start and goal with the right-of-way rule of a busy
lot and demand L drawn from the busy generator's stream of S, so the levels differ in demand
alone. The lots are written as TOML into ``OUT/lots``, run with ``parkcosim``'s batch into
``OUT`` and summed up per level and policy in ``OUT/curve.csv``, ``OUT/curve.md`` and the
figure ``OUT/curve.png``.

    nice .venv/bin/python -m bench.busy_curve --seeds 0-9 --out out/curve --workers 2
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.runs.analysis import metrics_frame
from cosim.runs.batch import make_specs, run_batch
from sumo_net.arrivals import Demand
from sumo_net.demand import (
    BUSY_HORIZON,
    BUSY_RELEASE,
    BUSY_SHARES,
    BUSY_START,
    BUSY_STREAM,
    apply_demand,
)
from sumo_net.random_gen import random_scenario
from sumo_net.scenario import Scenario, save_scenario

# (movements per hour per 100 bays, people on foot per hour) of each level
LEVELS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (400.0, 200.0),
    (1200.0, 400.0),
    (2400.0, 800.0),
)
POLICIES = ("paper", "smooth", "replan")
# marker and line per policy: equal values stay visible where the lines lie on one another
STYLES = {"paper": ("o", "-"), "smooth": ("s", "--"), "replan": ("^", ":")}


def level_scenario(seed: int, movements: float, people: float) -> Scenario:
    """``random:seed`` with ``movements`` [1/h per 100 bays] and ``people`` [1/h] of demand."""
    base = random_scenario(seed)
    if base.lot is None:
        raise SystemExit(f"random:{seed} has no lot (a generator bug)")
    rate = movements * base.lot.n_bays / 100.0  # [1/h]
    a, d, t = (round(rate * share, 1) for share in BUSY_SHARES)
    rng = np.random.default_rng([seed, BUSY_STREAM])
    demand = Demand(
        arrivals=a,
        departures=d,
        through=t,
        pedestrians=people,
        horizon=BUSY_HORIZON,
        start=BUSY_START,
        seed=int(rng.integers(0, 2**31)),
        goal_neighbours=True,
    )
    name = f"level{int(movements)}_{seed}"
    lot = dataclasses.replace(base, name=name, source=name, release_held_after=BUSY_RELEASE)
    return apply_demand(lot, demand)


def write_lots(seeds: list[int], out: Path) -> list[str]:
    """The TOML files of every level and seed, written under ``out/lots``."""
    folder = out / "lots"
    folder.mkdir(parents=True, exist_ok=True)
    refs = []
    for movements, people in LEVELS:
        for seed in seeds:
            path = folder / f"level{int(movements)}_{seed}.toml"
            save_scenario(level_scenario(seed, movements, people), path)
            refs.append(str(path))
    return refs


def curve(frame: pd.DataFrame) -> pd.DataFrame:
    """Per level and policy: runs, success rate, collisions, mean switches per run, pooled
    switches per road user avoided, mean time to the goal [s] where reached."""
    frame = frame.assign(level=frame["run_id"].str.extract(r"^level(\d+)_")[0].astype(int))
    rows = []
    for (level, policy), g in frame.groupby(["level", "policy"], sort=True):
        users = pd.to_numeric(g.get("users_avoided"), errors="coerce")
        some = users > 0
        rows.append(
            {
                "movements_per_h_100_bays": level,
                "policy": policy,
                "runs": len(g),
                "success_rate": float((g["outcome"] == "reached_goal").mean()),
                "collisions": int((g["outcome"] == "collision").sum()),
                "timeouts": int((g["outcome"] == "timeout").sum()),
                "switches_per_run": float(g["switches"].mean()),
                "switches_per_user": float(g["switches"][some].sum() / users[some].sum())
                if some.any()
                else float("nan"),
                "time_to_goal_s": float(g["time_to_goal_s"].mean()),
            }
        )
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """``table`` as a Markdown table, numbers to two decimals."""
    cells = [[f"{v:.2f}" if isinstance(v, float) else str(v) for v in row] for row in table.values]
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join(lines) + "\n"


def plot(table: pd.DataFrame, path: Path) -> None:
    """Four panels against demand, one line per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("success_rate", "reached the goal (share)"),
        ("collisions", "collisions (runs)"),
        ("switches_per_run", "NN/FC switches per run"),
        ("time_to_goal_s", "time to the goal [s]"),
    )
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    for ax, (col, label) in zip(axes, panels, strict=True):
        for policy, g in table.groupby("policy", sort=True):
            marker, line = STYLES.get(str(policy), ("o", "-"))
            x = g["movements_per_h_100_bays"]
            ax.plot(x, g[col], marker=marker, linestyle=line, label=policy, alpha=0.8)
        ax.set_xlabel("movements per hour per 100 bays")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    """Write the lots, run them, write the table and the figure (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0-9", help="random seeds, FIRST-LAST (default 0-9)")
    ap.add_argument("--out", type=Path, default=Path("out/curve"))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    first, _, last = args.seeds.partition("-")
    seeds = list(range(int(first), int(last or first) + 1))
    refs = write_lots(seeds, args.out)
    run_batch(make_specs(refs, POLICIES), args.out, workers=args.workers)
    table = curve(metrics_frame(sorted((args.out / "runs").iterdir())))
    table.to_csv(args.out / "curve.csv", index=False)
    (args.out / "curve.md").write_text(markdown(table))
    plot(table, args.out / "curve.png")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
