"""Checks of scenario numbers shared by the schema's dataclasses: a bad value raises
:class:`ScenarioError` naming the key, the value, the allowed range and its unit."""

from __future__ import annotations

import math

from sumo_net.errors import ScenarioError


def checked_number(value: object, lo: float, hi: float, key: str, unit: str) -> float:
    """``value`` as a float, if it is a finite number in ``[lo, hi]`` (``unit``); else
    ScenarioError for ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{key} = {value!r} is not a number; allowed {lo}..{hi} {unit}")
    if not lo <= value <= hi:
        raise ScenarioError(f"{key} = {value!r} is out of range; allowed {lo}..{hi} {unit}")
    return float(value)


def check_field(obj: object, name: str, lo: float, hi: float, key: str, unit: str) -> None:
    """Check the number in field ``name`` of the frozen dataclass ``obj`` (see
    :func:`checked_number`) and store it back as a float."""
    object.__setattr__(obj, name, checked_number(getattr(obj, name), lo, hi, key, unit))
