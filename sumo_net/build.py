"""Write the SUMO files of a scenario with the real netconvert and read the geometry back."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from sumo_net.area import LANE_WIDTH, RoadPlan, ring_array
from sumo_net.errors import NetBuildError, ScenarioError
from sumo_net.geometry import LotGeometry
from sumo_net.lot import EGO_LENGTH, EGO_WIDTH, LOT_SPEED, Bay, LotSpec
from sumo_net.scenario import Scenario

WARMUP = 2.0  # [s] least SUMO time at which the ego starts (scenario t = 0)
WARMUP_STEP = 0.1  # [s] step length for which `warmup_time` guarantees every car is parked
PARKED_DURATION = 1.0e7  # [s] parked cars stay longer than any run
JUNCTION_RADIUS = 1.0  # [m] netconvert corner radius (small: square car-park corners)
NETCONVERT_TIMEOUT = 60.0  # [s]


@dataclass(frozen=True, eq=False)
class BuiltScenario:
    """The SUMO files of one scenario and its geometry."""

    scenario: Scenario
    net_file: Path
    additional_file: Path
    route_file: Path
    sumocfg_file: Path
    geometry: LotGeometry
    warmup: float = WARMUP  # [s] SUMO time of scenario t = 0; route departures are shifted by it


def warmup_time(scenario: Scenario) -> float:
    """SUMO time [s] by which every parked car is parked (step length <= 0.1 s).

    With ``departPos="stop"`` SUMO inserts the cars of one lane one per step (measured: 17 steps
    for 16 cars on one lane); the result leaves 5 steps spare and is at least `WARMUP`.
    """
    if scenario.lot is None:
        return WARMUP  # a free area has no parked cars to insert
    per_lane: dict[str, int] = {}
    lay = scenario.lot.layout
    by_id = {b.id: b for b in lay.bays}
    for bid in scenario.occupied:
        lane = by_id[bid].lane
        per_lane[lane] = per_lane.get(lane, 0) + 1
    steps = max(per_lane.values(), default=0) + 5
    return max(WARMUP, math.ceil(steps * WARMUP_STEP * 2.0) / 2.0)


def find_binary(name: str) -> str:
    """Path of a SUMO binary: PATH first, then ``sumo.SUMO_HOME/bin`` (NetBuildError if none)."""
    found = shutil.which(name)
    if found:
        return found
    homes = [os.environ.get("SUMO_HOME", "")]
    try:
        import sumo  # the eclipse-sumo wheel

        homes.append(str(sumo.SUMO_HOME))
    except ImportError:
        pass
    for home in homes:
        if home:
            cand = Path(home) / "bin" / name
            if cand.is_file():
                return str(cand)
    raise NetBuildError(
        f"cannot find the SUMO binary {name!r} on PATH or under SUMO_HOME/bin; "
        "install it with `pip install eclipse-sumo` (or set SUMO_HOME)"
    )


def _a(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if math.isfinite(v) else str(v)


def _write_plain(spec: LotSpec, out: Path, allow: str = "passenger") -> tuple[Path, Path, Path]:
    lay = spec.layout
    nod, edg, typ = out / "lot.nod.xml", out / "lot.edg.xml", out / "lot.typ.xml"
    lines = ["<nodes>"]
    for nid, (x, y) in lay.nodes.items():
        lines.append(f'    <node id="{nid}" x="{_a(x)}" y="{_a(y)}" type="priority"/>')
    nod.write_text("\n".join([*lines, "</nodes>", ""]))
    w = spec.aisle_width
    typ.write_text(
        "<types>\n"
        f'    <type id="aisle" numLanes="1" speed="{_a(LOT_SPEED)}" width="{_a(w / 2)}" '
        f'priority="1" allow="{allow}"/>\n'
        f'    <type id="road" numLanes="1" speed="{_a(LOT_SPEED)}" width="{_a(w)}" '
        f'priority="1" allow="{allow}"/>\n'
        "</types>\n"
    )
    lines = ["<edges>"]
    for e in lay.edges:
        if e.two_way:
            lines.append(f'    <edge id="{e.id}" from="{e.src}" to="{e.dst}" type="aisle"/>')
        else:
            lines.append(
                f'    <edge id="{e.id}" from="{e.src}" to="{e.dst}" type="road" '
                'spreadType="center"/>'
            )
    edg.write_text("\n".join([*lines, "</edges>", ""]))
    return nod, edg, typ


def _write_plain_area(
    plan: RoadPlan, out: Path, allow: str = "passenger"
) -> tuple[Path, Path, Path]:
    """Plain XML of a free area's road: nodes ``a``, ``b``; edges ``in`` (a -> b), ``out``."""
    nod, edg, typ = out / "lot.nod.xml", out / "lot.edg.xml", out / "lot.typ.xml"
    nod.write_text(
        "<nodes>\n"
        f'    <node id="a" x="{_a(plan.a[0])}" y="{_a(plan.a[1])}" type="priority"/>\n'
        f'    <node id="b" x="{_a(plan.b[0])}" y="{_a(plan.b[1])}" type="priority"/>\n'
        "</nodes>\n"
    )
    typ.write_text(
        "<types>\n"
        f'    <type id="lane" numLanes="1" speed="{_a(LOT_SPEED)}" width="{_a(LANE_WIDTH)}" '
        f'priority="1" allow="{allow}"/>\n'
        "</types>\n"
    )
    lines = ["<edges>"]
    if plan.two_way:
        lines.append('    <edge id="in" from="a" to="b" type="lane"/>')
        lines.append('    <edge id="out" from="b" to="a" type="lane"/>')
    else:
        lines.append('    <edge id="in" from="a" to="b" type="lane" spreadType="center"/>')
    edg.write_text("\n".join([*lines, "</edges>", ""]))
    return nod, edg, typ


def run_netconvert(nod: Path, edg: Path, typ: Path, net: Path) -> None:
    """Run netconvert; NetBuildError with its stderr if it fails or writes no network."""
    cmd = [
        find_binary("netconvert"),
        "-n", str(nod), "-e", str(edg), "-t", str(typ), "-o", str(net),
        "--offset.disable-normalization", "true",
        "--no-turnarounds.except-deadend", "true",
        "--default.junctions.radius", _a(JUNCTION_RADIUS),
        "--junctions.corner-detail", "5",
    ]  # fmt: skip
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=NETCONVERT_TIMEOUT, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NetBuildError(f"netconvert could not run ({' '.join(cmd)}): {exc}") from exc
    if proc.returncode != 0 or not net.is_file():
        raise NetBuildError(
            f"netconvert failed with exit code {proc.returncode} for {edg}; "
            f"check the lot parameters. stderr:\n{proc.stderr.strip()}"
        )


def _lane_polygon(shape: np.ndarray, width: float) -> list[np.ndarray]:
    out = []
    for p, q in zip(shape[:-1], shape[1:], strict=True):
        t = q - p
        n = float(np.linalg.norm(t))
        if n < 1e-9:
            continue
        lat = np.array([-t[1], t[0]]) / n * width / 2
        out.append(np.array([p - lat, q - lat, q + lat, p + lat]))
    return out


def _net_lanes(net: object) -> tuple[dict[str, np.ndarray], list[np.ndarray]]:
    """Lane centre lines per edge id and the lanes' rectangles."""
    lanes: dict[str, np.ndarray] = {}
    polys: list[np.ndarray] = []
    # internal lanes lie inside junction shapes
    for edge in net.getEdges(withInternal=False):  # type: ignore[attr-defined]
        for lane in edge.getLanes():
            shape = np.array(lane.getShape(), dtype=float)
            polys += _lane_polygon(shape, lane.getWidth())
            lanes[edge.getID()] = shape
    return lanes, polys


def _bounds(points: np.ndarray, net: object) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = net.getBoundary()  # type: ignore[attr-defined]
    return (
        float(min(points[:, 0].min(), xmin)),
        float(min(points[:, 1].min(), ymin)),
        float(max(points[:, 0].max(), xmax)),
        float(max(points[:, 1].max(), ymax)),
    )


def read_geometry(
    spec: LotSpec, net_file: Path, obstacles: tuple[np.ndarray, ...] = ()
) -> LotGeometry:
    """Geometry of the built lot: lanes and junctions from the net file, bays from the layout.

    ``obstacles``: the scenario's obstacle polygons, added to the lot's islands.
    """
    import sumolib

    net = sumolib.net.readNet(str(net_file))
    lay = spec.layout
    lanes, polys = _net_lanes(net)
    for node in net.getNodes():
        shape = np.array(node.getShape(), dtype=float)
        if len(shape) >= 3:
            polys.append(shape[:, :2])
    # netconvert rounds or chamfers the outer corner of two-arm junctions; the paved corner of a
    # car park is square, so add the aisle-width square around every lot node.
    w = spec.aisle_width
    for nid, (x, y) in lay.nodes.items():
        if not nid.startswith("gate"):
            polys.append(
                np.array(
                    [
                        [x - w / 2, y - w / 2],
                        [x + w / 2, y - w / 2],
                        [x + w / 2, y + w / 2],
                        [x - w / 2, y + w / 2],
                    ]
                )
            )
    polys += [b.polygon for b in lay.bays]
    polys += list(lay.aprons)
    for arr in polys + list(lanes.values()):
        arr.setflags(write=False)
    b = lay.boundary
    return LotGeometry(
        bays=lay.bays,
        drivable=tuple(polys),
        boundary=b,
        bounds=_bounds(b, net),
        lanes=lanes,
        lot=spec,
        obstacles=(*lay.islands, *obstacles),
    )


def read_area_geometry(
    area: np.ndarray, obstacles: tuple[np.ndarray, ...], net_file: Path
) -> LotGeometry:
    """Geometry of a built free area: the area is the drivable polygon, lanes from the net."""
    import sumolib

    net = sumolib.net.readNet(str(net_file))
    lanes, _ = _net_lanes(net)
    for arr in lanes.values():
        arr.setflags(write=False)
    return LotGeometry(
        bays=(),
        drivable=(area,),
        boundary=area,
        bounds=_bounds(area, net),
        lanes=lanes,
        obstacles=obstacles,
    )


def _poly(pid: str, ptype: str, ring: np.ndarray, color: str, fill: bool, layer: int) -> str:
    pts = [*ring, ring[0]] if not fill else list(ring)
    shape = " ".join(f"{_a(float(x))},{_a(float(y))}" for x, y in pts)
    extra = "" if fill else ' lineWidth="0.2"'
    return (
        f'    <poly id="{pid}" type="{ptype}" color="{color}" fill="{"1" if fill else "0"}" '
        f'layer="{layer}"{extra} shape="{shape}"/>'
    )


def _polys(geometry: LotGeometry, scenario: Scenario) -> list[str]:
    """SUMO <poly> shapes: the free area's outline, islands and obstacles (shown by --gui)."""
    lines = []
    if scenario.lot is None:
        lines.append(_poly("area", "area", geometry.boundary, "0.3,0.6,0.3", False, 0))
    n_islands = len(geometry.obstacles) - len(scenario.obstacles)
    for i, ring in enumerate(geometry.obstacles):
        if i < n_islands:
            lines.append(_poly(f"island_{i}", "island", ring, "0.3,0.6,0.3", True, 1))
        else:
            k = i - n_islands
            lines.append(_poly(f"obstacle_{k}", "obstacle", ring, "0.5,0.5,0.5", True, 1))
    return lines


def _parking_area(bay: Bay, lane_shape: np.ndarray, lane_len: float, pitch: float) -> str:
    p, q = lane_shape[0], lane_shape[-1]
    t = (q - p) / np.linalg.norm(q - p)
    s = float(np.dot(bay.entry - p, t))
    half = max(pitch, EGO_LENGTH + 1.0) / 2
    start = min(max(s - half, 0.0), max(lane_len - 2 * half, 0.0))
    end = min(start + 2 * half, lane_len)
    x, y, ang = bay.space
    return (
        f'    <parkingArea id="{bay.parking_area}" lane="{bay.lane}" startPos="{_a(start)}" '
        f'endPos="{_a(end)}" roadsideCapacity="0" friendlyPos="true">\n'
        f'        <space x="{_a(x)}" y="{_a(y)}" angle="{_a(ang)}" '
        f'width="{_a(min(pitch, 2 * EGO_WIDTH))}" length="{_a(EGO_LENGTH)}"/>\n'
        "    </parkingArea>"
    )


def build(scenario: Scenario, out_dir: str | os.PathLike[str]) -> BuiltScenario:
    """Write net, additional, route and sumocfg files for ``scenario`` into ``out_dir``."""
    import sumolib

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    spec = scenario.lot
    net_file = out / "lot.net.xml"
    # SUMO places a person (person.moveToXY) only on a lane that allows pedestrians: the lanes
    # allow them only in a scenario with pedestrians, so every other network stays as it was
    allow = "passenger pedestrian" if scenario.pedestrians else "passenger"
    if spec is not None:
        run_netconvert(*_write_plain(spec, out, allow), net_file)
        geometry = read_geometry(spec, net_file, scenario.obstacle_polygons)
    else:
        plan = scenario.road_plan()
        if plan is None or scenario.area is None:
            raise ScenarioError(f"scenario {scenario.name!r} has neither a lot nor an area")
        run_netconvert(*_write_plain_area(plan, out, allow), net_file)
        area = ring_array(scenario.area)
        geometry = read_area_geometry(area, scenario.obstacle_polygons, net_file)
    start = scenario.ego_start
    if not geometry.contains(np.array([[start.x, start.y]]))[0]:
        raise ScenarioError(
            f"ego.start = ({start.x}, {start.y}) is outside the drivable area of the built lot; "
            "put it on a road, an aisle or in a bay"
        )
    net = sumolib.net.readNet(str(net_file))
    for car in scenario.traffic:
        _check_route_in_net(net, car.route, f"traffic {car.id!r} route")
    for lv in scenario.leaving:
        _check_route_in_net(net, lv.route, f"leaving {lv.bay!r} route")

    add_file = out / "lot.add.xml"
    lines = ["<additional>"]
    for bay in geometry.bays:
        lane = net.getLane(bay.lane)
        shape = np.array(lane.getShape(), dtype=float)
        lines.append(_parking_area(bay, shape, lane.getLength(), spec.pitch if spec else 0.0))
    lines += _polys(geometry, scenario)
    add_file.write_text("\n".join([*lines, "</additional>", ""]))

    route_file = out / "lot.rou.xml"
    warmup = warmup_time(scenario)
    route_file.write_text(_routes(scenario, geometry, warmup))
    cfg = out / "lot.sumocfg"
    cfg.write_text(
        "<configuration>\n"
        "    <input>\n"
        f'        <net-file value="{net_file.name}"/>\n'
        f'        <route-files value="{route_file.name}"/>\n'
        f'        <additional-files value="{add_file.name}"/>\n'
        "    </input>\n"
        "    <processing>\n"
        '        <time-to-teleport value="-1"/>\n'
        '        <collision.action value="warn"/>\n'
        "    </processing>\n"
        "    <report>\n"
        '        <no-step-log value="true"/>\n'
        "    </report>\n"
        "</configuration>\n"
    )
    return BuiltScenario(
        scenario=scenario,
        net_file=net_file,
        additional_file=add_file,
        route_file=route_file,
        sumocfg_file=cfg,
        geometry=geometry,
        warmup=warmup,
    )


def _check_route_in_net(net: object, route: tuple[str, ...], key: str) -> None:
    for a, b in zip(route[:-1], route[1:], strict=True):
        ea = net.getEdge(a)  # type: ignore[attr-defined]
        if not any(e.getID() == b for e in ea.getOutgoing()):
            raise NetBuildError(
                f"{key}: netconvert built no connection {a} -> {b}; the route cannot be driven"
            )


def _vtype(length: float, width: float) -> str:
    return (
        f'length="{_a(length)}" width="{_a(width)}" minGap="1.0" sigma="0" '
        f'accel="1.5" decel="3.0" emergencyDecel="6.0" maxSpeed="{_a(3 * LOT_SPEED)}" '
        'vClass="passenger" guiShape="passenger"'
    )


def _routes(scenario: Scenario, geometry: LotGeometry, warmup: float) -> str:
    veh = _vtype(EGO_LENGTH, EGO_WIDTH)
    ego = _vtype(scenario.vehicle.length, scenario.vehicle.width)
    lines = [
        "<routes>",
        f'    <vType id="parked" {veh} color="0.6,0.6,0.6"/>',
        f'    <vType id="car" {veh} color="0.2,0.4,1.0"/>',
        f'    <vType id="ego" {ego} color="1.0,0.2,0.2"/>',
        '    <route id="r_ego" edges="in"/>',
    ]
    entries: list[tuple[float, str]] = []
    for bid in scenario.occupied:
        bay = geometry.bay(bid)
        edge = bay.lane.rsplit("_", 1)[0]
        entries.append(
            (
                0.0,
                f'    <vehicle id="parked_{bid}" type="parked" depart="0" departPos="stop">\n'
                f'        <route edges="{edge}"/>\n'
                f'        <stop parkingArea="{bay.parking_area}" duration="{_a(PARKED_DURATION)}"'
                ' parking="true"/>\n'
                "    </vehicle>",
            )
        )
    for car in scenario.traffic:
        t = warmup + car.depart
        stop = ""
        if car.stop is not None:  # in the aisle, on the edge's only lane (not parking)
            st = car.stop
            stop = (
                f'        <stop lane="{st.edge}_0" endPos="{_a(st.pos)}" '
                f'duration="{_a(st.duration)}"/>\n'
            )
        entries.append(
            (
                t,
                f'    <vehicle id={quoteattr("car_" + car.id)} type="car" depart="{_a(t)}" '
                f'departSpeed="desired" departLane="best" '
                f'speedFactor="{_a(car.speed / LOT_SPEED)}">\n'
                f'        <route edges="{" ".join(car.route)}"/>\n'
                f"{stop}"
                "    </vehicle>",
            )
        )
    entries.sort(key=lambda e: e[0])
    lines += [e[1] for e in entries]
    return "\n".join([*lines, "</routes>", ""])
