"""Fake run functions for the batch tests: importable by name in spawned and Dask workers.

They follow :func:`cosim.run_to_dir`'s signature and write a tiny but real run folder
(``steps.parquet``, ``summary.json``) atomically, and they log every start and finish to
``$PARKCOSIM_FAKE_LOG`` (one line per event, appended with O_APPEND) so tests can count runs.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

LOG_ENV = "PARKCOSIM_FAKE_LOG"
SLEEP_ENV = "PARKCOSIM_FAKE_SLEEP"  # [s] how long each fake run takes


def _log(event: str, out_dir: Path) -> None:
    log = os.environ.get(LOG_ENV)
    if log:
        line = f"{event} {out_dir.name} {os.getpid()} {time.time():.6f}\n"
        fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)


def fake_steps(seed: int) -> pd.DataFrame:
    """Five steps with one justified FC episode; the steering amplitude depends on ``seed``."""
    n = 5
    amp = 0.1 * (1 + seed % 3)  # [rad]
    return pd.DataFrame(
        {
            "step": range(n),
            "t": [0.1 * k for k in range(n)],
            "x": [float(k) for k in range(n)],
            "y": [0.0] * n,
            "steer": [0.0, amp, -amp, amp, 0.0],
            "accel": [0.5, 0.5, -1.0, 0.0, 0.0],
            "mode": ["NN", "FC", "FC", "NN", "NN"],
            "blend": [0.0, 1.0, 1.0, 0.0, 0.0],
            "conflict": [False, True, False, False, False],
            "clearance": [3.0, 2.0, 1.0, 2.0, 3.0],
        }
    )


def fake_run_to_dir(
    ref: str,
    out_dir: Path,
    *,
    seed: int = 0,
    policy: str = "smooth",
    force: bool = False,
    figures: bool = True,
) -> dict[str, Any]:
    """A stand-in for :func:`cosim.run_to_dir`; ``ref`` ``"boom"`` raises, ``"die"`` exits hard."""
    out_dir = Path(out_dir)
    _log("start", out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not force:
        raise RuntimeError(f"{out_dir} is not empty")
    if ref.startswith("boom"):
        raise RuntimeError("SUMO said no (fake)")
    if ref.startswith("die"):
        os._exit(3)
    time.sleep(float(os.environ.get(SLEEP_ENV, "0")))
    scenario_seed = int(ref.split(":")[1]) if ref.startswith("random:") else 0
    summary = {
        "scenario": ref,
        "seed": seed,
        "policy": policy,
        "outcome": "reached_goal" if scenario_seed % 4 else "collision",
        "steps": 5,
    }
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    fake_steps(scenario_seed).to_parquet(tmp / "steps.parquet", index=False)
    (tmp / "summary.json").write_text(json.dumps(summary))
    os.replace(tmp, out_dir)
    _log("end", out_dir)
    return summary


def pure_pursuit_run_to_dir(
    ref: str,
    out_dir: Path,
    *,
    seed: int = 0,
    policy: str = "smooth",
    force: bool = False,
    figures: bool = True,
) -> dict[str, Any]:
    """The real :func:`cosim.run_to_dir` with the pure-pursuit tracker (no NN weights needed)."""
    from cosim.config import RunConfig
    from cosim.runs.result import run_to_dir

    config = RunConfig(seed=seed, policy=policy, tracker="pure-pursuit")
    return run_to_dir(ref, out_dir, force=force, figures=figures, config=config)
