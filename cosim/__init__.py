"""Co-simulation: the only package that talks to SUMO (libsumo), composing planner and control.

Heavy modules (SUMO, torch, pandas) are imported on first use of a name, so ``cosim.errors`` is
cheap to import.
"""

from __future__ import annotations

import importlib
from typing import Any

from cosim.errors import CosimError, RunDirError, SimulationError

_LAZY = {
    "SumoAdapter": "cosim.adapter",
    "RunConfig": "cosim.loop",
    "run_scenario": "cosim.loop",
    "RunResult": "cosim.result",
    "read_run": "cosim.result",
    "run_to_dir": "cosim.result",
    "simulate": "cosim.result",
    "write_run": "cosim.result",
}

__all__ = ["CosimError", "RunDirError", "SimulationError", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")
