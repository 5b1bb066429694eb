"""Scenario references as the CLI takes them: built-in names, ``random:SEED``, ``busy:SEED``,
files.

Kept apart from ``scenario`` so that the random generator and the TPCAP import, which build
on ``scenario``, are not imported by it (no import cycle).
"""

from __future__ import annotations

from pathlib import Path

from sumo_net.demand import busy_scenario
from sumo_net.errors import ScenarioError
from sumo_net.random_gen import random_scenario
from sumo_net.scenario import BUILTINS, Scenario, builtin_scenario, load_scenario
from sumo_net.tpcap import import_tpcap


def resolve_scenario(ref: str | Path) -> Scenario:
    """``e1``, ``e2``, ``e3``, ``random:SEED``, ``busy:SEED``, a ``.toml`` file or a TPCAP
    ``.csv`` case."""
    if isinstance(ref, Path):
        ref = str(ref)
    if ref in BUILTINS:
        return builtin_scenario(ref)
    if ref.startswith("random:"):
        seed = ref.split(":", 1)[1]
        if not seed.isdigit():
            raise ScenarioError(f"scenario {ref!r}: SEED must be an integer >= 0, as in random:7")
        return random_scenario(int(seed))
    if ref.startswith("busy:"):
        seed = ref.split(":", 1)[1]
        if not seed.isdigit():
            raise ScenarioError(f"scenario {ref!r}: SEED must be an integer >= 0, as in busy:7")
        return busy_scenario(int(seed))
    if ref.lower().endswith(".csv"):
        return import_tpcap(ref)
    if ref.endswith(".toml") or Path(ref).is_file():
        return load_scenario(ref)
    raise ScenarioError(
        f"scenario {ref!r} is unknown; allowed: {', '.join(BUILTINS)}, random:SEED, busy:SEED, "
        "a path to a .toml file or a TPCAP case .csv"
    )
