"""Batch runs: many co-simulations, one SUMO per process, resumable, on a local pool or Dask.

Layout of a batch folder ``DIR``:

- ``DIR/runs/<id>/`` one finished run each (``id`` like ``e1__smooth__s0``), written by
  :func:`cosim.run_to_dir` into a hidden temporary sibling and renamed into place, so a folder that
  exists is complete. A finished run is never redone nor overwritten.
- ``DIR/failed/<id>.json`` a run that raised (or whose worker process died): its error type,
  message and traceback. It is not retried on restart unless ``retry_failed``.
- ``DIR/metrics.parquet`` one row per finished or failed run (:func:`cosim.analysis.run_metrics`;
  failed runs have ``outcome == "error"`` and an ``error`` column), rewritten atomically after
  every run and at the end, so a killed batch loses nothing; a restart rebuilds any missing rows.

libsumo holds one simulation per process, so runs never share a process concurrently: the local
executor is a ``spawn`` process pool whose workers each serve ``runs_per_process`` runs (1 by
default: a fresh process per run), and a process-wide lock serialises runs inside any process
(a Dask worker with several threads then runs them one after the other, which is safe).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import re
import shutil
import sys
import threading
import time
import traceback
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

if TYPE_CHECKING:
    from tqdm import tqdm

from cosim.config import POLICIES as CONFIG_POLICIES
from cosim.errors import CosimError
from cosim.runs.analysis import METRIC_DOCS, run_dir_metrics, tidy_frame
from cosim.runs.jsonfile import write_json

POLICIES: tuple[str, ...] = CONFIG_POLICIES
RUNS, FAILED, METRICS = "runs", "failed", "metrics.parquet"
STALE_TMP_S = 120.0  # [s] a hidden temp run folder older than this belongs to a killed run
_RANDOM = re.compile(r"^(random|busy):(\d+)(?:-(\d+))?$")  # a generator and seeds
_RANGE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):(\d+)-(\d+)$")  # NAME:LO-HI, any generator
_RUN_LOCK = threading.Lock()  # libsumo: at most one simulation at a time in one process

RunFn = Callable[..., dict[str, Any]]


class BatchError(CosimError):
    """A batch cannot be set up: bad scenario list, policy, worker count or executor address."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a batch: scenario reference, supervisor policy and run seed."""

    ref: str  # e1, e2, random:SEED or a path to a scenario .toml
    policy: str
    seed: int = 0

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise BatchError(f"policy {self.policy!r} is unknown; use one of {list(POLICIES)}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise BatchError(f"seed {self.seed!r} must be an integer >= 0")
        if not self.ref:
            raise BatchError("an empty scenario reference; give e1, e2, random:SEED or a .toml")

    @property
    def run_id(self) -> str:
        """Folder name of the run, e.g. ``e1__smooth__s0`` or ``random-17__paper__s0``."""
        m = _RANDOM.match(self.ref)
        if m:
            slug = f"{m.group(1)}-{int(m.group(2))}"
        elif self.ref.endswith(".toml"):
            slug = Path(self.ref).stem
        else:
            slug = self.ref
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", slug).strip("-.") or "scenario"
        return f"{slug}__{self.policy}__s{self.seed}"


def parse_scenarios(text: str) -> list[str]:
    """``"e1,e2,random:0-3"`` -> ``["e1", "e2", "random:0", ..., "random:3"]`` (ranges inclusive,
    duplicates dropped, order kept). Only the list's form is checked here; :func:`check_specs`
    also resolves each entry."""
    entries = _scenario_entries(text)
    bad = [why for _, _, why in entries if why]
    if bad:
        raise BatchError(_listing("the scenario list", bad))
    return list(dict.fromkeys(ref for _, refs, _ in entries for ref in refs))


def _scenario_entries(text: str) -> list[tuple[str, list[str], str]]:
    """Each entry of ``text``: the entry, the references it stands for (a range ``NAME:LO-HI``
    of any generator ``NAME`` expanded, anything else as it is) and why its form is wrong
    (``""`` when it is not)."""
    entries: list[tuple[str, list[str], str]] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        m = _RANGE.match(item)
        if m:
            name, lo, hi = m.group(1), int(m.group(2)), int(m.group(3))
            refs = [f"{name}:{k}" for k in range(lo, hi + 1)]
            why = "" if refs else f"the range is empty; write {name}:LOW-HIGH with LOW <= HIGH"
            entries.append((item, refs, why))
        elif item.startswith(("random", "busy")) and not _RANDOM.match(item):
            gen = "busy" if item.startswith("busy") else "random"
            entries.append((item, [], f"not a {gen} range; write {gen}:SEED or {gen}:LO-HI"))
        else:
            entries.append((item, [item], ""))
    if not entries:
        entries.append((text, [], "no scenario in the list; give e.g. e1,e2,random:0-199"))
    return [(item, refs, f"{item!r}: {why}" if why else "") for item, refs, why in entries]


def parse_policies(text: str) -> list[str]:
    """``"paper,smooth"`` -> ``["paper", "smooth"]``, each checked against :data:`POLICIES`."""
    wanted, why = _policies(text)
    if why:
        raise BatchError(why)
    return wanted


def _policies(text: str) -> tuple[list[str], str]:
    """The policies of a comma list, and why the list is bad (``""`` when it is not)."""
    wanted = list(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    unknown = [p for p in wanted if p not in POLICIES]
    if unknown or not wanted:
        return wanted, f"policies {unknown or text!r} unknown; use a comma list of {list(POLICIES)}"
    return wanted, ""


def _listing(what: str, bad: Sequence[str]) -> str:
    """One message with a line per bad entry."""
    head = f"{what} has {len(bad)} bad entr{'y' if len(bad) == 1 else 'ies'}"
    return head + " (nothing was run or written):\n" + "\n".join(f"  {line}" for line in bad)


def _ref_problem(ref: str, resolve: Callable[[str], object]) -> str | None:
    """Why ``ref`` does not resolve to a scenario, or None when it does."""
    from sumo_net import NetBuildError, ScenarioError

    try:
        resolve(ref)
    except (ScenarioError, NetBuildError, OSError) as exc:  # what a user can get wrong
        return str(exc)
    return None


def check_specs(
    scenarios: str,
    policies: str,
    seed: int = 0,
    resolve: Callable[[str], object] | None = None,
) -> list[RunSpec]:
    """The runs of a batch, every entry checked before any run starts or any file is written.

    Every entry of ``scenarios`` (a comma list: names, ranges ``NAME:LO-HI``, ``.toml`` and
    TPCAP ``.csv`` files) must resolve with ``resolve`` (default
    :func:`sumo_net.resolve_scenario`, the resolver the runs use, so a new generator is checked
    with no change here), and every entry of ``policies`` must be in :data:`POLICIES`. One
    :class:`BatchError` lists every bad entry, in the order given. What fails only while a run
    runs (a net that netconvert refuses, a run that raises) stays a ``failed/`` record.
    """
    from sumo_net import resolve_scenario

    resolver = resolve_scenario if resolve is None else resolve
    bad: list[str] = []
    entries = _scenario_entries(scenarios)
    for item, refs, why in entries:
        problems = [p for ref in refs if (p := _ref_problem(ref, resolver)) is not None]
        if why or problems:
            more = len(problems) - 1
            tail = (
                f" (and {more} more seed{'s' if more > 1 else ''} of the range)" if more > 0 else ""
            )
            bad.append(why or f"{item!r}: {problems[0]}{tail}")
    wanted, why = _policies(policies)
    if why:
        bad.append(why)
    if bad:
        raise BatchError(_listing("the batch", bad))
    return make_specs(list(dict.fromkeys(r for _, refs, _ in entries for r in refs)), wanted, seed)


def make_specs(refs: Sequence[str], policies: Sequence[str], seed: int = 0) -> list[RunSpec]:
    """Every scenario with every policy, in that order."""
    specs = [RunSpec(ref, policy, seed) for ref in refs for policy in policies]
    ids = [s.run_id for s in specs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise BatchError(f"scenarios give the same run ids {dup}; rename the .toml files")
    return specs


def is_complete(run_dir: Path) -> bool:
    """A run folder is finished when it holds its summary and steps (it appears atomically)."""
    return (run_dir / "summary.json").is_file() and (run_dir / "steps.parquet").is_file()


def _error_dict(exc: BaseException) -> dict[str, str]:
    return {
        "type": type(exc).__name__,
        "message": str(exc),
        "traceback": "".join(traceback.format_exception(exc)),
    }


# -- the task, run inside a worker process ---------------------------------------------------


def _default_run_fn() -> RunFn:
    from cosim.runs.result import run_to_dir  # imported in the worker: libsumo, torch live there

    return run_to_dir


def _limit_threads(threads: int) -> None:
    # (not NUMBA_NUM_THREADS: numba refuses a change once its threads have started)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def execute_run(
    spec: RunSpec,
    runs_dir: str,
    run_fn: RunFn | None = None,
    figures: bool = False,
    threads: int | None = None,
) -> dict[str, Any]:
    """Run ``spec`` into ``runs_dir/<id>`` and return a record for the batch.

    The record has ``run_id``, ``status`` (``"done"``, ``"skipped"`` when the folder was already
    complete, or ``"failed"``), ``row`` (its metrics, or ``None``), ``error`` (a dict or ``None``)
    and ``wall_s``. Exceptions of the run are caught and returned; it never raises them.
    """
    t0 = time.perf_counter()
    out = Path(runs_dir) / spec.run_id
    record: dict[str, Any] = {"run_id": spec.run_id, "row": None, "error": None, "pid": os.getpid()}
    with _RUN_LOCK:
        if threads:
            _limit_threads(threads)
        try:
            if is_complete(out):
                record["status"] = "skipped"
            else:
                fn = run_fn if run_fn is not None else _default_run_fn()
                fn(spec.ref, out, seed=spec.seed, policy=spec.policy, figures=figures)
                record["status"] = "done"
        except Exception as exc:  # a failing run is recorded and the batch goes on
            # another process may have finished this very run meanwhile (a killed batch's orphan)
            record["status"] = "skipped" if is_complete(out) else "failed"
            record["error"] = None if is_complete(out) else _error_dict(exc)
        if record["status"] != "failed":
            try:
                record["row"] = {**run_dir_metrics(out), "ref": spec.ref}
            except CosimError as exc:
                record["status"], record["error"] = "failed", _error_dict(exc)
    record["wall_s"] = time.perf_counter() - t0
    return record


# -- executors ---------------------------------------------------------------------------------


def _crash_record(spec: RunSpec, why: str) -> dict[str, Any]:
    return {
        "run_id": spec.run_id,
        "status": "failed",
        "row": None,
        "wall_s": math.nan,
        "error": {"type": "WorkerDied", "message": why, "traceback": ""},
    }


@contextmanager
def _child_env(threads: int) -> Iterator[None]:
    """Thread limits inherited by spawned workers (each worker gets its share of the CPUs; the
    field's compiled kernels give the same bits on any number of threads)."""
    keys = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: str(threads) for k in keys})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _local_results(
    specs: list[RunSpec],
    runs_dir: Path,
    run_fn: RunFn | None,
    figures: bool,
    workers: int,
    runs_per_process: int,
) -> Generator[dict[str, Any], None, None]:
    """Records as runs finish, on a spawn process pool; at most ``workers`` runs in flight.

    If a worker process dies (the pool breaks), the runs that were in flight are run again one
    at a time in a pool of their own; one that kills its process there too is recorded failed.
    """
    threads = max(1, (os.cpu_count() or 1) // workers)
    ctx = multiprocessing.get_context("spawn")
    queue = list(specs)
    suspects: list[RunSpec] = []
    with _child_env(threads):
        while queue or suspects:
            alone = not queue
            batch, n = (suspects[:1], 1) if alone else (queue, workers)
            if alone:
                suspects = suspects[1:]
            pool = ProcessPoolExecutor(n, mp_context=ctx, max_tasks_per_child=runs_per_process)
            flight: dict[Future[dict[str, Any]], RunSpec] = {}
            broken = False
            try:
                while (batch or flight) and not broken:
                    while batch and len(flight) < n:
                        spec = batch.pop(0)
                        args = (spec, str(runs_dir), run_fn, figures, threads)
                        flight[pool.submit(execute_run, *args)] = spec
                    done, _ = wait(flight, return_when=FIRST_COMPLETED)
                    for fut in done:
                        spec = flight.pop(fut)
                        try:
                            yield fut.result()
                        except BrokenProcessPool:
                            broken = True
                            if alone:
                                yield _crash_record(spec, "the worker process died during the run")
                            else:
                                suspects.append(spec)
                if broken:
                    # the broken pool resolves every future; runs that died go to the suspects
                    wait(flight)
                    for fut, spec in flight.items():
                        try:
                            yield fut.result()
                        except BrokenProcessPool:
                            if alone:
                                yield _crash_record(spec, "the worker process died during the run")
                            else:
                                suspects.append(spec)
                    flight.clear()
            finally:
                pool.shutdown(wait=not broken, cancel_futures=True)
            if not alone:
                queue = batch


def dask_address(executor: str) -> str:
    """``dask://HOST:PORT`` (or ``tcp://HOST:PORT``) -> the scheduler address ``tcp://HOST:PORT``."""
    if executor.startswith("dask://"):
        rest = executor[len("dask://") :]
        return rest if "://" in rest else f"tcp://{rest}"
    if executor.startswith("tcp://"):
        return executor
    raise BatchError(f"executor {executor!r} unknown; use 'local' or 'dask://HOST:PORT'")


def _dask_results(
    specs: list[RunSpec],
    runs_dir: Path,
    run_fn: RunFn | None,
    figures: bool,
    address: str,
) -> Generator[dict[str, Any], None, None]:
    """Records as runs finish on a Dask distributed cluster (``runs_dir`` must be shared)."""
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError) as exc:
        raise BatchError(
            f"cannot reach the Dask scheduler at {address}: {exc}; is it running?"
        ) from exc
    try:
        futures = {
            client.submit(
                execute_run,
                spec,
                str(runs_dir),
                run_fn,
                figures,
                1,
                key=f"parkcosim-{spec.run_id}-{os.getpid()}-{time.time_ns()}",
                pure=False,
            ): spec
            for spec in specs
        }
        for fut in as_completed(futures):
            spec = futures[fut]
            if fut.status == "finished":
                yield fut.result()
            else:
                err = fut.exception()
                yield _crash_record(spec, f"the Dask task failed: {type(err).__name__}: {err}")
    finally:
        client.close()


# -- the batch -----------------------------------------------------------------------------------


@dataclass
class BatchReport:
    """What one :func:`run_batch` call did, and the throughput it measured."""

    out_dir: Path
    total: int  # runs asked for
    already_done: int  # finished before this call (never redone)
    already_failed: int  # recorded failed before this call and not retried
    finished: int = 0  # runs finished by this call
    failed: int = 0  # runs that failed in this call
    wall_s: float = 0.0  # [s] time spent running the pending runs
    workers: int = 1
    executor: str = "local"
    failures: list[str] = field(default_factory=list)

    @property
    def runs_per_min(self) -> float:
        """Runs (finished or failed) per minute of wall time in this call."""
        n = self.finished + self.failed
        return 60.0 * n / self.wall_s if self.wall_s > 0 else math.nan


def _failure_row(spec: RunSpec, error: dict[str, Any]) -> dict[str, Any]:
    return {
        "run_id": spec.run_id,
        "ref": spec.ref,
        "scenario": spec.ref,
        "seed": spec.seed,
        "policy": spec.policy,
        "outcome": "error",
        "success": False,
        "collision": False,
        "error": f"{error.get('type')}: {error.get('message')}",
    }


def write_metrics(out_dir: Path, rows: dict[str, dict[str, Any]]) -> Path:
    """Write ``out_dir/metrics.parquet`` atomically (temp file, then rename)."""
    path = Path(out_dir) / METRICS
    tmp = path.with_name(f".{METRICS}.{os.getpid()}.tmp")
    tidy_frame(rows.values()).to_parquet(tmp, index=False)
    os.replace(tmp, path)
    return path


def _clean_stale_tmp(runs_dir: Path) -> None:
    now = time.time()
    for d in runs_dir.iterdir():
        if d.name.startswith(".") and d.is_dir() and now - d.stat().st_mtime > STALE_TMP_S:
            shutil.rmtree(d, ignore_errors=True)


def _known_rows(out_dir: Path, specs: list[RunSpec], retry_failed: bool) -> dict[str, dict]:
    """Rows of every finished run and recorded failure already in ``out_dir``."""
    refs = {s.run_id: s.ref for s in specs}
    cached: dict[str, dict[str, Any]] = {}
    if (out_dir / METRICS).is_file():
        try:
            frame = pd.read_parquet(out_dir / METRICS)
            cached = {r["run_id"]: r for r in frame.to_dict("records")}
        except (OSError, ValueError):
            cached = {}  # unreadable: rebuilt from the run folders below
    rows: dict[str, dict[str, Any]] = {}
    for d in sorted((out_dir / RUNS).iterdir()):
        if d.name.startswith(".") or not is_complete(d):
            continue
        row = cached.get(d.name)
        if row is None or row.get("outcome") == "error" or any(k not in row for k in METRIC_DOCS):
            try:
                row = {**run_dir_metrics(d), "ref": refs.get(d.name, "")}
            except CosimError as exc:  # a finished run whose steps cannot be analysed
                row = {"run_id": d.name, "ref": refs.get(d.name, ""), "outcome": "error"}
                row["error"] = f"{type(exc).__name__}: {exc}"
        rows[d.name] = row
    if not retry_failed:
        for f in sorted((out_dir / FAILED).glob("*.json")):
            if f.stem not in rows:
                rec = json.loads(f.read_text())
                spec = RunSpec(rec["ref"], rec["policy"], int(rec["seed"]))
                rows[f.stem] = _failure_row(spec, rec["error"])
    return rows


def run_batch(
    specs: Sequence[RunSpec],
    out_dir: Path,
    *,
    workers: int = 1,
    executor: str = "local",
    run_fn: RunFn | None = None,
    figures: bool = False,
    retry_failed: bool = False,
    runs_per_process: int = 1,
    progress: bool = True,
) -> BatchReport:
    """Run every spec not yet finished into ``out_dir/runs``; see the module docstring.

    ``run_fn`` replaces :func:`cosim.run_to_dir` (same signature; it must be importable by
    name in the worker processes). ``executor`` is ``"local"`` or ``"dask://HOST:PORT"``.
    """
    specs = list(specs)
    address = _check_batch(specs, workers, runs_per_process, executor)
    out_dir = Path(out_dir).resolve()  # absolute: Dask workers may run elsewhere
    runs_dir = out_dir / RUNS
    runs_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / FAILED).mkdir(exist_ok=True)
    _clean_stale_tmp(runs_dir)

    rows = _known_rows(out_dir, specs, retry_failed)
    done_before = sum(1 for s in specs if is_complete(runs_dir / s.run_id))
    failed_before = sum(
        1 for s in specs if s.run_id in rows and rows[s.run_id].get("outcome") == "error"
    )
    todo = [s for s in specs if s.run_id not in rows]
    report = BatchReport(
        out_dir, len(specs), done_before, failed_before, workers=workers, executor=executor
    )
    write_metrics(out_dir, rows)
    if not todo:
        return report
    results = (
        _local_results(todo, runs_dir, run_fn, figures, workers, runs_per_process)
        if address is None
        else _dask_results(todo, runs_dir, run_fn, figures, address)
    )
    bar = _progress_bar(len(specs), done_before + failed_before, progress)
    t0 = time.perf_counter()
    try:
        by_id = {s.run_id: s for s in specs}
        for rec in results:
            _take_result(by_id[rec["run_id"]], rec, out_dir, rows, report)
            if bar is not None:
                bar.set_postfix(failed=report.failed, refresh=False)
                bar.update(1)
    finally:
        report.wall_s = time.perf_counter() - t0
        results.close()
        if bar is not None:
            bar.close()
        write_metrics(out_dir, rows)
    return report


def _check_batch(
    specs: list[RunSpec], workers: int, runs_per_process: int, executor: str
) -> str | None:
    """The Dask address (None: local); :class:`BatchError` for a bad worker count or executor,
    or a run that appears twice."""
    if not isinstance(workers, int) or workers < 1:
        raise BatchError(f"workers={workers!r} must be an integer >= 1")
    if not isinstance(runs_per_process, int) or runs_per_process < 1:
        raise BatchError(f"runs_per_process={runs_per_process!r} must be an integer >= 1")
    address = None if executor == "local" else dask_address(executor)
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise BatchError("the same run appears twice in the batch; remove the duplicate")
    return address


def _take_result(
    spec: RunSpec,
    rec: dict[str, Any],
    out_dir: Path,
    rows: dict[str, dict[str, Any]],
    report: BatchReport,
) -> None:
    """Book one worker record: its metrics row (or failure file and row), then the metrics."""
    failed_dir = out_dir / FAILED
    if rec["status"] == "failed":
        write_json(
            failed_dir / f"{spec.run_id}.json",
            {"ref": spec.ref, "policy": spec.policy, "seed": spec.seed, "error": rec["error"]},
        )
        rows[spec.run_id] = _failure_row(spec, rec["error"])
        report.failed += 1
        report.failures.append(f"{spec.run_id}: {rows[spec.run_id]['error']}")
    else:
        (failed_dir / f"{spec.run_id}.json").unlink(missing_ok=True)
        rows[spec.run_id] = rec["row"]
        report.finished += 1
    write_metrics(out_dir, rows)


def _progress_bar(total: int, initial: int, enabled: bool) -> tqdm | None:
    """A tqdm bar on stderr, or None when ``enabled`` is false."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc="batch", file=sys.stderr)


def read_metrics(out_dir: Path) -> pd.DataFrame:
    """``out_dir/metrics.parquet`` of a batch folder."""
    path = Path(out_dir) / METRICS
    if not path.is_file():
        raise BatchError(f"{path} does not exist; run `parkcosim batch --out {out_dir}` first")
    return pd.read_parquet(path)
