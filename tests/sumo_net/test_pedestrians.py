"""Pedestrians in scenarios: the [[pedestrian]] schema, the ways they walk, the seeded draws and
the network they need (lanes that allow them only where a scenario has them)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import sumolib

from sumo_net import (
    ScenarioError,
    build,
    builtin_scenario,
    scenario_from_dict,
    scenario_to_toml,
)
from sumo_net.pedestrians import (
    AISLE_MARGIN,
    DRAW_SPEED,
    GATE_STOP,
    KINDS,
    Pedestrian,
    Point,
    draw_pedestrians,
)

BASE = """
name = "t"
[lot]
rows = 3
bays_per_row = 10
[ego]
start = "entrance"
goal_bay = "r1b4"
[occupancy]
bays = ["r0b0", "r0b1", "r0b2", "r1b5"]
"""


def _load(extra: str):  # type: ignore[no-untyped-def]
    return scenario_from_dict(tomllib.loads(BASE + extra))


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


def test_every_kind_reads_and_round_trips_through_toml() -> None:
    sc = _load(
        """
[[pedestrian]]
kind = "to_exit"
start = 2.0
where = "r0b1"
duration = 12.0
[[pedestrian]]
id = "kid"
kind = "step_out"
start = 5
where = "r0b1"
speed = 2.0
[[pedestrian]]
kind = "crossing"
start = 1.0
where = { x = 30.0, y = 10.0 }
to = { x = 30.0, y = 14.0 }
[[pedestrian]]
kind = "standing"
start = 0.0
where = "r1b5"
"""
    )
    kinds = [p.kind for p in sc.pedestrians]
    assert kinds == ["to_exit", "step_out", "crossing", "standing"]
    assert [p.id for p in sc.pedestrians] == ["p0", "kid", "p2", "p3"]
    assert sc.pedestrians[1].speed == 2.0 and sc.pedestrians[0].speed == 1.3
    back = scenario_from_dict(tomllib.loads(scenario_to_toml(sc)))
    assert back.pedestrians == sc.pedestrians


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('kind = "jog"\nstart = 0\nwhere = "r0b1"', "kind = 'jog' is unknown"),
        ('kind = "to_exit"\nstart = -1\nwhere = "r0b1"', "start = -1 is out of range"),
        ('kind = "to_exit"\nstart = 0\nwhere = "r0b1"\nspeed = 9', "speed = 9 is out of range"),
        ('kind = "to_exit"\nstart = 0\nwhere = "r0b3"', "has no parked car"),
        ('kind = "step_out"\nstart = 0\nwhere = "r9b1"', "is out of range"),
        ('kind = "crossing"\nstart = 0\nwhere = { x = 30.0, y = 10.0 }', "needs its end"),
        ('kind = "to_exit"\nstart = 0\nwhere = { x = 30.0, y = 10.0 }', "give where = a bay"),
        ('kind = "crossing"\nstart = 0\nwhere = "r0b1"\nto = { x = 1.0, y = 1.0 }', "'to'"),
        (
            'kind = "crossing"\nstart = 0\nwhere = { x = 30.0, y = 10.0 }\n'
            "to = { x = 30.0, y = 90.0 }",
            "outside the drivable area",
        ),
        ('kind = "standing"\nstart = 0\nwhere = "r0b1"\nwalk = 1', "unknown key pedestrian.walk"),
        ('kind = "standing"\nwhere = "r0b1"', "missing key pedestrian[0].start"),
        ('kind = "standing"\nstart = 0\nwhere = { x = 1.0 }', "give a point"),
    ],
)
def test_bad_entries_say_what_to_fix(extra: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace("[", r"\[")):
        _load("[[pedestrian]]\n" + extra)


def test_ids_must_be_unique() -> None:
    entry = '[[pedestrian]]\nid = "a"\nkind = "standing"\nstart = 0\nwhere = "r0b1"\n'
    with pytest.raises(ScenarioError, match="used twice"):
        _load(entry + entry)


def test_walks_follow_the_lot() -> None:
    sc = _load("")
    lot = sc.lot
    assert lot is not None
    layout = lot.layout
    bays = {b.id: b for b in layout.bays}
    # to_exit: from the door between r0b1 and r0b2 to the exit gate, a wait, and back
    out, errand, back = Pedestrian("a", "to_exit", 0.0, "r0b1", duration=7.0).legs(lot)
    gate = np.array(layout.nodes["gate_out"]) - [GATE_STOP, 0.0]  # the exit is east
    assert np.allclose(out.path[-1], gate) and np.allclose(back.path, out.path[::-1])
    assert errand.wait == 7.0 and len(errand.path) == 1
    door = 0.5 * (bays["r0b1"].entry + bays["r0b2"].entry)
    assert out.path[0][0] == pytest.approx(door[0])
    # along aisle 0 AISLE_MARGIN from the row's edge, then the east connector, then the exit road
    edge_y = layout.aisle_y[0] - lot.aisle_width / 2
    assert out.path[1][1] == pytest.approx(edge_y + AISLE_MARGIN)
    assert out.path[-2][1] == pytest.approx(layout.aisle_y[-1])
    # crossing: straight over the aisle, from the row's edge to past the facing row's edge
    (cross,) = Pedestrian("b", "crossing", 0.0, "r1b5").legs(lot)
    assert _length(cross.path) == pytest.approx(lot.aisle_width + AISLE_MARGIN)
    assert cross.path[0][1] > cross.path[1][1]  # row 1 lies above aisle 0: walks south
    # the top aisle has no row facing row 2: the crossing ends on the aisle, short of the edge
    (top,) = Pedestrian("c", "crossing", 0.0, "r2b5").legs(lot)
    assert _length(top.path) == pytest.approx(lot.aisle_width - AISLE_MARGIN)
    # step_out: from half a bay deep between r0b1 and r0b2, out to the aisle and across it
    (step,) = Pedestrian("d", "step_out", 0.0, "r0b1").legs(lot)
    assert step.path[0][1] == pytest.approx(edge_y - lot.bay_length / 2)
    assert step.path[1][1] == pytest.approx(edge_y)
    assert step.path[0][0] == pytest.approx(door[0])
    # standing: by the boot of the car, a little into the aisle, for the whole run by default
    (stand,) = Pedestrian("e", "standing", 0.0, "r0b1").legs(lot)
    assert math.isinf(stand.wait) and stand.path[0][1] > edge_y


def test_draws_are_seeded_poisson_and_valid() -> None:
    sc = builtin_scenario("e2")
    lot = sc.lot
    assert lot is not None
    a = draw_pedestrians(np.random.default_rng(3), lot, 300.0, 600.0, sc.occupied)
    b = draw_pedestrians(np.random.default_rng(3), lot, 300.0, 600.0, sc.occupied)
    c = draw_pedestrians(np.random.default_rng(4), lot, 300.0, 600.0, sc.occupied)
    assert a == b and a != c
    starts = [p.start for p in a]
    assert starts == sorted(starts) and all(0.0 <= t < 600.0 for t in starts)
    for p in a:
        assert DRAW_SPEED[0] <= p.speed <= DRAW_SPEED[1]
        if p.kind != "crossing":
            assert p.where in sc.occupied
    # every draw makes a valid scenario (the scenario checks every walk against the lot)
    dataclasses.replace(sc, pedestrians=a)
    # the count over many horizons averages per_hour * horizon / 3600 (Poisson): 50 per draw
    rng = np.random.default_rng(0)
    counts = [len(draw_pedestrians(rng, lot, 300.0, 600.0, sc.occupied)) for _ in range(200)]
    assert np.mean(counts) == pytest.approx(50.0, abs=2.0)
    assert np.var(counts) == pytest.approx(50.0, rel=0.35)
    kinds = [p.kind for _ in range(20) for p in draw_pedestrians(rng, lot, 300, 600, sc.occupied)]
    assert set(kinds) == set(KINDS)
    assert draw_pedestrians(rng, lot, 0.0, 600.0, sc.occupied) == ()
    crossings = draw_pedestrians(rng, lot, 300.0, 600.0, ())
    assert crossings and {p.kind for p in crossings} == {"crossing"}


@pytest.mark.parametrize(
    ("args", "message"),
    [((-1.0, 600.0), "per hour"), ((10.0, 0.0), "horizon"), ((10.0, 60.0, {"fly": 1.0}), "kind")],
)
def test_draw_arguments_are_checked(args: tuple, message: str) -> None:
    sc = builtin_scenario("e1")
    assert sc.lot is not None
    with pytest.raises(ScenarioError, match=message):
        draw_pedestrians(np.random.default_rng(0), sc.lot, *args[:2], sc.occupied, *args[2:])


def test_lanes_allow_pedestrians_only_with_pedestrians(tmp_path: Path) -> None:
    sc = builtin_scenario("e1")
    build(sc, tmp_path / "plain")
    with_peds = dataclasses.replace(
        sc, pedestrians=(Pedestrian("a", "standing", 0.0, Point(30.0, 8.25)),)
    )
    build(with_peds, tmp_path / "peds")

    def walkable(folder: str) -> set[bool]:
        net = sumolib.net.readNet(str(tmp_path / folder / "lot.net.xml"))
        return {lane.allows("pedestrian") for e in net.getEdges() for lane in e.getLanes()}

    assert walkable("plain") == {False} and walkable("peds") == {True}
    # nothing else of the plain scenario's files changes
    for name in ("lot.add.xml", "lot.rou.xml", "lot.sumocfg"):
        assert (tmp_path / "plain" / name).read_text() == (tmp_path / "peds" / name).read_text()
