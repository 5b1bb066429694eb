"""Regenerate the golden metrics of the regression suite, on purpose.

    python tools/regen_golden.py            # runs the fixed set, rewrites tests/golden/metrics.json

It runs the fixed set below (both policies) with :func:`cosim.batch.run_batch` and writes each
run's metrics (:func:`cosim.analysis.run_metrics`) to ``tests/golden/metrics.json``. Review the
diff (``git diff tests/golden``) and commit it with the change that explains it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

from cosim.runs.analysis import METRIC_DOCS
from cosim.runs.batch import make_specs, run_batch

REPO = Path(__file__).resolve().parents[1]
GOLDEN_FILE = REPO / "tests" / "golden" / "metrics.json"
GOLDEN_SET: dict[str, Any] = {
    "scenarios": ["e1", "e2", "e3", "random:1", "random:2"],
    "policies": ["paper", "smooth", "replan"],
    "seed": 0,
}
KEYS: tuple[str, ...] = ("outcome", *METRIC_DOCS)
RUNS_PER_PROCESS = 4  # as in tests/cosim/test_regression.py


def _clean(value: Any) -> Any:
    """JSON-safe value: NaN as null, numpy scalars as Python numbers."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def golden_runs(out_dir: Path, workers: int = 2, progress: bool = False) -> dict[str, dict]:
    """Run the golden set into ``out_dir`` and return ``{run_id: {metric: value}}``."""
    specs = make_specs(GOLDEN_SET["scenarios"], GOLDEN_SET["policies"], GOLDEN_SET["seed"])
    report = run_batch(
        specs, out_dir, workers=workers, runs_per_process=RUNS_PER_PROCESS, progress=progress
    )
    if report.failures:
        raise SystemExit("golden runs failed:\n" + "\n".join(report.failures))
    import pandas as pd

    frame = pd.read_parquet(Path(out_dir) / "metrics.parquet").set_index("run_id")
    return {
        s.run_id: {k: _clean(frame.loc[s.run_id, k]) for k in KEYS if k in frame.columns}
        for s in specs
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="keep the runs in this batch folder")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--golden", default=str(GOLDEN_FILE), help="file to write")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="parkcosim-golden-") as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        runs = golden_runs(out, workers=args.workers, progress=True)
    doc = {
        "regenerate": "python tools/regen_golden.py",
        "set": GOLDEN_SET,
        "runs": runs,
    }
    path = Path(args.golden)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2, sort_keys=False, allow_nan=False) + "\n")
    print(f"golden metrics of {len(runs)} runs → {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
