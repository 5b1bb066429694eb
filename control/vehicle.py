"""Kinematic bicycle model of the ego car (rear-axle reference), its footprint and front point.

Integration per controller period ``dt`` (zero-order hold on the command):

1. the wheel angle moves towards the commanded angle at most ``max_steer_rate * dt`` and stays
   within ``+-max_steer`` (the actuator reaches its new angle at the start of the period);
2. the acceleration is clipped to ``[-max_decel, max_accel]`` and the speed to its allowed range;
   the distance travelled is integrated exactly, including reaching a speed limit mid-period.
   The ``gear`` selects the range and the sense of the acceleration: ``gear=+1`` (the default)
   drives forward, speed in ``[0, max_speed]``, ``dv/dt = accel``; ``gear=-1`` reverses, speed in
   ``[-max_reverse_speed, 0]``, ``dv/dt = -accel`` - so in either gear a positive ``accel`` speeds
   the car up in its direction of travel and a negative one brakes it, and braking stops the car
   at ``v = 0`` instead of driving it off the other way (a gear change is the tracker's business,
   at a standstill). The older ``allow_reverse=True`` (forward gear only) keeps its meaning:
   speed in ``[-max_reverse_speed, max_speed]`` with ``dv/dt = accel``, so braking runs through
   zero into reverse;
3. the rear-axle centre moves along the exact circular arc of curvature ``tan(steer) / wheelbase``
   (a straight line for zero steer), written with the chord formula so that it is exact and stable
   for every curvature.

Everything is vectorised: :func:`step_arrays` takes numpy arrays of states (used by training and
batch evaluation); :func:`step_vehicle` is the scalar, :class:`VehicleState` form.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.errors import ControlError
from control.types import Command, VehicleParams, VehicleState

__all__ = ["footprint", "front_point", "step_arrays", "step_vehicle"]

FloatArray = NDArray[np.float64]


def _clip(a: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> FloatArray:
    """``np.clip`` without its per-call overhead (several microseconds on small arrays)."""
    return np.minimum(np.maximum(a, lo), hi)


def _check_dt(dt: float) -> None:
    if not (math.isfinite(dt) and dt > 0):
        raise ControlError(f"dt must be a positive number of seconds, got {dt!r}")


def _check_gear(gear: ArrayLike, allow_reverse: bool) -> FloatArray:
    """Gear(s) as floats +-1; anything else, or reverse gear with ``allow_reverse``, raises."""
    g = np.asarray(gear, dtype=float)
    if not np.all((g == 1.0) | (g == -1.0)):
        raise ControlError(f"gear must be +1 (forward) or -1 (reverse), got {gear!r}")
    if allow_reverse and np.any(g < 0):
        raise ControlError(
            "allow_reverse=True is the forward gear's old 'speed may go negative' switch; with "
            "gear=-1 leave it False (the reverse gear already limits the speed to "
            "[-max_reverse_speed, 0])"
        )
    return g


def step_arrays(
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    v: ArrayLike,
    steer: ArrayLike,
    cmd_steer: ArrayLike,
    cmd_accel: ArrayLike,
    dt: float,
    params: VehicleParams,
    *,
    allow_reverse: bool = False,
    gear: ArrayLike = 1,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Advance arrays of states by one period ``dt`` [s]; returns ``(x, y, psi, v, steer)``.

    All inputs (``gear`` too: +1 forward, -1 reverse, see the module docstring) broadcast against
    each other. Non-finite commands and bad gears raise :class:`ControlError`.
    """
    _check_dt(dt)
    cs = np.asarray(cmd_steer, dtype=float)
    ca = np.asarray(cmd_accel, dtype=float)
    if not (np.all(np.isfinite(cs)) and np.all(np.isfinite(ca))):
        raise ControlError(
            "command steer/accel must be finite numbers; check the controller output"
        )
    x0 = np.asarray(x, dtype=float)
    y0 = np.asarray(y, dtype=float)
    psi0 = np.asarray(psi, dtype=float)
    g = _check_gear(gear, allow_reverse)
    # work in u = g * v, the speed along the direction of travel of the gear (u = v forward)
    v_lo = -params.max_reverse_speed if allow_reverse else 0.0  # [m/s]
    v_hi = np.where(g > 0, params.max_speed, params.max_reverse_speed)  # [m/s]
    v0 = _clip(g * np.asarray(v, dtype=float), v_lo, v_hi)
    d0 = _clip(np.asarray(steer, dtype=float), -params.max_steer, params.max_steer)

    # 1. steering actuator: rate limit, then angle limit
    target = _clip(cs, -params.max_steer, params.max_steer)
    max_delta = params.max_steer_rate * dt  # [rad]
    d1 = _clip(d0 + _clip(target - d0, -max_delta, max_delta), -params.max_steer, params.max_steer)

    # 2. longitudinal: exact distance with the speed saturating at v_lo / v_hi inside the period
    a = _clip(ca, -params.max_decel, params.max_accel)
    v_free = v0 + a * dt
    v1 = _clip(v_free, v_lo, v_hi)
    bound = np.where(v_free > v_hi, v_hi, v_lo)
    saturated = (v_free > v_hi) | (v_free < v_lo)
    safe_a = np.where(a == 0.0, 1.0, a)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        t_sat = np.where(saturated, _clip((bound - v0) / safe_a, 0.0, dt), dt)  # [s]
    s = v0 * t_sat + 0.5 * a * t_sat**2 + np.where(saturated, bound * (dt - t_sat), 0.0)  # [m]
    s = g * s  # signed distance along the heading (exact: g is +-1)
    v1 = g * v1

    # 3. exact arc: heading change kappa * s, chord of length s * sinc(dpsi / 2) at psi + dpsi / 2
    kappa = np.tan(d1) / params.wheelbase  # [1/m]
    dpsi = kappa * s
    chord = s * np.sinc(dpsi / (2.0 * np.pi))  # np.sinc(z) = sin(pi z) / (pi z)
    mid = psi0 + 0.5 * dpsi
    x1 = x0 + chord * np.cos(mid)
    y1 = y0 + chord * np.sin(mid)
    psi1 = np.angle(np.exp(1j * (psi0 + dpsi)))  # wrapped to (-pi, pi]
    return x1, y1, psi1, v1, d1


def step_vehicle(
    state: VehicleState,
    cmd: Command,
    dt: float,
    params: VehicleParams,
    *,
    allow_reverse: bool = False,
    gear: int = 1,
) -> VehicleState:
    """Advance one state by one controller period ``dt`` [s] with all limits applied (pure).

    ``gear`` +1 (forward, the default) or -1 (reverse): see the module docstring. Plain finite
    numbers take :func:`_step_scalar` (the same result as :func:`step_arrays`, bit for bit, without
    the 0-d array overhead); anything else goes through :func:`step_arrays`.
    """
    values = (state.x, state.y, state.psi, state.v, state.steer, cmd.steer, cmd.accel, dt)
    if (
        isinstance(gear, int)
        and (gear == 1 or gear == -1)
        and not (allow_reverse and gear < 0)
        and all(isinstance(u, float | int) and math.isfinite(u) for u in values)
        and dt > 0
    ):
        x, y, psi, v, steer, cs, ca, step = (float(u) for u in values)
        return _step_scalar(x, y, psi, v, steer, cs, ca, step, params, allow_reverse, float(gear))
    xa, ya, psia, va, da = step_arrays(
        state.x,
        state.y,
        state.psi,
        state.v,
        state.steer,
        cmd.steer,
        cmd.accel,
        dt,
        params,
        allow_reverse=allow_reverse,
        gear=gear,
    )
    return VehicleState(x=float(xa), y=float(ya), psi=float(psia), v=float(va), steer=float(da))


def _max(a: float, b: float) -> float:
    """``np.maximum`` of two finite floats (``b`` when they compare equal, as numpy does with
    -0.0 and 0.0)."""
    return a if a > b else b


def _min(a: float, b: float) -> float:
    """``np.minimum`` of two finite floats (``b`` when they compare equal, as numpy)."""
    return a if a < b else b


def _cl(a: float, lo: float, hi: float) -> float:
    """:func:`_clip` of finite floats."""
    return _min(_max(a, lo), hi)


def _step_scalar(
    x0: float,
    y0: float,
    psi0: float,
    v: float,
    steer: float,
    cmd_steer: float,
    cmd_accel: float,
    dt: float,
    params: VehicleParams,
    allow_reverse: bool,
    g: float,
) -> VehicleState:
    """:func:`step_arrays` for one state of finite floats: the same operations in the same order
    on Python floats (IEEE doubles, as numpy's), numpy's own tan/sin/cos/exp/arctan2 for the
    transcendental ones, so the result is the same bit for bit."""
    p = params
    v_lo = -p.max_reverse_speed if allow_reverse else 0.0  # [m/s]
    v_hi = p.max_speed if g > 0 else p.max_reverse_speed  # [m/s]
    v0 = _cl(g * v, v_lo, v_hi)
    d0 = _cl(steer, -p.max_steer, p.max_steer)
    target = _cl(cmd_steer, -p.max_steer, p.max_steer)
    max_delta = p.max_steer_rate * dt  # [rad]
    d1 = _cl(d0 + _cl(target - d0, -max_delta, max_delta), -p.max_steer, p.max_steer)
    a = _cl(cmd_accel, -p.max_decel, p.max_accel)
    v_free = v0 + a * dt
    v1 = _cl(v_free, v_lo, v_hi)
    bound = v_hi if v_free > v_hi else v_lo
    saturated = v_free > v_hi or v_free < v_lo
    t_sat = dt  # [s]
    if saturated:
        safe_a = 1.0 if a == 0.0 else a
        t_sat = _cl((bound - v0) / safe_a, 0.0, dt)
    tail = bound * (dt - t_sat) if saturated else 0.0
    s = g * (v0 * t_sat + 0.5 * a * (t_sat * t_sat) + tail)  # [m]
    kappa = float(np.tan(d1)) / p.wheelbase  # [1/m]
    dpsi = kappa * s
    z = np.pi * (dpsi / (2.0 * np.pi))  # np.sinc's argument times pi
    z = z if z != 0.0 else _EPS
    chord = s * (float(np.sin(z)) / z)
    mid = psi0 + 0.5 * dpsi
    x1 = x0 + chord * float(np.cos(mid))
    y1 = y0 + chord * float(np.sin(mid))
    psi1 = float(np.angle(np.exp(1j * np.float64(psi0 + dpsi))))
    return VehicleState(x=x1, y=y1, psi=psi1, v=g * v1, steer=d1)


_EPS = float(np.finfo(np.float64).eps)  # what np.sinc puts in for a zero argument


def footprint(state: VehicleState, params: VehicleParams) -> FloatArray:
    """Body rectangle corners ``(4, 2)`` [m], counter-clockwise: rear-right, front-right,
    front-left, rear-left."""
    c, s = math.cos(state.psi), math.sin(state.psi)
    back, ahead, half = -params.rear_overhang, params.rear_to_front, params.width / 2
    local = np.array([[back, -half], [ahead, -half], [ahead, half], [back, half]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([state.x, state.y])


def front_point(state: VehicleState, params: VehicleParams) -> FloatArray:
    """Front-bumper centre ``(2,)`` [m] (SUMO's reference point of a vehicle)."""
    d = params.rear_to_front
    return np.array([state.x + d * math.cos(state.psi), state.y + d * math.sin(state.psi)])
