"""Regression suite: a fixed set of real SUMO runs compared with golden metrics.

The set (E1, E2, two random lots, both policies) and the golden values live in
``tests/golden/metrics.json``; regenerate it on purpose with ``python tools/regen_golden.py``.

Tolerances (runs are deterministic; these allow for float noise across CPUs and library builds):

- ``outcome`` (and the ``success``/``collision`` flags derived from it): exact;
- counts (:data:`COUNTS`: steps, switches, mode changes, spurious switches, steering reversals):
  within +-1;
- every other metric (floats): ``|actual - golden| <= ATOL + RTOL * |golden|`` with
  ``RTOL = 1e-4`` and ``ATOL = 1e-6``; NaN (stored as null) must stay NaN.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

GOLDEN_FILE = Path(__file__).resolve().parents[1] / "golden" / "metrics.json"
COUNTS = ("steps", "switches", "mode_changes", "spurious_switches", "steer_reversals")
COUNT_TOL = 1
RTOL = 1e-4
ATOL = 1e-6
# worker processes serve several runs (results are identical to fresh processes, and it saves
# the per-process start-up: imports and JIT compilation); the same value as tools/regen_golden.py
RUNS_PER_PROCESS = 4


def compare_metrics(actual: dict[str, Any], golden: dict[str, Any]) -> list[str]:
    """What differs between one run's metrics and its golden values (empty when all agree)."""
    problems = []
    for key, want in golden.items():
        if key not in actual:
            problems.append(f"{key}: missing from the run's metrics")
            continue
        got = actual[key]
        got = None if isinstance(got, float) and math.isnan(got) else got
        if key == "outcome" or isinstance(want, bool) or isinstance(want, str):
            ok = got == want
        elif want is None or got is None:
            ok = want is None and got is None
        elif key in COUNTS:
            ok = abs(int(got) - int(want)) <= COUNT_TOL
        else:
            ok = abs(float(got) - float(want)) <= ATOL + RTOL * abs(float(want))
        if not ok:
            problems.append(f"{key}: got {got!r}, golden {want!r}")
    return problems


def test_compare_metrics_tolerances() -> None:
    golden = {
        "outcome": "reached_goal",
        "switches": 4,
        "jerk_rms_mps3": 2.0,
        "dwell_min_FC_s": None,
    }
    same = {
        "outcome": "reached_goal",
        "switches": 5,
        "jerk_rms_mps3": 2.0001,
        "dwell_min_FC_s": math.nan,
    }
    assert compare_metrics(same, golden) == []
    assert compare_metrics({**same, "switches": 6}, golden) == ["switches: got 6, golden 4"]
    assert len(compare_metrics({**same, "jerk_rms_mps3": 2.001}, golden)) == 1
    assert len(compare_metrics({**same, "outcome": "collision"}, golden)) == 1
    assert len(compare_metrics({**same, "dwell_min_FC_s": 0.5}, golden)) == 1
    assert compare_metrics({"outcome": "reached_goal"}, golden)[0].endswith(
        "missing from the run's metrics"
    )


def load_golden() -> dict[str, Any]:
    if not GOLDEN_FILE.is_file():
        pytest.fail(f"{GOLDEN_FILE} is missing; create it with `python tools/regen_golden.py`")
    return json.loads(GOLDEN_FILE.read_text())


def test_golden_set_covers_the_issue() -> None:
    doc = load_golden()
    refs, policies = doc["set"]["scenarios"], doc["set"]["policies"]
    assert {"e1", "e2", "e3"} <= set(refs) and sum(r.startswith("random:") for r in refs) >= 2
    assert set(policies) == {"paper", "smooth", "replan"}
    assert len(doc["runs"]) == len(refs) * len(policies)


@pytest.fixture(scope="module")
def golden_frame(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], pd.DataFrame]:
    """Run the golden set once (2 worker processes) for every comparison below."""
    from cosim.runs.batch import make_specs, run_batch

    doc = load_golden()
    s = doc["set"]
    specs = make_specs(s["scenarios"], s["policies"], s["seed"])
    out = tmp_path_factory.mktemp("golden")
    report = run_batch(specs, out, workers=2, runs_per_process=RUNS_PER_PROCESS, progress=False)
    assert report.failures == [], report.failures
    return doc, pd.read_parquet(out / "metrics.parquet").set_index("run_id")


@pytest.mark.golden
@pytest.mark.sumo
@pytest.mark.slow
def test_metrics_match_golden(golden_frame: tuple[dict[str, Any], pd.DataFrame]) -> None:
    doc, frame = golden_frame
    problems = []
    for run_id, golden in doc["runs"].items():
        if run_id not in frame.index:
            problems.append(f"{run_id}: not run")
            continue
        actual = {k: frame.loc[run_id, k] for k in frame.columns}
        actual = {k: (v.item() if hasattr(v, "item") else v) for k, v in actual.items()}
        problems += [f"{run_id}: {p}" for p in compare_metrics(actual, golden)]
    assert not problems, (
        "metrics differ from tests/golden/metrics.json (if the change is intended, regenerate "
        "with `python tools/regen_golden.py` and commit the diff):\n" + "\n".join(problems)
    )
