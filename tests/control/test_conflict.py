"""Path-conflict prediction: crossing, parallel, moving-away, oncoming and stationary obstacles."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from control import ControlError, VehicleParams, VehicleState
from control.conflict import predict_path_conflict

PARAMS = VehicleParams()  # width 1.8 m, rear overhang 0.9 m, rear axle to front bumper 3.6 m
PATH = np.column_stack([np.linspace(0.0, 30.0, 31), np.zeros(31)])  # straight along +x [m]
EGO = VehicleState(x=0.0, y=0.0, psi=0.0, v=2.0)  # [m], [rad], [m/s]
RADIUS = 1.0  # [m] obstacle bounding circle; reach = 1.0 + 0.9 + 0.3 = 2.2 m


def predict(xy, vel, ego: VehicleState = EGO, path=PATH, **kw):  # type: ignore[no-untyped-def]
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return predict_path_conflict(
        path, ego, PARAMS, xy, np.asarray(vel, dtype=float).reshape(-1, 2),
        np.full(len(xy), RADIUS), horizon=6.0, dt=0.1, **kw,
    )  # fmt: skip


def test_typical_cases_in_one_vectorised_call() -> None:
    cases = {
        # crosses y=0 at x=10 at t=4 s, when the ego (rear axle at x=8) covers [5.1, 13.6] m
        "crossing": ((10.0, -8.0), (0.0, 2.0), True),
        # crosses at x=25 at t=0.7 s, long before the ego gets there, then drives off
        "crossing_early": ((25.0, -2.0), (0.0, 3.0), False),
        # adjacent aisle, same direction, 4 m to the side
        "parallel": ((5.0, 4.0), (2.0, 0.0), False),
        # beside the path, driving away from it
        "away": ((10.0, -2.5), (0.0, -1.5), False),
        # on the path, coming toward the ego
        "oncoming": ((20.0, 0.0), (-2.0, 0.0), True),
        # on the path ahead, faster than the ego: the gap only grows
        "ahead_faster": ((10.0, 0.0), (3.0, 0.0), False),
        # parked right on the path: not a dynamic conflict (the planner handles it)
        "stationary": ((10.0, 0.0), (0.0, 0.0), False),
        "creeping": ((10.0, 0.0), (0.05, 0.0), False),
    }
    xy = [c[0] for c in cases.values()]
    vel = [c[1] for c in cases.values()]
    got = predict(xy, vel)
    assert got.dtype == bool and got.shape == (len(cases),)
    assert dict(zip(cases, got.tolist(), strict=True)) == {k: c[2] for k, c in cases.items()}


def test_timing_matters_not_just_geometry() -> None:
    """The same crossing line conflicts only when the ego is near it at the crossing time."""
    # obstacle crosses x=10 at t = 8 / speed; ego window at t is [2t - 2.9, 2t + 5.6]
    slow, fast = predict([(10.0, -8.0), (10.0, -8.0)], [(0.0, 0.5), (0.0, 2.0)])
    assert not slow  # crosses at t=16 s, beyond the 6 s horizon
    assert fast
    # a crossing at x=1 conflicts while the ego is at x=0, not once it is at x=5 (path behind)
    assert predict([(1.0, -3.0)], [(0.0, 3.0)])[0]
    ahead = VehicleState(x=5.0, y=0.0, psi=0.0, v=2.0)
    assert not predict([(1.0, -3.0)], [(0.0, 3.0)], ego=ahead)[0]


def test_stopped_ego_still_claims_the_path_at_min_speed() -> None:
    stopped = VehicleState(x=0.0, y=0.0, psi=0.0, v=0.0)
    # crossing at x=6 at t=3 s: ego window at min_speed 1 m/s is [1.1, 7.6] m
    assert predict([(6.0, -6.0)], [(0.0, 2.0)], ego=stopped)[0]
    assert not predict([(6.0, -6.0)], [(0.0, 2.0)], ego=stopped, min_speed=0.0, time_margin=0.0)[0]


def test_ego_is_projected_onto_the_path_and_curves_work() -> None:
    # L-shaped path: east 10 m, then north 10 m; the ego is halfway along the first leg
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    ego = VehicleState(x=5.0, y=0.2, psi=0.0, v=2.0)
    # crosses the second leg (x=10) at y=6 at t=4 s; ego arc length then 5+8=13 -> (10, 3),
    # window [10.1, 18.6] in arc length = y from 0.1 to 8.6 on the second leg
    assert predict([(4.0, 6.0)], [(1.5, 0.0)], ego=ego, path=path)[0]
    # crossing the first leg behind the ego (x=2) is not ahead
    assert not predict([(2.0, -3.0)], [(0.0, 1.5)], ego=ego, path=path)[0]


def test_empty_and_single_point_path() -> None:
    assert predict_path_conflict(PATH, EGO, PARAMS, [], [], [], 5.0, 0.1).shape == (0,)
    one = np.array([[3.0, 0.0]])
    got = predict_path_conflict(one, EGO, PARAMS, [[3.0, -4.0]], [[0.0, 2.0]], [1.0], 5.0, 0.1)
    assert got.tolist() == [True]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"path_ahead": np.zeros((3, 3))}, "path_ahead"),
        ({"obstacles_xy": np.zeros((2, 2))}, "same n"),
        ({"obstacles_vel": np.zeros(3)}, r"\(n, 2\)"),
        ({"obstacles_radius": [-1.0]}, "radius"),
        ({"horizon": 0.0}, "horizon"),
        ({"dt": 2.0, "horizon": 1.0}, "exceed"),
        ({"obstacles_xy": [[np.nan, 0.0]]}, "finite"),
    ],
)
def test_validation(kwargs: dict, match: str) -> None:
    args: dict[str, Any] = {
        "path_ahead": PATH,
        "ego_state": EGO,
        "params": PARAMS,
        "obstacles_xy": [[1.0, 1.0]],
        "obstacles_vel": [[1.0, 0.0]],
        "obstacles_radius": [1.0],
        "horizon": 5.0,
        "dt": 0.1,
    }
    args.update(kwargs)
    with pytest.raises(ControlError, match=match):
        predict_path_conflict(**args)


def test_rectangles_let_a_car_pass_in_the_other_lane_but_not_across_the_path() -> None:
    """A 4.6 x 1.8 m car driving toward the ego in the other lane of a two-way aisle, 3.6 m
    beside the path (random:11088): its bounding circle (2.47 m) reaches within 0.9 + 0.3 m of
    the path, its rectangle does not. Driving across the path it conflicts either way."""
    size = np.array([[4.6, 1.8]])  # [m] length, width
    radius = 0.5 * math.hypot(4.6, 1.8)

    def both(xy, vel, heading):  # type: ignore[no-untyped-def]
        args = (PATH, EGO, PARAMS, [xy], [vel], [radius], 6.0, 0.1)
        circle = predict_path_conflict(*args)[0]
        box = predict_path_conflict(*args, obstacles_heading=[heading], obstacles_size=size)[0]
        return bool(circle), bool(box)

    assert both((25.0, 3.6), (-2.0, 0.0), math.pi) == (True, False)  # the other lane
    assert both((25.0, 2.0), (-2.0, 0.0), math.pi) == (True, True)  # 0.2 m beside the ego's
    assert both((10.0, -8.0), (0.0, 2.0), math.pi / 2) == (True, True)  # across the path
    # the rectangle's heading counts: turned across the aisle, 3.4 m beside the path, its
    # length reaches 2.3 m toward it (1.1 m off), along the aisle its width 0.9 m (2.5 m off)
    assert both((25.0, 3.4), (-2.0, 0.0), math.pi / 2) == (True, True)
    assert both((25.0, 3.4), (-2.0, 0.0), math.pi) == (True, False)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"obstacles_heading": [0.0]}, "together"),
        ({"obstacles_heading": [0.0, 1.0], "obstacles_size": [[4.0, 2.0]]}, "describe"),
        ({"obstacles_heading": [0.0], "obstacles_size": [[-4.0, 2.0]]}, ">= 0"),
    ],
)
def test_rectangle_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ControlError, match=match):
        predict_path_conflict(
            PATH, EGO, PARAMS, [[1.0, 1.0]], [[1.0, 0.0]], [1.0], 5.0, 0.1, **kwargs
        )
