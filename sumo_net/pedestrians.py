"""Pedestrians of a scenario: the ``[[pedestrian]]`` entries, the ways they walk, seeded draws.

A pedestrian is one of four kinds (:data:`KINDS`):

- ``to_exit``: gets out of the car parked in bay ``where`` (at its door, in the gap to the next
  bay), walks along the aisle at the row's edge and up the exit-side connector to the exit gate,
  stays there ``duration`` seconds (an errand) and walks back the same way to the car;
- ``crossing``: crosses the aisle in front of bay ``where`` to the facing row, or walks straight
  from the point ``where`` to the point ``to``;
- ``step_out``: steps out from between the car parked in bay ``where`` and the next bay's car
  (hidden from a sonar by the two cars until it reaches the aisle) and crosses the aisle;
- ``standing``: stands at the aisle end of bay ``where`` (by the car's boot), or at the point
  ``where``, for ``duration`` seconds (the whole run when not given).

Everything here is geometry: :meth:`Pedestrian.legs` turns an entry into the walk a person
follows (polylines at the person's speed and waits in between); ``cosim.world.pedestrians``
moves the person in SUMO along it. Times count from the ego's start (t = 0), like the other
scenario times. The next bay of bay ``r{row}b{i}`` is ``r{row}b{i+1}`` (the last bay of a row
uses the one before it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sumo_net.checks import check_field as _number
from sumo_net.errors import ScenarioError
from sumo_net.lot import BAY_ID_RE, Bay, LotSpec

KINDS = ("to_exit", "crossing", "step_out", "standing")
BAY_KINDS = ("to_exit", "step_out")  # kinds that need a bay (and the car parked in it)
DEFAULT_SPEED = 1.3  # [m/s] a walking adult
SPEED_RANGE = (0.2, 3.0)  # [m/s] allowed walking speeds
ERRAND = 30.0  # [s] a ``to_exit`` walker's stay at the exit when no duration is given
AISLE_MARGIN = 0.6  # [m] a walker along an aisle keeps this far from the row's edge
DOOR_DEPTH = 1.5  # [m] from the bay's aisle edge to the car's door (a ``to_exit`` start)
BOOT_GAP = 0.4  # [m] a ``standing`` walker stands this far out from the bay's aisle edge
GATE_STOP = 1.0  # [m] a ``to_exit`` walker stops this far inside the exit gate (the lot's edge)
KEYS = {"id", "kind", "start", "where", "to", "speed", "duration"}


@dataclass(frozen=True)
class Point:
    """A point ``x``, ``y`` [m] in lot coordinates."""

    x: float
    y: float

    def __post_init__(self) -> None:
        for name in ("x", "y"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ScenarioError(f"pedestrian point {name} = {v!r} is not a finite number [m]")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class Leg:
    """One part of a walk: along ``path`` (k >= 2 points) [m] at the walker's speed, or, with
    one point, standing there for ``wait`` seconds (``math.inf``: to the end of the run)."""

    path: np.ndarray  # (k, 2) [m]
    wait: float = 0.0  # [s]


@dataclass(frozen=True)
class Pedestrian:
    """One ``[[pedestrian]]`` entry (SUMO person id ``ped_{id}``); see the module docstring."""

    id: str
    kind: str
    start: float  # [s] after the ego's start
    where: str | Point  # a bay id, or a point
    to: Point | None = None  # the end of a ``crossing`` from a point
    speed: float = DEFAULT_SPEED  # [m/s]
    duration: float | None = None  # [s] standing time, or a ``to_exit`` walker's errand

    def __post_init__(self) -> None:
        key = f"pedestrian {self.id!r}"
        if not isinstance(self.id, str) or not self.id or not _id_ok(self.id):
            raise ScenarioError(
                f"pedestrian.id = {self.id!r} is invalid; allowed letters, digits, '_', '.', '-'"
            )
        if self.kind not in KINDS:
            raise ScenarioError(f"{key} kind = {self.kind!r} is unknown; allowed {KINDS}")
        _number(self, "start", 0.0, 1e5, f"{key} start", "s")
        _number(self, "speed", *SPEED_RANGE, f"{key} speed", "m/s")
        if self.duration is not None:
            _number(self, "duration", 0.0, 1e5, f"{key} duration", "s")
        at_bay = isinstance(self.where, str)
        if not at_bay and not isinstance(self.where, Point):
            raise ScenarioError(
                f"{key} where = {self.where!r}; give a bay id like 'r1b4' or a point "
                "{x = .., y = ..}"
            )
        if not at_bay and self.kind in BAY_KINDS:
            raise ScenarioError(
                f"{key}: a {self.kind!r} walker starts at a parked car; give where = a bay id "
                "like 'r1b4' (of a bay in occupancy.bays)"
            )
        if self.to is not None and (self.kind != "crossing" or at_bay):
            raise ScenarioError(
                f"{key}: 'to' is only for a crossing from a point (where = {{x = .., y = ..}}); "
                "remove it"
            )
        if self.kind == "crossing" and not at_bay and self.to is None:
            raise ScenarioError(
                f"{key}: a crossing from a point needs its end, to = {{x = .., y = ..}}"
            )
        if self.to is not None and not isinstance(self.to, Point):
            raise ScenarioError(f"{key} to = {self.to!r}; give a point {{x = .., y = ..}}")

    @property
    def sumo_id(self) -> str:
        """The person's id in SUMO."""
        return f"ped_{self.id}"

    def legs(self, lot: LotSpec | None) -> tuple[Leg, ...]:
        """The walk of this pedestrian on ``lot`` (None: a free area, points only)."""
        if isinstance(self.where, Point):
            here = np.array([[self.where.x, self.where.y]])
            if self.kind == "standing":
                return (Leg(here, _wait(self.duration)),)
            assert self.to is not None  # checked on construction
            return (Leg(np.vstack([here, [[self.to.x, self.to.y]]])),)
        if lot is None:
            raise ScenarioError(f"pedestrian {self.id!r}: where = {self.where!r} needs a lot")
        bay = _bay(lot, self.where)
        if self.kind == "standing":
            return (Leg(_at_edge(bay, -BOOT_GAP)[None, :], _wait(self.duration)),)
        if self.kind == "crossing":
            start = _at_edge(bay, 0.0)
            return (Leg(np.vstack([start, _across(lot, bay, start)])),)
        if self.kind == "step_out":
            deep = _gap(lot, bay, 0.5 * lot.bay_length)
            out = _gap(lot, bay, 0.0)
            return (Leg(np.vstack([deep, out, _across(lot, bay, out)])),)
        way = _to_exit(lot, bay)
        errand = ERRAND if self.duration is None else self.duration
        return (Leg(way), Leg(way[-1:], errand), Leg(way[::-1].copy()))


def _id_ok(s: str) -> bool:
    return all(c.isalnum() or c in "_.-" for c in s) and s.isascii()


def _wait(duration: float | None) -> float:
    return math.inf if duration is None else duration


def _bay(lot: LotSpec, bay_id: str) -> Bay:
    return next(b for b in lot.layout.bays if b.id == bay_id)


def _at_edge(bay: Bay, depth: float) -> np.ndarray:
    """The middle of ``bay``'s aisle edge moved ``depth`` [m] into the bay (< 0: into the aisle)."""
    return np.asarray(bay.entry + depth * bay.direction, dtype=float)


def _next_bay(lot: LotSpec, bay: Bay) -> Bay:
    m = BAY_ID_RE.match(bay.id)
    assert m is not None
    row, i = int(m.group(1)), int(m.group(2))
    j = i + 1 if i + 1 < lot.bays_per_row else i - 1
    return _bay(lot, f"r{row}b{max(j, 0)}")


def _gap(lot: LotSpec, bay: Bay, depth: float) -> np.ndarray:
    """The point between ``bay`` and its next bay, ``depth`` [m] in from the aisle edge (in the
    gap between the two parked cars). A row of one bay: its side edge."""
    other = _next_bay(lot, bay)
    if other is bay:
        side = np.array([-bay.direction[1], bay.direction[0]])
        mid = bay.entry + 0.5 * lot.bay_width * side
    else:
        mid = 0.5 * (bay.entry + other.entry)
    return np.asarray(mid + depth * bay.direction, dtype=float)


def _aisle_side(lot: LotSpec, bay: Bay) -> tuple[float, float]:
    """The y [m] of ``bay``'s row edge and the unit sign (+1 north, -1 south) from that edge
    across its aisle."""
    aisle_y = lot.layout.aisle_y[bay.aisle]
    edge_y = aisle_y - lot.aisle_width / 2 if bay.row % 2 == 0 else aisle_y + lot.aisle_width / 2
    return edge_y, (1.0 if bay.row % 2 == 0 else -1.0)


def _across(lot: LotSpec, bay: Bay, start: np.ndarray) -> np.ndarray:
    """Where a walker from ``start`` at ``bay``'s row edge ends after crossing the aisle
    straight: AISLE_MARGIN past the facing row's edge (short of the lot's edge where no row
    faces it)."""
    edge_y, sign = _aisle_side(lot, bay)
    facing = bay.row + 1 if bay.row % 2 == 0 else bay.row - 1
    reach = lot.aisle_width + (AISLE_MARGIN if facing < lot.rows else -AISLE_MARGIN)
    return np.array([start[0], edge_y + sign * reach])


def _to_exit(lot: LotSpec, bay: Bay) -> np.ndarray:
    """From ``bay``'s car door out to the aisle, along it at the row's edge, along the exit
    side's connector road and the exit road to ``GATE_STOP`` short of the gate."""
    layout = lot.layout
    edge_y, sign = _aisle_side(lot, bay)
    walk_y = edge_y + sign * AISLE_MARGIN
    door = _gap(lot, bay, DOOR_DEPTH)
    east = lot.exit == "east"
    outward = 1.0 if east else -1.0
    x_conn = (layout.x_east if east else layout.x_west) + outward * (
        lot.aisle_width / 2 - AISLE_MARGIN
    )
    top = layout.aisle_y[-1]
    gate = np.array(layout.nodes["gate" if lot.shared_gate else "gate_out"], dtype=float)
    gate[0] -= outward * GATE_STOP
    pts = [door, [door[0], walk_y], [x_conn, walk_y], [x_conn, top], gate]
    out = [np.asarray(pts[0], dtype=float)]
    for p in pts[1:]:
        q = np.asarray(p, dtype=float)
        if np.linalg.norm(q - out[-1]) > 1e-6:
            out.append(q)
    return np.array(out)


# --------------------------------------------------------------------------------------------
# TOML
def _point_from(value: Any, key: str) -> Point:
    if not isinstance(value, dict) or set(value) != {"x", "y"}:
        raise ScenarioError(f"{key} = {value!r}; give a point {{x = .., y = ..}} [m]")
    return Point(value["x"], value["y"])


def pedestrians_from(tables: Any) -> tuple[Pedestrian, ...]:
    """The ``[[pedestrian]]`` tables of a scenario file (ids default to ``p0``, ``p1``, ...)."""
    if not isinstance(tables, list):
        raise ScenarioError(
            f"pedestrian must be an array of tables ([[pedestrian]]), got {tables!r}"
        )
    out = []
    for i, t in enumerate(tables):
        if not isinstance(t, dict):
            raise ScenarioError(f"pedestrian[{i}] must be a table, got {t!r}")
        for k in t:
            if k not in KEYS:
                raise ScenarioError(
                    f"unknown key pedestrian.{k} = {t[k]!r}; allowed: {sorted(KEYS)}"
                )
        for k in ("kind", "start", "where"):
            if k not in t:
                raise ScenarioError(f"missing key pedestrian[{i}].{k}; it is required")
        where = t["where"]
        key = f"pedestrian[{i}].where"
        where_v = where if isinstance(where, str) else _point_from(where, key)
        to = _point_from(t["to"], f"pedestrian[{i}].to") if "to" in t else None
        out.append(
            Pedestrian(
                id=str(t.get("id", f"p{i}")),
                kind=t["kind"],
                start=t["start"],
                where=where_v,
                to=to,
                speed=t.get("speed", DEFAULT_SPEED),
                duration=t.get("duration"),
            )
        )
    ids = [p.id for p in out]
    for pid in ids:
        if ids.count(pid) > 1:
            raise ScenarioError(f"pedestrian.id = {pid!r} is used twice; ids must be unique")
    return tuple(out)


def pedestrians_toml(pedestrians: tuple[Pedestrian, ...]) -> list[str]:
    """TOML lines of ``pedestrians`` (what :func:`pedestrians_from` reads back)."""
    out: list[str] = []
    for p in pedestrians:
        out += ["", "[[pedestrian]]", f'id = "{p.id}"', f'kind = "{p.kind}"']
        out.append(f"start = {p.start!r}")
        if isinstance(p.where, Point):
            out.append(f"where = {{ x = {p.where.x!r}, y = {p.where.y!r} }}")
        else:
            out.append(f'where = "{p.where}"')
        if p.to is not None:
            out.append(f"to = {{ x = {p.to.x!r}, y = {p.to.y!r} }}")
        out.append(f"speed = {p.speed!r}")
        if p.duration is not None:
            out.append(f"duration = {p.duration!r}")
    return out


def check_pedestrians(
    pedestrians: tuple[Pedestrian, ...],
    lot: LotSpec | None,
    occupied: tuple[str, ...],
    inside: Any,
) -> None:
    """Scenario-level checks: bays of the lot, a parked car where a walker starts from one,
    every point of every walk on the drivable area (``inside``: points (n, 2) -> bool (n,))."""
    for p in pedestrians:
        key = f"pedestrian {p.id!r}"
        if isinstance(p.where, str):
            if lot is None:
                raise ScenarioError(
                    f"{key} where = {p.where!r}: a free area has no bays; give a point "
                    "{x = .., y = ..}"
                )
            lot.check_bay(p.where, f"{key} where")
            if p.kind in BAY_KINDS and p.where not in occupied:
                raise ScenarioError(
                    f"{key} where = {p.where!r} has no parked car for a {p.kind!r} walker; "
                    "add the bay to occupancy.bays or choose an occupied bay"
                )
        for leg in p.legs(lot):
            off = ~inside(leg.path)
            if off.any():
                x, y = leg.path[int(np.argmax(off))]
                raise ScenarioError(
                    f"{key} walks through ({x:.2f}, {y:.2f}) m, outside the drivable area; "
                    "move 'where' / 'to' onto the lot"
                )


# --------------------------------------------------------------------------------------------
# seeded draws
DRAW_WEIGHTS = {"to_exit": 0.4, "crossing": 0.3, "step_out": 0.2, "standing": 0.1}
DRAW_SPEED = (1.0, 1.6)  # [m/s] range of drawn walking speeds
DRAW_STANDING = (10.0, 60.0)  # [s] range of drawn standing times
DRAW_ERRAND = (10.0, 60.0)  # [s] range of drawn errands at the exit


def draw_pedestrians(
    rng: np.random.Generator,
    lot: LotSpec,
    per_hour: float,
    horizon_s: float,
    occupied: tuple[str, ...],
    weights: dict[str, float] | None = None,
    prefix: str = "p",
) -> tuple[Pedestrian, ...]:
    """Pedestrians appearing as a Poisson process of ``per_hour`` people per hour over
    ``[0, horizon_s)`` seconds on ``lot``, sorted by start time.

    The number is Poisson(per_hour * horizon_s / 3600); start times are uniform over the
    horizon; each kind is drawn by ``weights`` (default :data:`DRAW_WEIGHTS`); ``to_exit``,
    ``step_out`` and ``standing`` walkers start at an ``occupied`` bay (a parked car), a
    ``crossing`` at any bay; speeds, errands and standing times are uniform over
    :data:`DRAW_SPEED`, :data:`DRAW_ERRAND` and :data:`DRAW_STANDING`. Every draw comes from
    ``rng``; a lot with no occupied bay gets crossings only.
    """
    if isinstance(per_hour, bool) or not isinstance(per_hour, int | float) or per_hour < 0:
        raise ScenarioError(f"pedestrians per hour = {per_hour!r}; allowed a number >= 0")
    if isinstance(horizon_s, bool) or not isinstance(horizon_s, int | float) or horizon_s <= 0:
        raise ScenarioError(f"pedestrian horizon = {horizon_s!r} s; allowed a number > 0")
    w = dict(DRAW_WEIGHTS if weights is None else weights)
    unknown = set(w) - set(KINDS)
    if unknown or any(v < 0 for v in w.values()) or sum(w.values()) <= 0:
        raise ScenarioError(
            f"pedestrian kind weights = {w!r}; give weights >= 0 (not all 0) for kinds {KINDS}"
        )
    occ = tuple(occupied)
    if not occ:
        w = {"crossing": 1.0}
    kinds = tuple(w)
    p = np.array([w[k] for k in kinds], dtype=float)
    n = int(rng.poisson(per_hour * horizon_s / 3600.0))
    starts = np.sort(rng.uniform(0.0, horizon_s, size=n))
    bay_ids = lot.bay_ids
    out = []
    for i, t in enumerate(starts.tolist()):
        kind = kinds[int(rng.choice(len(kinds), p=p / p.sum()))]
        pool = bay_ids if kind == "crossing" else occ
        where = pool[int(rng.integers(len(pool)))]
        speed = float(rng.uniform(*DRAW_SPEED))
        duration = None
        if kind == "standing":
            duration = float(rng.uniform(*DRAW_STANDING))
        elif kind == "to_exit":
            duration = float(rng.uniform(*DRAW_ERRAND))
        out.append(
            Pedestrian(f"{prefix}{i}", kind, round(t, 3), where, None, round(speed, 3), duration)
        )
    return tuple(out)
