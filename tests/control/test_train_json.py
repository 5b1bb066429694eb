"""The tracker's metadata file is strict JSON (no NaN or Infinity), like every file we write."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from control.train import _strict_json


def _refuse(name: str) -> float:
    raise ValueError(f"{name} is not JSON")


def test_non_finite_values_become_null_at_any_depth() -> None:
    meta = {"losses": [0.5, math.nan], "metrics": {"max": math.inf, "pair": (1.0, -math.inf)}}
    text = json.dumps(_strict_json(meta), allow_nan=False)
    assert json.loads(text, parse_constant=_refuse) == {
        "losses": [0.5, None],
        "metrics": {"max": None, "pair": [1.0, None]},
    }


def test_finite_values_are_kept_as_they_are() -> None:
    meta = {"seed": 0, "name": "nn", "loss": 0.125, "flags": [True, None]}
    assert _strict_json(meta) == meta


def test_the_shipped_tracker_metadata_is_strict_json() -> None:
    path = Path(__file__).parents[2] / "control" / "data" / "tracker.json"
    if not path.exists():
        pytest.fail(f"{path} is missing: the tracker ships its metadata beside its weights")
    json.loads(path.read_text(), parse_constant=_refuse)
