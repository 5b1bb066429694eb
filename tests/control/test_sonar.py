"""Sonar against hand-computed geometry, noise and dropout from a seeded Generator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import ControlError, VehicleParams, VehicleState
from control.sonar import SonarConfig, sonar_scan

P = VehicleParams()  # length 4.5, width 1.8, rear axle 1.35 m behind the body centre
CAR = VehicleState(0.0, 0.0, 0.0)  # body centre at (1.35, 0), front bumper x=3.6, rear x=-0.9
CFG = SonarConfig()


def beam(config: SonarConfig, angle: float) -> int:
    idx = int(np.argmin(np.abs(np.angle(np.exp(1j * (config.beam_angles - angle))))))
    assert math.isclose(config.beam_angles[idx], angle, abs_tol=1e-12) or math.isclose(
        abs(config.beam_angles[idx]), math.pi
    )
    return idx


def test_beam_layout() -> None:
    ang = CFG.beam_angles
    assert ang.shape == (12,)
    assert np.all(np.diff(ang) > 0) and np.isclose(np.diff(ang), math.pi / 6).all()
    assert 0.0 in ang and math.isclose(ang[-1], math.pi)
    fan = SonarConfig(n_beams=5, fov=math.pi).beam_angles
    assert np.allclose(fan, [-math.pi / 2, -math.pi / 4, 0, math.pi / 4, math.pi / 2])


def test_nothing_hit_gives_max_range() -> None:
    r = sonar_scan(CAR, P, None, None, CFG, None)
    assert np.array_equal(r, np.full(12, 8.0))
    far = np.array([[[20.0, -5.0], [20.0, 5.0]]])
    assert np.array_equal(sonar_scan(CAR, P, None, far, CFG, None), np.full(12, 8.0))


def test_walls_ahead_left_and_behind() -> None:
    walls = np.array(
        [
            [[10.0, -50.0], [10.0, 50.0]],  # x = 10: 6.4 m ahead of the front bumper (3.6)
            [[-50.0, 3.0], [50.0, 3.0]],  # y = 3: 2.1 m left of the left side (0.9)
            [[-4.0, -50.0], [-4.0, 50.0]],  # x = -4: 3.1 m behind the rear bumper (-0.9)
        ]
    )
    r = sonar_scan(CAR, P, None, walls, CFG, None)
    assert r[beam(CFG, 0.0)] == pytest.approx(6.4)
    assert r[beam(CFG, math.pi / 2)] == pytest.approx(2.1)
    assert r[beam(CFG, math.pi)] == pytest.approx(3.1)
    assert r[beam(CFG, -math.pi / 2)] == 8.0  # nothing on the right
    # 30 deg beam from the centre (1.35, 0): leaves the body at the side y=0.9, t=1.8;
    # hits y=3 at t=6, x = 1.35 + 6 cos30 = 6.55 < 10, so the range is 6 - 1.8 = 4.2
    assert r[beam(CFG, math.pi / 6)] == pytest.approx(4.2)
    # 60 deg: body exit t = 0.9/sin60, wall y=3 at t = 3/sin60
    assert r[beam(CFG, math.pi / 3)] == pytest.approx(2.1 / math.sin(math.pi / 3))


def test_rectangle_obstacle_and_rotation_invariance() -> None:
    # a parked car 2 m ahead of the bumper, 4.5 x 1.8, across the beam
    box = np.array([[[5.6, -2.25], [7.4, -2.25], [7.4, 2.25], [5.6, 2.25]]])
    r = sonar_scan(CAR, P, box, None, CFG, None)
    assert r[beam(CFG, 0.0)] == pytest.approx(2.0)
    # rotate and translate the whole scene: the readings do not change
    th, off = 1.1, np.array([3.0, -7.0])
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    moved = VehicleState(off[0], off[1], th)
    r2 = sonar_scan(moved, P, box @ rot.T + off, None, CFG, None)
    assert np.allclose(r, r2)


def test_overlapping_obstacle_gives_zero_and_clip() -> None:
    inside = np.array([[[2.0, -5.0], [2.0, 5.0]]])  # crosses the own body
    r = sonar_scan(CAR, P, None, inside, CFG, None)
    assert r[beam(CFG, 0.0)] == 0.0
    assert np.all((r >= 0) & (r <= CFG.max_range))


def test_noise_and_dropout_are_seeded() -> None:
    wall = np.array([[[6.0, -50.0], [6.0, 50.0]]])
    noisy = SonarConfig(noise_std=0.1, dropout=0.3)
    a = sonar_scan(CAR, P, None, wall, noisy, np.random.default_rng(7))
    b = sonar_scan(CAR, P, None, wall, noisy, np.random.default_rng(7))
    c = sonar_scan(CAR, P, None, wall, noisy, np.random.default_rng(8))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    clean = sonar_scan(CAR, P, None, wall, CFG, None)
    assert not np.array_equal(a, clean)
    # many draws: dropout fraction and noise level match the configuration
    rng = np.random.default_rng(0)
    scans = np.array([sonar_scan(CAR, P, None, wall, noisy, rng) for _ in range(400)])
    front = scans[:, beam(CFG, 0.0)]
    dropped = front == 8.0
    assert abs(dropped.mean() - 0.3) < 0.06
    assert abs(front[~dropped].std() - 0.1) < 0.02
    assert abs(front[~dropped].mean() - 2.4) < 0.02


def test_validation_messages() -> None:
    with pytest.raises(ControlError, match="n_beams"):
        SonarConfig(n_beams=0)
    with pytest.raises(ControlError, match="dropout"):
        SonarConfig(dropout=1.5)
    with pytest.raises(ControlError, match="Generator"):
        sonar_scan(CAR, P, None, None, SonarConfig(noise_std=0.1), None)
    with pytest.raises(ControlError, match=r"\(n, 4, 2\)"):
        sonar_scan(CAR, P, np.zeros((2, 3, 2)), None, CFG, None)
