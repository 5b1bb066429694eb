"""Policy ``replan``'s refresher on e1's real plan: a car that is not parked goes into the field
only where it matters. A car across the route ahead makes a new route round it; a car near the
ego but off the route ahead leaves the route, and the field, as they are (no solve at all)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cosim import ParkingSim, RunConfig
from cosim.drivers.plan import make_plan
from cosim.drivers.refresh import FieldRefresher, _crosses
from cosim.world.adapter import rectangles
from cosim.world.observation import Observation, OtherCars
from planner.marks import arc_length
from sumo_net import builtin_scenario

pytestmark = pytest.mark.sumo


def _with_car(obs: Observation, x: float, y: float, psi: float) -> Observation:
    """``obs`` with one more car, not parked and standing, its centre at (x, y) [m]."""
    o = obs.others
    length, width = 4.5, 1.8  # [m]
    centre = np.array([[x, y]])
    others = OtherCars(
        ids=(*o.ids, "blocker"),
        centres=np.vstack([o.centres, centre]),
        headings=np.append(o.headings, psi),
        speeds=np.append(o.speeds, 0.0),
        lengths=np.append(o.lengths, length),
        widths=np.append(o.widths, width),
        parked=np.append(o.parked, False),
        velocities=np.vstack([o.velocities, [[0.0, 0.0]]]),
        moving=np.append(o.moving, False),
        rects=np.concatenate(
            [o.rects, rectangles(centre, np.array([psi]), np.array([length]), np.array([width]))]
        ),
        yaw_rates=np.append(o.yaw_rates, 0.0),
    )
    return dataclasses.replace(obs, others=others)


@pytest.fixture(scope="module")
def e1():
    config = RunConfig(seed=0, policy="replan")
    scenario = builtin_scenario("e1")
    with ParkingSim(scenario, config) as sim:
        obs = sim.reset(seed=0)
        ctx = sim.context
    return config, ctx, obs


def _plan(e1):
    config, ctx, _ = e1
    return make_plan(ctx.geometry, ctx.scenario, ctx.parked, config)


def test_a_car_across_the_route_ahead_gets_a_route_round_it(e1):
    config, _, obs = e1
    plan = _plan(e1)
    poses = plan.current.poses
    k = int(np.searchsorted(arc_length(poses), 14.0))  # 14 m along the route
    x, y, psi = poses[k]
    blocked = _with_car(obs, x, y, psi)
    refresher = FieldRefresher(config, plan.grid.occupied.size)
    cells, _ = refresher._cars_mask(plan, blocked)
    assert _crosses(plan, cells, poses)
    assert refresher.refresh(plan, plan.field, blocked, poses)
    assert refresher.refreshes == 1
    assert not _crosses(plan, cells, plan.current.poses)  # the new route passes it
    # its body keeps clear of the car
    far = np.hypot(*(plan.current.poses[:, :2] - [x, y]).T)
    assert far.min() > 1.8 / 2 + config.vehicle.width / 2


def test_a_car_off_the_route_ahead_changes_nothing(e1):
    config, _, obs = e1
    plan = _plan(e1)
    before = plan.current.poses.copy()
    s = obs.ego
    # 6 m behind the ego, facing the same way: near, but not on the route still to drive
    behind = _with_car(obs, s.x - 6.0 * math.cos(s.psi), s.y - 6.0 * math.sin(s.psi), s.psi)
    refresher = FieldRefresher(config, plan.grid.occupied.size)
    assert refresher._cars_mask(plan, behind) is not None  # it is near enough to count
    assert not refresher.refresh(plan, plan.field, behind, before)
    assert refresher.refreshes == 0  # not even solved
    assert np.array_equal(plan.current.poses, before)
