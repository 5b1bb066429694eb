"""Metrics of cosim.analysis on small hand-made runs, with expected values computed by hand."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.errors import CosimError, RunDirError
from cosim.runs.analysis import (
    METRIC_DOCS,
    AnalysisError,
    expand_run_dirs,
    metric_docs_markdown,
    metrics_frame,
    policy_summary,
    run_metrics,
)


def make_steps(
    t: list[float],
    mode: list[str],
    conflict: list[bool] | None = None,
    steer: list[float] | None = None,
    accel: list[float] | None = None,
    x: list[float] | None = None,
    y: list[float] | None = None,
    clearance: list[float] | None = None,
) -> pd.DataFrame:
    n = len(t)
    zeros = [0.0] * n
    return pd.DataFrame(
        {
            "step": range(n),
            "t": t,
            "x": x if x is not None else zeros,
            "y": y if y is not None else zeros,
            "psi": zeros,
            "v": zeros,
            "steer": steer if steer is not None else zeros,
            "accel": accel if accel is not None else zeros,
            "mode": pd.Categorical(mode),
            "blend": [0.0 if m == "NN" else 1.0 for m in mode],
            "reason": ["r"] * n,
            "mark_index": range(n),
            "cross_track_error": zeros,
            "nearest_sonar": [8.0] * n,
            "clearance": clearance if clearance is not None else [5.0] * n,
            "conflict": conflict if conflict is not None else [False] * n,
        }
    )


SUMMARY = {"scenario": "e2", "seed": 3, "policy": "paper", "outcome": "reached_goal"}


def test_single_justified_episode() -> None:
    # NN NN FC FC NN NN at dt = 0.1 s; conflict at step 2 justifies the episode.
    steps = make_steps(
        t=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
        mode=["NN", "NN", "FC", "FC", "NN", "NN"],
        conflict=[False, False, True, False, False, False],
        steer=[0.0, 0.1, 0.4, 0.3, 0.3, 0.0],
        accel=[1.0, 1.0, -2.0, -2.0, 0.0, 0.0],
        x=[0.0, 3.0, 3.0, 3.0, 3.0, 3.0],
        y=[0.0, 4.0, 4.0, 4.0, 4.0, 4.0],
        clearance=[2.0, 1.5, 0.8, 1.0, 1.2, 2.0],
    )
    m = run_metrics(steps, SUMMARY)
    assert (m["scenario"], m["seed"], m["policy"], m["outcome"]) == (
        "e2",
        3,
        "paper",
        SUMMARY["outcome"],
    )
    assert m["success"] is True and m["collision"] is False
    assert m["steps"] == 6
    assert m["duration_s"] == pytest.approx(0.6)
    assert m["switches"] == 2  # k = 2 (NN -> FC) and k = 4 (FC -> NN)
    assert m["mode_changes"] == 2
    assert m["spurious_switches"] == 0
    assert m["switches_per_s"] == pytest.approx(2 / 0.6)
    assert m["fc_fraction"] == pytest.approx(2 / 6)
    assert m["dwell_mean_NN_s"] == pytest.approx(0.2)
    assert m["dwell_min_NN_s"] == pytest.approx(0.2)
    assert m["dwell_mean_FC_s"] == pytest.approx(0.2)
    assert math.isnan(m["dwell_mean_blend_s"]) and math.isnan(m["dwell_min_blend_s"])
    # |d steer| = 0.1, 0.3, 0.1, 0.0, 0.3 ; |d accel| = 0, 3, 0, 2, 0
    assert m["steer_tv_rad"] == pytest.approx(0.8)
    assert m["accel_tv_mps2"] == pytest.approx(5.0)
    assert m["steer_max_jump_rad"] == pytest.approx(0.3)
    assert m["accel_max_jump_mps2"] == pytest.approx(3.0)
    assert m["steer_switch_jump_rad"] == pytest.approx(0.3)  # max(0.3 at k=2, 0.0 at k=4)
    assert m["accel_switch_jump_mps2"] == pytest.approx(3.0)  # max(3 at k=2, 2 at k=4)
    # jerk = 0, -30, 0, 20, 0 m/s^3 -> rms = sqrt(1300 / 5)
    assert m["jerk_rms_mps3"] == pytest.approx(math.sqrt(260.0))
    # steering rates 1, 3, -1, 0, -3 rad/s -> signs + + - (0 skipped) - -> one reversal
    assert m["steer_reversals"] == 1
    assert m["steer_reversals_per_s"] == pytest.approx(1 / 0.6)
    assert m["time_to_goal_s"] == pytest.approx(0.6)
    assert m["driven_length_m"] == pytest.approx(5.0)
    assert m["path_length_to_goal_m"] == pytest.approx(5.0)
    assert m["min_clearance_m"] == pytest.approx(0.8)
    assert set(METRIC_DOCS) <= set(m)


def test_blend_counts_as_fc_and_spurious_episodes() -> None:
    # A:  NN FC FC FC NN FC NN (blend counts as FC); non-uniform t, median dt = 0.5 s.
    steps = make_steps(
        t=[0.0, 0.5, 1.0, 2.0, 2.5, 3.0, 3.5],
        mode=["NN", "blend", "FC", "blend", "NN", "FC", "NN"],
        conflict=[False, False, False, False, False, True, False],
    )
    m = run_metrics(steps, {**SUMMARY, "outcome": "collision"})
    assert m["switches"] == 4  # k = 1, 4, 5, 6
    assert m["mode_changes"] == 6
    assert m["spurious_switches"] == 2  # first episode (k = 1 and its exit k = 4) had no conflict
    assert m["duration_s"] == pytest.approx(4.0)
    assert m["switches_per_s"] == pytest.approx(1.0)
    assert m["fc_fraction"] == pytest.approx(4 / 7)
    assert m["dwell_mean_FC_s"] == pytest.approx(0.75)  # step 2 lasts 1.0 s, step 5 0.5 s
    assert m["dwell_min_FC_s"] == pytest.approx(0.5)
    assert m["dwell_mean_blend_s"] == pytest.approx(0.5)
    assert m["dwell_mean_NN_s"] == pytest.approx(0.5)
    assert m["success"] is False and m["collision"] is True
    assert math.isnan(m["time_to_goal_s"]) and math.isnan(m["path_length_to_goal_m"])
    assert m["steer_tv_rad"] == 0.0 and m["steer_switch_jump_rad"] == 0.0  # switches, no jumps


@pytest.mark.parametrize(
    ("mode", "conflict", "switches", "spurious"),
    [
        (["NN", "FC", "FC"], [False] * 3, 1, 1),  # episode runs to the end, no conflict
        (["FC", "FC", "NN", "NN"], [False] * 4, 1, 1),  # run starts in FC: only the exit
        (["FC", "FC", "NN", "NN"], [True, False, False, False], 1, 0),
        (["NN", "FC", "NN", "NN"], [False, False, True, False], 2, 0),  # conflict at exit step
        (["NN", "FC", "NN", "NN"], [False, False, False, True], 2, 2),  # conflict too late
        (["NN"] * 4, [True] * 4, 0, 0),
    ],
)
def test_spurious_edges(
    mode: list[str], conflict: list[bool], switches: int, spurious: int
) -> None:
    steps = make_steps(t=[0.1 * k for k in range(len(mode))], mode=mode, conflict=conflict)
    m = run_metrics(steps, SUMMARY)
    assert (m["switches"], m["spurious_switches"]) == (switches, spurious)


def test_summary_values_are_copied() -> None:
    steps = make_steps(t=[0.0, 0.1], mode=["NN", "NN"])
    m = run_metrics(steps, {**SUMMARY, "final_position_error_m": 0.25, "planner_seconds": 9.0})
    assert m["final_position_error_m"] == 0.25 and "planner_seconds" not in m


def test_no_switch_gives_nan_switch_jumps() -> None:
    m = run_metrics(make_steps(t=[0.0, 0.1, 0.2], mode=["NN"] * 3, steer=[0, 0.2, 0.1]), SUMMARY)
    assert math.isnan(m["steer_switch_jump_rad"]) and math.isnan(m["accel_switch_jump_mps2"])
    assert m["steer_max_jump_rad"] == pytest.approx(0.2)


def test_reversal_threshold() -> None:
    # rates +-0.01 rad/s: below the default threshold, four of them with eps = 0 -> 3 reversals
    steps = make_steps(t=[0.0, 0.1, 0.2, 0.3, 0.4], mode=["NN"] * 5, steer=[0, 1e-3, 0, 1e-3, 0])
    assert run_metrics(steps, SUMMARY)["steer_reversals"] == 0
    assert run_metrics(steps, SUMMARY, steer_rate_eps=0.0)["steer_reversals"] == 3
    assert run_metrics(steps, SUMMARY, steer_rate_eps=0.0)["steer_reversals_per_s"] == (
        pytest.approx(3 / 0.5)
    )


def test_single_step_run() -> None:
    m = run_metrics(make_steps(t=[0.0], mode=["FC"]), {**SUMMARY, "outcome": "collision"})
    assert m["steps"] == 1 and m["switches"] == 0 and m["steer_tv_rad"] == 0.0
    assert m["dwell_mean_FC_s"] == 0.0 and m["jerk_rms_mps3"] == 0.0


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (lambda s: s.drop(columns=["conflict"]), "conflict"),
        (lambda s: s.assign(mode=["NN", "XX", "NN"]), "XX"),
        (lambda s: s.assign(t=[0.0, 0.2, 0.1]), "increasing"),
        (lambda s: s.iloc[0:0], "empty"),
    ],
)
def test_bad_steps_raise(change, needle: str) -> None:
    steps = change(make_steps(t=[0.0, 0.1, 0.2], mode=["NN"] * 3))
    with pytest.raises(AnalysisError, match=needle) as info:
        run_metrics(steps, SUMMARY)
    assert isinstance(info.value, CosimError)


def test_bad_threshold_raises() -> None:
    with pytest.raises(AnalysisError, match="steer_rate_eps"):
        run_metrics(make_steps(t=[0.0], mode=["NN"]), SUMMARY, steer_rate_eps=-1.0)


def write_run_dir(path: Path, steps: pd.DataFrame, summary: dict) -> Path:
    path.mkdir(parents=True)
    steps.to_parquet(path / "steps.parquet", index=False)
    (path / "summary.json").write_text(json.dumps(summary))
    return path


def test_metrics_frame_tidy_rows(tmp_path: Path) -> None:
    a = make_steps(t=[0.0, 0.1, 0.2], mode=["NN", "FC", "NN"], conflict=[False, True, False])
    b = make_steps(t=[0.0, 0.1], mode=["NN", "NN"])
    batch = tmp_path / "batch"
    write_run_dir(batch / "runs" / "e2__paper__s0", a, {**SUMMARY, "seed": 0})
    write_run_dir(
        batch / "runs" / "e1__smooth__s0",
        b,
        {**SUMMARY, "scenario": "e1", "policy": "smooth", "seed": 0, "outcome": "timeout"},
    )
    (batch / "runs" / ".e1__paper__s0.tmp123").mkdir()  # a killed run's temp folder
    dirs = expand_run_dirs([batch])
    assert [d.name for d in dirs] == ["e1__smooth__s0", "e2__paper__s0"]
    frame = metrics_frame(dirs)
    assert list(frame.columns[:5]) == ["run_id", "scenario", "seed", "policy", "outcome"]
    assert list(frame["run_id"]) == ["e1__smooth__s0", "e2__paper__s0"]
    assert list(frame["switches"]) == [0, 2]
    assert list(frame["outcome"]) == ["timeout", "reached_goal"]
    summary = policy_summary(frame)
    assert summary.loc["paper", "success_rate"] == 1.0
    assert summary.loc["smooth", "success_rate"] == 0.0
    assert summary.loc["smooth", "timeouts"] == 1
    assert summary.loc["paper", "mean_switches"] == 2.0


def test_metrics_frame_missing_files(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    with pytest.raises(RunDirError, match="summary.json|steps.parquet"):
        metrics_frame([tmp_path / "run"])


def test_docs_table_lists_every_metric() -> None:
    table = metric_docs_markdown()
    for name in METRIC_DOCS:
        assert f"`{name}`" in table
    assert np.all([len(u) > 0 for u, _ in METRIC_DOCS.values()])
