"""Pedestrians in the running world: SUMO persons that the world walks along their ways.

Each ``[[pedestrian]]`` of the scenario (:mod:`sumo_net.pedestrians`) becomes a SUMO person
(``libsumo.person``, id ``ped_{id}``) at its start time, is placed with ``person.moveToXY``
every step and is removed when its walk is over. The world scripts the walk instead of giving
SUMO a ``<walk>`` because the ways people take in a car park — out of the gap between two
parked cars, across an aisle, along a row's edge — are not lanes: SUMO's pedestrian models walk
along sidewalks, walking areas and crossings only, which a lot does not have and which would
change the network of every scenario. ``moveToXY`` (``keepRoute=2``) puts a person exactly at a
point off any lane, so long as the network has a lane that allows pedestrians (``sumo_net.build``
allows them on the lot's lanes in a scenario with pedestrians, and only there).

A person is a square body ``PERSON_SIZE`` [m] on a side, centred at the person's SUMO position
and facing its walking direction; in the observation it is one more row of
:class:`~cosim.world.observation.OtherCars` with kind ``"person"``, so the sonar (parked cars
occlude it), the driver's checks and our collision check see it as they see a car.

Yield rule (SUMO's persons do not yield to an externally driven ego): a walker that has not yet
stepped into the ego's way stands while its next ``LOOKAHEAD`` metres would enter the ego's
*swept zone* — the ego's body stretched in its direction of travel by ``|v| * YIELD_HORIZON``
plus ``YIELD_MARGIN``, and ``YIELD_MARGIN`` wider on each side — and the ego moves faster
than ``EGO_STOPPED``. A walker already in the zone walks on (it clears the way rather than
stopping in it); an ego that stops is taken as letting the walker go. A walker waits at most
``MAX_WAIT`` seconds in one go, then walks on whatever the ego does (it never freezes for a
creeping ego); it never walks up to the ego's body (it stands while its next step would take
it closer than ``KEEP_CLEAR`` to it); one that a standing ego's body blocks for ``DETOUR_AFTER``
walks round the body's nearer end (a person does not wait for a stopped car to move; a moving
one it lets pass); one whose walk starts under the ego appears once the ego has left.
Tests: ``tests/cosim/test_pedestrians.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from control import VehicleParams, VehicleState
from cosim.world.adapter import Traffic
from cosim.world.observation import OtherCars
from sumo_net import Scenario
from sumo_net.pedestrians import Leg

PERSON_SIZE = 0.5  # [m] side of a person's square body
# [m] how far a person's body reaches from its centre at any heading: the square's half diagonal
# (the walker's distance checks are from its centre to the ego's body, KEEP_CLEAR is from its
# body: test_a_walker_keeps_its_clearance_from_a_standing_ego_at_any_heading)
PERSON_REACH = PERSON_SIZE / math.sqrt(2.0)
PERSON_TYPE = "walker"  # SUMO type of the persons (DEFAULT_PEDTYPE with our body size)
YIELD_HORIZON = 2.0  # [s] the ego's swept zone reaches |v| * this ahead of its bumper
YIELD_MARGIN = 0.5  # [m] the swept zone's margin around the ego's body
LOOKAHEAD = 1.5  # [m] of its own way a walker checks against the swept zone
EGO_STOPPED = 0.1  # [m/s] an ego slower than this lets walkers go
MAX_WAIT = 10.0  # [s] longest a walker yields in one go
# [m] a walker stands rather than come closer than this to the ego's body (as the ego's swept
# zone keeps it from a moving ego)
KEEP_CLEAR = YIELD_MARGIN
PROBE = 0.25  # [m] between the points of its way a walker tests
DETOUR_AFTER = 1.0  # [s] a walker a standing ego's body blocks this long walks round it
DETOUR_GAP = 0.3  # [m] more than KEEP_CLEAR between a walker going round the ego and its body


@dataclass
class Walker:
    """One pedestrian's progress: its legs, the current leg, the distance walked along it [m]
    or the time waited [s], where it stands and whether it is in SUMO."""

    sumo_id: str
    start: float  # [s]
    speed: float  # [m/s]
    legs: list[Leg]
    leg: int = 0
    done_on_leg: float = 0.0  # [m] along a walk leg, [s] into a wait leg
    xy: np.ndarray | None = None  # (2,) [m] body centre
    psi: float = 0.0  # [rad] facing
    v: float = 0.0  # [m/s] this step
    present: bool = False
    finished: bool = False
    yielded: float = 0.0  # [s] waited for the ego in the current wait
    blocked: float = 0.0  # [s] stood against the ego's body


def _polyline_point(path: np.ndarray, s: float) -> tuple[np.ndarray, float]:
    """The point ``s`` [m] along ``path`` (k, 2) (clamped to its ends) and the heading [rad] of
    the segment it lies on."""
    seg = np.diff(path, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    s = min(max(s, 0.0), float(cum[-1]))
    i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
    u = (s - cum[i]) / max(float(lens[i]), 1e-12)
    return path[i] + u * seg[i], math.atan2(float(seg[i, 1]), float(seg[i, 0]))


def _cumulative(path: np.ndarray) -> np.ndarray:
    """Arc length [m] of ``path`` (k, 2) at each of its points."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def swept_zone(
    state: VehicleState, params: VehicleParams, horizon: float, margin: float
) -> tuple[float, float, float]:
    """The ego's swept zone in its own frame (x forward from the rear axle [m]): its rear end,
    its front end and its half width [m] (see the module docstring)."""
    reach = abs(state.v) * horizon
    rear, front = -params.rear_overhang - margin, params.rear_to_front + margin
    if state.v >= 0.0:
        front += reach
    else:
        rear -= reach
    return rear, front, params.width / 2.0 + margin


def zone_distance(
    points: np.ndarray, state: VehicleState, zone: tuple[float, float, float]
) -> np.ndarray:
    """Distance [m] from each point (n, 2) to the ego-frame rectangle ``zone`` (0 inside)."""
    c, s = math.cos(state.psi), math.sin(state.psi)
    d = points - np.array([state.x, state.y])
    lx = d[:, 0] * c + d[:, 1] * s
    ly = -d[:, 0] * s + d[:, 1] * c
    rear, front, half = zone
    out_x = np.maximum(np.maximum(rear - lx, lx - front), 0.0)
    out_y = np.maximum(np.abs(ly) - half, 0.0)
    return np.hypot(out_x, out_y)


def in_zone(
    points: np.ndarray, state: VehicleState, zone: tuple[float, float, float], grow: float
) -> np.ndarray:
    """Which points (n, 2) [m] lie within ``grow`` [m] of the ego-frame rectangle ``zone``."""
    return zone_distance(points, state, zone) <= grow


class Walkers:
    """The scenario's pedestrians, moved in SUMO one step at a time (see the module docstring)."""

    def __init__(self, scenario: Scenario, params: VehicleParams) -> None:
        self.params = params
        self.walkers = [
            Walker(p.sumo_id, p.start, p.speed, list(p.legs(scenario.lot)))
            for p in scenario.pedestrians
        ]
        self._typed = False

    def __bool__(self) -> bool:
        return bool(self.walkers)

    def advance(self, api: Any, t: float, dt: float, ego: VehicleState) -> None:
        """Walk every pedestrian to where it is at time ``t`` [s] (one step of ``dt`` [s] on)
        with the ego at ``ego``; add those whose start has come to SUMO, remove those whose walk
        is over, ``moveToXY`` the others."""
        for w in self.walkers:
            if w.finished or t < w.start - 1e-9:
                continue
            if not w.present:
                if self._touches(_start_of(w.legs[0])[0], ego):
                    continue  # nobody appears under (or against) the ego's body: later
                self._add(api, w)
            else:
                self._step(w, dt, ego)
            if w.finished:
                api.person.remove(w.sumo_id)
                w.present = False
                continue
            assert w.xy is not None
            angle = (90.0 - math.degrees(w.psi)) % 360.0
            api.person.moveToXY(w.sumo_id, "", float(w.xy[0]), float(w.xy[1]), angle, 2)

    def _touches(self, xy: np.ndarray, ego: VehicleState) -> bool:
        """Whether a person's body at ``xy`` comes closer than ``KEEP_CLEAR`` to the ego's body."""
        body = swept_zone(ego, self.params, 0.0, 0.0)
        return bool(zone_distance(xy[None, :], ego, body)[0] < PERSON_REACH + KEEP_CLEAR)

    def _add(self, api: Any, w: Walker) -> None:
        if not self._typed:
            api.vehicletype.copy("DEFAULT_PEDTYPE", PERSON_TYPE)
            api.vehicletype.setLength(PERSON_TYPE, PERSON_SIZE)
            api.vehicletype.setWidth(PERSON_TYPE, PERSON_SIZE)
            self._typed = True
        edge = api.edge.getIDList()
        lane_edge = next(e for e in edge if not e.startswith(":"))
        api.person.add(w.sumo_id, lane_edge, 0.0, typeID=PERSON_TYPE)
        # the person waits in SUMO's eyes while the world walks it (moveToXY every step)
        api.person.appendWaitingStage(w.sumo_id, 1e7, "scripted walk")
        w.present = True
        leg = w.legs[0]
        w.xy, w.psi = _start_of(leg)

    def _step(self, w: Walker, dt: float, ego: VehicleState) -> None:
        leg = w.legs[w.leg]
        w.v = 0.0
        if len(leg.path) == 1:  # standing
            w.done_on_leg += dt
            if w.done_on_leg >= leg.wait - 1e-9:
                self._next_leg(w)
            return
        length = _length(leg.path)
        ahead = np.arange(w.done_on_leg + PROBE, w.done_on_leg + LOOKAHEAD + 1e-9, PROBE)
        way = np.array([_polyline_point(leg.path, s)[0] for s in ahead])
        new_s = min(w.done_on_leg + w.speed * dt, length)
        new_xy, new_psi = _polyline_point(leg.path, new_s)
        body = swept_zone(ego, self.params, 0.0, 0.0)
        assert w.xy is not None
        gap_new, gap_now = zone_distance(np.vstack([new_xy, w.xy]), ego, body)
        if gap_new < PERSON_REACH + KEEP_CLEAR and gap_new < gap_now:
            w.blocked += dt  # the step would take it up to the ego's body: stand
            if w.blocked >= DETOUR_AFTER - 1e-9 and abs(ego.v) <= EGO_STOPPED:
                self._detour(w, ego)
            return
        w.blocked = 0.0
        if self._yields(w, way, ego):
            w.yielded += dt
            return
        w.v = (new_s - w.done_on_leg) / dt
        w.done_on_leg, w.xy, w.psi = new_s, new_xy, new_psi
        if new_s >= length - 1e-9:
            self._next_leg(w)

    def _detour(self, w: Walker, ego: VehicleState) -> None:
        """Replace the rest of ``w``'s leg up to where it leaves the ego's body by a way round
        the body's nearer end (front or rear), ``PERSON_REACH + KEEP_CLEAR + DETOUR_GAP``
        from it. Nothing changes where the leg ends at the ego (it stands on)."""
        assert w.xy is not None
        leg = w.legs[w.leg]
        length = _length(leg.path)
        body = swept_zone(ego, self.params, 0.0, 0.0)
        gap = PERSON_REACH + KEEP_CLEAR + DETOUR_GAP
        ss = np.append(np.arange(w.done_on_leg, length, PROBE), length)
        pts = np.array([_polyline_point(leg.path, x)[0] for x in ss])
        dist = zone_distance(pts, ego, body)
        near = np.nonzero(dist < gap)[0]
        if not len(near):
            return
        after = np.nonzero((dist >= gap) & (np.arange(len(ss)) > near[0]))[0]
        if not len(after):
            return
        s_back = float(ss[after[0]])
        c, sn = math.cos(ego.psi), math.sin(ego.psi)
        rot = np.array([[c, -sn], [sn, c]])  # ego frame -> world
        origin = np.array([ego.x, ego.y])
        lx0, ly0 = rot.T @ (w.xy - origin)
        lx1, ly1 = rot.T @ (pts[after[0]] - origin)
        rear, front, half = body
        ends = (front + gap, rear - gap)
        x_end = min(ends, key=lambda x: abs(lx0 - x) + abs(x - lx1))

        def out(ly: float) -> float:  # a side's lateral offset, at least gap beside the body
            return math.copysign(max(abs(ly), half + gap), ly)

        local = np.array([[x_end, out(ly0)], [x_end, out(ly1)]])
        way = origin + local @ rot.T
        rest = [p for p, x in zip(leg.path, _cumulative(leg.path), strict=True) if x > s_back]
        w.legs[w.leg] = Leg(np.vstack([w.xy, way, pts[after[0]], *rest]))
        w.done_on_leg = 0.0
        w.blocked = 0.0

    def _yields(self, w: Walker, way: np.ndarray, ego: VehicleState) -> bool:
        """Whether ``w`` stands for the ego this step (the yield rule). Its wait clock runs while
        the conflict lasts and restarts once it is gone; past ``MAX_WAIT`` it walks on."""
        conflict = False
        if abs(ego.v) > EGO_STOPPED:
            zone = swept_zone(ego, self.params, YIELD_HORIZON, YIELD_MARGIN)
            assert w.xy is not None
            grow = PERSON_SIZE / 2
            outside = not in_zone(w.xy[None, :], ego, zone, grow)[0]
            conflict = outside and bool(in_zone(way, ego, zone, grow).any())
        if not conflict:
            w.yielded = 0.0
        return conflict and w.yielded < MAX_WAIT

    def _next_leg(self, w: Walker) -> None:
        w.leg += 1
        w.done_on_leg = 0.0
        if w.leg >= len(w.legs):
            w.finished = True
            return
        xy, psi = _start_of(w.legs[w.leg])
        w.xy = xy
        if len(w.legs[w.leg].path) > 1:
            w.psi = psi

    def read(self, api: Any) -> Traffic:
        """The persons in SUMO now, as rows of :class:`Traffic` (centres as SUMO holds them)."""
        here = [w for w in self.walkers if w.present]
        n = len(here)
        centres = np.array([api.person.getPosition(w.sumo_id) for w in here], dtype=float)
        return Traffic(
            ids=tuple(w.sumo_id for w in here),
            centres=centres.reshape(n, 2),
            headings=np.array([w.psi for w in here], dtype=float),
            speeds=np.array([w.v for w in here], dtype=float),
            lengths=np.full(n, PERSON_SIZE),
            widths=np.full(n, PERSON_SIZE),
            parked=np.zeros(n, dtype=bool),
        )


def _start_of(leg: Leg) -> tuple[np.ndarray, float]:
    if len(leg.path) == 1:
        return leg.path[0].astype(float), 0.0
    return _polyline_point(leg.path, 0.0)


def join(vehicles: Traffic, persons: Traffic) -> tuple[Traffic, np.ndarray]:
    """Vehicles and persons in one :class:`Traffic` (vehicles first) and their kinds (n,)."""
    kinds = np.array(["car"] * len(vehicles) + ["person"] * len(persons))
    both = Traffic(
        ids=vehicles.ids + persons.ids,
        centres=np.concatenate([vehicles.centres.reshape(-1, 2), persons.centres]),
        headings=np.concatenate([vehicles.headings, persons.headings]),
        speeds=np.concatenate([vehicles.speeds, persons.speeds]),
        lengths=np.concatenate([vehicles.lengths, persons.lengths]),
        widths=np.concatenate([vehicles.widths, persons.widths]),
        parked=np.concatenate([vehicles.parked, persons.parked]),
    )
    return both, kinds


def vehicles_only(cars: OtherCars) -> OtherCars:
    """``cars`` without its persons (``cars`` itself when it has none): what background traffic
    yields to the ego for."""
    if cars.kinds is None or not (cars.kinds == "person").any():
        return cars
    keep = cars.kinds != "person"
    idx = np.nonzero(keep)[0]
    return replace(
        cars,
        ids=tuple(cars.ids[i] for i in idx),
        centres=cars.centres[keep],
        headings=cars.headings[keep],
        speeds=cars.speeds[keep],
        lengths=cars.lengths[keep],
        widths=cars.widths[keep],
        parked=cars.parked[keep],
        velocities=cars.velocities[keep],
        moving=cars.moving[keep],
        rects=cars.rects[keep],
        yaw_rates=cars.yaw_rates[keep],
        kinds=cars.kinds[keep],
    )
