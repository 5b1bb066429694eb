"""Shared small grids for the planner tests."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from planner import Field, OccupancyGrid
from planner import _mgpcg as M
from planner.synthetic import car_park, maze


def reference_v(occupied: np.ndarray, goal_cells: np.ndarray) -> np.ndarray:
    """Independent scipy spsolve of the 5-point Laplace for V (goal 1, obstacles/outside 0)."""
    ny, nx = occupied.shape
    unknown = ~occupied & ~goal_cells
    idx = -np.ones((ny, nx), dtype=int)
    idx[unknown] = np.arange(int(unknown.sum()))
    rows, cols, vals = [], [], []
    b = np.zeros(int(unknown.sum()))
    for j in range(ny):
        for i in range(nx):
            k = idx[j, i]
            if k < 0:
                continue
            rows.append(k)
            cols.append(k)
            vals.append(4.0)
            for dj, di in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                jn, in_ = j + dj, i + di
                if not (0 <= jn < ny and 0 <= in_ < nx):
                    continue
                if goal_cells[jn, in_]:
                    b[k] += 1.0
                elif idx[jn, in_] >= 0:
                    rows.append(k)
                    cols.append(idx[jn, in_])
                    vals.append(-1.0)
    a = sp.csc_matrix((vals, (rows, cols)), shape=(len(b), len(b)))
    v = np.zeros((ny, nx))
    v[goal_cells] = 1.0
    v[unknown] = spla.spsolve(a, b)
    return v


def field_v(field: Field) -> np.ndarray:
    """V = 1 - U from any stored transform (0 where not reachable)."""
    return field.v()


@pytest.fixture(scope="session")
def helpers():
    """(reference_v, field_v) helper functions."""
    return reference_v, field_v


@pytest.fixture(scope="session")
def small_lot():
    """The 100 x 60 m car park at 0.5 m (200 x 120 cells), seed 3."""
    return car_park(0.5, np.random.default_rng(3))


@pytest.fixture(scope="session")
def small_maze():
    """A 16 x 16-room maze, corridors 4 cells, walls 2 (98 x 98 cells)."""
    return maze(16, 4, 2, np.random.default_rng(5))


@pytest.fixture(scope="session")
def random_grid():
    """A 17 x 23 grid with ~25 % random obstacles and a free goal cell."""
    rng = np.random.default_rng(11)
    occ = rng.random((17, 23)) < 0.25
    occ[8, 11] = False
    return OccupancyGrid(occupied=occ, resolution=0.5, origin=(-2.0, 1.0))


@pytest.fixture
def f64_levels(monkeypatch):
    """The compiled solve's V-cycle in float64 (``_mgpcg.LEVELS``): the bits of the Python-level
    and kernel-by-kernel references, which the bit-for-bit tests compare against."""
    monkeypatch.setattr(M, "LEVELS", np.float64)
