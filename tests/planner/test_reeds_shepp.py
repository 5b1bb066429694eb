"""Reeds-Shepp curves: lengths against OMPL, sampled paths end at the goal, well-formed words."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import reeds_shepp as rs


def _pairs(n: int, seed: int) -> np.ndarray:
    """(n, 2, 3) random start/goal poses: a third within 2 m (many cusps), the rest within 20 m."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-20.0, -20.0, -math.pi]), np.array([20.0, 20.0, math.pi])
    p = rng.uniform(lo, hi, size=(n, 2, 3))
    p[: n // 3, :, :2] *= 0.1
    return p


def test_lengths_equal_ompl_to_1e9() -> None:
    """3000 random pairs at three radii: our shortest length equals OMPL's ReedsSheppStateSpace."""
    ob = pytest.importorskip("ompl.base")
    worst = 0.0
    for radius in (1.0, 3.9534, 6.0):
        space = ob.ReedsSheppStateSpace(radius)
        a, b = space.allocState(), space.allocState()
        for p, q in _pairs(1000, seed=int(radius * 10)):
            a.setX(p[0]), a.setY(p[1]), a.setYaw(p[2])
            b.setX(q[0]), b.setY(q[1]), b.setYaw(q[2])
            worst = max(worst, abs(space.distance(a, b) - rs.distance(p, q, radius)))
    assert worst <= 1e-9


def test_sampled_path_ends_at_goal_with_its_length() -> None:
    """Sampling the shortest word reaches the goal pose, in steps <= 0.1 m, of the same length."""
    radius = 3.9534
    for p, q in _pairs(300, seed=7):
        poses, gear = rs.sample_path(p, q, radius, step=0.1)
        err = poses[-1] - q
        err[2] = (err[2] + math.pi) % (2 * math.pi) - math.pi
        assert np.abs(err).max() < 1e-9
        steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
        assert steps.max() <= 0.1 + 1e-9
        assert set(np.unique(gear)) <= {-1, 1}
        # arcs are longer than their chords: the sampled chord sum is a little below the length
        length = rs.distance(p, q, radius)
        assert length - 0.01 <= steps.sum() <= length + 1e-9


def test_word_letters_and_segments() -> None:
    """A pose straight ahead is one S; a pose straight behind is one reversed S; symmetry holds."""
    word, segs, length = rs.shortest_path((0, 0, 0), (5, 0, 0), 4.0)
    assert "S" in word
    assert np.count_nonzero(np.abs(segs) > 1e-12) == 1
    assert length == pytest.approx(5.0, abs=1e-12)
    _w, segs, length = rs.shortest_path((0, 0, 0), (-3, 0, 0), 4.0)
    assert length == pytest.approx(3.0, abs=1e-12)
    assert segs[np.abs(segs) > 1e-12].max() < 0  # all reverse
    for p, q in _pairs(50, seed=3):
        assert rs.distance(p, q, 2.0) == pytest.approx(rs.distance(q, p, 2.0), abs=1e-9)


def test_every_candidate_reaches_the_goal() -> None:
    """Not only the shortest: every candidate word ends at the goal (the search tries several)."""
    radius = 2.5
    for p, q in _pairs(100, seed=11):
        x, y, phi = rs.to_local(p[0], p[1], p[2], q[0], q[1], q[2], radius)
        words, segs, lengths = rs.rs_candidates(x, y, phi)
        assert len(words) >= 1
        for w, s in zip(words, segs, strict=True):
            poses, _gear = rs.rs_sample(p[0], p[1], p[2], w, s, radius, 0.2)
            err = poses[-1] - q
            err[2] = (err[2] + math.pi) % (2 * math.pi) - math.pi
            assert np.abs(err).max() < 1e-8
        assert rs.rs_length(x, y, phi) == pytest.approx(lengths.min(), abs=1e-12)
