"""Pedestrians in real SUMO: people walk their ways, the sonar sees them (parked cars hide
them), they yield to a moving ego, and the driver reaches its goal past a crossing person."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from control import Command, sonar_scan
from cosim import ParkingSim, RunConfig
from cosim.drivers.base import Action
from cosim.runs.frames import RunResult
from cosim.runs.loop import run_scenario
from cosim.world.observation import Context, Observation
from cosim.world.pedestrians import KEEP_CLEAR, MAX_WAIT, PERSON_SIZE
from sumo_net import Pose, Scenario, builtin_scenario, scenario_from_dict
from sumo_net.pedestrians import Pedestrian

DT = 0.1  # [s] RunConfig's default SUMO step


class StandStill:
    """A driver that never moves (the ego as a parked observer); keeps every observation."""

    def __init__(self) -> None:
        self.seen: list[Observation] = []

    def reset(self, context: Context) -> None:
        self.seen = []

    def act(self, obs: Observation) -> Action:
        self.seen.append(obs)
        return Action(Command(0.0, 0.0))


def lot(occupied: list[str], peds: str, timeout: float = 60.0) -> Scenario:
    """A one-aisle lot of 2 x 8 bays (row 0 below aisle 0, row 1 above it), the ego at the
    entrance, the ``[[pedestrian]]`` tables ``peds``."""
    text = f"""
name = "peds"
timeout = {timeout}
[lot]
rows = 2
bays_per_row = 8
[ego]
start = "entrance"
goal_bay = "r1b7"
[occupancy]
bays = {occupied!r}
{peds}
"""
    return scenario_from_dict(tomllib.loads(text.replace("'", '"')))


def person_rows(obs: Observation) -> np.ndarray:
    kinds = obs.others.kinds
    return np.zeros(0, dtype=np.intp) if kinds is None else np.nonzero(kinds == "person")[0]


def test_a_walker_goes_from_its_car_to_the_exit_and_back() -> None:
    sc = lot(
        ["r0b2", "r0b3"],
        '[[pedestrian]]\nkind = "to_exit"\nstart = 0.5\nwhere = "r0b2"\n'
        "speed = 1.2\nduration = 2.0",
    )
    assert sc.lot is not None
    out, _, back = sc.pedestrians[0].legs(sc.lot)
    walk = float(np.hypot(*np.diff(out.path, axis=0).T).sum())  # [m] one way
    total = 0.5 + 2 * walk / 1.2 + 2.0  # [s] start, out, errand, back
    sc = dataclasses.replace(sc, timeout=total + 3.0)
    raw = run_scenario(sc, RunConfig(seed=0, stall_time=None), driver=StandStill())
    tracks = RunResult.from_raw(raw).tracks
    assert set(tracks["kind"]) == {"car", "person"}
    assert set(tracks.loc[tracks["kind"] == "car", "id"]) == {"parked_r0b2", "parked_r0b3"}
    me = tracks[tracks["kind"] == "person"]
    assert set(me["id"]) == {"ped_p0"}
    # appears at its start, beside its car; gone (back in the car) once the walk is over
    assert me["t"].min() == pytest.approx(0.5)
    assert np.allclose(me[["x", "y"]].iloc[0], out.path[0])
    assert me["t"].max() == pytest.approx(total, abs=2 * DT)
    assert np.allclose(me[["x", "y"]].iloc[-1], back.path[-1], atol=0.05)
    # its track moves at its speed (what SUMO holds, step to step) while it walks
    step = np.hypot(np.diff(me["x"]), np.diff(me["y"])) / DT
    walking = step > 0.05
    assert np.median(step[walking]) == pytest.approx(1.2, rel=0.02)
    assert step.max() <= 1.2 * 1.02
    # it stands at the gate for its errand
    gate = np.asarray(out.path[-1])
    at_gate = np.hypot(me["x"] - gate[0], me["y"] - gate[1]) < 1e-6
    assert me.loc[at_gate, "t"].max() - me.loc[at_gate, "t"].min() == pytest.approx(2.0, abs=0.15)
    assert raw.summary["min_person_clearance_m"] > 0.0


def observer(lot_sc: Scenario, x: float, y: float, psi: float) -> Scenario:
    """``lot_sc`` with the ego standing at rear-axle pose (x, y, psi)."""
    return dataclasses.replace(lot_sc, ego_start=Pose(x, y, psi))


def watch(sc: Scenario, seconds: float) -> tuple[list[Observation], RunConfig, Context]:
    """Observations of an ego standing still for ``seconds``."""
    config = RunConfig(seed=0, stall_time=None)
    seen = []
    with ParkingSim(sc, config) as sim:
        obs = sim.reset(seed=0)
        seen.append(obs)
        for _ in range(int(round(seconds / DT))):
            obs, events = sim.step(Command(0.0, 0.0))
            assert events.collision is None
            seen.append(obs)
        return seen, sim.config, sim.context


def test_the_sonar_sees_a_person_crossing_in_front_of_a_parked_observer() -> None:
    sc = lot([], '[[pedestrian]]\nkind = "crossing"\nstart = 1.0\nwhere = "r1b4"')
    assert sc.lot is not None
    ya = sc.lot.layout.aisle_y[0]
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b4")
    # the ego faces east in the aisle, its front 3 m short of the person's crossing line
    sc = observer(sc, float(bay.entry[0]) - 3.0 - 3.6, ya, 0.0)
    seen, config, _ = watch(sc, 8.0)
    ticks = [o for o in seen if o.control_tick]
    max_range = config.sonar.max_range
    before = [o for o in ticks if o.t < 1.0]
    assert before and all((o.sonar_cars == max_range).all() for o in before)  # nobody yet
    present = [o for o in ticks if len(person_rows(o))]
    hits = [o for o in present if o.sonar_cars.min() < max_range]
    assert hits, "the crossing person never showed on the sonar"
    for o in hits:  # a reading is the free distance along a beam: never below the clearance
        assert o.person_clearance is not None
        assert o.sonar_cars.min() >= o.person_clearance - 1e-6
    assert min(o.sonar_cars.min() for o in hits) < 3.5
    # the person crossed and left: gone from the observation at the end
    assert not len(person_rows(seen[-1]))


def test_a_person_stepping_out_between_parked_cars_is_hidden_until_out() -> None:
    sc = lot(
        ["r0b2", "r0b3", "r0b4", "r0b5"],
        '[[pedestrian]]\nkind = "step_out"\nstart = 0.5\nwhere = "r0b3"\nspeed = 1.0',
    )
    assert sc.lot is not None
    layout = sc.lot.layout
    ya = layout.aisle_y[0]
    edge_y = ya - sc.lot.aisle_width / 2
    bays = {b.id: b for b in layout.bays}
    gap_x = 0.5 * float(bays["r0b3"].entry[0] + bays["r0b4"].entry[0])
    # the ego faces east, its body centre 3 m west of the gap: beams reach into the gap
    sc = observer(sc, gap_x - 3.0 - 1.35, ya, 0.0)
    seen, config, context = watch(sc, 10.0)
    params, sonar = config.vehicle, config.sonar
    rng = np.random.default_rng(0)  # the sonar has no noise and no dropout: never drawn from
    hidden = seen_out = in_gap_visible_alone = 0
    for o in seen:
        rows = person_rows(o)
        if not o.control_tick or not len(rows):
            continue
        i = int(rows[0])
        rects = o.others.rects
        others = np.delete(rects, i, axis=0)
        without = sonar_scan(o.ego, params, others, None, sonar, rng)
        alone = sonar_scan(o.ego, params, rects[i : i + 1], None, sonar, rng)
        assert np.array_equal(o.sonar_cars, sonar_scan(o.ego, params, rects, None, sonar, rng))
        deep = o.others.centres[i, 1] < edge_y - PERSON_SIZE / 2 - 0.1  # between the cars
        visible = not np.array_equal(o.sonar_cars, without)
        if deep:
            assert not visible, f"seen between the parked cars at t = {o.t}"
            hidden += 1
            in_gap_visible_alone += bool((alone < sonar.max_range).any())
        elif visible:
            seen_out += 1
    assert hidden >= 5 and seen_out >= 1
    # without the parked cars some of those beams would have reached the person in the gap:
    # it is the cars that hide it, not the gaps between beams
    assert in_gap_visible_alone >= 1
    assert len(context.parked) == 4


def drive_by(sc: Scenario, speed: float, seconds: float) -> list[Observation]:
    """Observations of an ego driving straight ahead at ``speed`` [m/s]."""
    config = RunConfig(seed=0, stall_time=None)
    seen = []
    with ParkingSim(sc, config) as sim:
        obs = sim.reset(seed=0)
        for _ in range(int(round(seconds / DT))):
            accel = float(np.clip((speed - obs.ego.v) / DT, -3.0, 1.5))
            obs, events = sim.step(Command(0.0, accel))
            assert events.collision is None, events.collision
            seen.append(obs)
    return seen


def test_a_walker_waits_for_a_moving_ego_then_crosses() -> None:
    sc = lot([], '[[pedestrian]]\nkind = "crossing"\nstart = 3.0\nwhere = "r1b3"')
    assert sc.lot is not None
    ya = sc.lot.layout.aisle_y[0]
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b3")
    # the ego drives east along the aisle from 9 m short of the walker's crossing line (its
    # front); the walker sets off when the ego is 4.5 m from the line
    sc = observer(sc, float(bay.entry[0]) - 9.0 - 3.6, ya + 0.2, 0.0)
    seen = drive_by(sc, 1.5, 16.0)
    track = [
        (o.t, o.others.centres[person_rows(o)[0]], o.ego.x) for o in seen if len(person_rows(o))
    ]
    ys = np.array([p[1] for _, p, _ in track])
    # it stood (still on its own side of the ego's way) while the ego came by ...
    still = np.abs(np.diff(ys)) < 1e-9
    assert still.sum() * DT >= 1.0
    assert (ys[1:][still] > ya + 1.0).all()
    # ... and crossed once the ego had passed (never more than MAX_WAIT in one go)
    assert ys[-1] < ya - 1.0 or not len(seen[-1].others.ids)
    assert still.sum() * DT < MAX_WAIT
    clearances = [o.person_clearance for o in seen if o.person_clearance is not None]
    assert min(clearances) > 0.5


def test_the_ego_reaches_its_goal_past_a_person_crossing_its_route() -> None:
    """e1 with a person crossing aisle 1 from r2b4 at t = 26 s, when the ego drives along it
    towards its goal: the paper's driver (smooth policy) sees the person as a moving car, stops
    for it and goes on to its goal."""
    sc = dataclasses.replace(
        builtin_scenario("e1"), pedestrians=(Pedestrian("x", "crossing", 26.0, "r2b4"),)
    )
    raw = run_scenario(sc, RunConfig(seed=0))
    s = raw.summary
    assert s["outcome"] == "reached_goal" and s["collided_with"] is None
    assert s["min_person_clearance_m"] is not None
    assert s["min_person_clearance_m"] > 0.5
    speeds = np.array([row[5] for row in raw.steps])
    times = np.array([row[1] for row in raw.steps])
    person_t = [row[1] for row in raw.tracks if row[-1] == "person"]
    during = (times >= min(person_t)) & (times <= max(person_t))
    assert speeds[during].min() <= 0.05  # it stood for the person


def test_our_collision_check_names_the_person_hit() -> None:
    """An ego driven straight into a person standing in the aisle (no driver to stop it):
    the run ends as a collision with the person, by its SUMO id."""
    sc = lot([], '[[pedestrian]]\nid = "bob"\nkind = "standing"\nstart = 0.0\nwhere = "r1b4"')
    assert sc.lot is not None
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b4")
    # the ego's left side runs 0.3 m over the standing person's body
    y = float(bay.entry[1]) - 0.4 - PERSON_SIZE / 2 + 0.3 - 0.9
    sc = observer(sc, float(bay.entry[0]) - 8.0, y, 0.0)
    config = RunConfig(seed=0, stall_time=None)
    with ParkingSim(sc, config) as sim:
        obs = sim.reset(seed=0)
        for _ in range(100):
            accel = float(np.clip((1.0 - obs.ego.v) / DT, -3.0, 1.5))
            obs, events = sim.step(Command(0.0, accel))
            if events.done:
                break
    assert events.collision == "ped_bob" and events.outcome == "collision"
    assert obs.person_clearance == 0.0


def test_a_background_car_stops_behind_a_person_on_its_lane() -> None:
    """SUMO's own car following sees a person the world places on a lane: a car driving along
    aisle 0 stops short of a person standing on its lane, and does not drive through."""
    sc = lot(
        [],
        '[[traffic]]\nid = "a"\nroute = ["in", "a0e", "out"]\ndepart = 0.0\nspeed = 3.0\n'
        '[[pedestrian]]\nkind = "standing"\nstart = 0.0\nwhere = { x = 32.0, y = 6.6 }',
    )
    assert sc.lot is not None
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b6")
    # the ego stands in a free bay out of the car's way
    sc = observer(sc, float(bay.centre[0]), float(bay.centre[1]) - 1.35, math.pi / 2)
    seen, _, _ = watch(sc, 20.0)
    fronts = []
    for o in seen:
        if "car_a" in o.others.ids:
            i = o.others.ids.index("car_a")
            fronts.append(o.others.centres[i, 0] + o.others.lengths[i] / 2)
    assert fronts and fronts[-1] == pytest.approx(max(fronts))  # it stands at the end
    assert 32.0 - PERSON_SIZE / 2 - 2.0 < fronts[-1] < 32.0 - PERSON_SIZE / 2


def test_a_walker_waits_for_a_creeping_ego_no_longer_than_max_wait() -> None:
    """The ego creeps at 0.15 m/s towards the walker's crossing line: the walker yields for
    MAX_WAIT, then walks on (it never freezes for an ego that takes ~40 s to pass) and stops
    short of the ego's body, never touching it."""
    sc = lot([], '[[pedestrian]]\nkind = "crossing"\nstart = 0.0\nwhere = "r1b3"')
    assert sc.lot is not None
    ya = sc.lot.layout.aisle_y[0]
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b3")
    sc = observer(sc, float(bay.entry[0]) - 1.0 - 3.6, ya + 0.2, 0.0)  # front 1 m short
    seen = drive_by(sc, 0.15, 16.0)
    track = [(o.t, o.others.centres[person_rows(o)[0], 1]) for o in seen if len(person_rows(o))]
    t = np.array([p[0] for p in track])
    ys = np.array([p[1] for p in track])
    moved = np.nonzero(np.abs(ys - ys[0]) > 1e-9)[0]
    assert len(moved)
    first_move = t[moved[0]] - t[0]
    assert MAX_WAIT - 0.3 <= first_move <= MAX_WAIT + 0.3
    clearances = [o.person_clearance for o in seen if o.person_clearance is not None]
    assert min(clearances) >= KEEP_CLEAR - 0.02
    assert ys[-1] < ys[0] - 0.5  # it stepped on towards the ego's side of the aisle


def test_a_walker_whose_start_is_under_the_ego_appears_once_it_has_left() -> None:
    sc = lot([], '[[pedestrian]]\nkind = "standing"\nstart = 0.0\nwhere = { x = 28.0, y = 8.25 }')
    sc = observer(sc, 28.0 - 1.35, 8.25, 0.0)  # the ego's body centre on the person's spot
    seen = drive_by(sc, 1.5, 6.0)  # asserts no collision on the way
    present = np.array([len(person_rows(o)) > 0 for o in seen])
    assert not present[0] and present[-1]
    first = seen[int(np.argmax(present))]
    assert first.person_clearance is not None and first.person_clearance >= KEEP_CLEAR - 1e-6


def test_a_walker_walks_round_a_standing_ego_across_its_way() -> None:
    """The ego stands across a crossing walker's line (its body centre on it): the walker stops
    short of the body, walks round its nearer end, and finishes its crossing on the far side."""
    sc = lot([], '[[pedestrian]]\nkind = "crossing"\nstart = 0.0\nwhere = "r1b3"')
    assert sc.lot is not None
    ya = sc.lot.layout.aisle_y[0]
    bay = next(b for b in sc.lot.layout.bays if b.id == "r1b3")
    (leg,) = sc.pedestrians[0].legs(sc.lot)
    sc = observer(sc, float(bay.entry[0]) - 1.0, ya, 0.0)  # the body's front half on the line
    seen, _, _ = watch(sc, 20.0)
    track = np.array([o.others.centres[person_rows(o)[0]] for o in seen if len(person_rows(o))])
    clearances = [o.person_clearance for o in seen if o.person_clearance is not None]
    assert min(clearances) >= KEEP_CLEAR - 0.02
    assert np.abs(track[:, 0] - leg.path[0][0]).max() > 1.0  # it left its line to go round
    assert np.allclose(track[-1], leg.path[-1], atol=0.15)  # and reached the far side
    assert not len(person_rows(seen[-1]))  # its walk is over
