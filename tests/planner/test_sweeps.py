"""The smoother's sweeps in one pass (``_kernels.rb_sweeps_spans``) equal sweeps one by one."""

from __future__ import annotations

import numpy as np
import pytest

from planner import _kernels as K


@pytest.mark.parametrize("shape", [(3, 3), (3, 6), (4, 4), (7, 9), (40, 31)])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_pipelined_sweeps_equal_sequential_sweeps_bit_for_bit(shape, n):
    rng = np.random.default_rng(shape[0] * 100 + shape[1] + n)
    fixed = rng.random(shape) < 0.3
    fixed[1, 1] = False  # at least one unknown cell
    fixed[0, :] = fixed[-1, :] = fixed[:, 0] = fixed[:, -1] = True
    ptr, starts, stops = K.unknown_spans(fixed)
    for first in (0, 1):
        x0 = np.where(fixed, 0.0, rng.standard_normal(shape))
        b = np.where(fixed, 0.0, rng.standard_normal(shape))
        fused = x0.copy()
        K.rb_sweeps_spans(fused, b, ptr, starts, stops, first, n)
        one_by_one = x0.copy()
        for _ in range(n):
            K.rb_sweep(one_by_one, b, fixed, first)  # the cell-by-cell reference sweep
        np.testing.assert_array_equal(fused, one_by_one)
        assert not np.array_equal(fused, x0)  # the sweeps did change something
