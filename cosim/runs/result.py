"""Run folders written atomically, read back, and redrawn; ``simulate``/``run_to_dir``.

A run folder holds ``steps.parquet`` (one row per SUMO step), ``tracks.parquet`` (other cars),
``plan.npz`` (path, marks, goal), ``summary.json`` and ``figures/``. It is written into a hidden
temporary sibling and renamed into place, so a folder that exists is always complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim.config import RunConfig
from cosim.errors import RunDirError
from cosim.runs.frames import RunResult
from cosim.runs.jsonfile import read_summary, write_json
from cosim.runs.loop import run_scenario
from cosim.runs.recorder import TRACK_COLUMNS
from sumo_net import Scenario, build, load_scenario, resolve_scenario, scenario_to_toml


def ensure_writable(out_dir: Path, force: bool) -> None:
    """Refuse a non-empty folder unless ``force``, or one that cannot be written: raise
    :class:`RunDirError` saying so (before any simulation is spent on it)."""
    out_dir = Path(out_dir)
    parent = out_dir.absolute().parent
    try:  # the folder is written as a temporary sibling: probe exactly that
        parent.mkdir(parents=True, exist_ok=True)
        os.rmdir(tempfile.mkdtemp(prefix=f".{out_dir.name}.probe.", dir=parent))
    except OSError as exc:
        raise RunDirError(
            f"cannot write {out_dir}: {exc.strerror or exc} in {parent}; choose an --out in a "
            "folder you can write"
        ) from exc
    if out_dir.exists() and not out_dir.is_dir():
        raise RunDirError(f"{out_dir} exists and is not a folder: choose another --out")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        raise RunDirError(
            f"{out_dir} is not empty: choose another --out, or pass --force to replace it"
        )


def write_run(
    result: RunResult, out_dir: Path, *, force: bool = False, figures: bool = True
) -> Path:
    """Write ``result`` into ``out_dir`` atomically (temp sibling, then rename)."""
    out_dir = Path(out_dir)
    ensure_writable(out_dir, force)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        result.steps.to_parquet(tmp / "steps.parquet", index=False)
        result.tracks.to_parquet(tmp / "tracks.parquet", index=False)
        np.savez(tmp / "plan.npz", path=result.path, marks=result.marks)
        write_json(tmp / "summary.json", result.summary)  # strict JSON: null for inf/nan
        if result.raw is not None:
            # the scenario travels with its run: `parkcosim run DIR/scenario.toml` repeats it and
            # `parkcosim figures DIR` redraws the figures
            (tmp / "scenario.toml").write_text(scenario_to_toml(result.raw.scenario))
        if figures and result.raw is not None:
            from cosim.runs import plots  # matplotlib only when figures are asked for

            raw = result.raw
            plots.run_figures(result, tmp / "figures", raw.built.geometry, raw.scenario.goal_bay)
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old.", dir=out_dir.parent))
            os.replace(out_dir, old / "run")
            os.replace(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def read_run(run_dir: Path) -> RunResult:
    """Read a run folder back; :class:`RunDirError` if it is not a complete run."""
    run_dir = Path(run_dir)
    needed = ("steps.parquet", "summary.json")
    missing = [n for n in needed if not (run_dir / n).exists()]
    if missing:
        raise RunDirError(
            f"{run_dir} is not a run folder (missing {', '.join(missing)}); "
            "give a folder written by 'parkcosim run'"
        )
    steps = pd.read_parquet(run_dir / "steps.parquet")
    tracks_file = run_dir / "tracks.parquet"
    tracks = (
        pd.read_parquet(tracks_file)
        if tracks_file.exists()
        else pd.DataFrame(columns=list(TRACK_COLUMNS))
    )
    summary = read_summary(run_dir / "summary.json")
    path = np.zeros((0, 2))
    marks = np.zeros((0, 3))
    if (run_dir / "plan.npz").exists():
        with np.load(run_dir / "plan.npz") as data:
            path, marks = data["path"], data["marks"]
    return RunResult(steps, tracks, summary, path, marks)


def simulate(ref: str | Scenario, config: RunConfig | None = None) -> RunResult:
    """Resolve a scenario reference (``e1``, ``e2``, ``random:SEED``, a TOML path) and run it."""
    scenario = resolve_scenario(ref) if isinstance(ref, str) else ref
    return RunResult.from_raw(run_scenario(scenario, config))


def run_to_dir(
    ref: str | Scenario,
    out_dir: Path,
    *,
    seed: int = 0,
    policy: str = "smooth",
    force: bool = False,
    figures: bool = True,
    config: RunConfig | None = None,
) -> dict[str, Any]:
    """Run one co-simulation and write its folder; returns the summary.

    The folder is checked *before* the run, so a refused ``out_dir`` costs no simulation.
    """
    ensure_writable(Path(out_dir), force)
    if config is None:
        config = RunConfig(seed=seed, policy=policy)
    result = simulate(ref, config)
    write_run(result, Path(out_dir), force=force, figures=figures)
    return result.summary


def draw_figures(run_dir: Path) -> list[Path]:
    """Redraw a run folder's figures from its files (the lot is rebuilt from ``scenario.toml``).

    The figures are drawn into a temporary sibling folder and swapped in at the end, so a failure
    leaves the run's existing figures as they were.
    """
    run_dir = Path(run_dir)
    result = read_run(run_dir)
    toml = run_dir / "scenario.toml"
    if not toml.is_file():
        raise RunDirError(
            f"{run_dir} has no scenario.toml (written by runs since this version); rerun it with "
            "'parkcosim run' to get figures"
        )
    from cosim.runs import plots  # matplotlib only when figures are asked for

    scenario = load_scenario(toml)
    with tempfile.TemporaryDirectory(prefix="parkcosim-fig-") as tmp:
        geometry = build(scenario, Path(tmp) / "sumo").geometry
        staged = Path(tmp) / "figures"
        written = plots.run_figures(result, staged, geometry, scenario.goal_bay)
        target = run_dir / "figures"
        old = Path(tempfile.mkdtemp(prefix=".figures.old.", dir=run_dir))
        if target.exists():
            os.replace(target, old / "figures")
        shutil.move(str(staged), str(target))
        shutil.rmtree(old, ignore_errors=True)
    return [target / p.name for p in written]
