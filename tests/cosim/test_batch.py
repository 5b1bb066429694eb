"""Batch runs: parsing, resuming without redoing, failures recorded, a killed batch, Dask."""

from __future__ import annotations

import importlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from types import ModuleType

import pandas as pd
import pytest

from cosim.errors import CosimError
from cosim.runs.batch import (
    BatchError,
    RunSpec,
    dask_address,
    is_complete,
    make_specs,
    parse_policies,
    parse_scenarios,
    run_batch,
)

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


@pytest.fixture
def fakes(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> ModuleType:
    """The fake run module, importable by name here and in spawned workers; a fresh run log."""
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    module = importlib.import_module("batch_fakes")
    monkeypatch.setenv(module.LOG_ENV, str(tmp_path / "runs.log"))
    monkeypatch.setenv(module.SLEEP_ENV, "0")
    return module


def events(tmp_path: Path) -> list[tuple[str, str]]:
    log = tmp_path / "runs.log"
    if not log.exists():
        return []
    return [tuple(line.split()[:2]) for line in log.read_text().splitlines()]  # type: ignore[misc]


def snapshot(runs: Path) -> dict[str, tuple[int, int]]:
    """(inode, mtime_ns) of every finished run's summary.json."""
    out = {}
    for d in runs.iterdir():
        if not d.name.startswith(".") and is_complete(d):
            st = (d / "summary.json").stat()
            out[d.name] = (st.st_ino, st.st_mtime_ns)
    return out


def test_parse_scenarios_and_specs() -> None:
    assert parse_scenarios("e1, e2,random:0-2,random:7,e1") == [
        "e1", "e2", "random:0", "random:1", "random:2", "random:7",
    ]  # fmt: skip
    assert len(parse_scenarios("random:0-199")) == 200
    for bad in ("random:3-1", "random:x", " , "):
        with pytest.raises(BatchError):
            parse_scenarios(bad)
    assert parse_policies("paper,smooth") == ["paper", "smooth"]
    with pytest.raises(BatchError, match="bogus"):
        parse_policies("paper,bogus")
    specs = make_specs(["e1", "random:17", "/tmp/my lot.toml"], ["smooth", "paper"], seed=3)
    assert [s.run_id for s in specs] == [
        "e1__smooth__s3", "e1__paper__s3", "random-17__smooth__s3", "random-17__paper__s3",
        "my-lot__smooth__s3", "my-lot__paper__s3",
    ]  # fmt: skip
    with pytest.raises(BatchError, match="policy"):
        RunSpec("e1", "fast")
    with pytest.raises(BatchError, match="seed"):
        RunSpec("e1", "paper", -1)
    with pytest.raises(BatchError, match="same run ids"):
        make_specs(["a/x.toml", "b/x.toml"], ["paper"])
    assert issubclass(BatchError, CosimError)
    assert dask_address("dask://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    with pytest.raises(BatchError, match="executor"):
        dask_address("ray://x")


def test_batch_runs_once_and_resumes(fakes: ModuleType, tmp_path: Path) -> None:
    out = tmp_path / "batch"
    specs = make_specs(parse_scenarios("random:0-3"), ["paper"])
    report = run_batch(specs, out, workers=2, run_fn=fakes.fake_run_to_dir, progress=False)
    assert (report.finished, report.failed, report.already_done) == (4, 0, 0)
    assert report.runs_per_min > 0
    before = snapshot(out / "runs")
    assert sorted(before) == sorted(s.run_id for s in specs)
    frame = pd.read_parquet(out / "metrics.parquet")
    assert sorted(frame["run_id"]) == sorted(before)
    assert list(frame.sort_values("run_id")["outcome"]) == ["collision"] + ["reached_goal"] * 3
    assert (frame["switches"] == 2).all() and (frame["ref"].str.startswith("random:")).all()
    n_events = len(events(tmp_path))
    assert n_events == 8  # 4 starts, 4 ends

    # a second call with more runs does only the new ones and keeps the old folders untouched
    more = make_specs(parse_scenarios("random:0-4"), ["paper"])
    report = run_batch(more, out, workers=1, run_fn=fakes.fake_run_to_dir, progress=False)
    assert (report.finished, report.already_done) == (1, 4)
    assert {k: v for k, v in snapshot(out / "runs").items() if k in before} == before
    assert [e for e in events(tmp_path)[n_events:]] == [
        ("start", "random-4__paper__s0"), ("end", "random-4__paper__s0"),
    ]  # fmt: skip
    assert len(pd.read_parquet(out / "metrics.parquet")) == 5


def test_failing_runs_are_recorded_and_do_not_stop(fakes: ModuleType, tmp_path: Path) -> None:
    out = tmp_path / "batch"
    specs = make_specs(["boom", "random:1", "die", "random:2"], ["smooth"])
    report = run_batch(specs, out, workers=2, run_fn=fakes.fake_run_to_dir, progress=False)
    assert (report.finished, report.failed) == (2, 2)
    boom = json.loads((out / "failed" / "boom__smooth__s0.json").read_text())
    assert boom["error"]["type"] == "RuntimeError"
    assert "SUMO said no" in boom["error"]["message"] and "Traceback" in boom["error"]["traceback"]
    die = json.loads((out / "failed" / "die__smooth__s0.json").read_text())
    assert die["error"]["type"] == "WorkerDied"
    assert is_complete(out / "runs" / "random-1__smooth__s0")
    assert is_complete(out / "runs" / "random-2__smooth__s0")
    assert not (out / "runs" / "boom__smooth__s0").exists()
    frame = pd.read_parquet(out / "metrics.parquet").set_index("run_id")
    assert frame.loc["boom__smooth__s0", "outcome"] == "error"
    assert "SUMO said no" in frame.loc["boom__smooth__s0", "error"]
    assert frame.loc["random-1__smooth__s0", "outcome"] == "reached_goal"

    # restart: recorded failures are not retried unless asked
    n = len(events(tmp_path))
    report = run_batch(specs, out, workers=1, run_fn=fakes.fake_run_to_dir, progress=False)
    assert (report.finished, report.failed, report.already_failed) == (0, 0, 2)
    assert len(events(tmp_path)) == n
    report = run_batch(
        specs[:1], out, run_fn=fakes.fake_run_to_dir, retry_failed=True, progress=False
    )
    assert report.failed == 1 and events(tmp_path)[n:] == [("start", "boom__smooth__s0")]


def test_bad_arguments_raise(tmp_path: Path) -> None:
    specs = make_specs(["e1"], ["paper"])
    with pytest.raises(BatchError, match="workers"):
        run_batch(specs, tmp_path, workers=0)
    with pytest.raises(BatchError, match="twice"):
        run_batch(specs + specs, tmp_path)
    with pytest.raises(BatchError, match="executor"):
        run_batch(specs, tmp_path, executor="mpi")


KILL_SCRIPT = """
import sys
from pathlib import Path
import batch_fakes
from cosim.runs.batch import make_specs, parse_scenarios, run_batch
specs = make_specs(parse_scenarios(sys.argv[2]), ["paper", "smooth"])
run_batch(specs, Path(sys.argv[1]), workers=2, run_fn={fn}, progress=False)
"""


def kill_midway_and_restart(
    tmp_path: Path, scenarios: str, fn: str, run_fn, finished_before_kill: int, timeout: float
) -> None:
    """Start a batch in its own process group, SIGKILL it all after some runs finished, restart
    it here, and check that no finished run was lost or redone."""
    out = tmp_path / "batch"
    script = textwrap.dedent(KILL_SCRIPT.format(fn=fn))
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(out), scenarios], start_new_session=True, cwd=REPO
    )
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if (
                out.joinpath("runs").is_dir()
                and len(snapshot(out / "runs")) >= finished_before_kill
            ):
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the batch ended before it could be killed; slow it down"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    time.sleep(0.2)  # let the killed group go
    before = snapshot(out / "runs")
    n_events = len(events(tmp_path))
    specs = make_specs(parse_scenarios(scenarios), ["paper", "smooth"])
    assert finished_before_kill <= len(before) < len(specs)
    if (out / "metrics.parquet").exists():  # written atomically: readable, no unknown run
        assert set(pd.read_parquet(out / "metrics.parquet")["run_id"]) <= set(before)

    report = run_batch(specs, out, workers=2, run_fn=run_fn, progress=False)
    after = snapshot(out / "runs")
    assert sorted(after) == sorted(s.run_id for s in specs)  # nothing lost, everything there
    assert {k: after[k] for k in before} == before  # finished folders untouched
    assert report.already_done == len(before) and report.finished == len(specs) - len(before)
    restarted = {rid for ev, rid in events(tmp_path)[n_events:] if ev == "start"}
    assert not restarted & set(before)  # nothing finished was redone
    frame = pd.read_parquet(out / "metrics.parquet")
    assert sorted(frame["run_id"]) == sorted(after) and (frame["outcome"] != "error").all()


def test_killed_batch_continues_and_loses_nothing(
    fakes: ModuleType, tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setenv(fakes.SLEEP_ENV, "0.3")
    kill_midway_and_restart(
        tmp_path, "random:0-5", "batch_fakes.fake_run_to_dir", fakes.fake_run_to_dir, 3, 60.0
    )
    ends = [rid for ev, rid in events(tmp_path) if ev == "end"]
    assert len(ends) == len(set(ends)) == 12  # every run finished exactly once


@pytest.mark.slow
def test_dask_local_cluster(fakes: ModuleType, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "batch"
    specs = make_specs(["random:1", "boom", "random:2", "random:3"], ["paper"])
    with distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address.replace("tcp://", "dask://")
        report = run_batch(
            specs, out, executor=address, run_fn=fakes.fake_run_to_dir, progress=False
        )
    assert (report.finished, report.failed) == (3, 1)
    assert json.loads((out / "failed" / "boom__paper__s0.json").read_text())["error"]["type"] == (
        "RuntimeError"
    )
    assert len(snapshot(out / "runs")) == 3
    pids = {line.split()[2] for line in (tmp_path / "runs.log").read_text().splitlines()}
    assert str(os.getpid()) not in pids  # the runs ran in the Dask worker processes
    assert len(pd.read_parquet(out / "metrics.parquet")) == 4


def test_cli_batch_analyze_on_finished_runs(
    fakes: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cosim.cli import main

    out = tmp_path / "batch"
    specs = make_specs(parse_scenarios("random:1-2"), ["paper", "smooth"])
    run_batch(specs, out, workers=2, run_fn=fakes.fake_run_to_dir, progress=False)
    n = len(events(tmp_path))
    # every run is finished: the CLI redoes nothing and prints the per-policy summary
    rc = main(["batch", "--scenarios", "random:1-2", "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0 and len(events(tmp_path)) == n
    assert "4 runs: 4 already done" in text and "success_rate" in text
    csv = tmp_path / "m.csv"
    assert main(["analyze", str(out), "--csv", str(csv)]) == 0
    text = capsys.readouterr().out
    assert "random-1__paper__s0" in text and "steer_reversals_per_s" in text
    assert len(pd.read_csv(csv)) == 4
    assert main(["analyze", str(out), "--summary"]) == 0
    text = capsys.readouterr().out
    assert "success_rate" in text and "mean_steer_reversals_per_s" in text
    assert main(["analyze", str(tmp_path / "nothing")]) == 2
    assert "not a finished run folder" in capsys.readouterr().err
    assert main(["batch", "--scenarios", "e1", "--policy", "fast", "--out", str(out)]) == 2


def test_compare_table_ratios() -> None:
    from cosim.cli.batch import compare_table

    inf = float("inf")
    table = compare_table(
        {
            "paper": {"outcome": "reached_goal", "switches": 4, "jerk_rms_mps3": 2.0,
                      "time_to_goal_s": 0.0, "min_clearance_m": inf},
            "smooth": {"outcome": "collision", "switches": 2, "jerk_rms_mps3": 3.0,
                       "time_to_goal_s": 5.0, "min_clearance_m": 1.0},
            "replan": {"outcome": "timeout", "switches": 6, "jerk_rms_mps3": None},
        }
    )  # fmt: skip
    assert list(table.columns) == ["paper", "smooth", "replan", "smooth/paper", "replan/paper"]
    assert table.loc["switches", "smooth/paper"] == pytest.approx(0.5)
    assert table.loc["switches", "replan/paper"] == pytest.approx(1.5)
    assert table.loc["jerk_rms_mps3", "smooth/paper"] == pytest.approx(1.5)
    assert pd.isna(table.loc["jerk_rms_mps3", "replan/paper"])  # missing value
    assert pd.isna(table.loc["time_to_goal_s", "smooth/paper"])  # paper is 0
    assert pd.isna(table.loc["min_clearance_m", "smooth/paper"])  # no ratio to infinity
    assert table.loc["outcome", "smooth"] == "collision"
    assert table.loc["outcome", "replan"] == "timeout"


@pytest.mark.sumo
@pytest.mark.slow
def test_killed_real_batch_continues(fakes: ModuleType, tmp_path: Path) -> None:
    """The same with real SUMO runs (cosim.run_to_dir in fresh spawned processes)."""
    kill_midway_and_restart(tmp_path, "random:2,random:0", "None", None, 1, 300.0)


@pytest.mark.sumo
@pytest.mark.slow
def test_dask_real_runs_reuse_one_worker_process(tmp_path: Path) -> None:
    """Two real SUMO runs one after the other in the same Dask worker process."""
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "batch"
    specs = make_specs(["random:2"], ["paper", "smooth"])
    with distributed.LocalCluster(
        processes=True, n_workers=1, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address.replace("tcp://", "dask://")
        report = run_batch(specs, out, executor=address, progress=False)
    assert report.failures == [] and report.finished == 2
    frame = pd.read_parquet(out / "metrics.parquet")
    assert set(frame["policy"]) == {"paper", "smooth"} and (frame["steps"] > 0).all()
    assert set(frame["outcome"]) <= {"reached_goal", "collision", "timeout"}
