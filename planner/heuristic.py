"""The harmonic field's cost-to-go: how far the field's own route still runs from each cell.

Steepest descent on a solved field goes from every reachable cell to the goal through strictly
lower neighbours, so the length of that route follows from the neighbour's: one pass over the
cells in increasing potential order (the goal first) fills it in. The manoeuvre search uses it,
with the Reeds-Shepp distance, as its heuristic: the field knows where the obstacles are, the
Reeds-Shepp distance knows how the car turns.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.field import Field

_SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def _descent_lengths(pot, blocked, goal, order, res):  # pragma: no cover - compiled
    """Route length [m] per padded cell; cells visited in ``order`` (flat indices, rising pot)."""
    ny, nx = pot.shape
    cost = np.full((ny, nx), np.inf)
    for k in range(order.shape[0]):
        j = order[k] // nx
        i = order[k] % nx
        if goal[j, i]:
            cost[j, i] = 0.0
            continue
        best = pot[j, i]
        bi = -1
        bj = -1
        for dj in range(-1, 2):  # the descent's rule: lowest strictly lower 8-neighbour,
            for di in range(-1, 2):  # never cutting a blocked corner
                if di == 0 and dj == 0:
                    continue
                ni = i + di
                nj = j + dj
                if blocked[nj, ni]:
                    continue
                if di != 0 and dj != 0 and (blocked[j, ni] or blocked[nj, i]):
                    continue
                if pot[nj, ni] < best:
                    best = pot[nj, ni]
                    bi = ni
                    bj = nj
        if bi >= 0:
            step = res * (_SQRT2 if (bi != i and bj != j) else 1.0)
            cost[j, i] = cost[bj, bi] + step
    return cost


def field_cost_to_go(field: Field) -> NDArray[np.float64]:
    """Arc length [m] (ny, nx) of the field's steepest-descent route from each cell to the goal.

    The route is the 8-neighbour descent ``Field.descend_cells`` takes (cell centre to cell
    centre); ``inf`` where a cell is blocked, not connected to the goal, or its descent stalls.
    """
    if not isinstance(field, Field):
        raise PlannerError(f"field must be a planner.Field, got {type(field).__name__}")
    blocked = np.pad(~field.reachable, 1, constant_values=True)
    pot = np.pad(np.asarray(field.potential, dtype=float), 1, constant_values=np.inf)
    goal = np.pad(field.goal_mask, 1)
    flat = np.flatnonzero(~blocked)
    order = flat[np.argsort(pot.ravel()[flat], kind="stable")]
    cost = _descent_lengths(pot, blocked, goal, order, float(field.grid.resolution))
    return np.ascontiguousarray(cost[1:-1, 1:-1])
