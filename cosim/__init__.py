"""Co-simulation: the only package that talks to SUMO (libsumo), composing planner and control.

Heavy modules (SUMO, torch, pandas) are imported on first use of a name, so ``cosim.errors`` is
cheap to import.
"""

from __future__ import annotations

import importlib
from typing import Any

from cosim.errors import CosimError, RunDirError, SimulationError

_LAZY = {
    "SumoAdapter": "cosim.world.adapter",
    "ParkingSim": "cosim.world.sim",
    "Observation": "cosim.world.observation",
    "Events": "cosim.world.observation",
    "Context": "cosim.world.observation",
    "RunConfig": "cosim.config",
    "Driver": "cosim.drivers.base",
    "Action": "cosim.drivers.base",
    "DriverRecord": "cosim.drivers.base",
    "PaperDriver": "cosim.drivers.paper",
    "PursuitDriver": "cosim.drivers.simple",
    "ScriptedDriver": "cosim.drivers.simple",
    "run_scenario": "cosim.runs.loop",
    "RunResult": "cosim.runs.frames",
    "read_run": "cosim.runs.result",
    "run_to_dir": "cosim.runs.result",
    "simulate": "cosim.runs.result",
    "write_run": "cosim.runs.result",
}

__all__ = ["CosimError", "RunDirError", "SimulationError", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")
