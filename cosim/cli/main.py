"""The ``parkcosim`` command line: plan, run, train-nn (and analyze, compare, batch).

Every error a user can cause is one of our exception types; ``main`` prints its message without a
traceback and returns exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

import numpy as np

from control import ControlError
from cosim.cli import batch as cli_batch
from cosim.config import POLICIES
from cosim.errors import CosimError
from cosim.world.adapter import check_display
from planner import PlannerError
from sumo_net import NetBuildError, ScenarioError

USER_ERRORS: tuple[type[Exception], ...] = (
    CosimError,
    ScenarioError,
    NetBuildError,
    PlannerError,
    ControlError,
)


def _plan(args: argparse.Namespace) -> int:
    from cosim.config import RunConfig
    from cosim.drivers.plan import make_plan
    from cosim.runs import plots
    from cosim.runs.jsonfile import dumps, write_json
    from cosim.runs.result import ensure_writable
    from sumo_net import build, parked_footprints, resolve_scenario

    out = Path(args.out)
    ensure_writable(out, args.force)
    scenario = resolve_scenario(args.scenario)
    config = RunConfig(resolution=args.resolution, planner_method=args.method)
    out.mkdir(parents=True, exist_ok=True)
    geometry = build(scenario, out / "sumo").geometry
    parked = parked_footprints(geometry, scenario.occupied)
    plan = make_plan(geometry, scenario, parked, config)
    grid, field, path, marks = plan.grid, plan.field, plan.path, plan.marks
    start = (scenario.ego_start.x, scenario.ego_start.y)
    goal = (float(plan.goals[0, 0]), float(plan.goals[0, 1]))
    figures = plots.plan_figures(
        out / "figures",
        geometry=geometry,
        parked=parked,
        grid=grid,
        field=field,
        path=path,
        marks=marks,
        field_path=plan.field_path,
        start=start,
        goal=goal,
        goal_bay=scenario.goal_bay,
    )
    info = {
        "scenario": scenario.name,
        "grid_shape": list(grid.shape),
        "resolution_m": args.resolution,
        "method": field.method,
        "iterations": int(field.iterations),
        "seconds": float(field.seconds),
        "path_length_m": float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
        "marks": len(marks),
        "field_path_length_m": float(
            np.linalg.norm(np.diff(plan.field_path, axis=0), axis=1).sum()
        ),
        "planner_total_seconds": plan.seconds,  # field + descent + route + manoeuvres
        **plan.summary(),
        "no_path": plan.failure,
        "figures": [str(p.relative_to(out)) for p in figures],
    }
    write_json(out / "plan.json", info)  # strict JSON: null for inf/nan
    np.savez(out / "plan.npz", path=path, marks=marks)
    print(dumps(info), end="")
    return 0


def _import_tpcap(args: argparse.Namespace) -> int:
    from sumo_net import import_tpcap, save_scenario

    out = Path(args.out)
    if out.exists() and not args.force:
        raise CosimError(f"{out} exists: choose another --out, or pass --force to replace it")
    scenario = import_tpcap(args.case)
    save_scenario(scenario, out)
    print(
        f"{args.case} → {out}: {len(scenario.obstacles)} obstacles, start "
        f"({scenario.ego_start.x:.2f}, {scenario.ego_start.y:.2f}) m, "
        f"run it with 'parkcosim run {out} --out DIR'"
    )
    return 0


def _run(args: argparse.Namespace) -> int:
    from cosim.config import RunConfig
    from cosim.runs.result import ensure_writable, simulate, write_run

    if args.gui:
        check_display()  # before anything is written: sumo-gui without a display never connects
    out = Path(args.out)
    ensure_writable(out, args.force)
    config = RunConfig(
        seed=args.seed,
        policy=args.policy,
        tracker=args.tracker,
        resolution=args.resolution,
        planner_method=args.method,
        gui=args.gui,
    )
    result = simulate(args.scenario, config)
    write_run(result, out, force=args.force, figures=not args.no_figures)
    s = result.summary
    print(
        f"{s['scenario']} seed {s['seed']} policy {s['policy']}: {s['outcome']} after "
        f"{s['sim_time_s']:.1f} s simulated ({s['wall_time_s']:.2f} s wall), "
        f"final position error {s['final_position_error_m']:.2f} m, {s['switches']} switches, "
        f"{s['fc_steps']} FC steps, min clearance {s['min_clearance_m']:.2f} m → {out}"
    )
    return 0


def _train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from control.train import TrainConfig, format_table, train
    from cosim.runs import plots

    out = Path(args.out)
    config = TrainConfig()
    if args.rounds is not None:
        config = replace(config, rounds=args.rounds)
    if args.paths is not None:
        config = replace(config, n_paths=args.paths)
    out.parent.mkdir(parents=True, exist_ok=True)
    result = train(config, seed=args.seed, out=out, progress=not args.quiet)
    curve = Path(args.loss_curve) if args.loss_curve else out.with_suffix(".loss.png")
    plots.loss_curve(list(result.losses), curve)
    print(f"trained in {result.seconds:.1f} s on {result.n_samples} samples")
    print(f"weights → {result.weights}; loss curve → {curve}")
    print(format_table(result.metrics))
    return 0


def _figures(args: argparse.Namespace) -> int:
    from cosim.runs.result import draw_figures

    for run_dir in args.run_dirs:
        for path in draw_figures(Path(run_dir)):
            print(path)
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with our error format: ``parkcosim: error: ...`` on stderr, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"parkcosim: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = _Parser(
        prog="parkcosim",
        description="SUMO co-simulation of car-park navigation (harmonic potential field, "
        "NN tracker, Mamdani fuzzy avoider).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("plan", help="plan a path with the harmonic potential field, draw figures")
    p.add_argument("scenario", help="e1, e2, random:SEED or a scenario .toml file")
    p.add_argument("--out", required=True, help="output folder (must be empty unless --force)")
    p.add_argument("--resolution", type=float, default=0.1, help="grid cell size [m]")
    p.add_argument("--method", default=None, help="field solver (default: the planner's)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out")
    p.set_defaults(func=_plan)

    p = sub.add_parser("run", help="co-simulate one scenario in SUMO")
    p.add_argument("scenario", help="e1, e2, random:SEED or a scenario .toml file")
    p.add_argument("--out", required=True, help="run folder (must be empty unless --force)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy", default="smooth", choices=POLICIES)
    p.add_argument("--tracker", default="nn", choices=("nn", "pure-pursuit"))
    p.add_argument("--resolution", type=float, default=0.1, help="planner grid cell [m]")
    p.add_argument("--method", default=None, help="field solver (default: the planner's)")
    p.add_argument("--gui", action="store_true", help="watch in sumo-gui (through traci)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out")
    p.set_defaults(func=_run)

    p = sub.add_parser("import-tpcap", help="write a scenario TOML from a TPCAP benchmark case")
    p.add_argument("case", metavar="CASE.csv", help="a TPCAP case file")
    p.add_argument("--out", required=True, help="the scenario file to write (.toml)")
    p.add_argument("--force", action="store_true", help="replace an existing --out")
    p.set_defaults(func=_import_tpcap)

    p = sub.add_parser("figures", help="redraw the figures of run folders (e.g. batch runs)")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="folders written by 'run'")
    p.set_defaults(func=_figures)

    p = sub.add_parser("train-nn", help="train the NN tracker reproducibly (CPU, minutes)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="tracker.pt", help="weights file to write (.pt, + .json)")
    p.add_argument("--rounds", type=int, default=None, help="DAgger rounds (default: config)")
    p.add_argument("--paths", type=int, default=None, help="training paths per round")
    p.add_argument("--loss-curve", default=None, help="PNG of the loss (default: beside --out)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)

    cli_batch.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``parkcosim`` and ``python -m cosim``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result: int | None = args.func(args)  # every subcommand returns its exit code
    except USER_ERRORS as exc:
        print(f"parkcosim: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or folder the user named that cannot be read or written
        print(f"parkcosim: error: {exc}; check the path and its permissions", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("parkcosim: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
