"""The compiled multigrid-CG (``planner._mgpcg``) and the run labelling equal what they replace,
bit for bit: the kernel-by-kernel solve, ``scipy.ndimage.label``, and the banded default."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from planner import _kernels as K
from planner import _mgpcg as M
from planner import bandpeel as B
from planner import fastsolve as F
from planner import solvers as S
from planner.synthetic import car_park

TOL = 1e-13


def _box(rng, shape, blocked=0.3):
    """A padded box: fixed cells at random and on the ring, V = 1 on some fixed cells."""
    fixed = rng.random(shape) < blocked
    fixed[0, :] = fixed[-1, :] = fixed[:, 0] = fixed[:, -1] = True
    fixed[1, 1] = False
    v = np.where(fixed & (rng.random(shape) < 0.05), 1.0, 0.0)
    warm = ~fixed & (rng.random(shape) < 0.5)
    v[warm] = rng.random(int(warm.sum())) * 1e-3
    return v, fixed


def _problem(lot) -> S.Problem:
    """The padded problem solve_field builds for a synthetic lot (reachable cells, one goal)."""
    gi, gj = lot.grid.world_to_cell(*lot.goal)
    labels, _ = ndimage.label(~lot.grid.occupied)
    goal = np.zeros(lot.grid.shape, dtype=bool)
    goal[gj, gi] = True
    reach = labels == labels[gj, gi]
    return S.Problem(np.pad(reach & ~goal, 1), np.pad(goal, 1), gi + 1, gj + 1)


SHAPES = [(3, 3), (3, 12), (9, 9), (12, 11), (21, 40), (40, 21), (67, 130), (130, 67)]


@pytest.mark.usefixtures("f64_levels")
def test_compiled_solve_equals_the_kernel_by_kernel_solve_bit_for_bit():
    rng = np.random.default_rng(11)
    ws = M.Workspace()  # one workspace for all, large and small in turn: nothing stale leaks
    for shape in SHAPES + SHAPES[::-1]:
        for blocked in (0.1, 0.4):
            v, fixed = _box(rng, shape, blocked)
            a, b = v.copy(), v.copy()
            ra = F.mg_pcg_stepwise(a, fixed, TOL, 200)
            rb = M.solve(b, fixed, TOL, 200, ws)
            assert ra == rb, shape
            np.testing.assert_array_equal(a, b)
    a, b = v.copy(), v.copy()  # an iteration cap stops both at the same point
    assert F.mg_pcg_stepwise(a, fixed, TOL, 3) == M.solve(b, fixed, TOL, 3)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("levels", [np.float64, np.float32])
def test_compiled_solve_matches_the_direct_solve_on_a_lot(levels):
    lot = car_park(0.5, np.random.default_rng(3), occupancy=0.7)
    problem = _problem(lot)
    v = np.where(problem.goal, 1.0, 0.0)
    its, res = M.solve(v, problem.fixed, TOL, 200, levels=levels)
    assert res < TOL and its > 0
    direct = S.solve_direct(problem).values
    assert np.abs(v - direct)[problem.unknown].max() < 1e-11


def test_float32_levels_precondition_the_float64_cg_to_the_same_field(monkeypatch):
    """The default's V-cycle in float32 (``_mgpcg.LEVELS``) only preconditions: the CG stops at
    the same float64 residual, so the field is the float64 one within the solve's own tolerance
    (V within 1e-11 of the direct solve, W where V > 1e-8 within 1e-4: the bounds the banded
    default is held to against the unbanded one), and every cell still descends strictly."""
    rng = np.random.default_rng(8)
    v, fixed = _box(rng, (130, 67), 0.3)
    a, b = v.copy(), v.copy()
    ra, rb = M.solve(a, fixed, TOL, 200, levels=np.float64), M.solve(b, fixed, TOL, 200)
    assert M.LEVELS is np.float32 and ra[1] < TOL and rb[1] < TOL
    assert abs(ra[0] - rb[0]) <= 2  # the same convergence, give or take an iteration
    assert np.abs(a - b).max() < 10 * TOL
    assert not np.array_equal(a, b)  # float32 levels did run: the bits differ
    lot = car_park(0.25, np.random.default_rng(2), occupancy=0.9)
    problem = _problem(lot)
    fields = {}
    for levels in (np.float32, np.float64):
        monkeypatch.setattr(M, "LEVELS", levels)
        fields[levels] = B.solve_banded(problem, TOL, 200, factor=2, min_cells=0, deep=0.0)
    w64, w32 = fields[np.float64].values, fields[np.float32].values
    u = problem.unknown
    assert fields[np.float32].converged and np.isfinite(w32[u]).all()
    assert np.abs(np.exp(-w32[u]) - S.solve_direct(problem).values[u]).max() < 1e-11
    resolved = u & (w64 < -np.log(1e-8))
    assert np.abs(w32[resolved] - w64[resolved]).max() < 1e-4
    assert not K.descent_defects(w32, u).any()


def test_run_labelling_equals_ndimage_label_and_find_objects():
    rng = np.random.default_rng(5)
    for _ in range(300):
        shape = (int(rng.integers(1, 45)), int(rng.integers(1, 45)))
        mask = rng.random(shape) < rng.random()
        boxes, runs = K.label_runs(mask)
        ref, n = ndimage.label(mask)
        assert len(boxes) == n
        for c, ((sj, si), box) in enumerate(zip(ndimage.find_objects(ref), boxes, strict=True)):
            assert tuple(box) == (sj.start, sj.stop, si.start, si.stop)
            out = np.empty((box[1] - box[0], box[3] - box[2]), dtype=bool)
            K.component_mask(runs, c, box[0], box[2], out)
            np.testing.assert_array_equal(out, ref[sj, si] == c + 1)


@pytest.mark.usefixtures("f64_levels")
def test_banded_default_equals_its_rounds_with_the_kernel_by_kernel_solve(monkeypatch):
    lot = car_park(0.25, np.random.default_rng(2), occupancy=0.9)
    problem = _problem(lot)
    fast = B.solve_banded(problem, TOL, 200, factor=2, min_cells=0, deep=0.0)
    assert fast.converged and fast.variable == "W"

    def stepwise(v, fixed, tol, max_iter, ws=None):
        return F.mg_pcg_stepwise(v, fixed, tol, max_iter)

    monkeypatch.setattr(B.M, "solve", stepwise)
    monkeypatch.setattr(F, "mg_pcg_fast", stepwise)
    slow = B.solve_banded(problem, TOL, 200, factor=2, min_cells=0, deep=0.0)
    np.testing.assert_array_equal(fast.values, slow.values)
    assert fast.iterations == slow.iterations


def test_a_cut_that_keeps_nothing_is_dropped_and_the_region_solved_whole():
    lot = car_park(0.5, np.random.default_rng(4), occupancy=0.7)
    problem = _problem(lot)
    gi, gj = problem.gi - 1, problem.gj - 1
    est = B.coarse_estimate(problem, 2, TOL)
    wrong = est.copy()  # the estimate claims the cells round the goal lie far deeper than they do
    wrong[gj - 2 : gj + 5, gi - 2 : gi + 5] += 1000.0  # (padded index = cell + 1)
    wrong[gj + 1, gi + 1] = est[gj + 1, gi + 1]  # but not the goal: the cut keeps no cell
    w = np.full(problem.unknown.shape, np.inf)
    w[problem.goal] = 0.0
    rounds = B._Rounds(w, wrong, TOL, 200, 1e-8, B.MARGIN)
    rounds.run(problem.unknown.copy(), max_regions=200)  # kept nothing: came back for ever
    assert rounds.converged and np.isfinite(w[problem.unknown]).all()
    direct = S.solve_direct(problem).values
    assert np.abs(np.exp(-w[problem.unknown]) - direct[problem.unknown]).max() < 1e-11
    assert not K.descent_defects(w, problem.unknown).any()


def test_a_refresh_whose_estimate_lies_far_above_the_old_field_is_solved_unbanded():
    lot = car_park(0.1, np.random.default_rng(2), occupancy=0.9)
    problem = _problem(lot)
    fresh = B.solve_banded(problem, TOL, 200)
    w_old = fresh.values.copy()  # the exact field: the estimate lies at most ~1 above it
    banded = B.refresh_banded(problem, TOL, 200, w_old)
    np.testing.assert_array_equal(banded.values, fresh.values)  # banded afresh, as before
    u = problem.unknown
    low = np.where(u & (w_old > 40.0), w_old - 30.0, w_old)  # an old W far below the estimate
    assert float(low[u].max()) >= B.DEEP
    assert float((B.coarse_estimate(problem, 8, TOL)[u] - low[u]).max()) > B.OVER
    out = B.refresh_banded(problem, TOL, 200, low)
    ref = F.solve_peeled_fast(problem, TOL, 200, w0=low)
    np.testing.assert_array_equal(out.values, ref.values)
    assert out.iterations == ref.iterations  # no banded rounds were tried first
