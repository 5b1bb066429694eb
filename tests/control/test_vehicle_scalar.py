"""``step_vehicle``'s scalar fast path gives what ``step_arrays`` gives, bit for bit.

Random states and commands, and the corners where the arithmetic branches or signs of zero
could differ: standing still, zero steer and acceleration, speed limits reached mid-period,
braking through zero (``allow_reverse``), reverse gear, headings at +-pi, negative zeros.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from control import Command, ControlError, VehicleParams, VehicleState
from control.vehicle import step_arrays, step_vehicle


def _reference(
    state: VehicleState, cmd: Command, dt: float, p: VehicleParams, allow_reverse: bool, gear: int
) -> tuple[float, ...]:
    out = step_arrays(
        state.x, state.y, state.psi, state.v, state.steer, cmd.steer, cmd.accel, dt, p,
        allow_reverse=allow_reverse, gear=gear,
    )  # fmt: skip
    return tuple(float(u) for u in out)


def _bits(values: tuple[float, ...]) -> tuple[int, ...]:
    return tuple(int(np.float64(u).view(np.int64)) for u in values)


def _check(state, cmd, dt, p, allow_reverse, gear) -> None:
    got = step_vehicle(state, cmd, dt, p, allow_reverse=allow_reverse, gear=gear)
    fast = (got.x, got.y, got.psi, got.v, got.steer)
    assert all(type(u) is float for u in fast)
    ref = _reference(state, cmd, dt, p, allow_reverse, gear)
    assert _bits(fast) == _bits(ref), (state, cmd, dt, allow_reverse, gear, fast, ref)


SPECIAL = (0.0, -0.0, 1e-300, -1e-300)


@pytest.mark.parametrize("block", range(3))
def test_random_steps_bit_identical(block: int) -> None:
    rng = np.random.default_rng(block)
    p_default = VehicleParams()
    for _ in range(6000):
        p = p_default if rng.random() < 0.5 else VehicleParams(
            wheelbase=float(rng.uniform(2.0, 3.5)),
            max_steer=float(rng.uniform(0.3, 0.8)),
            max_reverse_speed=float(rng.choice([0.0, rng.uniform(0.2, 2.0)])),
        )  # fmt: skip
        gear = int(rng.choice([1, -1]))
        allow_reverse = gear == 1 and bool(rng.random() < 0.4)

        def pick(lo: float, hi: float) -> float:
            if rng.random() < 0.15:
                return float(rng.choice(SPECIAL))
            return float(rng.uniform(lo, hi))

        state = VehicleState(
            pick(-50, 50), pick(-50, 50), pick(-math.pi, math.pi), pick(-4, 4), pick(-1, 1)
        )
        cmd = Command(pick(-1.2, 1.2), pick(-8, 8))
        dt = float(rng.choice([0.1, 0.05, 0.2, rng.uniform(0.001, 1.0)]))
        _check(state, cmd, dt, p, allow_reverse, gear)


def test_corners_bit_identical() -> None:
    p = VehicleParams()
    speeds = (0.0, -0.0, p.max_speed, -p.max_reverse_speed, 0.05, -0.05, 2.99)
    accels = (0.0, -0.0, p.max_accel, -p.max_decel, 100.0, -100.0, 0.3)
    steers = (0.0, -0.0, p.max_steer, -p.max_steer, 2.0, 1e-9)
    headings = (0.0, -0.0, math.pi, -math.pi, math.pi - 1e-12, 3.0)
    n = 0
    for v, a, s, psi in itertools.product(speeds, accels, steers, headings):
        for gear, allow_reverse in ((1, False), (1, True), (-1, False)):
            _check(VehicleState(1.0, -2.0, psi, v, s), Command(s, a), 0.1, p, allow_reverse, gear)
            n += 1
    assert n == len(speeds) * len(accels) * len(steers) * len(headings) * 3


def test_other_inputs_take_the_array_path() -> None:
    """numpy scalars and ints give the same state as plain floats; bad input raises as before."""
    p = VehicleParams()
    a = step_vehicle(VehicleState(1, 2, 0, 1, 0), Command(np.float64(0.2), 1), 0.1, p)
    b = step_vehicle(VehicleState(1.0, 2.0, 0.0, 1.0, 0.0), Command(0.2, 1.0), 0.1, p)
    assert a == b
    with pytest.raises(ControlError, match="finite"):
        step_vehicle(b, Command(math.nan, 0.0), 0.1, p)
    with pytest.raises(ControlError, match="dt"):
        step_vehicle(b, Command(0.0, 0.0), 0.0, p)
    with pytest.raises(ControlError, match="gear"):
        step_vehicle(b, Command(0.0, 0.0), 0.1, p, gear=2)
    with pytest.raises(ControlError, match="allow_reverse"):
        step_vehicle(b, Command(0.0, 0.0), 0.1, p, gear=-1, allow_reverse=True)
