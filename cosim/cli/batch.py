"""``parkcosim analyze``, ``compare`` and ``batch``: metrics of runs, every policy side by side,
and resumable batch runs. :func:`register` adds them to the ``parkcosim`` parser."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any, TypeVar

import pandas as pd

from cosim.config import POLICIES
from cosim.errors import CosimError

#: metrics shown by ``compare`` (the chattering ones first)
COMPARE_METRICS: tuple[str, ...] = (
    "switches",
    "mode_changes",
    "spurious_switches",
    "fc_fraction",
    "dwell_min_NN_s",
    "dwell_min_FC_s",
    "dwell_min_blend_s",
    "steer_tv_rad",
    "accel_tv_mps2",
    "steer_max_jump_rad",
    "accel_max_jump_mps2",
    "steer_switch_jump_rad",
    "accel_switch_jump_mps2",
    "jerk_rms_mps3",
    "steer_reversals_per_s",
    "time_to_goal_s",
    "driven_length_m",
    "min_clearance_m",
)

P = TypeVar("P", bound=argparse.ArgumentParser)  # the parkcosim parser's class


def _fmt(value: object) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def _print_frame(frame: pd.DataFrame) -> None:
    with pd.option_context("display.max_columns", None, "display.width", 200):
        print(frame.to_string(float_format=lambda v: f"{v:.4g}"))


def _analyze(args: argparse.Namespace) -> int:
    from cosim.runs.analysis import expand_run_dirs, metrics_frame, policy_summary

    dirs = expand_run_dirs(Path(p) for p in args.run_dirs)
    if not dirs:
        raise CosimError(f"no run folder found in {args.run_dirs}; give run or batch folders")
    frame = metrics_frame(dirs)
    if args.summary:
        _print_frame(policy_summary(frame).T)
    else:  # few runs: one column per run reads better than a very wide row
        _print_frame(frame.set_index("run_id").T if len(frame) <= 6 else frame)
    if args.csv:
        frame.to_csv(args.csv, index=False)
        print(f"metrics of {len(frame)} runs → {args.csv}")
    return 0


def compare_table(metrics: dict[str, dict[str, Any]], base: str = "paper") -> pd.DataFrame:
    """Each metric (rows) for each policy (columns, in the order given), and the ratio of every
    other policy to ``base`` (``POLICY/base``; NaN where ``base`` is 0 or a value is missing)."""
    rows = []
    ref = metrics[base]
    for name in ("outcome", *COMPARE_METRICS):
        row: dict[str, Any] = {"metric": name}
        row.update({policy: _fmt(m.get(name)) for policy, m in metrics.items()})
        for policy, m in metrics.items():
            if policy != base:
                row[f"{policy}/{base}"] = _ratio(m.get(name), ref.get(name))
        rows.append(row)
    return pd.DataFrame(rows).set_index("metric")


def _number(value: object) -> float:
    """``value`` as a float, NaN unless it is an int or a float (booleans are not numbers here)."""
    return (
        float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan
    )


def _ratio(value: object, base: object) -> float:
    """``value / base``; NaN unless both are finite numbers and ``base`` is not 0."""
    a, b = _number(value), _number(base)
    return a / b if math.isfinite(a) and math.isfinite(b) and b != 0 else math.nan


def _compare(args: argparse.Namespace) -> int:
    from cosim.runs.analysis import run_dir_metrics
    from cosim.runs.batch import check_specs, run_batch

    specs = check_specs(args.scenario, ",".join(POLICIES), seed=args.seed)  # before any folder
    if len({s.ref for s in specs}) != 1:
        raise CosimError(
            f"compare takes one scenario, {args.scenario!r} names several; compare them one by "
            "one, or run 'parkcosim batch' on the list"
        )
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="parkcosim-compare-"))
    try:
        report = run_batch(specs, out, workers=args.workers, progress=not args.quiet)
        if report.failures:
            raise CosimError("a run failed: " + "; ".join(report.failures))
        metrics = {s.policy: run_dir_metrics(out / "runs" / s.run_id) for s in specs}
        print(f"{args.scenario} seed {args.seed}: {' vs '.join(metrics)}, metric by metric")
        _print_frame(compare_table(metrics, base=specs[0].policy))
        if args.out:
            print(f"runs → {out / 'runs'}")
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)
    return 0


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM ends the batch like Ctrl-C (finished runs are kept; restart to continue)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _batch(args: argparse.Namespace) -> int:
    from cosim.runs.analysis import policy_summary
    from cosim.runs.batch import check_specs, read_metrics, run_batch

    # every scenario and policy is checked before the batch folder is created or touched
    specs = check_specs(args.scenarios, args.policy, args.seed)
    with _sigterm_as_interrupt():
        report = run_batch(
            specs,
            Path(args.out),
            workers=args.workers,
            executor=args.executor,
            figures=args.figures,
            retry_failed=args.retry_failed,
            runs_per_process=args.runs_per_process,
            progress=not args.quiet,
        )
    frame = read_metrics(Path(args.out))
    wanted = {s.run_id for s in specs}
    frame = frame[frame["run_id"].isin(wanted)]
    print(
        f"{report.total} runs: {report.already_done} already done, {report.already_failed} "
        f"failed before, {report.finished} finished and {report.failed} failed now"
    )
    if report.finished + report.failed:
        where = (
            f"{report.workers} local worker process(es)"
            if report.executor == "local"
            else report.executor
        )
        print(
            f"throughput: {report.runs_per_min:.2f} runs/min on {where}, {report.wall_s:.1f} s wall"
        )
    for line in report.failures:
        print(f"failed: {line}", file=sys.stderr)
    if len(frame):
        _print_frame(policy_summary(frame).T)
    print(f"metrics → {Path(args.out) / 'metrics.parquet'}")
    return 1 if report.failed else 0


def register(subparsers: argparse._SubParsersAction[P]) -> None:
    """Add ``analyze``, ``compare`` and ``batch`` to the ``parkcosim`` subparsers."""
    p = subparsers.add_parser("analyze", help="switching and chattering metrics of run folders")
    p.add_argument("run_dirs", nargs="+", help="run folders, or batch folders (their runs/)")
    p.add_argument("--csv", default=None, help="also write the metrics table to this CSV file")
    p.add_argument(
        "--summary", action="store_true", help="print per-policy rates and means instead"
    )
    p.set_defaults(func=_analyze)

    p = subparsers.add_parser("compare", help="run every policy on one scenario, side by side")
    p.add_argument("scenario", help="e1, e2, random:SEED or a scenario .toml file")
    p.add_argument("--seed", type=int, default=0, help="run seed (SUMO, sonar noise)")
    p.add_argument("--out", default=None, help="batch folder to keep the runs (default: temp)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_compare)

    p = subparsers.add_parser("batch", help="many runs, resumable, one SUMO process per run")
    p.add_argument(
        "--scenarios", required=True, help="comma list: e1,e2,random:0-199,random:7,lot.toml"
    )
    p.add_argument("--policy", default="paper,smooth", help="comma list of policies")
    p.add_argument("--seed", type=int, default=0, help="run seed of every run")
    p.add_argument("--out", required=True, help="batch folder (runs/, failed/, metrics.parquet)")
    p.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="processes (default: CPUs)"
    )
    p.add_argument("--executor", default="local", help="'local' or 'dask://HOST:PORT'")
    p.add_argument(
        "--runs-per-process",
        type=int,
        default=1,
        help="runs a local worker process serves before it is replaced (default 1: fresh each)",
    )
    p.add_argument("--figures", action="store_true", help="also draw each run's figures")
    p.add_argument("--retry-failed", action="store_true", help="run recorded failures again")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_batch)
