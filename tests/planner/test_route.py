"""Car routes on the field (planner.route): the field's path where the car fits, manoeuvres where
it does not, gaps a point fits through and a car does not closed, marks with the gear."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.config import RunConfig
from cosim.drivers.plan import make_plan
from cosim.world.geometry import overlaps
from planner import CarShape, manoeuvre_marks
from sumo_net import analytic_geometry, load_scenario, parked_footprints, resolve_scenario

ROWS, BAYS = 4, 14


def lot_scenario(tmp_path, goal: str, free: tuple[str, ...], start: str):
    bays = [f"r{r}b{b}" for r in range(ROWS) for b in range(BAYS)]
    taken = [b for b in bays if b != goal and b not in free]
    path = tmp_path / "lot.toml"
    path.write_text(
        f'name = "lot"\n[lot]\nrows = {ROWS}\nbays_per_row = {BAYS}\n'
        f'[ego]\nstart = {start}\ngoal_bay = "{goal}"\n'
        f"[occupancy]\nbays = {json.dumps(taken)}\n"
    )
    return load_scenario(path)


def exact_collisions(poses: np.ndarray, rects: np.ndarray, car: CarShape) -> np.ndarray:
    """Poses whose rectangle overlaps a parked car (separating axes, no grid)."""
    return np.array([overlaps(car.rectangle(p), rects).any() for p in poses])


def plan_for(scenario):
    geometry = analytic_geometry(scenario.lot)
    parked = parked_footprints(geometry, scenario.occupied)
    return make_plan(geometry, scenario, parked, RunConfig()), geometry, parked


def test_tight_bay_route_is_collision_free_and_reverses(tmp_path):
    plan, geometry, parked = plan_for(lot_scenario(tmp_path, "r1b6", (), '"entrance"'))
    route = plan.current
    car = plan.router.car
    assert not exact_collisions(route.poses, parked, car).any()
    assert route.reverse_length > 1.0 and route.cusps >= 1
    assert route.in_manoeuvre.any() and not route.in_manoeuvre.all()  # the field's route, then
    assert set(np.unique(route.marks[:, 3])) == {-1.0, 1.0}
    # the route ends at one of the goal poses (nose-in or backed in)
    end = route.poses[-1]
    assert np.min(np.hypot(*(plan.goals[:, :2] - end[:2]).T)) < 0.15


def test_gap_between_back_to_back_bays_is_driven_only_as_a_searched_manoeuvre(tmp_path):
    # r1b7 and r2b7 (back to back, between aisle 0 and aisle 1) are empty: the field's path for
    # a point leads through the 2.5 m gap from aisle 0 to the goal r3b7 right above it; a 4.5 m
    # car cannot follow that bend, so the route may pass the gap only where a manoeuvre was
    # searched for the car's rectangle (or go round), never along the point's path
    start = "{ x = 36.0, y = 8.25, psi = 0.0 }"
    plan, geometry, parked = plan_for(lot_scenario(tmp_path, "r3b7", ("r1b7", "r2b7"), start))
    route = plan.current
    fp = route.field_path
    in_gap = (fp[:, 0] > 37.5) & (fp[:, 0] < 40.0) & (fp[:, 1] > 11.5) & (fp[:, 1] < 21.5)
    assert in_gap.any()  # the point's route does take the gap
    assert not exact_collisions(route.poses, parked, plan.router.car).any()
    m = route.marks
    marks_in_gap = (m[:, 0] > 37.5) & (m[:, 0] < 40.0) & (m[:, 1] > 12.0) & (m[:, 1] < 21.0)
    assert route.in_manoeuvre[marks_in_gap].all()


def test_manoeuvre_marks_end_each_gear_at_its_cusp():
    class Fake:
        poses = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1.5, 0, 0], [0.5, 0, 0]], float)
        gear = np.array([1, 1, -1, -1, -1])

        def segments(self):
            return [(self.poses[:3], 1), (self.poses[2:], -1)]

    marks = manoeuvre_marks(Fake(), spacing=0.5)  # type: ignore[arg-type]
    cusp = int(np.flatnonzero(np.diff(marks[:, 3]))[0])
    assert marks[cusp, 0] == pytest.approx(2.0)  # the last forward mark is the cusp
    assert marks[-1, 0] == pytest.approx(0.5) and marks[-1, 3] == -1


def test_a_manoeuvre_without_length_is_one_mark_at_its_end():
    # a replan from where the car already stands at a goal pose (random:8037 after an avoidance
    # ended there) searched a manoeuvre of no length; its marks raised an error and ended the run
    class Fake:
        poses = np.array([[3.0, 4.0, 0.5], [3.0, 4.0, 0.5]])
        gear = np.array([-1, -1])

        def segments(self):
            return [(self.poses, -1)]

    marks = manoeuvre_marks(Fake(), spacing=0.5)  # type: ignore[arg-type]
    np.testing.assert_array_equal(marks, [[3.0, 4.0, 0.5, -1.0]])


def test_a_car_closer_to_a_parked_car_than_the_fields_inflation_still_gets_a_route():
    # where an avoidance left the car in random:4 (policy replan), 2.1 m from its goal: its rear
    # axle in the field's inflated obstacles (the field keeps a point 1.05 m from everything),
    # its rectangle clear of the parked cars. The field's descent alone cannot start there.
    plan, geometry, parked = plan_for(resolve_scenario("random:4"))
    start = (60.63, 33.85, 0.95)
    i, j = plan.grid.world_to_cell(start[0], start[1])
    assert plan.grid.occupied[j, i]
    car = plan.router.car
    assert not exact_collisions(np.array([start]), parked, car).any()
    assert plan.replan(start)
    route = plan.current
    assert np.allclose(route.poses[0, :2], start[:2], atol=0.05)
    assert not exact_collisions(route.poses, parked, car).any()
    end = route.poses[-1]
    assert np.min(np.hypot(*(plan.goals[:, :2] - end[:2]).T)) < 0.15
