"""``tools/equal_logs.py``: equal runs pass with the new columns listed, a changed value, a
missing column or a missing run fails."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

TOOL = Path(__file__).resolve().parents[1] / "tools" / "equal_logs.py"


def _run(root: Path, run: str, steps: pd.DataFrame) -> None:
    folder = root / "runs" / run
    folder.mkdir(parents=True)
    steps.to_parquet(folder / "steps.parquet")
    pd.DataFrame({"step": [0], "id": ["a"], "x": [1.0]}).to_parquet(folder / "tracks.parquet")


def _compare(base: Path, new: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(TOOL), str(base), str(new)], capture_output=True, text=True
    )


def test_equal_runs_pass_and_new_columns_are_listed(tmp_path: Path) -> None:
    steps = pd.DataFrame({"step": [0, 1], "x": [0.0, 0.1]})
    _run(tmp_path / "base", "e1", steps)
    _run(tmp_path / "new", "e1", steps.assign(behaviour=["follow", "wait"]))
    done = _compare(tmp_path / "base", tmp_path / "new")
    assert done.returncode == 0, done.stdout
    assert "e1: equal" in done.stdout and "steps.behaviour" in done.stdout
    assert done.stdout.strip().endswith("1 equal, 0 differ")


def test_a_changed_value_a_missing_column_or_run_differs(tmp_path: Path) -> None:
    steps = pd.DataFrame({"step": [0, 1], "x": [0.0, 0.1]})
    for run in ("a", "b", "c"):
        _run(tmp_path / "base", run, steps)
    _run(tmp_path / "new", "a", steps.assign(x=[0.0, 0.1 + 1e-12]))
    _run(tmp_path / "new", "b", steps.drop(columns="x"))
    done = _compare(tmp_path / "base", tmp_path / "new")
    assert done.returncode == 1
    lines = done.stdout.splitlines()
    assert lines[0].startswith("a: DIFFERS: steps.parquet")
    assert lines[1] == "b: DIFFERS: steps.parquet: columns missing: x"
    assert lines[2] == "c: DIFFERS: run missing"
    assert lines[-1] == "0 equal, 3 differ"


def test_a_folder_without_runs_is_an_error(tmp_path: Path) -> None:
    done = _compare(tmp_path / "nothing", tmp_path)
    assert done.returncode == 2 and "is not a folder of runs" in done.stderr
