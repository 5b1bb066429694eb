"""field_cost_to_go: the arc length of the field's own descent route, from every cell."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import OccupancyGrid, PlannerError, field_cost_to_go, solve_field


def _lot() -> OccupancyGrid:
    """20 x 12 m at 0.1 m: walls round it and two blocks to go round."""
    occ = np.zeros((120, 200), dtype=bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[20:100, 60:70] = True
    occ[0:60, 130:140] = True
    return OccupancyGrid(occupied=occ, resolution=0.1)


def test_cost_to_go_is_descent_arc_length() -> None:
    """From random free cells, the value equals the length of Field.descend_cells' route."""
    grid = _lot()
    field = solve_field(grid, goal=(18.0, 2.0))
    cost = field_cost_to_go(field)
    assert cost.shape == grid.shape
    assert cost[field.goal_cell[1], field.goal_cell[0]] == 0.0
    assert np.isinf(cost[grid.occupied]).all()
    rng = np.random.default_rng(2)
    free = np.argwhere(field.reachable)
    for j, i in free[rng.choice(len(free), 40, replace=False)]:
        x, y = grid.cell_to_world(i, j)
        cells = field.descend_cells((x, y))
        steps = np.hypot(*np.diff(cells, axis=0).T) * grid.resolution
        assert cost[j, i] == pytest.approx(steps.sum(), abs=1e-9)
    # it runs round the blocks: longer than the straight line from the far corner
    far = cost[110, 5]
    assert far > math.hypot(18.0 - 0.55, 2.0 - 11.05) + 2.0


def test_cost_to_go_needs_a_field() -> None:
    """A grid instead of a field is our own error."""
    with pytest.raises(PlannerError, match="Field"):
        field_cost_to_go(_lot())  # type: ignore[arg-type]
