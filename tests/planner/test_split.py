"""The red/black split layout's kernels (``_kernels.split_*``, ``rb_sweeps_listed``) equal the
normal layout's span kernels bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from planner import _kernels as K


def _split(a: np.ndarray) -> np.ndarray:
    """a in the split layout: cell (j, i) at [(i + j) & 1, j, i >> 1]."""
    ny, nx = a.shape
    out = np.zeros((2, ny, (nx + 1) // 2))
    for j in range(ny):
        for i in range(nx):
            out[(i + j) & 1, j, i >> 1] = a[j, i]
    return out


def _case(shape, seed):
    rng = np.random.default_rng(seed)
    fixed = rng.random(shape) < 0.3
    fixed[1, 1] = False
    fixed[0, :] = fixed[-1, :] = fixed[:, 0] = fixed[:, -1] = True
    x = np.where(fixed, 0.0, rng.standard_normal(shape))
    b = np.where(fixed, 0.0, rng.standard_normal(shape))
    return fixed, x, b


SHAPES = [(3, 3), (3, 6), (4, 4), (7, 9), (8, 13), (40, 31), (31, 40)]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("n", [1, 2, 5])
def test_split_and_listed_sweeps_equal_the_span_sweeps(shape, n):
    fixed, x0, b = _case(shape, shape[0] * 100 + shape[1] + n)
    ptr, st, so = K.unknown_spans(fixed)
    for first in (0, 1):
        ref = x0.copy()
        K.rb_sweeps_spans(ref, b, ptr, st, so, first, n)
        xs = _split(x0)
        K.split_sweeps(xs, _split(b), ptr, st, so, first, n)
        np.testing.assert_array_equal(xs, _split(ref))
        listed = x0.copy()
        K.rb_sweeps_listed(listed, b, ptr, st, so, first, n)
        np.testing.assert_array_equal(listed, ref)


@pytest.mark.parametrize("shape", SHAPES[2:])
def test_split_residual_restriction_and_prolongation_equal_the_span_kernels(shape):
    fixed, x, b = _case(shape, shape[0] + 7 * shape[1])
    ny, nx = shape
    coarse = ((ny - 1) // 2 + 2, (nx - 1) // 2 + 2)
    fixed_c = np.empty(coarse, dtype=bool)
    K.coarsen_fixed(fixed, fixed_c, K.MG_NEED)
    pc, sc, oc = K.unknown_spans(fixed_c)
    ref = np.zeros(coarse)
    K.residual_restrict_spans(x, b, fixed, pc, sc, oc, ref, 1.0)
    ptr, st, so = K.unknown_spans(fixed)
    r = np.zeros((2, ny, (nx + 1) // 2))
    K.split_residual(_split(x), _split(b), ptr, st, so, r)
    out = np.zeros((2, coarse[0], (coarse[1] + 1) // 2))
    K.split_restrict(r, pc, sc, oc, out, 1.0, np.empty(coarse[1]))  # r: 0 on fixed cells
    np.testing.assert_array_equal(out, _split(ref))
    xp = x.copy()
    K.prolong_add_spans(xp, ref, ptr, st, so)
    xs = _split(x)
    K.split_prolong_add(xs, out, ptr, st, so)
    np.testing.assert_array_equal(xs, _split(xp))


@pytest.mark.parametrize("shape", SHAPES)
def test_apply_a_dot_over_spans_equals_the_cell_by_cell_kernel(shape):
    fixed, p, _ = _case(shape, 3 * shape[0] + shape[1])
    ptr, st, so = K.unknown_spans(fixed)
    q_ref, q = np.zeros(shape), np.zeros(shape)
    assert K.apply_a_dot_spans(p, ptr, st, so, q) == K.apply_a_dot(p, fixed, q_ref)
    np.testing.assert_array_equal(q, q_ref)


@pytest.mark.parametrize("shape", SHAPES)
def test_cg_vector_updates_with_r_and_z_split_equal_the_span_kernels(shape):
    fixed, x0, p = _case(shape, 5 * shape[0] + shape[1])
    rng = np.random.default_rng(shape[0] * shape[1])
    r0, q, z = (np.where(fixed, 0.0, rng.standard_normal(shape)) for _ in range(3))
    ptr, st, so = K.unknown_spans(fixed)
    x, r = x0.copy(), r0.copy()
    m_ref = K.cg_step_spans(x, r, p, q, 0.37, ptr, st, so)
    xs, rs = x0.copy(), _split(r0)
    assert K.cg_step_rs(xs, rs, p, q, 0.37, ptr, st, so) == m_ref
    np.testing.assert_array_equal(xs, x)
    np.testing.assert_array_equal(rs, _split(r))
    assert K.dot_rs(rs, _split(z), ptr, st, so) == K.dot_spans(r, z, ptr, st, so)
    p_ref, p_new = p.copy(), p.copy()
    K.cg_direction_spans(p_ref, z, 0.61, ptr, st, so)
    K.cg_direction_split(p_new, _split(z), 0.61, ptr, st, so)
    np.testing.assert_array_equal(p_new, p_ref)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("n", [1, 2, 5])
def test_sweeps_from_zero_ignore_the_old_values_and_equal_zero_then_sweeps(shape, n):
    fixed, x0, b = _case(shape, 11 * shape[0] + shape[1] + n)
    b[~fixed & (np.arange(shape[1]) % 3 == 0)] = -0.0  # b + 0.0 must give +0.0 as the sweep
    ptr, st, so = K.unknown_spans(fixed)
    for first in (0, 1):
        ref = _split(x0)
        K.split_zero(ref, ptr, st, so)
        K.split_sweeps(ref, _split(b), ptr, st, so, first, n)
        xs = _split(x0)  # old values on the unknown cells, 0 on the fixed ones
        K.split_sweeps_from_zero(xs, _split(b), ptr, st, so, first, n)
        np.testing.assert_array_equal(xs.view(np.int64), ref.view(np.int64))
