"""``adapter.rectangles`` gives the corners of the stacked formula it replaced, bit for bit."""

from __future__ import annotations

import numpy as np

from cosim.world.adapter import rectangles


def _stacked(centres, headings, lengths, widths):  # the formula as first written
    c, s = np.cos(headings), np.sin(headings)
    hl, hw = lengths / 2.0, widths / 2.0
    lx = np.stack([-hl, hl, hl, -hl], axis=1)
    ly = np.stack([-hw, -hw, hw, hw], axis=1)
    x = centres[:, 0:1] + lx * c[:, None] - ly * s[:, None]
    y = centres[:, 1:2] + lx * s[:, None] + ly * c[:, None]
    return np.stack([x, y], axis=2)


def test_rectangles_bit_identical() -> None:
    rng = np.random.default_rng(0)
    for n in (0, 1, 2, 41, 300):
        for _ in range(20):
            args = (
                rng.uniform(-80, 80, (n, 2)),
                rng.choice([0.0, -0.0, np.pi / 2, rng.uniform(-4, 4)], n),
                rng.choice([0.0, rng.uniform(0.5, 12)], n),
                rng.uniform(0.0, 2.6, n),
            )
            got, ref = rectangles(*args), _stacked(*args)
            assert got.shape == ref.shape == (n, 4, 2)
            assert np.array_equal(got.view(np.int64), ref.view(np.int64))


def test_rectangle_corners() -> None:
    r = rectangles(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), np.array([4.0]), np.array([2.0]))
    # heading +y: rear-right is below and to the right (+x), front-left above and to the left
    assert np.allclose(r[0], [[2.0, 0.0], [2.0, 4.0], [0.0, 4.0], [0.0, 0.0]])
