"""Real netconvert and real SUMO (libsumo): the built files load and parked cars stand in place."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sumo_net import (
    WARMUP,
    BuiltScenario,
    LotSpec,
    NetBuildError,
    Scenario,
    TrafficCar,
    build,
    find_binary,
    random_scenario,
)
from sumo_net.build import run_netconvert
from sumo_net.random_gen import is_solvable

pytestmark = pytest.mark.sumo


def test_net_uses_types_and_world_coordinates(built_e1: BuiltScenario) -> None:
    import sumolib

    s = built_e1.scenario
    net = sumolib.net.readNet(str(built_e1.net_file))
    assert tuple(net.getLocationOffset()) == (0.0, 0.0)
    lay = s.lot.layout
    lane = net.getLane("a1e_0")
    assert lane.getWidth() == pytest.approx(s.lot.aisle_width / 2)
    assert lane.getSpeed() == pytest.approx(5.0)  # type from the .typ.xml, not the 13.89 default
    ys = np.array(lane.getShape())[:, 1]
    assert np.allclose(ys, lay.aisle_y[1] - s.lot.aisle_width / 4, atol=0.006)  # net: 0.01 m
    assert net.getLane("in_0").getWidth() == pytest.approx(s.lot.aisle_width)
    assert set(built_e1.geometry.lanes) == {e.id for e in lay.edges}
    for f in (built_e1.additional_file, built_e1.route_file, built_e1.sumocfg_file):
        assert f.is_file() and f.parent == built_e1.net_file.parent
    text = built_e1.additional_file.read_text()
    assert text.count("<parkingArea ") == s.lot.n_bays == text.count("<space ")
    assert text.count('roadsideCapacity="0"') == s.lot.n_bays


@pytest.mark.parametrize(
    "spec",
    [
        LotSpec(rows=1, bays_per_row=5, entrance="east", exit="east"),
        LotSpec(rows=2, bays_per_row=5, entrance="west", exit="west"),
        LotSpec(rows=5, bays_per_row=7, bay_angle=math.pi / 4, entrance="east", exit="west"),
    ],
)
def test_network_connections_match_the_plan(spec: LotSpec, tmp_path: Path) -> None:
    import sumolib

    b = build(Scenario("t", spec, spec.layout.entrance_pose, "r0b0"), tmp_path)
    net = sumolib.net.readNet(str(b.net_file))
    lay = spec.layout
    for e in net.getEdges():
        got = sorted(o.getID() for o in e.getOutgoing())
        assert got == sorted(lay.successors[e.getID()]), e.getID()
    assert lay.route("in", "out")  # every lot can be crossed from entrance to exit


def test_netconvert_failure_shows_stderr(tmp_path: Path) -> None:
    nod, edg, typ = tmp_path / "n.nod.xml", tmp_path / "e.edg.xml", tmp_path / "t.typ.xml"
    nod.write_text('<nodes><node id="a" x="0" y="0"/></nodes>')
    edg.write_text('<edges><edge id="x" from="a" to="missing"/></edges>')
    typ.write_text("<types/>")
    with pytest.raises(NetBuildError, match=r"(?s)exit code [1-9].*stderr:.*missing"):
        run_netconvert(nod, edg, typ, tmp_path / "out.net.xml")


def test_find_binary() -> None:
    assert Path(find_binary("netconvert")).is_file()
    with pytest.raises(NetBuildError, match="pip install eclipse-sumo"):
        find_binary("no-such-sumo-tool")


def test_sumo_loads_files_without_errors_or_warnings(built_e2: BuiltScenario) -> None:
    proc = subprocess.run(
        [find_binary("sumo"), "-c", str(built_e2.sumocfg_file), "--end", "30"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not re.search(r"(?i)error|warning", proc.stdout + proc.stderr), proc.stderr


def _check_parked(ls, built: BuiltScenario) -> float:
    """Step until every parked car is parked; check position/angle; return the time it took."""
    occupied = built.scenario.occupied
    while ls.simulation.getTime() < built.warmup - 1e-9:
        ls.simulationStep()
        ids = [v for v in ls.vehicle.getIDList() if v.startswith("parked_")]
        if len(ids) == len(occupied) and all(ls.vehicle.isStoppedParking(v) for v in ids):
            break
    t_parked = ls.simulation.getTime()
    ids = set(ls.vehicle.getIDList())
    for bid in occupied:
        vid = f"parked_{bid}"
        assert vid in ids, f"{vid} not in SUMO by t = {t_parked}"
        assert ls.vehicle.isStoppedParking(vid)
        assert ls.vehicle.getLaneID(vid) == ""
        bay = built.geometry.bay(bid)
        x, y = ls.vehicle.getPosition(vid)
        assert (x, y) == pytest.approx(bay.space[:2], abs=1e-6)
        angle = ls.vehicle.getAngle(vid)
        assert angle == pytest.approx((180.0 - bay.space[2]) % 360.0, abs=1e-6)
        nav = (90.0 - math.degrees(bay.heading)) % 360.0  # heading as a navigational angle
        assert (angle - nav + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-6)
    return t_parked


def test_e2_parked_cars_stand_at_their_bays(built_e2: BuiltScenario, libsumo_sim) -> None:
    ls = libsumo_sim(built_e2.sumocfg_file)
    t = _check_parked(ls, built_e2)
    assert t < built_e2.warmup == WARMUP
    assert ls.parkingarea.getVehicleCount("pa_" + built_e2.scenario.occupied[0]) == 1
    for _ in range(100):  # nothing moves for 10 s
        ls.simulationStep()
    for bid in built_e2.scenario.occupied:
        assert ls.vehicle.getPosition(f"parked_{bid}") == pytest.approx(
            built_e2.geometry.bay(bid).space[:2]
        )


def test_long_rows_are_parked_by_warmup(tmp_path: Path, libsumo_sim) -> None:
    spec = LotSpec(rows=1, bays_per_row=40)
    s = Scenario("t", spec, spec.layout.entrance_pose, "r0b0", spec.bay_ids[1:])
    built = build(s, tmp_path)
    assert built.warmup > WARMUP  # 39 cars on one lane need more than 2 s at 0.1 s steps
    ls = libsumo_sim(built.sumocfg_file)
    assert _check_parked(ls, built) < built.warmup


def test_angled_random_lot_in_sumo(tmp_path: Path, libsumo_sim) -> None:
    seed = next(k for k in range(50) if random_scenario(k).lot.bay_angle < 1.0)  # a 45 deg lot
    built = build(random_scenario(seed), tmp_path)
    assert is_solvable(built.scenario, built.geometry)  # also with netconvert's junction shapes
    ls = libsumo_sim(built.sumocfg_file)
    _check_parked(ls, built)


def test_traffic_car_departs_and_drives_at_its_speed(tmp_path: Path, libsumo_sim) -> None:
    spec = LotSpec(rows=3, bays_per_row=10)
    car = TrafficCar("x", spec.layout.route("in", "a1e") + ("ce0s", "a0w", "cw0n", "a1e", "out"),
                     depart=1.0, speed=2.5)  # fmt: skip
    s = Scenario("t", spec, spec.layout.entrance_pose, "r2b5", ("r2b4",), traffic=(car,))
    built = build(s, tmp_path)
    ls = libsumo_sim(built.sumocfg_file)
    seen: list[tuple[float, float, str]] = []
    while ls.simulation.getTime() < built.warmup + 30.0:
        ls.simulationStep()
        if "car_x" in ls.vehicle.getIDList():
            seen.append((ls.simulation.getTime(), ls.vehicle.getSpeed("car_x"),
                         ls.vehicle.getRoadID("car_x")))  # fmt: skip
    assert seen[0][0] == pytest.approx(built.warmup + car.depart + 0.1, abs=0.11)
    assert max(v for _, v, _ in seen) == pytest.approx(2.5, abs=0.01)
    roads = [r for _, _, r in seen if not r.startswith(":")]
    assert list(dict.fromkeys(roads)) == list(car.route[: len(dict.fromkeys(roads))])


def test_route_file_lets_cosim_add_the_ego(built_e1: BuiltScenario, libsumo_sim) -> None:
    ls = libsumo_sim(built_e1.sumocfg_file)
    while ls.simulation.getTime() < built_e1.warmup - 1e-9:
        ls.simulationStep()
    ls.vehicle.add("ego", "r_ego", typeID="ego")
    start = built_e1.scenario.ego_start
    reach = 2.7 + 0.9  # [m] rear axle to front bumper
    fx, fy = start.x + reach * math.cos(start.psi), start.y + reach * math.sin(start.psi)
    angle = (90.0 - math.degrees(start.psi)) % 360.0
    for _ in range(3):
        ls.vehicle.moveToXY("ego", "", -1, fx, fy, angle, keepRoute=2)
        ls.simulationStep()
    assert ls.vehicle.getPosition("ego") == pytest.approx((fx, fy), abs=1e-6)
    assert ls.vehicle.getLength("ego") == pytest.approx(4.5)
    assert ls.vehicle.getWidth("ego") == pytest.approx(1.8)


def _sumo_quiet(cfg: Path) -> None:
    proc = subprocess.run(
        [find_binary("sumo"), "-c", str(cfg), "--end", "20"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert not re.search(r"(?i)error|warning", proc.stdout + proc.stderr), proc.stderr


def test_tpcap_area_and_island_lot_load_without_errors_or_warnings(tmp_path: Path) -> None:
    from sumo_net import import_tpcap

    case = Path(__file__).parent / "data" / "tpcap" / "Case4.csv"  # 33 obstacles, one lane
    built = build(import_tpcap(case), tmp_path / "case4")
    assert set(built.geometry.lanes) == {"in"} and len(built.geometry.obstacles) == 33
    _sumo_quiet(built.sumocfg_file)
    lot = LotSpec(rows=4, bays_per_row=5, islands=True)
    s = Scenario("isl", lot, lot.layout.entrance_pose, "r2b2", ("r1b2", "r3b0"))
    built = build(s, tmp_path / "isl")
    assert len(built.geometry.obstacles) == 1
    assert 'id="island_0"' in built.additional_file.read_text()
    _sumo_quiet(built.sumocfg_file)
