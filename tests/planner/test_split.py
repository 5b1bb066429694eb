"""The red/black split layout's kernels (``_kernels.split_*``, ``rb_sweeps_listed``) equal the
normal layout's span kernels bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from planner import _kernels as K
from planner import _mgpcg as M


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
    rb = np.zeros(rs.shape, dtype=np.float32)  # the V-cycle's right-hand side, float32 levels
    assert K.cg_step_rs(xs, rs, p, q, 0.37, ptr, st, so, rb) == m_ref
    np.testing.assert_array_equal(xs, x)
    np.testing.assert_array_equal(rs, _split(r))
    np.testing.assert_array_equal(rb, rs.astype(np.float32))  # r is 0 off the spans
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


THREADS = [2, 3, 7]


@pytest.mark.parametrize("shape", [(40, 31), (63, 50), (101, 37)])
@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("n_threads", THREADS)
def test_the_sweeps_on_threads_equal_the_serial_sweeps(shape, n, n_threads):
    fixed, x0, b = _case(shape, 13 * shape[0] + shape[1] + n)
    ptr, st, so = K.unknown_spans(fixed)
    for first in (0, 1):
        for from_zero in (False, True):
            ref = _split(x0)
            sweep = K.split_sweeps_from_zero if from_zero else K.split_sweeps
            sweep(ref, _split(b), ptr, st, so, first, n)
            xs = _split(x0)
            K.split_sweeps_threads(xs, _split(b), ptr, st, so, first, n, from_zero, n_threads)
            np.testing.assert_array_equal(xs.view(np.int64), ref.view(np.int64))


@pytest.mark.parametrize("shape", [(40, 31), (63, 50)])
@pytest.mark.parametrize("n_threads", THREADS)
def test_the_v_cycle_and_cg_kernels_on_threads_equal_the_serial_ones(shape, n_threads):
    fixed, x, b = _case(shape, 17 * shape[0] + shape[1])
    ny, nx = shape
    ptr, st, so = K.unknown_spans(fixed)
    coarse = ((ny - 1) // 2 + 2, (nx - 1) // 2 + 2)
    fixed_c = np.empty(coarse, dtype=bool)
    K.coarsen_fixed(fixed, fixed_c, K.MG_NEED)
    pc, sc, oc = K.unknown_spans(fixed_c)
    r, r_t = np.zeros((2, ny, (nx + 1) // 2)), np.zeros((2, ny, (nx + 1) // 2))
    K.split_residual(_split(x), _split(b), ptr, st, so, r)
    K.split_residual_threads(_split(x), _split(b), ptr, st, so, r_t, n_threads)
    np.testing.assert_array_equal(r_t, r)
    out, out_t = (np.zeros((2, coarse[0], (coarse[1] + 1) // 2)) for _ in range(2))
    K.split_restrict(r, pc, sc, oc, out, 1.0, np.empty(coarse[1]))
    K.split_restrict_threads(r, pc, sc, oc, out_t, 1.0, n_threads)
    np.testing.assert_array_equal(out_t, out)
    xs, xs_t = _split(x), _split(x)
    K.split_prolong_add(xs, out, ptr, st, so)
    K.split_prolong_add_threads(xs_t, out, ptr, st, so, n_threads)
    np.testing.assert_array_equal(xs_t, xs)
    rng = np.random.default_rng(ny * nx)
    p, q, z = (np.where(fixed, 0.0, rng.standard_normal(shape)) for _ in range(3))
    e, e_t, rs, rs_t = x.copy(), x.copy(), _split(b), _split(b)
    rb, rb_t = np.zeros(rs.shape), np.zeros(rs.shape)
    m = K.cg_step_rs(e, rs, p, q, 0.37, ptr, st, so, rb)
    assert K.cg_step_rs_threads(e_t, rs_t, p, q, 0.37, ptr, st, so, rb_t, n_threads) == m
    np.testing.assert_array_equal(e_t, e)
    np.testing.assert_array_equal(rs_t, rs)
    np.testing.assert_array_equal(rb_t, rb)
    p_s, p_t = p.copy(), p.copy()
    K.cg_direction_split(p_s, _split(z), 0.61, ptr, st, so)
    K.cg_direction_split_threads(p_t, _split(z), 0.61, ptr, st, so, n_threads)
    np.testing.assert_array_equal(p_t, p_s)


def test_a_solve_large_enough_for_threads_gives_the_same_bits_on_any_number_of_threads():
    rng = np.random.default_rng(5)
    shape = (470, 460)  # above THREAD_CELLS: its finest level and CG vectors run on threads
    assert shape[0] * shape[1] >= K.THREAD_CELLS
    fixed = rng.random(shape) < 0.2
    fixed[0, :] = fixed[-1, :] = fixed[:, 0] = fixed[:, -1] = True
    v0 = np.where(fixed, 0.0, 0.5)
    v0[200, 200], fixed[200, 200] = 1.0, True  # the goal
    results = []
    for n_threads in (1, 2, 3):
        v = v0.copy()
        its, res = M.solve(v, fixed, 1e-13, 200, n_threads=n_threads)
        assert res < 1e-13 and its > 3
        results.append(v)
    for v in results[1:]:
        np.testing.assert_array_equal(v.view(np.int64), results[0].view(np.int64))
