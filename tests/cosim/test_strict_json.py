"""Every JSON file the co-simulation writes is RFC 8259 JSON: non-finite floats become ``null``.

``summary.json`` and ``failed/*.json`` are written here by the real writers and read back with
a strict parser; ``plan.json`` and the run folders of real SUMO runs are read the same way in
``tests/cosim/test_readme_usage.py``.
"""

from __future__ import annotations

import importlib
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.runs.batch import make_specs, run_batch
from cosim.runs.frames import RunResult
from cosim.runs.jsonfile import dumps, finite, loads_strict, read_summary, write_json
from cosim.runs.result import read_run, write_run

HERE = Path(__file__).resolve().parent


def test_non_finite_values_become_null_at_any_depth() -> None:
    data = {
        "a": math.inf,
        "b": [1.0, -math.inf, {"c": math.nan}],
        "d": np.float64("nan"),
        "e": np.int64(3),
        "f": (np.float32(0.5), Path("x/y")),
        "g": np.array([1.0, np.inf]),
        "h": True,
        "i": None,
    }
    assert finite(data) == {
        "a": None,
        "b": [1.0, None, {"c": None}],
        "d": None,
        "e": 3,
        "f": [0.5, "x/y"],
        "g": [1.0, None],
        "h": True,
        "i": None,
    }
    assert loads_strict(dumps(data)) == finite(data)


def test_the_strict_reader_refuses_what_python_writes_by_default() -> None:
    for constant in ("Infinity", "-Infinity", "NaN"):
        with pytest.raises(ValueError, match=constant):
            loads_strict(json.dumps({"x": float(constant.replace("Infinity", "inf"))}), "f")


def test_a_value_json_cannot_hold_leaves_the_old_file_and_no_temp_file(tmp_path) -> None:
    path = write_json(tmp_path / "a.json", {"ok": 1})
    with pytest.raises(TypeError):
        write_json(path, {"bad": object()})
    assert loads_strict(path.read_text()) == {"ok": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_summary_with_no_car_sensed_is_strict_json_and_reads_back_infinite(tmp_path) -> None:
    steps = pd.DataFrame({"step": [0, 1], "clearance": [math.inf, math.inf]})
    summary = {
        "scenario": "free-area",
        "outcome": "reached_goal",
        "min_clearance_m": math.inf,  # no other car in the area
        "min_boundary_clearance_m": 0.4,
        "final_heading_error_rad": math.nan,
        "seed": np.int64(0),
    }
    result = RunResult(steps, pd.DataFrame(), summary, np.zeros((2, 2)), np.zeros((1, 4)))
    out = write_run(result, tmp_path / "run", figures=False)
    text = (out / "summary.json").read_text()
    written = loads_strict(text, "summary.json")
    assert written["min_clearance_m"] is None and written["final_heading_error_rad"] is None
    assert written["seed"] == 0
    back = read_run(out).summary
    assert back["min_clearance_m"] == math.inf  # null there means: unbounded
    assert back["min_boundary_clearance_m"] == 0.4
    assert back["final_heading_error_rad"] is None


def test_an_old_summary_with_infinity_still_reads(tmp_path) -> None:
    (tmp_path / "summary.json").write_text('{"min_clearance_m": Infinity}\n')
    assert read_summary(tmp_path / "summary.json") == {"min_clearance_m": math.inf}


def test_failure_records_of_a_batch_are_strict_json(tmp_path, monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    fakes = importlib.import_module("batch_fakes")
    monkeypatch.setenv(fakes.SLEEP_ENV, "0")
    out = tmp_path / "b"
    report = run_batch(
        make_specs(["boom", "die"], ["paper"]), out, run_fn=fakes.fake_run_to_dir, progress=False
    )
    assert report.failed == 2
    records = sorted((out / "failed").glob("*.json"))
    assert [p.name for p in records] == ["boom__paper__s0.json", "die__paper__s0.json"]
    for path in records:
        record = loads_strict(path.read_text(), str(path))
        assert record["policy"] == "paper" and record["error"]["type"]
