"""The manoeuvre planner on a tight 90-degree bay (6.5 m aisle, both neighbours parked) and more.

Every result is re-checked exactly: the car's bare rectangle at every pose against every parked
car's rectangle (separating axes), against the lot boundary's segments, and sampled points of it
inside the drivable area.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import sumo_net
from planner import (
    CarShape,
    FootprintChecker,
    Manoeuvre,
    NoPathError,
    PlannerError,
    SearchConfig,
    approach_start,
    plan_manoeuvre,
    solve_field,
)

GOAL = "r1b7"
CAR = CarShape()  # 4.5 x 1.8 m, min radius 3.95 m


def _lot(occupied: str = "all", extra: np.ndarray | None = None):
    """Geometry, parked rectangles, checker; ``occupied``: "all" but the goal, or "far" bays."""
    spec = sumo_net.LotSpec(rows=4, bays_per_row=14)
    geo = sumo_net.analytic_geometry(spec)
    assert spec.aisle_width == 6.5 and spec.bay_width == 2.5 and spec.bay_length == 5.0
    if occupied == "all":
        ids = [b.id for b in geo.bays if b.id != GOAL]
    else:  # the goal's row free for 3 bays either side
        ids = [b.id for b in geo.bays if b.row != 1 or abs(b.index - 7) > 3]
    rects = sumo_net.parked_footprints(geo, ids)
    if extra is not None:
        rects = np.concatenate([rects, extra])
    grid = sumo_net.occupancy_grid(geo, 0.1, obstacles=rects, inflation=0.0)
    return geo, rects, FootprintChecker(grid, CAR, 0.2)


def _goals(geo) -> np.ndarray:
    """Nose-in (Bay.parked_pose) and backed-in (psi + pi, body centred) rear-axle poses."""
    bay = geo.bay(GOAL)
    nose = bay.parked_pose(CAR.length, CAR.rear_overhang)
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    back = np.asarray(bay.centre) + CAR.centre_offset * u
    return np.array([[nose.x, nose.y, nose.psi], [back[0], back[1], bay.heading + math.pi]])


def _start(geo, along: float = -10.0) -> tuple[float, float, float]:
    """On the aisle's centre line, ``along`` [m] from the goal bay, heading along the aisle."""
    bay = geo.bay(GOAL)
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    c = np.asarray(bay.entry) - u * 3.25 + along * np.array([u[1], -u[0]])
    return float(c[0]), float(c[1]), float(bay.heading - math.pi / 2)


def _sat_overlaps(body: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Which convex quadrilaterals (n, 4, 2) overlap the convex ``body`` (4, 2)? (by SAT)"""
    edges = np.concatenate(
        [np.broadcast_to(np.roll(body, -1, 0) - body, rects.shape), np.roll(rects, -1, 1) - rects],
        axis=1,
    )  # (n, 8, 2): the body's edges and each rectangle's
    axes = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
    pb = np.einsum("kd,nad->nak", body, axes)  # (n, 8, 4) body corners on each axis
    pr = np.einsum("nkd,nad->nak", rects, axes)
    separated = (pb.max(-1) < pr.min(-1)) | (pr.max(-1) < pb.min(-1))
    return ~separated.any(axis=1)


def _segments_cross(a0, a1, b0, b1) -> np.ndarray:
    """Do segments a0-a1 cross segments b0-b1? (broadcast over leading axes; proper crossings)"""

    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))  # fmt: skip

    return (orient(a0, a1, b0) != orient(a0, a1, b1)) & (orient(b0, b1, a0) != orient(b0, b1, a1))


def _assert_collision_free(m: Manoeuvre, geo, rects: np.ndarray) -> None:
    """Exact polygon re-check of every pose (bare rectangle)."""
    steps = np.hypot(*np.diff(m.poses[:, :2], axis=0).T)
    assert steps.max() <= 0.1 + 1e-9
    boundary = geo.boundary_segments()
    u, v = np.meshgrid(np.linspace(-0.5, 0.5, 19), np.linspace(-0.5, 0.5, 9))
    points = []
    for pose in m.poses:
        body = CAR.rectangle(pose)
        hit = _sat_overlaps(body, rects)
        assert not hit.any(), f"pose {pose} hits the parked car {rects[hit][0].mean(axis=0)}"
        e0, e1 = body[:, None, :], np.roll(body, -1, 0)[:, None, :]
        assert not _segments_cross(e0, e1, boundary[None, :, 0], boundary[None, :, 1]).any()
        ax, ay = body[1] - body[0], body[3] - body[0]
        points.append(body.mean(axis=0) + u.ravel()[:, None] * ax + v.ravel()[:, None] * ay)
    inside = geo.contains(np.vstack(points)).reshape(len(m.poses), -1).all(axis=1)
    assert inside.all(), f"poses {m.poses[~inside][:3]} leave the drivable area"


@pytest.fixture(scope="module")
def tight():
    geo, rects, checker = _lot("all")
    return geo, rects, checker, _goals(geo)


def test_exact_check_catches_collisions(tight) -> None:
    """The re-check itself: a path through a parked car, or off the lot, fails it."""
    geo, rects, _checker, _goals = tight
    centre = rects[0].mean(axis=0)
    through = np.column_stack([centre[0] + np.linspace(-3, 3, 61), np.full(61, centre[1])])
    poses = np.column_stack([through, np.zeros(61)])
    m = Manoeuvre(poses, np.ones(61, int), np.zeros(0, int), 6.0, 0.0, 0, 0)
    with pytest.raises(AssertionError, match="parked car"):
        _assert_collision_free(m, geo, rects)
    xmin, ymin = geo.bounds[0], geo.bounds[1]
    off = np.column_stack([np.linspace(xmin - 3, xmin + 3, 61), np.full(61, ymin + 1.0)])
    m = Manoeuvre(np.column_stack([off, np.zeros(61)]), np.ones(61, int), np.zeros(0, int),
                  6.0, 0.0, 0, 0)  # fmt: skip
    with pytest.raises(AssertionError):
        _assert_collision_free(m, geo, rects[:0])


def test_tight_bay_any_needs_reverse(tight) -> None:
    """Both neighbours parked: the cheaper of nose-in and back-in, with a reverse stretch, no
    dearer than either planned alone."""
    geo, rects, checker, goals = tight
    assert not checker.collides(goals).any()
    m = plan_manoeuvre(_start(geo), goals, checker, CAR, SearchConfig(max_seconds=None))
    _assert_collision_free(m, geo, rects)
    assert (m.gear < 0).any()
    assert m.reverse_length > 0.3 and len(m.cusps) >= 1
    cfg = SearchConfig(max_seconds=None)
    for g in range(2):
        alone = plan_manoeuvre(_start(geo), goals[g], checker, CAR, cfg)
        assert m.cost <= alone.cost + 1e-9
    end = goals[m.goal_index]
    assert np.hypot(*(m.poses[-1, :2] - end[:2])) < 1e-6
    assert abs((m.poses[-1, 2] - end[2] + math.pi) % (2 * math.pi) - math.pi) < 1e-6
    assert m.length > 10.0 and m.expansions > 0 and m.seconds > 0


def test_tight_bay_nose_in_is_multi_point(tight) -> None:
    """Nose-in only: one arc cannot do it, the search finds a multi-point entry (cusps)."""
    geo, rects, checker, goals = tight
    m = plan_manoeuvre(_start(geo), goals[0], checker, CAR, SearchConfig(max_seconds=None))
    _assert_collision_free(m, geo, rects)
    assert len(m.cusps) >= 1
    assert (m.gear < 0).any()
    assert m.goal_index == 0


def test_tight_bay_with_field_heuristic(tight) -> None:
    """The field's cost-to-go in the heuristic: still a valid, collision-free manoeuvre."""
    geo, rects, checker, goals = tight
    inflated = sumo_net.occupancy_grid(geo, 0.1, obstacles=rects, inflation=CAR.width / 2 + 0.15)
    field = solve_field(inflated, goal=(float(goals[0, 0]), float(goals[0, 1])))
    m = plan_manoeuvre(_start(geo), goals, checker, CAR, SearchConfig(max_seconds=None), field)
    _assert_collision_free(m, geo, rects)
    assert (m.gear < 0).any()


def test_forward_nose_in_where_it_fits() -> None:
    """Neighbours free: nose-in forward in one go, no reverse."""
    geo, rects, checker = _lot("far")
    goals = _goals(geo)
    m = plan_manoeuvre(_start(geo, -12.0), goals[0], checker, CAR, SearchConfig(max_seconds=None))
    _assert_collision_free(m, geo, rects)
    assert len(m.cusps) == 0
    assert (m.gear > 0).all()


@pytest.mark.parametrize("direction", [1, -1])
def test_angled_bay_both_neighbours_parked(direction: int) -> None:
    """45-degree bays (0.13-0.17 m beside the neighbours), margin 0.1 m: entered from the aisle
    in the bays' lean (forward) and against it (it backs in or turns); collision-free."""
    spec = sumo_net.LotSpec(rows=4, bays_per_row=14, bay_angle=math.pi / 4)
    geo = sumo_net.analytic_geometry(spec)
    rects = sumo_net.parked_footprints(geo, [b.id for b in geo.bays if b.id != GOAL])
    grid = sumo_net.occupancy_grid(geo, 0.1, obstacles=rects, inflation=0.0)
    checker = FootprintChecker(grid, CAR, 0.1)
    goals = _goals(geo)
    entry = np.asarray(geo.bay(GOAL).entry)
    heading = 0.0 if direction > 0 else math.pi
    start = (entry[0] - direction * 10.0, entry[1] - spec.aisle_width / 2, heading)
    m = plan_manoeuvre(start, goals, checker, CAR, SearchConfig(margin=0.1, max_seconds=None))
    _assert_collision_free(m, geo, rects)
    if direction > 0:
        assert m.goal_index == 0 and len(m.cusps) == 0
    else:
        assert len(m.cusps) >= 1


def test_shortcut_is_no_dearer(tight) -> None:
    """Reeds-Shepp shortcuts never raise the cost, keep the goal, and stay collision-free."""
    geo, rects, checker, goals = tight
    raw = plan_manoeuvre(_start(geo), goals[0], checker, CAR, SearchConfig(shortcut=False))
    smooth = plan_manoeuvre(_start(geo), goals[0], checker, CAR, SearchConfig(shortcut=True))
    assert smooth.cost <= raw.cost + 1e-9
    assert smooth.length <= raw.length + 0.5
    np.testing.assert_allclose(smooth.poses[-1], raw.poses[-1], atol=1e-9)
    _assert_collision_free(smooth, geo, rects)
    _assert_collision_free(raw, geo, rects)


def test_segments_split_at_cusps(tight) -> None:
    """segments(): single-gear pieces that share their cusp poses and cover the whole path."""
    geo, _rects, checker, goals = tight
    m = plan_manoeuvre(_start(geo), goals[0], checker, CAR)
    segs = m.segments()
    assert len(segs) == len(m.cusps) + 1
    assert sum(len(p) for p, _g in segs) == len(m.poses) + len(m.cusps)
    gears = [g for _p, g in segs]
    assert all(a != b for a, b in zip(gears[:-1], gears[1:], strict=True))
    np.testing.assert_array_equal(segs[-1][0][-1], m.poses[-1])


def test_gear_is_the_direction_of_travel(tight) -> None:
    """gear[i] is the gear driven from pose i-1 into pose i: the step's sign along the heading."""
    geo, _rects, checker, goals = tight
    m = plan_manoeuvre(_start(geo), goals, checker, CAR)
    step = np.diff(m.poses[:, :2], axis=0)
    along = step[:, 0] * np.cos(m.poses[:-1, 2]) + step[:, 1] * np.sin(m.poses[:-1, 2])
    np.testing.assert_array_equal(np.sign(along).astype(int), m.gear[1:])
    assert m.gear[0] == m.gear[1]
    for c in m.cusps:
        assert m.gear[c] != m.gear[c + 1]
    assert m.marks().shape == (len(m.poses), 4)
    # never tighter than the car can turn: the turn per step is at most that of an arc at R_min
    # over the step's chord
    dpsi = np.abs((np.diff(m.poses[:, 2]) + math.pi) % (2 * math.pi) - math.pi)
    chord = np.hypot(*step.T)
    assert (dpsi <= 2 * np.arcsin(chord / (2 * CAR.min_radius)) + 1e-9).all()


def test_deterministic(tight) -> None:
    """The same input gives the same manoeuvre, pose for pose."""
    geo, _rects, checker, goals = tight
    a = plan_manoeuvre(_start(geo), goals, checker, CAR)
    b = plan_manoeuvre(_start(geo), goals, checker, CAR)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.gear, b.gear)
    assert a.expansions == b.expansions


def _bay_blocks(geo, inset: float) -> np.ndarray:
    """Two thin blocks along the goal bay's sides, ``inset`` [m] into it (a narrowed bay)."""
    bay = geo.bay(GOAL)
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    lat = np.array([-u[1], u[0]])
    c = np.asarray(bay.centre)
    out = []
    for side in (-1.0, 1.0):
        m = c + side * (1.25 - inset / 2) * lat
        corners = [m + a * 2.5 * u + b * inset / 2 * lat for a, b in ((-1, -1), (1, -1), (1, 1))]
        corners.append(m - 2.5 * u + inset / 2 * lat)
        out.append(corners)
    return np.array(out)


def test_no_path_narrow_bay_raises() -> None:
    """A bay narrowed to 2.0 m: the car plus margin does not fit, NoPathError says so."""
    geo, _r, _c = _lot("all")
    _geo, _rects, checker = _lot("all", extra=_bay_blocks(geo, 0.25))
    with pytest.raises(NoPathError, match="goal is in collision|every goal"):
        plan_manoeuvre(_start(geo), _goals(geo), checker, CAR)


def test_no_path_walled_in_raises() -> None:
    """The bay's mouth walled off: the search runs out of expansions and says so."""
    geo, _r, _c = _lot("all")
    bay = geo.bay(GOAL)
    u = np.array([math.cos(bay.heading), math.sin(bay.heading)])
    lat = np.array([-u[1], u[0]])
    e = np.asarray(bay.entry) - 0.1 * u
    wall = np.array([[e - 1.5 * lat - 0.1 * u, e + 1.5 * lat - 0.1 * u,
                      e + 1.5 * lat + 0.1 * u, e - 1.5 * lat + 0.1 * u]])  # fmt: skip
    _geo, _rects, checker = _lot("all", extra=wall)
    cfg = SearchConfig(max_expansions=3000, max_seconds=None)
    with pytest.raises(NoPathError, match="expansion"):
        plan_manoeuvre(_start(geo), _goals(geo), checker, CAR, cfg)


def test_start_in_collision_and_bad_input(tight) -> None:
    """A start inside a parked car, malformed poses and configs are our own errors."""
    geo, rects, checker, goals = tight
    inside = rects[0].mean(axis=0)
    with pytest.raises(NoPathError, match="start"):
        plan_manoeuvre((inside[0], inside[1], 0.0), goals, checker, CAR)
    with pytest.raises(PlannerError, match="goals"):
        plan_manoeuvre(_start(geo), np.zeros((2, 2)), checker, CAR)
    with pytest.raises(PlannerError, match="steer_samples"):
        SearchConfig(steer_samples=4)
    with pytest.raises(NoPathError, match="time limit"):
        plan_manoeuvre(_start(geo), goals[0], checker, CAR, SearchConfig(max_seconds=1e-9))


def test_approach_start() -> None:
    """12 m of arc length before the end, heading along the path; a short path gives its start."""
    path = np.column_stack([np.linspace(0, 30, 301), np.zeros(301)])
    x, y, psi = approach_start(path, 12.0)
    assert (x, y) == pytest.approx((18.0, 0.0))
    assert psi == pytest.approx(0.0)
    bent = np.array([[0.0, 0.0], [0.0, 20.0], [5.0, 20.0]])
    x, y, psi = approach_start(bent, 12.0)
    assert (x, y, psi) == pytest.approx((0.0, 13.0, math.pi / 2))
    assert approach_start(path[:20], 12.0)[:2] == pytest.approx((0.0, 0.0))
    with pytest.raises(PlannerError):
        approach_start(np.zeros((1, 2)))
