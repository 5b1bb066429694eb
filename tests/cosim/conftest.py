"""Fixtures shared by the cosim tests."""

from __future__ import annotations

import pytest

from cosim import ParkingSim, RunConfig
from cosim.drivers.paper import PaperDriver
from sumo_net import builtin_scenario


@pytest.fixture(scope="module")
def e1_driver():  # type: ignore[no-untyped-def]
    """(config, driver, first observation) of e1 in real SUMO: the driver reset on its lot,
    its plan made, the simulation closed again (for tests of the driver's own checks)."""
    config = RunConfig(seed=0)
    with ParkingSim(builtin_scenario("e1"), config) as sim:
        obs = sim.reset(seed=0)
        driver = PaperDriver()
        driver.reset(sim.context)
    return config, driver, obs
