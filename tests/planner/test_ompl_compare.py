"""The measures of bench/ompl_compare.py on paths whose answers are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

oc = pytest.importorskip("bench.ompl_compare")

WHEELBASE = 2.8  # [m]


def _line(x0: float, x1: float, step: float = 0.05) -> np.ndarray:
    n = round(abs(x1 - x0) / step)
    x = np.linspace(x0, x1, n + 1)
    return np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])


def test_a_straight_run_takes_the_trapezoid_time():
    """10 m straight: 2.5 s up to 2.5 m/s over 3.125 m, 3.75 m at 2.5 m/s, 2.5 s down: 6.5 s."""
    poses = _line(0.0, 10.0)
    length, cusps, reversals, duration = oc.measure(poses, WHEELBASE)
    assert length == pytest.approx(10.0)
    assert (cusps, reversals) == (0, 0)
    assert duration == pytest.approx(6.5, abs=0.02)


def test_a_cusp_stops_the_car():
    """5 m forward, 5 m back: two triangles peaking at sqrt(2 * 1 * 2.5) m/s, 4.47 s each."""
    poses = np.vstack([_line(0.0, 5.0), _line(5.0, 0.0)[1:]])
    length, cusps, reversals, duration = oc.measure(poses, WHEELBASE)
    assert length == pytest.approx(10.0)
    assert cusps == 1
    assert duration == pytest.approx(2 * 2 * math.sqrt(5.0), abs=0.02)


def test_turning_the_wheels_takes_time_and_reversals_are_counted():
    """An S: 4 m of left arc, then 4 m of right arc at the same radius, one steering reversal.
    The wheels swing from one side to the other (2 * atan(wheelbase / R)) at 0.5 rad/s, so the
    car all but stops where the arcs meet: two 4 m triangles peaking at 2 m/s (4 s each) plus
    the swing."""
    radius = 5.0  # [m]
    s = np.arange(0.0, 4.0 + 1e-9, 0.05)
    left = np.column_stack(
        [radius * np.sin(s / radius), radius * (1 - np.cos(s / radius)), s / radius]
    )
    x0, y0, p0 = left[-1]
    c, d = math.cos(p0), math.sin(p0)
    local = np.column_stack([radius * np.sin(s / radius), -radius * (1 - np.cos(s / radius))])
    right = np.column_stack([x0 + c * local[:, 0] - d * local[:, 1],
                             y0 + d * local[:, 0] + c * local[:, 1], p0 - s / radius])  # fmt: skip
    poses = np.vstack([left, right[1:]])
    length, cusps, reversals, duration = oc.measure(poses, WHEELBASE)
    assert cusps == 0 and reversals == 1
    assert length == pytest.approx(8.0, abs=1e-3)
    swing = 2 * math.atan(WHEELBASE / radius) / oc.STEER_RATE  # [s] at a standstill
    assert duration == pytest.approx(2 * 4.0 + swing, abs=0.15)
