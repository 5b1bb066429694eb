"""A car that arrives and parks: SUMO drives it along the aisles, then it curves into its bay.

SUMO's own parking is a jump from the lane into the bay (see ../shared/SUMO_NOTES.md). At its
depart time the arriving car is added to SUMO on the access road with a route to its bay's aisle
and a stop on that aisle where its manoeuvre starts: before the bay for a nose-in entry, past it
for a backed-in one. Once SUMO has brought it to a halt there, the world moves it with
``moveToXY`` along a cubic Bézier curve from where it stands into the bay (forward, or reversing
with its nose towards the aisle). In the bay it leaves SUMO and stays a parked car of the world
(:attr:`Arrival.parked_body`): SUMO has no call that parks a car at a pose without the jump,
and a car held there by ``moveToXY`` would be mapped onto the aisle lane (a backed-in car's
front bumper is within a lane's reach), where SUMO's cars would queue behind it.

While it drives the aisles it is a SUMO car like any other (held for the ego by
:class:`cosim.world.traffic.Yielding`); while it manoeuvres it waits whenever the ego's body,
or a moving car's, is in the strip it is about to enter (cars driving the aisle go first).
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.adapter import SumoAdapter, rectangles
from cosim.world.geometry import overlaps
from sumo_net import ArrivingCar, LotGeometry

FORWARD_SPEED = 1.0  # [m/s] turning into a bay nose-in (capped by the car's own speed)
REVERSE_SPEED = 0.8  # [m/s] backing into a bay
WATCH = 1.5  # [m] ahead of it (in the way it moves) that a manoeuvring car keeps clear
WATCH_SIDE = 0.3  # [m] either side of it
STOP_DURATION = 1.0e5  # [s] of the SUMO stop where the manoeuvre starts (the world ends it)
STOPPED_SPEED = 0.01  # [m/s] slower than this, a car at its stop counts as halted
MIN_TANGENT = 1.0  # [m] shortest Bézier tangent (a car standing almost at its bay)
SAMPLES = 400  # points of a manoeuvre curve
ENTRY_CLEAR = 12.0  # [m] an arriving car enters only once the ego's centre is this far from
# the access road's start (SUMO would otherwise insert it into the ego: the ego is driven by
# moveToXY and SUMO's insertion does not see it in the step it starts)


def bezier(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
    """Points (SAMPLES, 2) of the cubic Bézier curve with control points p0..p3."""
    t = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3


def manoeuvre_curve(
    start: np.ndarray, motion: np.ndarray, goal: np.ndarray, axis: np.ndarray
) -> np.ndarray:
    """Body-centre curve (SAMPLES, 2) from ``start`` leaving along unit ``motion`` to ``goal``,
    arriving along unit ``axis`` (the bay's axis, aisle to back).

    Both inner control points lie where the line of travel meets the bay's axis, so the curve
    leaves along the aisle and enters the bay along its axis; where the two lines do not meet
    ahead of the car, tangents of MIN_TANGENT or more stand in."""
    m = np.column_stack([motion, axis])  # start + motion a = goal - axis b
    a = b = -1.0
    if abs(np.linalg.det(m)) > 1e-6:
        a, b = np.linalg.solve(m, goal - start)
    if a > 0.0 and b > 0.0:
        corner = start + motion * a
        return bezier(start, corner, corner, goal)
    reach = max(MIN_TANGENT, 0.5 * float(np.linalg.norm(goal - start)))
    return bezier(start, start + motion * reach, goal - axis * reach, goal)


def lane_foot(line: np.ndarray, point: np.ndarray) -> tuple[float, np.ndarray]:
    """Arc length [m] along polyline ``line`` (k, 2) of the point nearest to ``point``, and the
    unit direction of the segment it lies on."""
    a, b = line[:-1], line[1:]
    d = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    u = np.clip(np.einsum("ij,ij->i", point - a, d) / length2, 0.0, 1.0)
    feet = a + u[:, None] * d
    i = int(np.argmin(np.linalg.norm(feet - point, axis=1)))
    seg = np.sqrt(length2)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return float(cum[i] + u[i] * seg[i]), d[i] / seg[i]


class Arrival:
    """State machine of one arriving car: pending → driving (SUMO) → parking (scripted) →
    parked (a parked car of the world, no longer in SUMO)."""

    def __init__(
        self,
        car: ArrivingCar,
        geometry: LotGeometry,
        route: tuple[str, ...],
        body: tuple[float, float],
    ):
        self.car = car
        self.route = route  # edges from the access road to the bay's aisle lane
        self.bay = geometry.bay(car.bay)
        self.length, self.width = body  # [m]
        self.id = car.vehicle_id
        self.edge = route[-1]  # the aisle lane it drives to (the bay's own where it can)
        self.phase = "pending"
        self.hidden = False  # True in the step it is added (SUMO has not placed it yet)
        self.waiting = False  # manoeuvring, but standing: the ego is in its way
        self.s = 0.0  # [m] along the manoeuvre curve
        self.backwards = car.park == "reverse"
        self._lane = np.asarray(geometry.lanes[self.edge], dtype=float)
        self._entry = np.asarray(geometry.lanes[route[0]], dtype=float)[0]  # where it enters
        self._curve = np.zeros((1, 2))
        self._cum = np.zeros(1)
        self.parked_body: tuple[np.ndarray, float] | None = None  # centre [m], heading [rad]

    # -- where the manoeuvre starts ----------------------------------------------------------
    def stop_position(self) -> float:
        """Front-bumper position [m] along the bay's aisle lane where SUMO halts the car: the
        manoeuvre's start, as far before (nose-in) or past (backed in) the point where the bay's
        axis meets the lane as the bay centre lies from that point."""
        centre = np.asarray(self.bay.centre, dtype=float)
        axis = np.array([math.cos(self.bay.heading), math.sin(self.bay.heading)])
        s_entry, d = lane_foot(self._lane, np.asarray(self.bay.entry, dtype=float))
        # where the bay's axis meets the lane: the entry moved along the axis onto the lane
        foot = self._lane_point(s_entry)
        sin = abs(d[0] * axis[1] - d[1] * axis[0])
        lateral = abs(float(np.dot(centre - foot, np.array([-d[1], d[0]]))))
        along = float(np.dot(centre - foot, d))
        s_meet = s_entry + along - lateral * float(np.dot(axis, d)) / max(sin, 1e-6)
        reach = lateral / max(sin, 1e-6)  # [m] from the meeting point to the bay centre
        s_centre = s_meet + reach if self.backwards else s_meet - reach
        total = float(np.linalg.norm(np.diff(self._lane, axis=0), axis=1).sum())
        return float(np.clip(s_centre + 0.5 * self.length, self.length + 0.5, total - 0.1))

    def _lane_point(self, s: float) -> np.ndarray:
        seg = np.linalg.norm(np.diff(self._lane, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
        u = (s - cum[i]) / max(seg[i], 1e-12)
        return self._lane[i] + u * (self._lane[i + 1] - self._lane[i])

    # -- the curve -------------------------------------------------------------------------
    def _start_manoeuvre(self, centre: np.ndarray, heading: float) -> None:
        facing = np.array([math.cos(heading), math.sin(heading)])
        motion = -facing if self.backwards else facing
        axis = np.array([math.cos(self.bay.heading), math.sin(self.bay.heading)])
        goal = np.asarray(self.bay.centre, dtype=float)
        self._curve = manoeuvre_curve(centre, motion, goal, axis)
        seg = np.linalg.norm(np.diff(self._curve, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.s = 0.0

    @property
    def total(self) -> float:
        """Length of the manoeuvre curve [m]."""
        return float(self._cum[-1])

    def pose(self, at: float | None = None) -> tuple[np.ndarray, float]:
        """Body centre and heading [rad] at arc length ``at`` [m] (default: now). The heading
        is the curve's direction (reversed when backing in); at the end it is the bay's."""
        cum = self._cum
        s = min(self.s if at is None else at, cum[-1])
        if s >= cum[-1]:
            h = self.bay.heading + (math.pi if self.backwards else 0.0)
            return np.asarray(self.bay.centre, dtype=float), math.atan2(math.sin(h), math.cos(h))
        i = int(min(np.searchsorted(cum, s), len(cum) - 1))
        j = max(i, 1)
        motion = self._curve[j] - self._curve[j - 1]
        sign = -1.0 if self.backwards else 1.0
        return self._curve[i], math.atan2(sign * motion[1], sign * motion[0])

    def strip(self, at: float | None = None) -> np.ndarray:
        """The strip (4, 2) it is about to move into at arc length ``at`` (default: now): its
        body and ``WATCH`` metres in the way it moves, ``WATCH_SIDE`` wider either side."""
        centre, heading = self.pose(at)
        sign = -1.0 if self.backwards else 1.0
        ahead = centre + sign * 0.5 * WATCH * np.array([math.cos(heading), math.sin(heading)])
        return rectangles(
            ahead[None],
            np.array([heading]),
            np.array([self.length + WATCH]),
            np.array([self.width + 2 * WATCH_SIDE]),
        )[0]

    def keep_out(self) -> np.ndarray:
        """Strips (m, 4, 2) of the rest of its manoeuvre (every 0.5 m): where the ego must not
        stand for it to park."""
        return np.array([self.strip(float(s)) for s in [*np.arange(self.s, self.total, 0.5)]])

    # -- one step ----------------------------------------------------------------------------
    def update(
        self, sim: SumoAdapter, t: float, ego_rect: np.ndarray, moving_rects: np.ndarray
    ) -> None:
        """Advance by one SUMO step at run time ``t`` [s]; ``moving_rects`` (n, 4, 2): the
        bodies of the cars driving (the aisle's traffic goes first)."""
        api = sim.api.vehicle
        self.hidden = False
        if self.phase == "pending":
            if t < self.car.depart:
                return
            if float(np.linalg.norm(ego_rect.mean(axis=0) - self._entry)) < ENTRY_CLEAR:
                return  # waits at the gate while the ego is at the entrance
            self._add(sim)
            return
        if self.phase == "driving":
            if self.id not in api.getIDList():  # SUMO has not found room to insert it yet
                self.hidden = True
                return
            if api.isStopped(self.id) and api.getSpeed(self.id) < STOPPED_SPEED:
                fx, fy = api.getPosition(self.id)
                heading = math.radians(90.0 - api.getAngle(self.id))
                front = np.array([fx, fy])
                centre = front - 0.5 * self.length * np.array(
                    [math.cos(heading), math.sin(heading)]
                )
                api.resume(self.id)
                api.setSpeedMode(self.id, 0)
                self._start_manoeuvre(centre, heading)
                self.phase = "parking"
            else:
                return
        if self.phase == "parking":
            self._manoeuvre(sim, ego_rect, moving_rects)

    def _add(self, sim: SumoAdapter) -> None:
        api = sim.api
        api.route.add(f"route_{self.id}", list(self.route))
        api.vehicle.add(self.id, f"route_{self.id}", typeID="car", depart="now")
        api.vehicle.setMaxSpeed(self.id, self.car.speed)
        api.vehicle.setStop(
            self.id, self.edge, pos=self.stop_position(), laneIndex=0, duration=STOP_DURATION
        )
        self.phase = "driving"
        self.hidden = True

    def _manoeuvre(self, sim: SumoAdapter, ego_rect: np.ndarray, moving_rects: np.ndarray) -> None:
        api = sim.api.vehicle
        strip = self.strip()
        others = moving_rects
        blocked = bool(overlaps(ego_rect, strip[None])[0])
        self.waiting = blocked
        if not blocked and len(others):
            blocked = bool(overlaps(strip, others).any())
        if not blocked:
            speed = REVERSE_SPEED if self.backwards else min(FORWARD_SPEED, self.car.speed)
            self.s = min(self.s + speed * sim.step_length, self.total)
        centre, heading = self.pose()
        if self.s >= self.total:
            sim.remove(self.id)
            self.parked_body = (centre, heading)
            self.phase = "parked"
            self.waiting = False
            return
        front = centre + 0.5 * self.length * np.array([math.cos(heading), math.sin(heading)])
        angle = (90.0 - math.degrees(heading)) % 360.0
        api.moveToXY(self.id, "", -1, float(front[0]), float(front[1]), angle, keepRoute=2)
        api.setSpeed(self.id, 0.0)

    @property
    def started(self) -> bool:
        """Whether it has begun to move into its bay (it has claimed the bay)."""
        return self.phase == "parked" or (self.phase == "parking" and self.s > 0.0)

    @property
    def scripted(self) -> bool:
        """Whether the world moves it now (not SUMO): Yielding leaves it alone."""
        return self.phase == "parking"
