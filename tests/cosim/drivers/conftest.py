"""Hand-built worlds for the behaviours' unit tests: e1's lot built by netconvert (no
simulation), the paper driver reset on it with no parked cars, and observations built by hand."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from control import VehicleState
from cosim import RunConfig
from cosim.drivers.behaviours import DriverState
from cosim.drivers.paper import PaperDriver
from cosim.world.adapter import rectangles
from cosim.world.observation import Context, Observation, OtherCars
from sumo_net import builtin_scenario
from sumo_net.build import build

CAR = (4.5, 1.8)  # [m] length, width of the hand-built cars


def cars(*placed: tuple[str, float, float, float, float, bool]) -> OtherCars:
    """Other cars from (id, x [m], y [m], psi [rad], speed [m/s], parked) each (body centres),
    driving along their heading."""
    n = len(placed)
    centres = np.array([[c[1], c[2]] for c in placed]).reshape(n, 2)
    headings = np.array([c[3] for c in placed])
    speeds = np.array([c[4] for c in placed])
    parked = np.array([c[5] for c in placed], dtype=bool)
    lengths, widths = np.full(n, CAR[0]), np.full(n, CAR[1])
    return OtherCars(
        ids=tuple(c[0] for c in placed),
        centres=centres,
        headings=headings,
        speeds=speeds,
        lengths=lengths,
        widths=widths,
        parked=parked,
        velocities=speeds[:, None] * np.column_stack([np.cos(headings), np.sin(headings)]),
        moving=~parked & (speeds > 0.05),
        rects=rectangles(centres, headings, lengths, widths).reshape(n, 4, 2),
        yaw_rates=np.zeros(n),
    )


def observe(
    state: DriverState,
    ego: VehicleState,
    t: float = 0.0,
    others: OtherCars | None = None,
    yielding: dict[str, np.ndarray] | None = None,
    position_error: float = 10.0,
) -> Observation:
    """An observation at time ``t`` [s] (a controller tick) with the ego at ``ego``: the sonar
    reads 10 m on every beam, the clearances 5 m."""
    beams = np.full(len(state.beam_angles), 10.0)
    return Observation(
        step=int(round(t / state.config.step_length)),
        t=t,
        ego=ego,
        goal=state.context.goal,
        others=others if others is not None else cars(),
        sonar=beams,
        sonar_cars=beams,
        sonar_walls=beams,
        control_tick=True,
        clearance=5.0,
        boundary_clearance=5.0,
        position_error=position_error,
        heading_error=0.0,
        yielding=yielding or {},
    )


def route_pose(state: DriverState, k: int) -> VehicleState:
    """The ego standing on pose ``k`` of the current route."""
    x, y, psi = state.plan.current.poses[k][:3]
    return VehicleState(float(x), float(y), float(psi))


def ahead_on_route(state: DriverState, metres: float) -> tuple[float, float, float]:
    """A pose (x, y, psi) ``metres`` along the current route from its start."""
    poses = state.plan.current.poses
    step = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    k = int(np.searchsorted(np.cumsum(step), metres))
    x, y, psi = poses[min(k, len(poses) - 1)][:3]
    return float(x), float(y), float(psi)


@pytest.fixture(scope="package")
def e1_context(tmp_path_factory: pytest.TempPathFactory) -> Context:
    """e1's lot as netconvert builds it, with no parked cars (nothing simulated)."""
    scenario = builtin_scenario("e1")
    built = build(scenario, Path(tmp_path_factory.mktemp("e1")))
    config = RunConfig(seed=0)
    s = scenario.ego_start
    goals = scenario.goal_poses()
    return Context(
        scenario=scenario,
        geometry=built.geometry,
        config=config,
        vehicle=config.vehicle,
        sonar=config.sonar,
        parked=np.zeros((0, 4, 2)),
        start=VehicleState(s.x, s.y, s.psi),
        goal=goals[0],
        goals=goals,
    )


@pytest.fixture(scope="package")
def e1_driver(e1_context: Context) -> PaperDriver:
    """The paper driver (policy ``smooth``) reset on e1's empty lot; tests take copies."""
    driver = PaperDriver(policy="smooth")
    driver.reset(e1_context)
    return driver


@pytest.fixture
def fresh(e1_driver: PaperDriver) -> Callable[[], PaperDriver]:
    """Copies of :func:`e1_driver`, as it stands after ``reset`` (planning takes seconds)."""
    return lambda: copy.deepcopy(e1_driver)
