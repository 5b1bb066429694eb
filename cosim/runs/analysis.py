"""Metrics of controller switching and chattering, computed from one run's steps DataFrame.

Notation (one row per controller step ``k = 0 .. n-1`` of ``steps``):

- ``t_k`` [s] the time column; ``dt_k = t_k - t_{k-1}`` for ``k >= 1``.
- ``m_k`` the acting mode, one of ``"NN"``, ``"FC"``, ``"blend"``.
- ``delta_k`` [rad] the ``steer`` column, ``a_k`` [m/s^2] the ``accel`` column (the commands the
  supervisor sent to the vehicle).
- ``c_k`` the ``conflict`` column: ``True`` when a moving obstacle really intersects the path ahead.

**Acting controller and switch.** The acting controller is ``A_k = "NN"`` when ``m_k == "NN"``
and ``A_k = "FC"`` otherwise: a blend counts as FC, because the fuzzy controller then has some
authority. A *switch* happens at step ``k >= 1`` when ``A_k != A_{k-1}`` (the same count as the
run summary's ``switches``). A blended hand-over NN -> blend -> FC -> blend -> NN is therefore two
switches for either policy; ``mode_changes`` counts every change of the label ``m_k`` instead.

**Spurious switch.** An *episode* is a maximal run of steps with ``A_k = "FC"``; its switches are
the one that enters it (at its first step, unless that is step 0) and the one that leaves it (at
the first NN step after it, if any). Both are spurious when ``c_k`` is ``False`` at every step
from the episode's first step through its exit step, i.e. no moving obstacle intersected the path
at any time the fuzzy controller had authority. The exit switch of a justified episode is not
spurious even though the conflict has ended by then.

Every public metric is described, with its formula and unit, in :data:`METRIC_DOCS`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cosim.errors import CosimError, RunDirError

MODES: tuple[str, ...] = ("NN", "FC", "blend")
REQUIRED_COLUMNS: tuple[str, ...] = (
    "t",
    "x",
    "y",
    "steer",
    "accel",
    "mode",
    "conflict",
    "clearance",
)
STEER_RATE_EPS = 0.05  # [rad/s] steering rates up to this are ignored when counting reversals
SUCCESS = "reached_goal"
#: copied from the run summary into each row, after the metrics (not compared with golden values)
SUMMARY_KEYS: tuple[str, ...] = (
    "final_position_error_m",
    "final_heading_error_rad",
    "collided_with",
    "no_path_reason",
    "wall_time_s",
    "corrections",
    "made_way",
    "stalled",
    "collided_with_kind",
    "goal_taken_by",
    "waits",
    "wait_time_s",
    "deadlocks_resolved",
    "min_person_clearance_m",
    "users_avoided",
    "people_avoided",
)

#: metric name -> (unit, formula / definition). The table of docs/metrics.md is generated from this.
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "steps": ("-", "n, number of logged controller steps"),
    "duration_s": ("s", "t_{n-1} - t_0 + dt (dt = median step period)"),
    "switches": ("-", "#{k >= 1 : A_k != A_{k-1}}, A_k = NN if m_k = NN else FC"),
    "mode_changes": ("-", "#{k >= 1 : m_k != m_{k-1}} (NN, FC, blend labels)"),
    "spurious_switches": (
        "-",
        "switches of FC episodes with conflict False at every step from the episode's first "
        "step through its exit step",
    ),
    "switches_per_s": ("1/s", "switches / duration_s"),
    "switches_per_user": (
        "-",
        "switches / users_avoided, the run summary's count of road users (cars, people) the "
        "ego had to avoid: across the route ahead or predicted onto it (NaN if none)",
    ),
    "fc_fraction": ("-", "#{k : m_k != NN} / n"),
    "dwell_mean_NN_s": ("s", "mean duration of maximal runs of m_k = NN (NaN if none)"),
    "dwell_min_NN_s": ("s", "shortest run of m_k = NN (NaN if none)"),
    "dwell_mean_FC_s": ("s", "mean duration of maximal runs of m_k = FC (NaN if none)"),
    "dwell_min_FC_s": ("s", "shortest run of m_k = FC (NaN if none)"),
    "dwell_mean_blend_s": ("s", "mean duration of maximal runs of m_k = blend (NaN if none)"),
    "dwell_min_blend_s": ("s", "shortest run of m_k = blend (NaN if none)"),
    "steer_tv_rad": ("rad", "sum_{k>=1} |delta_k - delta_{k-1}| (total variation)"),
    "accel_tv_mps2": ("m/s^2", "sum_{k>=1} |a_k - a_{k-1}| (total variation)"),
    "steer_max_jump_rad": ("rad", "max_{k>=1} |delta_k - delta_{k-1}|"),
    "accel_max_jump_mps2": ("m/s^2", "max_{k>=1} |a_k - a_{k-1}|"),
    "steer_switch_jump_rad": (
        "rad",
        "max over switch steps k (A_k != A_{k-1}) of |delta_k - delta_{k-1}| (NaN if none)",
    ),
    "accel_switch_jump_mps2": (
        "m/s^2",
        "max over switch steps k (A_k != A_{k-1}) of |a_k - a_{k-1}| (NaN if none)",
    ),
    "jerk_rms_mps3": ("m/s^3", "sqrt(mean_{k>=1} ((a_k - a_{k-1}) / dt_k)^2)"),
    "steer_reversals": (
        "-",
        "sign changes of r_k = (delta_k - delta_{k-1}) / dt_k between consecutive k with "
        f"|r_k| > {STEER_RATE_EPS} rad/s (smaller rates, and zero, skipped)",
    ),
    "steer_reversals_per_s": ("1/s", "steer_reversals / duration_s (chattering)"),
    "time_to_goal_s": ("s", "t_{n-1} - t_0 + dt if the goal was reached, else NaN"),
    "driven_length_m": ("m", "sum_{k>=1} sqrt((x_k - x_{k-1})^2 + (y_k - y_{k-1})^2)"),
    "path_length_to_goal_m": ("m", "driven_length_m if the goal was reached, else NaN"),
    "min_clearance_m": ("m", "min_k clearance_k"),
    "cusps": ("-", "#{k >= 1 : g_k != g_{k-1}}, g_k the gear (+1 forward, -1 reverse)"),
    "reverse_length_m": (
        "m",
        "sum_{k>=1, v_k < 0 or v_{k-1} < 0} sqrt((x_k - x_{k-1})^2 + (y_k - y_{k-1})^2)",
    ),
}


class AnalysisError(CosimError):
    """Steps or summary given to the metrics are not those of a cosim run."""


def _fail(what: str) -> AnalysisError:
    return AnalysisError(f"cannot compute run metrics: {what}")


def _check_steps(steps: pd.DataFrame) -> None:
    missing = [c for c in REQUIRED_COLUMNS if c not in steps.columns]
    if missing:
        raise _fail(
            f"steps lack columns {missing} (have {list(steps.columns)}); pass the steps "
            "DataFrame of a cosim run (steps.parquet)"
        )
    if len(steps) == 0:
        raise _fail("steps is empty; the run logged no step, re-run it")
    bad = sorted(set(steps["mode"].astype(str)) - set(MODES))
    if bad:
        raise _fail(f"unknown mode values {bad}; allowed {list(MODES)}")
    t = steps["t"].to_numpy(dtype=float)
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        raise _fail("column t is not strictly increasing; steps must be sorted by time")


def _runs(labels: np.ndarray) -> list[tuple[str, int, int]]:
    """Maximal runs of equal labels as (label, first index, last index inclusive)."""
    out: list[tuple[str, int, int]] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            out.append((str(labels[start]), start, k - 1))
            start = k
    return out


def _spurious(fc: np.ndarray, conflict: np.ndarray, switch_at: np.ndarray) -> int:
    """Switches of FC episodes during which ``conflict`` never held (module docstring)."""
    n = len(fc)
    count = 0
    for is_fc, first, last in _runs(fc):
        if is_fc != "True":
            continue
        end = last + 1 if last + 1 < n else last  # through the exit step, if there is one
        if not conflict[first : end + 1].any():
            count += int(switch_at[first : end + 1].sum())  # switch_at[0] is always False
    return count


def _reversals(rate: np.ndarray, eps: float) -> int:
    signs = np.sign(rate[np.abs(rate) > eps])
    return int(np.count_nonzero(signs[1:] != signs[:-1])) if len(signs) > 1 else 0


def _max_or_nan(values: np.ndarray) -> float:
    return float(values.max()) if values.size else math.nan


def run_metrics(
    steps: pd.DataFrame, summary: Mapping[str, Any], *, steer_rate_eps: float = STEER_RATE_EPS
) -> dict[str, Any]:
    """Metrics of one run as a flat dict (see :data:`METRIC_DOCS` for each formula).

    ``steps`` is the run's steps DataFrame (columns as in docs/interfaces.md); ``summary`` its
    summary dict, from which ``scenario``, ``seed``, ``policy`` and ``outcome`` are copied.
    Steering rates with ``|r_k| <= steer_rate_eps`` [rad/s] are skipped when counting reversals.
    """
    if not steer_rate_eps >= 0:
        raise _fail(f"steer_rate_eps={steer_rate_eps!r} must be >= 0 [rad/s]")
    _check_steps(steps)
    t = steps["t"].to_numpy(dtype=float)
    mode = steps["mode"].astype(str).to_numpy(dtype=object)
    n = len(t)
    dt_k = np.diff(t)
    dt = float(np.median(dt_k)) if n > 1 else float(summary.get("dt", 0.0) or 0.0)
    duration = float(t[-1] - t[0] + dt)
    per_step = np.append(dt_k, dt)  # duration each step stands for [s]
    outcome = str(summary.get("outcome", ""))
    fc = mode != "NN"  # the acting controller is FC (blend included)
    switch_at = np.zeros(n, dtype=bool)
    switch_at[1:] = fc[1:] != fc[:-1]

    out: dict[str, Any] = {
        "scenario": summary.get("scenario"),
        "seed": summary.get("seed"),
        "policy": summary.get("policy"),
        "outcome": outcome,
        "success": outcome == SUCCESS,
        "collision": outcome == "collision",
        "no_path": outcome == "no_path",
        "steps": n,
        "duration_s": duration,
    }
    conflict = steps["conflict"].to_numpy(dtype=bool)
    out.update(_switch_metrics(mode, fc, conflict, switch_at, duration))
    users = summary.get("users_avoided")
    out["switches_per_user"] = out["switches"] / users if users else math.nan
    out.update(_dwell_metrics(mode, per_step))
    out.update(_smoothness_metrics(steps, dt_k, switch_at[1:], duration, steer_rate_eps))
    out.update(_driving_metrics(steps, duration, outcome))
    out.update({k: summary[k] for k in SUMMARY_KEYS if k in summary})
    return out


def _switch_metrics(
    mode: np.ndarray, fc: np.ndarray, conflict: np.ndarray, switch_at: np.ndarray, duration: float
) -> dict[str, Any]:
    """NN/FC switches, mode changes, spurious switches, their rate and the FC fraction."""
    return {
        "switches": int(switch_at.sum()),
        "mode_changes": int(np.count_nonzero(mode[1:] != mode[:-1])),
        "spurious_switches": _spurious(fc, conflict, switch_at),
        "switches_per_s": float(switch_at.sum()) / duration if duration > 0 else math.nan,
        "fc_fraction": float(np.count_nonzero(fc)) / len(mode),
    }


def _dwell_metrics(mode: np.ndarray, per_step: np.ndarray) -> dict[str, float]:
    """Mean and shortest dwell [s] in each mode (NaN for a mode never entered)."""
    out: dict[str, float] = {}
    segments = _runs(mode)
    for m in MODES:
        lengths = [float(per_step[a : b + 1].sum()) for lab, a, b in segments if lab == m]
        out[f"dwell_mean_{m}_s"] = float(np.mean(lengths)) if lengths else math.nan
        out[f"dwell_min_{m}_s"] = float(np.min(lengths)) if lengths else math.nan
    return out


def _smoothness_metrics(
    steps: pd.DataFrame, dt_k: np.ndarray, at_switch: np.ndarray, duration: float, eps: float
) -> dict[str, Any]:
    """Total variation, largest jumps (overall and at switches), jerk and steering reversals."""
    steer = steps["steer"].to_numpy(dtype=float)
    accel = steps["accel"].to_numpy(dtype=float)
    n = len(steer)
    d_steer = np.abs(np.diff(steer))
    d_accel = np.abs(np.diff(accel))
    rate = np.diff(steer) / dt_k if n > 1 else np.zeros(0)
    jerk = np.diff(accel) / dt_k if n > 1 else np.zeros(0)
    reversals = _reversals(rate, eps)
    return {
        "steer_tv_rad": float(d_steer.sum()),
        "accel_tv_mps2": float(d_accel.sum()),
        "steer_max_jump_rad": _max_or_nan(d_steer) if n > 1 else 0.0,
        "accel_max_jump_mps2": _max_or_nan(d_accel) if n > 1 else 0.0,
        "steer_switch_jump_rad": _max_or_nan(d_steer[at_switch]),
        "accel_switch_jump_mps2": _max_or_nan(d_accel[at_switch]),
        "jerk_rms_mps3": float(np.sqrt(np.mean(jerk**2))) if jerk.size else 0.0,
        "steer_reversals": reversals,
        "steer_reversals_per_s": reversals / duration if duration > 0 else math.nan,
    }


def _driving_metrics(steps: pd.DataFrame, duration: float, outcome: str) -> dict[str, float]:
    """Time to the goal, the driven length, the smallest clearance, gear changes and reversing."""
    x = steps["x"].to_numpy(dtype=float)
    y = steps["y"].to_numpy(dtype=float)
    ds = np.hypot(np.diff(x), np.diff(y))
    driven = float(ds.sum())
    v = steps["v"].to_numpy(dtype=float) if "v" in steps else np.zeros(len(steps))
    back = (v[1:] < 0.0) | (v[:-1] < 0.0)
    gear = steps["gear"].to_numpy() if "gear" in steps else np.ones(len(steps))
    return {
        "cusps": float(np.count_nonzero(np.diff(gear))),
        "reverse_length_m": float(ds[back].sum()),
        "time_to_goal_s": duration if outcome == SUCCESS else math.nan,
        "driven_length_m": driven,
        "path_length_to_goal_m": driven if outcome == SUCCESS else math.nan,
        "min_clearance_m": float(np.nanmin(steps["clearance"].to_numpy(dtype=float))),
    }


def read_run_files(run_dir: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """``steps.parquet`` and ``summary.json`` of a run folder; :class:`RunDirError` if absent."""
    run_dir = Path(run_dir)
    steps_file, summary_file = run_dir / "steps.parquet", run_dir / "summary.json"
    for f in (steps_file, summary_file):
        if not f.is_file():
            raise RunDirError(
                f"{run_dir} is not a finished run folder: {f.name} is missing; "
                "pass a folder written by `parkcosim run --out` or `parkcosim batch`"
            )
    try:
        summary = json.loads(summary_file.read_text())
        steps = pd.read_parquet(steps_file)
    except (OSError, ValueError) as exc:
        raise RunDirError(f"cannot read run folder {run_dir}: {exc}; re-run that run") from exc
    return steps, summary


def run_dir_metrics(run_dir: Path) -> dict[str, Any]:
    """:func:`run_metrics` of a run folder, with ``run_id`` (the folder name) first."""
    steps, summary = read_run_files(Path(run_dir))
    return {"run_id": Path(run_dir).name, **run_metrics(steps, summary)}


def expand_run_dirs(paths: Iterable[Path]) -> list[Path]:
    """Run folders named by ``paths``: a batch folder (with ``runs/``) stands for all its runs."""
    out: list[Path] = []
    for p in map(Path, paths):
        if (p / "runs").is_dir() and not (p / "summary.json").exists():
            runs = (p / "runs").iterdir()
            out.extend(sorted(d for d in runs if not d.name.startswith(".") and d.is_dir()))
        else:
            out.append(p)
    return out


def metrics_frame(run_dirs: Iterable[Path]) -> pd.DataFrame:
    """One tidy row per run folder (``run_id``, ``scenario``, ``seed``, ``policy``, ``outcome``,
    then every metric of :data:`METRIC_DOCS`)."""
    rows = [run_dir_metrics(d) for d in run_dirs]
    return tidy_frame(rows)


def tidy_frame(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Rows (dicts) as a DataFrame with the identifying columns first, sorted by ``run_id``."""
    frame = pd.DataFrame(list(rows))
    lead = ["run_id", "scenario", "seed", "policy", "outcome", "success", "collision"]
    for c in lead:
        if c not in frame.columns:
            frame[c] = pd.Series(dtype=object)
    metrics = [c for c in METRIC_DOCS if c in frame.columns]
    rest = [c for c in frame.columns if c not in lead and c not in metrics]
    frame = frame[lead + metrics + rest]
    if len(frame):
        frame = frame.sort_values("run_id", kind="stable").reset_index(drop=True)
    return frame


def policy_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per policy: runs, success rate, collisions (all and by kind), timeouts and stalls, errors,
    the road users' waits, and mean chattering metrics (see :func:`_busy_counts`)."""
    if len(frame) == 0:
        return pd.DataFrame()
    rows = []
    for policy, g in frame.groupby("policy", sort=True):
        ok = g[g["outcome"] != "error"]
        row: dict[str, Any] = {
            "policy": policy,
            "runs": len(g),
            "success_rate": float((g["outcome"] == SUCCESS).mean()),
            "collisions": int((g["outcome"] == "collision").sum()),
            "timeouts": int((g["outcome"] == "timeout").sum()),
            "no_paths": int((g["outcome"] == "no_path").sum()),
            "errors": int((g["outcome"] == "error").sum()),
            **_busy_counts(g, ok),
        }
        for c in (
            "switches",
            "switches_per_user",
            "waits",
            "wait_time_s",
            "mode_changes",
            "spurious_switches",
            "steer_reversals_per_s",
            "steer_max_jump_rad",
            "steer_switch_jump_rad",
            "accel_switch_jump_mps2",
            "jerk_rms_mps3",
            "min_clearance_m",
            "time_to_goal_s",
            "cusps",
            "reverse_length_m",
            "wall_time_s",
        ):
            if c in ok.columns:
                row[f"mean_{c}"] = float(pd.to_numeric(ok[c], errors="coerce").mean())
        rows.append(row)
    return pd.DataFrame(rows).set_index("policy")


def _column(frame: pd.DataFrame, name: str) -> pd.Series:
    """Column ``name`` as numbers (NaN where absent or not a number)."""
    if name not in frame.columns:
        return pd.Series(math.nan, index=frame.index, dtype=float)
    return pd.to_numeric(frame[name], errors="coerce")


def _busy_counts(g: pd.DataFrame, ok: pd.DataFrame) -> dict[str, Any]:
    """The busy car park's counts of one policy's runs ``g`` (``ok``: those without an error):
    collisions by kind, goals taken, stalls, mutual waits the world's rule resolved (summed),
    the smallest clearance to a person [m] over all runs (NaN where no person was seen), and
    the switches per road user avoided pooled over the runs (all switches of the runs that
    avoided someone / all the road users they avoided)."""
    kind = g["collided_with_kind"] if "collided_with_kind" in g.columns else pd.Series(dtype=object)
    users = _column(ok, "users_avoided")
    some = users > 0
    pooled = (
        float(_column(ok, "switches")[some].sum() / users[some].sum()) if some.any() else math.nan
    )
    stalled = g["stalled"] if "stalled" in g.columns else pd.Series(dtype=object)
    return {
        **{f"collisions_{k}": int((kind == k).sum()) for k in ("car", "person", "wall")},
        "goal_taken": int((g["outcome"] == "goal_taken").sum()),
        "stalls": int((stalled == True).sum()),  # noqa: E712 (a column of objects)
        "deadlocks_resolved": int(_column(ok, "deadlocks_resolved").sum()),
        "min_person_clearance_m": float(_column(ok, "min_person_clearance_m").min()),
        "pooled_switches_per_user": pooled,
    }


def metric_docs_markdown() -> str:
    """The metric table (name, unit, formula) as Markdown, for docs/metrics.md."""
    lines = ["| metric | unit | definition |", "|---|---|---|"]
    for name, (unit, formula) in METRIC_DOCS.items():
        lines.append(f"| `{name}` | {unit} | {formula.replace('|', '&#124;')} |")
    return "\n".join(lines)
