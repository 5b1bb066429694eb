"""A run's results as objects with ``to_pandas()``: the step log and tracks as DataFrames, built
once at the end of a run from the recorder's tuples."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from cosim.runs.loop import RawRun
from cosim.runs.recorder import STEP_COLUMNS, TRACK_COLUMNS

TRACK_DTYPES = dict(
    zip(
        TRACK_COLUMNS,
        ("int64", "float64", "str", "float64", "float64", "float64", "float64", "bool", "str"),
        strict=True,
    )
)


@dataclass
class RunResult:
    """One co-simulation: per-step records, other cars' tracks, the plan and a summary."""

    steps: pd.DataFrame
    tracks: pd.DataFrame
    summary: dict[str, Any]
    path: np.ndarray  # (k, 2) planned rear-axle path [m]
    marks: np.ndarray  # (m, 3) orientation marks x, y [m], heading [rad]
    raw: RawRun | None = None  # the in-memory run (grid, field, geometry) when freshly simulated

    def to_pandas(self) -> pd.DataFrame:
        """The tidy per-step DataFrame."""
        return self.steps

    @classmethod
    def from_raw(cls, raw: RawRun) -> RunResult:
        """Build the DataFrames once, at the end of a run."""
        steps = pd.DataFrame.from_records(raw.steps, columns=list(STEP_COLUMNS))
        steps["mode"] = steps["mode"].astype("category")
        steps["reason"] = steps["reason"].astype(str)
        tracks = (
            pd.DataFrame.from_records(raw.tracks, columns=list(TRACK_COLUMNS))
            if raw.tracks
            else pd.DataFrame({c: pd.Series(dtype=t) for c, t in TRACK_DTYPES.items()})
        )  # a free area with no other car has no tracks, but the columns stay
        return cls(steps, tracks, raw.summary, raw.path, raw.marks, raw)
