"""The compiled sonar scan equals the numpy reference bit for bit, and draws the same numbers.

Thousands of random scenes (rectangle sets, segments, poses, beam layouts, noise and dropout) and
hand-made awkward ones (edges through the body, beams parallel to edges, zero-length segments,
obstacles exactly at the body outline).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import ControlError, VehicleParams, VehicleState
from control.sonar import SonarConfig, sonar_scan, sonar_scan_reference


def _rects(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """``n`` random oriented rectangles (n, 4, 2) within ``spread`` [m] of the origin."""
    centre = rng.uniform(-spread, spread, (n, 2))
    h = rng.uniform(-math.pi, math.pi, n)
    if rng.random() < 0.3:  # axis-aligned: edges parallel to beams of an aligned car
        h = np.round(h / (math.pi / 2)) * (math.pi / 2)
    hl, hw = rng.uniform(0.2, 3.0, n), rng.uniform(0.2, 1.2, n)
    lx = np.stack([-hl, hl, hl, -hl], axis=1)
    ly = np.stack([-hw, -hw, hw, hw], axis=1)
    c, s = np.cos(h)[:, None], np.sin(h)[:, None]
    return np.stack([centre[:, :1] + lx * c - ly * s, centre[:, 1:] + lx * s + ly * c], axis=2)


def _config(rng: np.random.Generator) -> SonarConfig:
    fov = 2 * math.pi if rng.random() < 0.6 else float(rng.uniform(0.1, 2 * math.pi))
    return SonarConfig(
        n_beams=int(rng.integers(1, 40)),
        max_range=float(rng.uniform(0.5, 15.0)),
        noise_std=float(rng.choice([0.0, 0.0, rng.uniform(0.01, 0.5)])),
        dropout=float(rng.choice([0.0, 0.0, rng.uniform(0.0, 0.6), 1.0])),
        fov=fov,
    )


def _scene(seed: int) -> tuple[VehicleState, VehicleParams, object, object, SonarConfig]:
    rng = np.random.default_rng(seed)
    spread = float(rng.choice([3.0, 8.0, 20.0]))
    state = VehicleState(
        float(rng.uniform(-2, 2)),
        float(rng.uniform(-2, 2)),
        float(rng.choice([0.0, math.pi / 2, -math.pi, rng.uniform(-math.pi, math.pi)])),
    )
    params = VehicleParams(
        wheelbase=float(rng.uniform(2.0, 3.2)),
        front_overhang=float(rng.uniform(0.5, 1.2)),
        rear_overhang=float(rng.uniform(0.5, 1.2)),
        width=float(rng.uniform(1.5, 2.1)),
    )
    kind = rng.integers(0, 6)
    rects: object = None if kind == 0 else _rects(rng, int(rng.integers(0, 9)), spread)
    segs: object = None
    if kind != 1:
        segs = rng.uniform(-spread, spread, (int(rng.integers(0, 12)), 2, 2))
        if len(segs) and rng.random() < 0.2:
            segs[0, 1] = segs[0, 0]  # a zero-length segment
    if kind == 2 and rects is not None:
        rects = np.asarray(rects).tolist()  # nested lists are accepted too
    return state, params, rects, segs, _config(rng)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shapes and equal bits (so -0.0 and 0.0 differ)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


def _check(state, params, rects, segs, config, seed: int) -> None:
    r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
    fast = sonar_scan(state, params, rects, segs, config, r1)
    ref = sonar_scan_reference(state, params, rects, segs, config, r2)
    assert _same(fast, ref), (seed, fast, ref)
    assert r1.bit_generator.state == r2.bit_generator.state  # the same draws, in the same order
    # the next draws match too: both generators are at the same place
    assert r1.random() == r2.random()


@pytest.mark.parametrize("block", range(4))
def test_random_scenes_bit_identical(block: int) -> None:
    hits = 0
    for seed in range(block * 1000, (block + 1) * 1000):
        state, params, rects, segs, config = _scene(seed)
        _check(state, params, rects, segs, config, seed)
        hits += int(
            (
                sonar_scan(state, params, rects, segs, config, np.random.default_rng(0))
                < config.max_range
            ).any()
        )
    assert hits > 200  # the scenes do put obstacles in reach (not all max_range)


def test_awkward_scenes_bit_identical() -> None:
    p, cfg = VehicleParams(), SonarConfig(n_beams=36)
    car = VehicleState(0.0, 0.0, 0.0)  # body x in [-0.9, 3.6], y in [-0.9, 0.9]
    outline = np.array([[[-0.9, -0.9], [3.6, -0.9], [3.6, 0.9], [-0.9, 0.9]]])
    scenes = [
        (outline, None),  # obstacle exactly on the own outline: ranges 0
        (outline + 1e-9, None),
        (None, np.array([[[-5.0, 0.0], [5.0, 0.0]]])),  # through the body, parallel to beam 0
        (None, np.array([[[1.35, -5.0], [1.35, 5.0]]])),  # through the body centre
        (None, np.array([[[8.0, 0.0], [9.0, 0.0]]])),  # collinear with the forward beam
        (None, np.array([[[4.0, 1.0], [4.0, 1.0]]])),  # a point
        (np.zeros((0, 4, 2)), np.zeros((0, 2, 2))),
        (np.array([[[3.6, -0.5], [5.0, -0.5], [5.0, 0.5], [3.6, 0.5]]]), None),  # touching
    ]
    for k, (rects, segs) in enumerate(scenes):
        for psi in (0.0, math.pi / 2, -math.pi, 0.3):
            _check(VehicleState(0.0, 0.0, psi), p, rects, segs, cfg, k)
            _check(car, p, rects, segs, SonarConfig(noise_std=0.2, dropout=0.3), k)
    # integer coordinates are converted to floats as the reference converts them
    _check(car, p, [[[4, -1], [6, -1], [6, 1], [4, 1]]], [[[0, 3], [2, 3]]], cfg, 0)


@pytest.mark.parametrize(
    ("rects", "segs"),
    [
        (np.zeros((2, 3, 2)), None),
        (None, np.zeros((2, 3, 2))),
        (np.zeros((4, 2)), None),
        (np.full((1, 4, 2), np.nan), None),
        (None, np.array([[[0.0, 0.0], [np.inf, 1.0]]])),
    ],
)
def test_bad_obstacles_raise_like_the_reference(rects: object, segs: object) -> None:
    state, p, cfg = VehicleState(0.0, 0.0, 0.0), VehicleParams(), SonarConfig()
    with pytest.raises(ControlError) as fast:
        sonar_scan(state, p, rects, segs, cfg)
    with pytest.raises(ControlError) as ref:
        sonar_scan_reference(state, p, rects, segs, cfg)
    assert str(fast.value) == str(ref.value)


def test_one_config_object_serves_other_params() -> None:
    """The cached beam layout follows the vehicle: a wider car reads less on its sides."""
    cfg, state = SonarConfig(), VehicleState(0.0, 0.0, 0.0)
    wall = np.array([[[-50.0, 3.0], [50.0, 3.0]]])
    narrow = sonar_scan(state, VehicleParams(width=1.6), None, wall, cfg)
    wide = sonar_scan(state, VehicleParams(width=2.0), None, wall, cfg)
    left = int(np.argmin(np.abs(cfg.beam_angles - math.pi / 2)))
    assert narrow[left] == pytest.approx(3.0 - 0.8)
    assert wide[left] == pytest.approx(3.0 - 1.0)


def test_rects_at_the_edge_of_reach_bit_identical() -> None:
    """Rectangles around the distance where the compiled scan starts skipping them (max_range
    plus the body's half-diagonal): the ranges are still those of the full numpy scan."""
    p, state = VehicleParams(), VehicleState(0.3, -0.2, 0.7)
    centre = np.array(
        [0.3 + p.rear_to_centre * math.cos(0.7), -0.2 + p.rear_to_centre * math.sin(0.7)]
    )
    short = 0
    for seed in range(600):
        rng = np.random.default_rng(10_000 + seed)
        cfg = SonarConfig(n_beams=int(rng.integers(4, 60)), max_range=float(rng.uniform(1, 10)))
        rects = _rects(rng, 12, 1.0)
        bearing = rng.uniform(-math.pi, math.pi, 12)
        dist = cfg.max_range + rng.uniform(-0.5, 4.0, 12)
        rects += (centre + dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], 1))[
            :, None, :
        ]
        _check(state, p, rects, None, cfg, seed)
        short += int((sonar_scan(state, p, rects, None, cfg) < cfg.max_range).any())
    assert short > 100  # many of these scenes do see a rectangle
