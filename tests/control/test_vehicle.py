"""Kinematic bicycle model: limits (property tests), straight driving, exact circles, footprint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control import Command, ControlError, VehicleParams, VehicleState
from control.vehicle import footprint, front_point, step_arrays, step_vehicle

P = VehicleParams()
finite = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
states = st.builds(
    VehicleState,
    x=finite,
    y=finite,
    psi=st.floats(min_value=-math.pi, max_value=math.pi),
    v=st.floats(min_value=0.0, max_value=P.max_speed),
    steer=st.floats(min_value=-P.max_steer, max_value=P.max_steer),
)
commands = st.builds(
    Command,
    steer=st.floats(min_value=-3.0, max_value=3.0),
    accel=st.floats(min_value=-20.0, max_value=20.0),
)
dts = st.floats(min_value=0.01, max_value=0.5)


@settings(max_examples=300, deadline=None)
@given(states, commands, dts)
def test_limits_always_hold(state: VehicleState, cmd: Command, dt: float) -> None:
    nxt = step_vehicle(state, cmd, dt, P)
    eps = 1e-9
    assert abs(nxt.steer) <= P.max_steer + eps
    assert abs(nxt.steer - state.steer) <= P.max_steer_rate * dt + eps
    assert -eps <= nxt.v <= P.max_speed + eps
    assert -P.max_decel * dt - eps <= nxt.v - state.v <= P.max_accel * dt + eps
    moved = math.hypot(nxt.x - state.x, nxt.y - state.y)
    assert moved <= P.max_speed * dt + eps
    # the car never moves backwards when reversing is not allowed
    forward = (nxt.x - state.x) * math.cos(state.psi) + (nxt.y - state.y) * math.sin(state.psi)
    assert forward >= -1e-9
    assert -math.pi <= nxt.psi <= math.pi


@settings(max_examples=200, deadline=None)
@given(states, st.floats(min_value=-5.0, max_value=5.0), dts)
def test_zero_steer_drives_straight(state: VehicleState, accel: float, dt: float) -> None:
    start = VehicleState(state.x, state.y, state.psi, state.v, 0.0)
    s = start
    for _ in range(5):
        s = step_vehicle(s, Command(0.0, accel), dt, P)
    assert s.steer == 0.0
    assert math.isclose(math.sin(s.psi - start.psi), 0.0, abs_tol=1e-12)
    # displacement lies on the heading line through the start
    dx, dy = s.x - start.x, s.y - start.y
    lateral = -dx * math.sin(start.psi) + dy * math.cos(start.psi)
    assert abs(lateral) <= 1e-9 * (1 + abs(start.x) + abs(start.y))


@pytest.mark.parametrize("steer", [0.1, 0.35, -0.6])
def test_constant_steer_follows_the_analytic_circle(steer: float) -> None:
    v, dt = 2.0, 0.1
    radius = P.wheelbase / math.tan(abs(steer))  # [m]
    s = VehicleState(1.0, -2.0, 0.4, v, steer)
    sign = math.copysign(1.0, steer)
    cx = s.x - sign * radius * math.sin(s.psi)
    cy = s.y + sign * radius * math.cos(s.psi)
    n = round(2 * math.pi * radius / (v * dt))
    for _ in range(n):
        s = step_vehicle(s, Command(steer, 0.0), dt, P)
        assert math.isclose(math.hypot(s.x - cx, s.y - cy), radius, rel_tol=1e-12)
    # after one full revolution (to within one step of distance) the car is back at its start
    travelled = n * v * dt
    expected_angle = 0.4 + sign * travelled / radius
    assert math.isclose(math.cos(s.psi), math.cos(expected_angle), abs_tol=1e-9)
    assert math.isclose(math.sin(s.psi), math.sin(expected_angle), abs_tol=1e-9)


def test_full_steer_radius_matches_params() -> None:
    s = VehicleState(0.0, 0.0, 0.0, 1.0, 0.0)
    for _ in range(200):
        s = step_vehicle(s, Command(5.0, 0.0), 0.1, P)
    assert s.steer == pytest.approx(P.max_steer)
    # centre of the full-lock circle is at (x, y + R) of a point driven at full lock
    r = P.min_turning_radius
    cx, cy = s.x - r * math.sin(s.psi), s.y + r * math.cos(s.psi)
    s2 = step_vehicle(s, Command(5.0, 0.0), 0.1, P)
    assert math.hypot(s2.x - cx, s2.y - cy) == pytest.approx(r, rel=1e-12)


def test_speed_saturation_distance_is_exact() -> None:
    # from 2.9 m/s with 1.5 m/s^2 for 1 s: reaches 3.0 after 1/15 s, then cruises
    s = step_vehicle(VehicleState(0, 0, 0, 2.9, 0), Command(0.0, 10.0), 1.0, P)
    t = 0.1 / 1.5
    assert s.v == 3.0
    assert s.x == pytest.approx(2.9 * t + 0.75 * t**2 + 3.0 * (1 - t), rel=1e-12)
    # braking to a stop mid-period does not reverse
    s = step_vehicle(VehicleState(0, 0, 0, 1.0, 0), Command(0.0, -10.0), 1.0, P)
    assert s.v == 0.0 and s.x == pytest.approx(1.0 / (2 * 4.0))


def test_reverse_is_possible_when_allowed() -> None:
    s = step_vehicle(VehicleState(0, 0, 0, 0.0, 0), Command(0.0, -1.0), 0.5, P, allow_reverse=True)
    assert s.v == pytest.approx(-0.5) and s.x < 0
    s = step_vehicle(VehicleState(0, 0, 0, 0.0, 0), Command(0.0, -1.0), 0.5, P)
    assert s.v == 0.0 and s.x == 0.0


def test_arrays_match_scalar() -> None:
    rng = np.random.default_rng(3)
    n = 50
    x, y, psi = rng.normal(size=n), rng.normal(size=n), rng.uniform(-3, 3, n)
    v, d = rng.uniform(0, 3, n), rng.uniform(-0.6, 0.6, n)
    cs, ca = rng.uniform(-1, 1, n), rng.uniform(-5, 3, n)
    out = step_arrays(x, y, psi, v, d, cs, ca, 0.1, P)
    for i in range(n):
        s = step_vehicle(
            VehicleState(x[i], y[i], psi[i], v[i], d[i]), Command(cs[i], ca[i]), 0.1, P
        )
        assert np.allclose([s.x, s.y, s.psi, s.v, s.steer], [o[i] for o in out], atol=1e-12)


def test_bad_inputs_raise_control_error() -> None:
    with pytest.raises(ControlError, match="dt"):
        step_vehicle(VehicleState(0, 0, 0), Command(0, 0), 0.0, P)
    with pytest.raises(ControlError, match="finite"):
        step_vehicle(VehicleState(0, 0, 0), Command(float("nan"), 0), 0.1, P)


def test_footprint_and_front_point() -> None:
    s = VehicleState(1.0, 2.0, math.pi / 2)
    fp = footprint(s, P)
    # heading north: rear bumper 0.9 m south of the axle, front bumper 3.6 m north, 0.9 m each side
    expected = np.array([[1.9, 1.1], [1.9, 5.6], [0.1, 5.6], [0.1, 1.1]])
    assert np.allclose(fp, expected)
    assert np.allclose(front_point(s, P), [1.0, 5.6])
    # rectangle area and centre
    centre = fp.mean(axis=0)
    assert np.allclose(centre, [1.0, 2.0 + P.rear_to_centre])
    xs, ys = fp[:, 0], fp[:, 1]
    area = 0.5 * abs(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1)))
    assert area == pytest.approx(P.length * P.width)


def test_reverse_gear_limits_speed_and_brakes_to_zero() -> None:
    # accel counts along the direction of travel: +accel speeds up backwards
    s = VehicleState(0, 0, 0, 0.0, 0)
    for _ in range(40):
        s = step_vehicle(s, Command(0.0, 1.5), 0.1, P, gear=-1)
        assert -P.max_reverse_speed <= s.v <= 0.0
    assert s.v == -P.max_reverse_speed and s.x < -3.0 and s.y == 0.0
    # braking in reverse stops at v = 0 and does not drive off forwards
    for _ in range(10):
        s = step_vehicle(s, Command(0.0, -4.0), 0.1, P, gear=-1)
        assert s.v <= 0.0
    assert s.v == 0.0
    x_stop = s.x
    s = step_vehicle(s, Command(0.0, -4.0), 0.1, P, gear=-1)
    assert s.x == x_stop
    # a forward speed is clipped to 0 when stepping in reverse
    s = step_vehicle(VehicleState(0, 0, 0, 0.5, 0), Command(0.0, 0.0), 0.1, P, gear=-1)
    assert s.v == 0.0 and s.x == 0.0


def test_reverse_gear_arc_turns_the_other_way() -> None:
    # reversing with left steer: the rear axle moves back and the heading turns clockwise
    s = VehicleState(0, 0, 0, -1.0, 0.3)
    s = step_vehicle(s, Command(0.3, 0.0), 0.5, P, gear=-1)
    assert s.psi == pytest.approx(-0.5 * math.tan(0.3) / P.wheelbase, rel=1e-12)
    assert s.x < 0 and s.y > 0


def test_forward_gear_is_the_old_default_and_bad_gears_raise() -> None:
    rng = np.random.default_rng(5)
    n = 30
    x, y, psi = rng.normal(size=n), rng.normal(size=n), rng.uniform(-3, 3, n)
    v, d = rng.uniform(0, 3, n), rng.uniform(-0.6, 0.6, n)
    cs, ca = rng.uniform(-1, 1, n), rng.uniform(-5, 3, n)
    a = step_arrays(x, y, psi, v, d, cs, ca, 0.1, P)
    b = step_arrays(x, y, psi, v, d, cs, ca, 0.1, P, gear=np.ones(n))
    for u, w in zip(a, b, strict=True):
        assert np.array_equal(u, w)
    with pytest.raises(ControlError, match="gear"):
        step_vehicle(VehicleState(0, 0, 0), Command(0, 0), 0.1, P, gear=0)
    with pytest.raises(ControlError, match="allow_reverse"):
        step_vehicle(VehicleState(0, 0, 0), Command(0, 0), 0.1, P, gear=-1, allow_reverse=True)
