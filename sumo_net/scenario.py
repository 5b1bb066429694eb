"""Scenarios: dataclasses, validation, TOML files and the built-ins.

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

from sumo_net.area import (
    PARK_MODES,
    Ring,
    RoadPlan,
    VehicleSpec,
    as_ring,
    plan_road,
    point_in_ring,
    rect_fits,
    ring_array,
)
from sumo_net.arrivals import ArrivingCar, Demand, arrival_edge
from sumo_net.checks import check_field as _number
from sumo_net.errors import ScenarioError
from sumo_net.geometry import LotGeometry, analytic_geometry
from sumo_net.lot import Bay, LotSpec, Pose
from sumo_net.pedestrians import (
    Pedestrian,
    check_pedestrians,
    pedestrians_from,
    pedestrians_toml,
)

ID_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
MAX_SPEED = 10.0  # [m/s] fastest background car allowed
BUILTINS = ("e1", "e2", "e3")


@dataclass(frozen=True)
class AisleStop:
    """A stop in the aisle, not in a bay: the car stands on ``edge`` with its front bumper
    ``pos`` [m] along it for ``duration`` [s] (a car letting a passenger out, a delivery van)."""

    edge: str
    pos: float  # [m] from the edge's start
    duration: float  # [s]

    def __post_init__(self) -> None:
        if not isinstance(self.edge, str) or not self.edge:
            raise ScenarioError(f"traffic stop edge = {self.edge!r}; give an edge id of the route")
        _number(self, "pos", 0.0, 1e4, "traffic stop pos", "m")
        _number(self, "duration", 0.1, 1e5, "traffic stop duration", "s")


@dataclass(frozen=True)
class TrafficCar:
    """A background car (SUMO id ``car_{id}``) driving ``route`` from ``depart`` [s], with an
    optional ``stop`` in an aisle on the way."""

    id: str
    route: tuple[str, ...]
    depart: float  # [s] after the ego's start
    speed: float  # [m/s] desired speed
    stop: AisleStop | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not ID_RE.match(self.id):
            raise ScenarioError(
                f"traffic.id = {self.id!r} is invalid; allowed letters, digits, '_', '.', '-'"
            )
        object.__setattr__(self, "route", _route(self.route, f"traffic {self.id!r} route"))
        _number(self, "depart", 0.0, 1e5, f"traffic {self.id!r} depart", "s")
        _number(self, "speed", 0.1, MAX_SPEED, f"traffic {self.id!r} speed", "m/s")
        if self.stop is not None and self.stop.edge not in self.route:
            raise ScenarioError(
                f"traffic {self.id!r} stop edge = {self.stop.edge!r} is not on its route "
                f"{list(self.route)}; stop on one of its edges"
            )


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


def _unique_entries(entries: tuple[Any, ...], cls: type[Any], key: str) -> None:
    """Every entry of the table ``key`` is a ``cls`` and its ``id`` is used once."""
    ids: set[str] = set()
    for entry in entries:
        if not isinstance(entry, cls):
            raise ScenarioError(f"{key} entry {entry!r} is not a {cls.__name__}")
        if entry.id in ids:
            raise ScenarioError(f"{key}.id = {entry.id!r} is used twice; ids must be unique")
        ids.add(entry.id)


def _route(route: Any, key: str) -> tuple[str, ...]:
    if isinstance(route, str) or not all(isinstance(e, str) for e in route) or not route:
        raise ScenarioError(f"{key} = {route!r}; give a non-empty list of edge ids")
    return tuple(route)


@dataclass(frozen=True)
class Scenario:
    """One scenario: a generated lot or a free area, the ego's start and goal, other cars.

    Exactly one of ``lot`` (a generated car park) and ``area`` (a free-form drivable polygon)
    is given. The goal is a bay (``goal_bay``, lots only) or a rear-axle pose (``goal``); use
    :meth:`goal_poses` for either. ``obstacles`` are static polygons (either kind); ``vehicle``
    is the ego's size; ``park`` the allowed way into the goal (``forward`` | ``reverse`` |
    ``any``).
    """

    name: str
    lot: LotSpec | None
    ego_start: Pose
    goal_bay: str | None = None
    occupied: tuple[str, ...] = ()
    traffic: tuple[TrafficCar, ...] = ()
    leaving: tuple[LeavingCar, ...] = ()
    timeout: float = 120.0  # [s]
    source: str = field(default="", compare=False)  # where it came from (for messages)
    area: Ring | None = None  # free area: the drivable region's outline [m]
    obstacles: tuple[Ring, ...] = ()  # static obstacle polygons [m]
    goal: Pose | None = None  # goal as a rear-axle pose (instead of goal_bay)
    vehicle: VehicleSpec = field(default_factory=VehicleSpec)
    park: str = "any"  # "forward" | "reverse" | "any"
    arriving: tuple[ArrivingCar, ...] = ()  # cars that enter and park ([[arriving]])
    # [s] a car held for the ego this long while the ego stands still gets the right of way
    # once the ego's body is out of its path ([yielding] release_after); None: held until free
    release_held_after: float | None = None
    pedestrians: tuple[Pedestrian, ...] = ()  # [[pedestrian]] (sumo_net.pedestrians)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not ID_RE.match(self.name):
            raise ScenarioError(
                f"name = {self.name!r} is invalid; allowed letters, digits, '_', '.', '-'"
            )
        self._check_kind()
        if not isinstance(self.vehicle, VehicleSpec):
            raise ScenarioError(f"vehicle = {self.vehicle!r} is not a VehicleSpec")
        if self.park not in PARK_MODES:
            raise ScenarioError(f"ego.park = {self.park!r} is invalid; allowed {PARK_MODES}")
        if not isinstance(self.ego_start, Pose):
            raise ScenarioError(f"ego.start = {self.ego_start!r} is not a Pose(x, y, psi)")
        if self.goal is not None and not isinstance(self.goal, Pose):
            raise ScenarioError(f"ego.goal = {self.goal!r} is not a Pose(x, y, psi)")
        if (self.goal is None) == (self.goal_bay is None):
            raise ScenarioError(
                "give exactly one goal: ego.goal_bay (a bay of a generated lot) or "
                "ego.goal = {x = .., y = .., psi = ..} (a rear-axle pose)"
            )
        _number(self, "timeout", 1.0, 1e5, "timeout", "s")
        object.__setattr__(self, "traffic", tuple(self.traffic))
        object.__setattr__(self, "leaving", tuple(self.leaving))
        object.__setattr__(self, "occupied", tuple(self.occupied))
        object.__setattr__(self, "arriving", tuple(self.arriving))
        if self.release_held_after is not None:
            _number(self, "release_held_after", 0.5, 1e5, "yielding.release_after", "s")
        if self.lot is not None:
            self._check_lot(self.lot)
        else:
            self._check_area()
        self._check_poses()
        self._check_traffic()
        self._check_pedestrians()

    # -- either kind ---------------------------------------------------------------------------
    @property
    def kind(self) -> str:
        """``"lot"`` (a generated car park) or ``"area"`` (a free-form area)."""
        return "lot" if self.lot is not None else "area"

    @property
    def area_polygon(self) -> np.ndarray | None:
        """The free area's outline (k, 2), counter-clockwise; None for a lot."""
        return None if self.area is None else ring_array(self.area)

    @property
    def obstacle_polygons(self) -> tuple[np.ndarray, ...]:
        """The ``[[obstacle]]`` polygons (k, 2), counter-clockwise (without a lot's islands)."""
        return tuple(ring_array(o) for o in self.obstacles)

    def goal_poses(self) -> tuple[Pose, ...]:
        """Rear-axle poses the ego may end at, in order of preference, for ``park``.

        A goal bay: the ego (``vehicle``) centred in the bay, nose-in for ``forward``, backed in
        (facing the aisle) for ``reverse``, both (nose-in first) for ``any``. A goal pose: that
        pose whatever ``park`` is; ``park`` then says in which gear the ego may arrive.
        """
        if self.goal is not None:
            return (self.goal,)
        bay = self._goal_bay_obj()
        length, rear = self.vehicle.length, self.vehicle.rear_overhang
        modes = {"forward": (False,), "reverse": (True,), "any": (False, True)}[self.park]
        return tuple(bay.parked_pose(length, rear, reverse=r) for r in modes)

    def road_plan(self) -> RoadPlan | None:
        """The road netconvert builds in a free area (see `sumo_net.area.plan_road`); None for
        a lot."""
        if self.area is None:
            return None
        heads = (self.ego_start.psi, *(() if self.goal is None else (self.goal.psi,)))
        return plan_road(self.area, self.obstacles, tuple(round(h, 9) for h in heads))

    def _goal_bay_obj(self) -> Bay:
        if self.lot is None or self.goal_bay is None:
            raise ScenarioError(f"scenario {self.name!r} has no goal bay")
        return next(b for b in self.lot.layout.bays if b.id == self.goal_bay)

    def _check_kind(self) -> None:
        if self.lot is not None and not isinstance(self.lot, LotSpec):
            raise ScenarioError(f"lot = {self.lot!r} is not a LotSpec")
        if (self.lot is None) == (self.area is None):
            raise ScenarioError(
                "give exactly one of [lot] (a generated car park) and [area] (a free-form "
                "area with boundary = [[x, y], ...])"
            )
        if self.area is not None:
            object.__setattr__(self, "area", as_ring(self.area, "area.boundary"))
        if isinstance(self.obstacles, str) or not isinstance(self.obstacles, tuple | list):
            raise ScenarioError(f"obstacle = {self.obstacles!r} must be a list of polygons")
        rings = tuple(as_ring(o, f"obstacle[{i}].polygon") for i, o in enumerate(self.obstacles))
        object.__setattr__(self, "obstacles", rings)

    # -- generated lots ------------------------------------------------------------------------
    def _check_lot(self, lot: LotSpec) -> None:
        if self.goal_bay is not None:
            lot.check_bay(self.goal_bay, "ego.goal_bay")
            v = self.vehicle
            if v.length > lot.bay_length or v.width >= lot.bay_width:
                raise ScenarioError(
                    f"the vehicle ({v.length:.3f} x {v.width:.3f} m) does not fit the lot's "
                    f"{lot.bay_length} x {lot.bay_width} m bays; make the bays bigger "
                    "(lot.bay_length, lot.bay_width) or the vehicle smaller"
                )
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
        self._check_arriving(lot)

    def _check_arriving(self, lot: LotSpec) -> None:
        """Each arrival parks in a bay of the lot that is free when it arrives, once."""
        leaves = {lv.bay: lv.leave_time for lv in self.leaving}
        occupied = set(self.occupied)
        seen: set[str] = set()
        for a in self.arriving:
            if not isinstance(a, ArrivingCar):
                raise ScenarioError(f"arriving entry {a!r} is not an ArrivingCar")
            lot.check_bay(a.bay, "arriving.bay")
            if a.bay in seen:
                raise ScenarioError(
                    f"arriving.bay = {a.bay!r} is the bay of two arrivals; give each its own bay"
                )
            seen.add(a.bay)
            if a.bay in occupied and not leaves.get(a.bay, math.inf) < a.depart:
                raise ScenarioError(
                    f"arriving.bay = {a.bay!r} is taken by a parked car (occupancy.bays) that "
                    "has not left by the arrival's depart time; choose a free bay, or let the "
                    "parked car leave earlier ([[leaving]] leave_time < depart)"
                )
            if arrival_edge(lot, a.bay) is None:
                raise ScenarioError(
                    f"arriving.bay = {a.bay!r}: no route leads from the entrance to a lane of "
                    "its aisle that it can be entered from; choose another bay"
                )
            if a.park == "reverse" and abs(lot.bay_angle - math.pi / 2) > 1e-9:
                raise ScenarioError(
                    f"arriving {a.bay!r} park = 'reverse': backing into an angled bay needs "
                    "the aisle's other direction; give park = 'forward' or a lot with "
                    "bay_angle_deg = 90"
                )

    # -- free areas ----------------------------------------------------------------------------
    def _check_area(self) -> None:
        if self.goal_bay is not None:
            raise ScenarioError(
                f"ego.goal_bay = {self.goal_bay!r}: a free area has no bays; give "
                "ego.goal = {x = .., y = .., psi = ..}"
            )
        if self.occupied or self.leaving or self.arriving:
            raise ScenarioError(
                "occupancy, [[leaving]] and [[arriving]] need the bays of a generated lot; in a "
                "free area give parked cars as [[obstacle]] polygons"
            )
        self.road_plan()  # raises ScenarioError where no lane fits

    def _check_poses(self) -> None:
        """Start and goal on the drivable area, off every obstacle, and the car fits there."""
        poses = [("ego.start", self.ego_start)]
        if self.goal is not None:
            poses.append(("ego.goal", self.goal))
        obstacles = self.obstacle_polygons
        for key, p in poses:
            where = f"{key} = {{x = {p.x}, y = {p.y}, psi = {p.psi}}}"
            for i, obs in enumerate(obstacles):
                if point_in_ring((p.x, p.y), obs):
                    raise ScenarioError(f"{where} is inside obstacle {i}; move it or the obstacle")
            if self.area is not None:
                self._check_in_area(where, p, ring_array(self.area), obstacles)
            elif self.lot is not None:
                geom = analytic_geometry(self.lot, obstacles)
                if not geom.contains(np.array([[p.x, p.y]]))[0]:
                    raise ScenarioError(self._off_lot(where, geom.bounds))

    def _check_in_area(
        self, where: str, p: Pose, area: np.ndarray, obstacles: tuple[np.ndarray, ...]
    ) -> None:
        if not point_in_ring((p.x, p.y), area):
            xmin, ymin = area.min(axis=0)
            xmax, ymax = area.max(axis=0)
            raise ScenarioError(
                f"{where} is outside the area; allowed: a point inside [area] boundary (it "
                f"spans x {xmin:.1f}..{xmax:.1f}, y {ymin:.1f}..{ymax:.1f} m)"
            )
        why = rect_fits(self.vehicle.footprint(p), area, obstacles)
        if why:
            v = self.vehicle
            raise ScenarioError(
                f"the vehicle ({v.length:.3f} x {v.width:.3f} m) does not fit at {where}: its "
                f"rectangle {why}; move the pose, or give a smaller [vehicle]"
            )

    def _off_lot(self, where: str, bounds: tuple[float, float, float, float]) -> str:
        xmin, ymin, xmax, ymax = bounds
        named = ', or start = "entrance"' if where.startswith("ego.start") else ""
        return (
            f"{where} is outside the drivable area; allowed: a point on a road, an aisle or a "
            f"bay, off any obstacle (the lot spans x {xmin:.1f}..{xmax:.1f}, "
            f"y {ymin:.1f}..{ymax:.1f} m){named}"
        )

    # -- traffic -------------------------------------------------------------------------------
    def _successors(self) -> dict[str, tuple[str, ...]]:
        if self.lot is not None:
            return self.lot.layout.successors
        plan = self.road_plan()
        return plan.successors if plan is not None else {}

    def _check_traffic(self) -> None:
        _unique_entries(self.traffic, TrafficCar, "traffic")
        for car in self.traffic:
            self._check_route(car.route, f"traffic {car.id!r} route")

    def _check_pedestrians(self) -> None:
        object.__setattr__(self, "pedestrians", tuple(self.pedestrians))
        if not self.pedestrians:
            return
        _unique_entries(self.pedestrians, Pedestrian, "pedestrian")
        inside = scenario_geometry(self).contains
        check_pedestrians(self.pedestrians, self.lot, self.occupied, inside)

    def _check_route(self, route: tuple[str, ...], key: str) -> None:
        succ = self._successors()
        known = list(succ)
        for e in route:
            if e not in succ:
                raise ScenarioError(f"{key}: unknown edge {e!r}; allowed edges: {known}")
        for a, b in zip(route[:-1], route[1:], strict=True):
            if b not in succ[a]:
                raise ScenarioError(
                    f"{key}: edge {b!r} does not follow {a!r} (U-turns only at dead ends); "
                    f"allowed after {a!r}: {list(succ[a])}"
                )


# --------------------------------------------------------------------------------------------
# TOML
_TOP_KEYS = {
    "name", "timeout", "lot", "area", "obstacle", "vehicle", "ego", "occupancy", "traffic",
    "leaving", "arriving", "demand", "yielding", "pedestrian",
}  # fmt: skip
_LOT_KEYS = {
    "rows", "bays_per_row", "bay_width", "bay_length", "aisle_width", "bay_angle",
    "bay_angle_deg", "entrance", "exit", "islands",
}  # fmt: skip
_AREA_KEYS = {"boundary"}
_OBSTACLE_KEYS = {"polygon"}
_VEHICLE_KEYS = {"wheelbase", "front_overhang", "rear_overhang", "width", "max_steer"}
_EGO_KEYS = {"start", "goal_bay", "goal", "park"}
_OCC_KEYS = {"bays", "fraction", "seed"}
_TRAFFIC_KEYS = {"id", "route", "depart", "speed", "stop"}
_STOP_KEYS = {"edge", "pos", "duration"}
_LEAVING_KEYS = {"bay", "leave_time", "route"}
_ARRIVING_KEYS = {"bay", "depart", "speed", "park"}
_DEMAND_KEYS = {
    "arrivals", "departures", "through", "pedestrians", "horizon", "start", "seed",
    "goal_neighbours",
}  # fmt: skip
_YIELDING_KEYS = {"release_after"}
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


def _table_list(data: dict[str, Any], where: str) -> list[Any]:
    lst = data.get(where, [])
    if not isinstance(lst, list):
        raise ScenarioError(f"{where} must be an array of tables ([[{where}]]), got {lst!r}")
    return lst


def _lot_from(lot_t: Any) -> LotSpec:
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
    return LotSpec(**lot_kw)


def _pose_from(value: Any, key: str) -> Pose:
    _keys(value, {"x", "y", "psi"}, key, ("x", "y", "psi"))
    for k in ("x", "y", "psi"):
        v = value[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            unit = "rad" if k == "psi" else "m"
            raise ScenarioError(f"{key}.{k} = {v!r} is not a finite number [{unit}]")
    return Pose(value["x"], value["y"], value["psi"])


def _start_from(ego: dict[str, Any], lot: LotSpec | None) -> Pose:
    start_v = ego["start"]
    if isinstance(start_v, str):
        if start_v not in NAMED_STARTS or lot is None:
            allowed = NAMED_STARTS if lot is not None else "none in a free area"
            raise ScenarioError(
                f"ego.start = {start_v!r} is not a named start; allowed {allowed} "
                "or a table {x = .., y = .., psi = ..}"
            )
        return lot.layout.entrance_pose
    return _pose_from(start_v, "ego.start")


def _cars_from(data: dict[str, Any]) -> tuple[list[TrafficCar], list[LeavingCar]]:
    leaving = []
    for t in _table_list(data, "leaving"):
        _keys(t, _LEAVING_KEYS, "leaving", ("bay", "leave_time", "route"))
        leaving.append(LeavingCar(t["bay"], t["leave_time"], _route(t["route"], "leaving.route")))
    traffic = []
    for t in _table_list(data, "traffic"):
        _keys(t, _TRAFFIC_KEYS, "traffic", ("id", "route", "depart", "speed"))
        stop = None
        if "stop" in t:
            st = t["stop"]
            if not isinstance(st, dict):
                raise ScenarioError(
                    f"traffic stop = {st!r}; give a table {{edge = .., pos = .., duration = ..}}"
                )
            _keys(st, _STOP_KEYS, "traffic.stop", tuple(sorted(_STOP_KEYS)))
            stop = AisleStop(st["edge"], st["pos"], st["duration"])
        route = _route(t["route"], "traffic.route")
        traffic.append(TrafficCar(str(t["id"]), route, t["depart"], t["speed"], stop))
    return traffic, leaving


def _arriving_from(data: dict[str, Any]) -> list[ArrivingCar]:
    out = []
    for t in _table_list(data, "arriving"):
        _keys(t, _ARRIVING_KEYS, "arriving", ("bay", "depart"))
        out.append(ArrivingCar(**t))
    return out


def _demand_from(data: dict[str, Any]) -> Demand | None:
    if "demand" not in data:
        return None
    _keys(data["demand"], _DEMAND_KEYS, "demand")
    return Demand(**data["demand"])


def _release_from(data: dict[str, Any]) -> float | None:
    table = data.get("yielding", {})
    _keys(table, _YIELDING_KEYS, "yielding")
    value = table.get("release_after")
    return None if value is None else value


def _occupied_from(
    occ_t: Any, lot: LotSpec | None, goal: Any, leaving: list[LeavingCar]
) -> list[str]:
    _keys(occ_t, _OCC_KEYS, "occupancy")
    if occ_t and lot is None:
        raise ScenarioError(
            "occupancy needs the bays of a generated [lot]; in a free area give parked cars "
            "as [[obstacle]] polygons"
        )
    if "bays" in occ_t and ("fraction" in occ_t or "seed" in occ_t):
        raise ScenarioError("occupancy has bays and fraction/seed; give a list or a fraction")
    if "bays" in occ_t:
        occupied = occ_t["bays"]
        if not isinstance(occupied, list):
            raise ScenarioError(f"occupancy.bays = {occupied!r} must be a list of bay ids")
        return occupied
    if "fraction" in occ_t and lot is not None:
        frac, seed = occ_t["fraction"], occ_t.get("seed", 0)
        if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0 <= frac <= 1:
            raise ScenarioError(f"occupancy.fraction = {frac!r}; allowed a number 0..1")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"occupancy.seed = {seed!r}; allowed an integer >= 0")
        if goal is not None:
            lot.check_bay(goal, "ego.goal_bay")
        occupied = _random_occupied(lot, goal, float(frac), np.random.default_rng(seed))
        must = [lv.bay for lv in leaving if lv.bay not in occupied and lv.bay != goal]
        return sorted({*occupied, *must}, key=lot.bay_ids.index)
    return []


def _vehicle_from(data: dict[str, Any]) -> VehicleSpec:
    veh_t = data.get("vehicle", {})
    _keys(veh_t, _VEHICLE_KEYS, "vehicle")
    return VehicleSpec(**veh_t)


def _area_from(data: dict[str, Any]) -> tuple[Ring | None, tuple[Ring, ...]]:
    area: Ring | None = None
    if "area" in data:
        _keys(data["area"], _AREA_KEYS, "area", ("boundary",))
        area = as_ring(data["area"]["boundary"], "area.boundary")
    obstacles = []
    for i, t in enumerate(_table_list(data, "obstacle")):
        _keys(t, _OBSTACLE_KEYS, "obstacle", ("polygon",))
        obstacles.append(as_ring(t["polygon"], f"obstacle[{i}].polygon"))
    return area, tuple(obstacles)


def scenario_from_dict(data: dict[str, Any], source: str = "") -> Scenario:
    """Build a Scenario from the parsed TOML dictionary (schema in docs/scenarios.md)."""
    _keys(data, _TOP_KEYS, "(top level)", ("name", "ego"))
    if ("lot" in data) == ("area" in data):
        raise ScenarioError(
            "give exactly one of [lot] (a generated car park) and [area] (a free-form area "
            "with boundary = [[x, y], ...])"
        )
    lot = _lot_from(data["lot"]) if "lot" in data else None
    area, obstacles = _area_from(data)
    vehicle = _vehicle_from(data)
    ego = data["ego"]
    _keys(ego, _EGO_KEYS, "ego", ("start",))
    if ("goal_bay" in ego) == ("goal" in ego):
        raise ScenarioError(
            "give exactly one of ego.goal_bay (a bay of a generated lot) and "
            "ego.goal = {x = .., y = .., psi = ..} (a rear-axle pose)"
        )
    start = _start_from(ego, lot)
    goal_bay = ego.get("goal_bay")
    goal = _pose_from(ego["goal"], "ego.goal") if "goal" in ego else None
    traffic, leaving = _cars_from(data)
    occupied = _occupied_from(data.get("occupancy", {}), lot, goal_bay, leaving)
    scenario = Scenario(
        name=data["name"],
        lot=lot,
        ego_start=start,
        goal_bay=goal_bay,
        occupied=tuple(occupied),
        traffic=tuple(traffic),
        leaving=tuple(leaving),
        timeout=data.get("timeout", 120.0),
        source=source,
        area=area,
        obstacles=obstacles,
        goal=goal,
        vehicle=vehicle,
        park=ego.get("park", "any"),
        arriving=tuple(_arriving_from(data)),
        release_held_after=_release_from(data),
        pedestrians=pedestrians_from(data.get("pedestrian", [])),
    )
    demand = _demand_from(data)
    if demand is None:
        return scenario
    from sumo_net.demand import apply_demand  # it builds on this module's dataclasses

    return apply_demand(scenario, demand)


def _random_occupied(
    lot: LotSpec, goal: str | None, fraction: float, rng: np.random.Generator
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


def _toml_pose(p: Pose) -> str:
    return f"{{ x = {p.x!r}, y = {p.y!r}, psi = {p.psi!r} }}"


def _toml_ring(key: str, ring: Ring) -> list[str]:
    return [f"{key} = [", *(f"    [{x!r}, {y!r}]," for x, y in ring), "]"]


def _toml_place(s: Scenario) -> list[str]:
    """The [lot] or [area] table, [[obstacle]] and a non-default [vehicle]."""
    out: list[str] = []
    if s.lot is not None:
        lot = s.lot
        out.append("[lot]")
        for k in ("rows", "bays_per_row", "bay_width", "bay_length", "aisle_width", "bay_angle"):
            out.append(f"{k} = {_toml_value(getattr(lot, k))}")
        out += [f"entrance = {_toml_value(lot.entrance)}", f"exit = {_toml_value(lot.exit)}"]
        if lot.islands:
            out.append("islands = true")
        out.append("")
    if s.area is not None:
        out += ["[area]", *_toml_ring("boundary", s.area), ""]
    for ring in s.obstacles:
        out += ["[[obstacle]]", *_toml_ring("polygon", ring), ""]
    if s.vehicle != VehicleSpec():
        out.append("[vehicle]")
        for k in ("wheelbase", "front_overhang", "rear_overhang", "width", "max_steer"):
            out.append(f"{k} = {getattr(s.vehicle, k)!r}")
        out.append("")
    return out


def scenario_to_toml(scenario: Scenario) -> str:
    """TOML text that `load_scenario` reads back to an equal Scenario."""
    s = scenario
    out = [f"name = {_toml_value(s.name)}", f"timeout = {_toml_value(s.timeout)}", ""]
    if s.source.startswith("tpcap:"):  # say where an imported case came from, and its shift
        out.insert(0, f"# {s.source.splitlines()[0]}; benchmark coordinates = these + origin [m]")
    out += _toml_place(s)
    out += ["[ego]", f"start = {_toml_pose(s.ego_start)}"]
    if s.goal is not None:
        out.append(f"goal = {_toml_pose(s.goal)}")
    else:
        out.append(f"goal_bay = {_toml_value(s.goal_bay)}")
    if s.park != "any":
        out.append(f"park = {_toml_value(s.park)}")
    if s.lot is not None:
        out += ["", "[occupancy]", f"bays = {_toml_value(list(s.occupied))}"]
    for c in s.traffic:
        out += ["", "[[traffic]]", f"id = {_toml_value(c.id)}", f"route = {_toml_value(c.route)}"]
        out += [f"depart = {c.depart!r}", f"speed = {c.speed!r}"]
        if c.stop is not None:
            st = c.stop
            out.append(
                f"stop = {{ edge = {_toml_value(st.edge)}, pos = {st.pos!r}, "
                f"duration = {st.duration!r} }}"
            )
    for lv in s.leaving:
        out += ["", "[[leaving]]", f"bay = {_toml_value(lv.bay)}"]
        out += [f"leave_time = {lv.leave_time!r}", f"route = {_toml_value(lv.route)}"]
    for a in s.arriving:
        out += ["", "[[arriving]]", f"bay = {_toml_value(a.bay)}", f"depart = {a.depart!r}"]
        out += [f"speed = {a.speed!r}", f"park = {_toml_value(a.park)}"]
    if s.release_held_after is not None:
        out += ["", "[yielding]", f"release_after = {s.release_held_after!r}"]
    out += pedestrians_toml(s.pedestrians)
    return "\n".join(out) + "\n"


def save_scenario(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as TOML to ``path``."""
    p = Path(path)
    p.write_text(scenario_to_toml(scenario), encoding="utf-8")
    return p


def builtin_scenario(name: str) -> Scenario:
    """A built-in scenario: ``e1`` (static car park), ``e2`` (a car crosses the path) or
    ``e3`` (e1 with both of the goal's neighbours parked)."""
    if name not in BUILTINS:
        raise ScenarioError(f"unknown built-in scenario {name!r}; allowed {BUILTINS}")
    text = resources.files("sumo_net").joinpath("scenarios", f"{name}.toml").read_text("utf-8")
    try:
        return scenario_from_dict(tomllib.loads(text), source=f"builtin:{name}")
    except ScenarioError as exc:  # a broken shipped file is our bug; say which
        raise ScenarioError(f"built-in scenario {name}: {exc}") from None


def scenario_geometry(scenario: Scenario) -> LotGeometry:
    """The geometry of either kind without SUMO (lane lines from the plan, not netconvert).

    A lot: `analytic_geometry` with the scenario's obstacles. A free area: no bays, the area
    polygon as boundary and only drivable polygon, the road plan's lanes, the obstacles.
    """
    if scenario.lot is not None:
        return analytic_geometry(scenario.lot, scenario.obstacle_polygons)
    area = ring_array(scenario.area or ())
    plan = scenario.road_plan()
    lanes = dict(plan.lanes) if plan is not None else {}
    lo, hi = area.min(axis=0), area.max(axis=0)
    return LotGeometry(
        bays=(),
        drivable=(area,),
        boundary=area,
        bounds=(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])),
        lanes=lanes,
        obstacles=scenario.obstacle_polygons,
    )
