"""Scenarios: dataclasses, validation, TOML files, built-ins and the random generator.

Scenario times (``TrafficCar.depart``, ``LeavingCar.leave_time``) count from the ego's start,
t = 0, which is SUMO time ``build.WARMUP`` after the parked cars have been parked.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sumo_net.errors import ScenarioError
from sumo_net.lot import LotSpec, Pose

ID_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
MAX_SPEED = 10.0  # [m/s] fastest background car allowed
BUILTINS = ("e1", "e2")


@dataclass(frozen=True)
class TrafficCar:
    """A background car (SUMO id ``car_{id}``) driving ``route`` from ``depart`` [s]."""

    id: str
    route: tuple[str, ...]
    depart: float  # [s] after the ego's start
    speed: float  # [m/s] desired speed

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not ID_RE.match(self.id):
            raise ScenarioError(
                f"traffic.id = {self.id!r} is invalid; allowed letters, digits, '_', '.', '-'"
            )
        object.__setattr__(self, "route", _route(self.route, f"traffic {self.id!r} route"))
        _number(self, "depart", 0.0, 1e5, f"traffic {self.id!r} depart", "s")
        _number(self, "speed", 0.1, MAX_SPEED, f"traffic {self.id!r} speed", "m/s")


@dataclass(frozen=True)
class LeavingCar:
    """The car parked in ``bay`` pulls out at ``leave_time`` [s] and then drives ``route``."""

    bay: str
    leave_time: float  # [s] after the ego's start
    route: tuple[str, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.bay, str):
            raise ScenarioError(f"leaving.bay = {self.bay!r} is not a bay id like 'r1b4'")
        object.__setattr__(self, "route", _route(self.route, f"leaving {self.bay!r} route"))
        _number(self, "leave_time", 0.0, 1e5, f"leaving {self.bay!r} leave_time", "s")


def _number(obj: object, name: str, lo: float, hi: float, key: str, unit: str) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(f"{key} = {v!r} is not a number; allowed {lo}..{hi} {unit}")
    if not lo <= v <= hi:
        raise ScenarioError(f"{key} = {v!r} is out of range; allowed {lo}..{hi} {unit}")
    object.__setattr__(obj, name, float(v))


def _route(route: Any, key: str) -> tuple[str, ...]:
    if isinstance(route, str) or not all(isinstance(e, str) for e in route) or not route:
        raise ScenarioError(f"{key} = {route!r}; give a non-empty list of edge ids")
    return tuple(route)


@dataclass(frozen=True)
class Scenario:
    """One car-park scenario: lot, ego start and goal, parked cars and moving cars."""

    name: str
    lot: LotSpec
    ego_start: Pose
    goal_bay: str
    occupied: tuple[str, ...] = ()
    traffic: tuple[TrafficCar, ...] = ()
    leaving: tuple[LeavingCar, ...] = ()
    timeout: float = 120.0  # [s]
    source: str = field(default="", compare=False)  # where it came from (for messages)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not ID_RE.match(self.name):
            raise ScenarioError(
                f"name = {self.name!r} is invalid; allowed letters, digits, '_', '.', '-'"
            )
        if not isinstance(self.lot, LotSpec):
            raise ScenarioError(f"lot = {self.lot!r} is not a LotSpec")
        if not isinstance(self.ego_start, Pose):
            raise ScenarioError(f"ego.start = {self.ego_start!r} is not a Pose(x, y, psi)")
        lot = self.lot
        lot.check_bay(self.goal_bay, "ego.goal_bay")
        object.__setattr__(self, "occupied", tuple(self.occupied))
        seen: set[str] = set()
        for b in self.occupied:
            lot.check_bay(b, "occupancy.bays")
            if b in seen:
                raise ScenarioError(f"occupancy.bays lists {b!r} twice; list each bay once")
            seen.add(b)
        if self.goal_bay in seen:
            raise ScenarioError(
                f"ego.goal_bay = {self.goal_bay!r} is occupied (listed in occupancy.bays); "
                "choose a free bay or remove it from the occupied bays"
            )
        _number(self, "timeout", 1.0, 1e5, "timeout", "s")
        self._check_start()
        object.__setattr__(self, "traffic", tuple(self.traffic))
        object.__setattr__(self, "leaving", tuple(self.leaving))
        ids: set[str] = set()
        for car in self.traffic:
            if not isinstance(car, TrafficCar):
                raise ScenarioError(f"traffic entry {car!r} is not a TrafficCar")
            if car.id in ids:
                raise ScenarioError(f"traffic.id = {car.id!r} is used twice; ids must be unique")
            ids.add(car.id)
            self._check_route(car.route, f"traffic {car.id!r} route")
        bays: set[str] = set()
        for lv in self.leaving:
            if not isinstance(lv, LeavingCar):
                raise ScenarioError(f"leaving entry {lv!r} is not a LeavingCar")
            lot.check_bay(lv.bay, "leaving.bay")
            if lv.bay not in seen:
                raise ScenarioError(
                    f"leaving.bay = {lv.bay!r} has no parked car; add it to occupancy.bays"
                )
            if lv.bay in bays:
                raise ScenarioError(f"leaving.bay = {lv.bay!r} leaves twice; list it once")
            bays.add(lv.bay)
            aisle = int(lv.bay[1:].split("b")[0]) // 2
            first = (f"a{aisle}e", f"a{aisle}w")
            if lv.route[0] not in first:
                raise ScenarioError(
                    f"leaving {lv.bay!r} route starts with {lv.route[0]!r}; a car leaving this bay "
                    f"joins its aisle, so the route must start with one of {first}"
                )
            self._check_route(lv.route, f"leaving {lv.bay!r} route")

    def _check_start(self) -> None:
        from sumo_net.geometry import analytic_geometry

        s = self.ego_start
        geom = analytic_geometry(self.lot)
        if not geom.contains(np.array([[s.x, s.y]]))[0]:
            xmin, ymin, xmax, ymax = geom.bounds
            raise ScenarioError(
                f"ego.start = {{x = {s.x}, y = {s.y}, psi = {s.psi}}} is outside the drivable "
                f"area; allowed: a point on a road, an aisle or a bay (the lot spans "
                f'x {xmin:.1f}..{xmax:.1f}, y {ymin:.1f}..{ymax:.1f} m), or start = "entrance"'
            )

    def _check_route(self, route: tuple[str, ...], key: str) -> None:
        lay = self.lot.layout
        known = [e.id for e in lay.edges]
        for e in route:
            if e not in lay.successors:
                raise ScenarioError(f"{key}: unknown edge {e!r}; allowed edges: {known}")
        for a, b in zip(route[:-1], route[1:], strict=True):
            if b not in lay.successors[a]:
                raise ScenarioError(
                    f"{key}: edge {b!r} does not follow {a!r} (U-turns only at dead ends); "
                    f"allowed after {a!r}: {list(lay.successors[a])}"
                )


# --------------------------------------------------------------------------------------------
# TOML
_TOP_KEYS = {"name", "timeout", "lot", "ego", "occupancy", "traffic", "leaving"}
_LOT_KEYS = {
    "rows", "bays_per_row", "bay_width", "bay_length", "aisle_width", "bay_angle",
    "bay_angle_deg", "entrance", "exit",
}  # fmt: skip
_EGO_KEYS = {"start", "goal_bay"}
_OCC_KEYS = {"bays", "fraction", "seed"}
_TRAFFIC_KEYS = {"id", "route", "depart", "speed"}
_LEAVING_KEYS = {"bay", "leave_time", "route"}
NAMED_STARTS = ("entrance",)


def _keys(table: Any, allowed: set[str], where: str, required: tuple[str, ...] = ()) -> None:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {table!r}")
    for k in table:
        if k not in allowed:
            raise ScenarioError(
                f"unknown key {where}.{k} = {table[k]!r}; allowed: {sorted(allowed)}"
            )
    for k in required:
        if k not in table:
            raise ScenarioError(f"missing key {where}.{k}; it is required")


def scenario_from_dict(data: dict[str, Any], source: str = "") -> Scenario:
    """Build a Scenario from the parsed TOML dictionary (schema in docs/scenarios.md)."""
    _keys(data, _TOP_KEYS, "(top level)", ("name", "lot", "ego"))
    lot_t = data["lot"]
    _keys(lot_t, _LOT_KEYS, "lot", ("rows", "bays_per_row"))
    lot_kw = {k: v for k, v in lot_t.items() if k != "bay_angle_deg"}
    if "bay_angle_deg" in lot_t:
        if "bay_angle" in lot_t:
            raise ScenarioError("lot has both bay_angle and bay_angle_deg; give only one")
        deg = lot_t["bay_angle_deg"]
        if isinstance(deg, bool) or not isinstance(deg, int | float):
            raise ScenarioError(f"lot.bay_angle_deg = {deg!r} is not a number; allowed 45..90")
        if not 45.0 - 1e-9 <= deg <= 90.0 + 1e-9:
            raise ScenarioError(f"lot.bay_angle_deg = {deg!r} is out of range; allowed 45..90")
        lot_kw["bay_angle"] = math.radians(deg)
    lot = LotSpec(**lot_kw)
    ego = data["ego"]
    _keys(ego, _EGO_KEYS, "ego", ("start", "goal_bay"))
    start_v = ego["start"]
    if isinstance(start_v, str):
        if start_v not in NAMED_STARTS:
            raise ScenarioError(
                f"ego.start = {start_v!r} is not a named start; allowed {NAMED_STARTS} "
                "or a table {x = .., y = .., psi = ..}"
            )
        start = lot.layout.entrance_pose
    else:
        _keys(start_v, {"x", "y", "psi"}, "ego.start", ("x", "y", "psi"))
        start = Pose(start_v["x"], start_v["y"], start_v["psi"])
    goal = ego["goal_bay"]
    occ_t = data.get("occupancy", {})
    _keys(occ_t, _OCC_KEYS, "occupancy")
    leaving_l = data.get("leaving", [])
    traffic_l = data.get("traffic", [])
    for where, lst in (("traffic", traffic_l), ("leaving", leaving_l)):
        if not isinstance(lst, list):
            raise ScenarioError(f"{where} must be an array of tables ([[{where}]]), got {lst!r}")
    leaving = []
    for t in leaving_l:
        _keys(t, _LEAVING_KEYS, "leaving", ("bay", "leave_time", "route"))
        leaving.append(LeavingCar(t["bay"], t["leave_time"], _route(t["route"], "leaving.route")))
    traffic = []
    for t in traffic_l:
        _keys(t, _TRAFFIC_KEYS, "traffic", ("id", "route", "depart", "speed"))
        traffic.append(
            TrafficCar(str(t["id"]), _route(t["route"], "traffic.route"), t["depart"], t["speed"])
        )
    if "bays" in occ_t and ("fraction" in occ_t or "seed" in occ_t):
        raise ScenarioError("occupancy has bays and fraction/seed; give a list or a fraction")
    if "bays" in occ_t:
        occupied = occ_t["bays"]
        if not isinstance(occupied, list):
            raise ScenarioError(f"occupancy.bays = {occupied!r} must be a list of bay ids")
    elif "fraction" in occ_t:
        frac, seed = occ_t["fraction"], occ_t.get("seed", 0)
        if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0 <= frac <= 1:
            raise ScenarioError(f"occupancy.fraction = {frac!r}; allowed a number 0..1")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"occupancy.seed = {seed!r}; allowed an integer >= 0")
        lot.check_bay(goal, "ego.goal_bay")
        occupied = _random_occupied(lot, goal, float(frac), np.random.default_rng(seed))
        must = [lv.bay for lv in leaving if lv.bay not in occupied and lv.bay != goal]
        occupied = sorted({*occupied, *must}, key=lot.bay_ids.index)
    else:
        occupied = []
    name = data["name"]
    timeout = data.get("timeout", 120.0)
    return Scenario(
        name=name,
        lot=lot,
        ego_start=start,
        goal_bay=goal,
        occupied=tuple(occupied),
        traffic=tuple(traffic),
        leaving=tuple(leaving),
        timeout=timeout,
        source=source,
    )


def _random_occupied(
    lot: LotSpec, goal: str, fraction: float, rng: np.random.Generator
) -> list[str]:
    cands = [b for b in lot.bay_ids if b != goal]
    n = int(round(fraction * len(cands)))
    picked = set(rng.choice(len(cands), size=n, replace=False).tolist()) if n else set()
    return [b for i, b in enumerate(cands) if i in picked]


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file; ScenarioError (naming the file) if it is invalid."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {p}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p} is not valid TOML: {exc}") from exc
    try:
        return scenario_from_dict(data, source=str(p))
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def scenario_to_toml(scenario: Scenario) -> str:
    """TOML text that `load_scenario` reads back to an equal Scenario."""
    s, lot = scenario, scenario.lot
    out = [f"name = {_toml_value(s.name)}", f"timeout = {_toml_value(s.timeout)}", "", "[lot]"]
    for k in ("rows", "bays_per_row", "bay_width", "bay_length", "aisle_width", "bay_angle"):
        out.append(f"{k} = {_toml_value(getattr(lot, k))}")
    out += [f"entrance = {_toml_value(lot.entrance)}", f"exit = {_toml_value(lot.exit)}", ""]
    p = s.ego_start
    out += [
        "[ego]",
        f"start = {{ x = {p.x!r}, y = {p.y!r}, psi = {p.psi!r} }}",
        f"goal_bay = {_toml_value(s.goal_bay)}",
        "",
        "[occupancy]",
        f"bays = {_toml_value(list(s.occupied))}",
    ]
    for c in s.traffic:
        out += ["", "[[traffic]]", f"id = {_toml_value(c.id)}", f"route = {_toml_value(c.route)}"]
        out += [f"depart = {c.depart!r}", f"speed = {c.speed!r}"]
    for lv in s.leaving:
        out += ["", "[[leaving]]", f"bay = {_toml_value(lv.bay)}"]
        out += [f"leave_time = {lv.leave_time!r}", f"route = {_toml_value(lv.route)}"]
    return "\n".join(out) + "\n"


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as TOML to ``path``."""
    p = Path(path)
    p.write_text(scenario_to_toml(scenario), encoding="utf-8")
    return p


def builtin_scenario(name: str) -> Scenario:
    """The built-in scenario ``e1`` (static car park) or ``e2`` (a car crosses the path)."""
    if name not in BUILTINS:
        raise ScenarioError(f"unknown built-in scenario {name!r}; allowed {BUILTINS}")
    text = resources.files("sumo_net").joinpath("scenarios", f"{name}.toml").read_text("utf-8")
    try:
        return scenario_from_dict(tomllib.loads(text), source=f"builtin:{name}")
    except ScenarioError as exc:  # a broken shipped file is our bug; say which
        raise ScenarioError(f"built-in scenario {name}: {exc}") from None


def resolve_scenario(ref: str | Path) -> Scenario:
    """``e1``, ``e2``, ``random:SEED`` or a path to a ``.toml`` file → Scenario."""
    if isinstance(ref, Path):
        return load_scenario(ref)
    if ref in BUILTINS:
        return builtin_scenario(ref)
    if ref.startswith("random:"):
        seed = ref.split(":", 1)[1]
        if not seed.isdigit():
            raise ScenarioError(f"scenario {ref!r}: SEED must be an integer >= 0, as in random:7")
        from sumo_net.random_gen import random_scenario

        return random_scenario(int(seed))
    if ref.endswith(".toml") or Path(ref).is_file():
        return load_scenario(ref)
    raise ScenarioError(
        f"scenario {ref!r} is unknown; allowed: {', '.join(BUILTINS)}, random:SEED "
        "or a path to a .toml file"
    )
