"""The forward speed cap of searched manoeuvres on e1's real plan: the run's manoeuvre_speed where
the car's rectangle passes close to a parked car or the lot's edge, faster where it keeps room,
and the slow one whenever a car that is not parked is near."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.drivers.behaviours import drive as P
from tests.cosim.test_refresh_policy import _with_car

pytestmark = pytest.mark.sumo


def test_the_manoeuvre_cap_follows_the_clearance_ahead(e1_driver):
    config, driver, obs = e1_driver
    route = driver.plan.current
    marks = np.flatnonzero(route.in_manoeuvre & (route.marks[:, 3] > 0))
    assert len(marks) > 3
    clear, s_marks = P.mark_clearance(driver.state)
    caps = np.array([P.manoeuvre_cap(driver.state, obs, int(k)) for k in marks])
    assert (caps >= config.manoeuvre_speed).all() and (caps <= P.MANOEUVRE_OPEN_SPEED).all()
    for k, cap in zip(marks, caps, strict=True):
        window = (s_marks >= s_marks[k - 1 if k else k]) & (
            s_marks <= s_marks[k] + P.MANOEUVRE_LOOK
        )
        tight = clear[window].min()
        if tight <= P.MANOEUVRE_TIGHT:
            assert cap == config.manoeuvre_speed
        if tight >= P.MANOEUVRE_OPEN:
            assert cap == P.MANOEUVRE_OPEN_SPEED
    # e1's manoeuvre has both: room where it starts, parked cars close where it ends in the bay
    assert caps.max() > config.manoeuvre_speed + 0.3
    assert caps[-1] == config.manoeuvre_speed


def test_a_car_that_is_not_parked_nearby_keeps_the_manoeuvre_slow(e1_driver):
    config, driver, obs = e1_driver
    route = driver.plan.current
    marks = np.flatnonzero(route.in_manoeuvre & (route.marks[:, 3] > 0))
    k = int(marks[np.argmax([P.manoeuvre_cap(driver.state, obs, int(m)) for m in marks])])
    assert P.manoeuvre_cap(driver.state, obs, k) > config.manoeuvre_speed
    s = obs.ego
    near = _with_car(obs, s.x + 10.0, s.y, 0.0)  # 10 m from the ego, standing, not parked
    assert P.manoeuvre_cap(driver.state, near, k) == config.manoeuvre_speed
    far = _with_car(obs, s.x + 40.0, s.y, 0.0)
    assert P.manoeuvre_cap(driver.state, far, k) == P.manoeuvre_cap(driver.state, obs, k)
