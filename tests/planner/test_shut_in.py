"""Manoeuvres from and into a pocket the search's primitives cannot leave, on TPCAP Case20.

Case20 (``data/Case20.csv``, a copy of the benchmark's file) starts 0.15 m from an obstacle at the
mouth of a narrow passage. With the benchmark's car at full lock and the 0.05 m margin the
co-simulation falls back to there, the search on its usual lattice (0.6 m primitives, 0.3 m
cells) exhausts within a few hundred expansions: no primitive sequence leaves the pocket. The
finer lattices (planner.manoeuvre.FINER_LATTICES) do, either way: out of the pocket to the goal,
and from the goal back into the pocket.

Every manoeuvre is re-checked: every pose free under the same footprint check, consecutive poses
at most one sample step apart, each step moving the way its gear says, and the ends exact.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import CarShape, FootprintChecker, Manoeuvre, NoPathError, SearchConfig, plan_manoeuvre
from planner.manoeuvre import POCKET, _search, _shut_in

pytestmark = pytest.mark.sumo  # the case's area is built by the real netconvert

CASE = Path(__file__).resolve().parent / "data" / "Case20.csv"
MARGIN = 0.05  # [m] the smallest clearance margin the co-simulation plans with


@pytest.fixture(scope="module")
def case20(tmp_path_factory):
    """(start, goal, checker, car) of Case20: its true obstacles on a 0.1 m grid."""
    from sumo_net import build, import_tpcap, occupancy_grid

    scenario = import_tpcap(CASE)
    geometry = build(scenario, tmp_path_factory.mktemp("case20")).geometry
    grid = occupancy_grid(geometry, 0.1, obstacles=np.zeros((0, 4, 2)), inflation=0.0)
    v = scenario.vehicle
    car = CarShape(v.wheelbase, v.front_overhang, v.rear_overhang, v.width, v.max_steer)
    start = np.array([scenario.ego_start.x, scenario.ego_start.y, scenario.ego_start.psi])
    goal = np.array([scenario.goal.x, scenario.goal.y, scenario.goal.psi])
    return start, goal, FootprintChecker(grid, car, MARGIN), car


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _check(m: Manoeuvre, start, goal, checker: FootprintChecker, cfg: SearchConfig) -> None:
    assert not checker.collides(m.poses).any()
    np.testing.assert_allclose(m.poses[0, :2], start[:2], atol=1e-9)
    assert abs(_wrap(m.poses[0, 2] - start[2])) < 1e-9
    end = m.poses[-1]
    assert math.hypot(*(end[:2] - goal[:2])) <= cfg.pos_tol
    assert abs(_wrap(end[2] - goal[2])) <= cfg.heading_tol
    d = np.diff(m.poses[:, :2], axis=0)
    assert np.hypot(*d.T).max() <= cfg.sample_step + 1e-6
    along = d[:, 0] * np.cos(m.poses[:-1, 2]) + d[:, 1] * np.sin(m.poses[:-1, 2])
    moving = np.abs(along) > 1e-6
    assert (np.sign(along[moving]) == m.gear[1:][moving]).all()  # each step in its gear


def test_the_start_is_shut_in_on_the_usual_lattice(case20):
    start, goal, checker, car = case20
    cfg = SearchConfig(max_seconds=None)
    assert not checker.collides(np.array([start, goal])).any()
    assert _shut_in(start, goal, checker, car, cfg)
    fterms = (np.full((1, 1), np.inf), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(NoPathError, match="exhausted"):
        _search(start, goal[None], np.zeros(1, dtype=np.int64), np.zeros(1), fterms, checker, car,
                cfg, 0.0, False)  # fmt: skip


def test_a_finer_lattice_leaves_the_pocket(case20):
    start, goal, checker, car = case20
    cfg = SearchConfig(max_seconds=None)
    m = plan_manoeuvre(start, goal, checker, car, cfg)
    _check(m, start, goal, checker, cfg)
    assert m.length > math.hypot(*(goal[:2] - start[:2]))


def test_a_finer_lattice_enters_the_pocket(case20):
    pocket, open_pose, checker, car = case20
    cfg = SearchConfig(max_seconds=None)
    m = plan_manoeuvre(open_pose, pocket, checker, car, cfg)
    _check(m, open_pose, pocket, checker, cfg)
    assert m.goal_index == 0
    assert len(m.cusps) == int(np.count_nonzero(np.diff(m.gear[1:])))


def test_an_open_start_is_not_shut_in():
    """On an empty grid no search exhausts: the probe stops at its limit, not shut in."""
    from planner import OccupancyGrid

    occ = np.zeros((200, 300), dtype=bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    car = CarShape()
    checker = FootprintChecker(OccupancyGrid(occupied=occ, resolution=0.1), car, 0.1)
    cfg = SearchConfig(max_seconds=None)
    start, far = np.array([5.0, 5.0, 0.0]), np.array([25.0, 15.0, math.pi])
    assert POCKET >= 100
    assert not _shut_in(start, far, checker, car, cfg)
