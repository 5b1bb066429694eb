"""Fixtures for sumo_net tests: built scenarios (cached per session) and a libsumo runner."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from sumo_net import BuiltScenario, build, builtin_scenario


@pytest.fixture(scope="session")
def built_e1(tmp_path_factory: pytest.TempPathFactory) -> BuiltScenario:
    return build(builtin_scenario("e1"), tmp_path_factory.mktemp("e1"))


@pytest.fixture(scope="session")
def built_e2(tmp_path_factory: pytest.TempPathFactory) -> BuiltScenario:
    return build(builtin_scenario("e2"), tmp_path_factory.mktemp("e2"))


@pytest.fixture
def libsumo_sim() -> Iterator[Callable[[Path], object]]:
    """Start one libsumo simulation from a .sumocfg; it is always closed afterwards."""
    libsumo = pytest.importorskip("libsumo")
    started = []

    def start(cfg: Path) -> object:
        if started:  # a second start would silently discard the first
            libsumo.close()
        libsumo.start(["sumo", "-c", str(cfg), "--step-length", "0.1", "--no-warnings", "true"])
        started.append(cfg)
        return libsumo

    try:
        yield start
    finally:
        if started:
            libsumo.close()
