"""A realistic pull-out of a parked car: reverse out of the bay, then SUMO drives it on.

SUMO's own leaving is a jump onto the lane (see ../shared/SUMO_NOTES.md). At its leave time the
parked car is removed and a twin is added, moved out of the bay with ``moveToXY`` along a cubic
Bézier curve (reversing, its nose swinging round to the lane direction), and handed back to SUMO
with ``setRoute`` on the lane it ended on.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.adapter import SumoAdapter
from cosim.world.geometry import overlaps
from sumo_net import LeavingCar, LotGeometry

REVERSE_SPEED = 1.0  # [m/s] while backing out
HANDOVER_PAUSE = 1.0  # [s] standing still on the lane before driving off
DRIVE_SPEED = 2.5  # [m/s] then at most (a car park's pace; the lanes' limit is 5 m/s)
WATCH = 1.5  # [m] behind its rear bumper that a reversing car keeps free of the ego
WATCH_SIDE = 0.3  # [m] either side of it


class PullOut:
    """State machine of one leaving car: parked → reversing → handed over to SUMO."""

    def __init__(
        self, car: LeavingCar, geometry: LotGeometry, params_length: float, params_width: float
    ):
        self.car = car
        self.bay = geometry.bay(car.bay)
        self.length = params_length  # [m]
        self.width = params_width  # [m]
        self.parked_id = f"parked_{car.bay}"
        self.twin_id = f"leave_{car.bay}"
        self.phase = "parked"
        self.s = 0.0  # [m] arc length travelled along the curve
        self.wait = 0.0  # [s] paused on the lane
        self.hidden = False  # True in the step the twin is inserted (its position is not real yet)
        self.waiting = False  # reversing, but standing: the ego is in the strip it backs into
        self._curve = self._build_curve(geometry)
        seg = np.linalg.norm(np.diff(self._curve, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])  # [m] arc length at each sample

    def _build_curve(self, geometry: LotGeometry) -> np.ndarray:
        """Body-centre positions (k, 2) from the bay to the lane, sampled every 5 cm."""
        h = float(self.bay.heading)
        axis = np.array([math.cos(h), math.sin(h)])
        centre0 = np.asarray(self.bay.centre, dtype=float)
        lane = np.asarray(geometry.lanes[self._first_lane(geometry)], dtype=float)
        entry = np.asarray(self.bay.entry, dtype=float)
        # the lane point the car's centre backs to: the entry's foot on the lane's centre line
        foot, lane_dir = _foot(lane, entry)
        # back past the entry, so that the nose swings round towards lane_dir
        end = foot - lane_dir * 0.5 * self.length
        p0, p3 = centre0, end
        reach = 0.5 * float(np.linalg.norm(p3 - p0))
        p1 = p0 - axis * reach
        p2 = p3 + lane_dir * reach
        t = np.linspace(0.0, 1.0, 400)[:, None]
        curve = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
        self._lane_dir = lane_dir
        return curve

    def _first_lane(self, geometry: LotGeometry) -> str:
        edge = self.car.route[0]
        for lane_id in geometry.lanes:
            if lane_id == edge or lane_id.rsplit("_", 1)[0] == edge:
                return lane_id
        raise KeyError(f"leaving car of bay {self.car.bay}: route edge {edge!r} has no lane")

    def _pose(self, at: float | None = None) -> tuple[np.ndarray, float]:
        """Body centre and heading [rad] at arc length ``at`` [m] (default: the current one)."""
        cum = self._cum
        s = min(self.s if at is None else at, cum[-1])
        i = int(min(np.searchsorted(cum, s), len(cum) - 1))
        j = max(i, 1)
        motion = self._curve[j] - self._curve[j - 1]
        heading = math.atan2(-motion[1], -motion[0])  # reversing: the nose points backwards
        return self._curve[i], heading

    def keep_out(self) -> np.ndarray:
        """Rectangles (m, 4, 2) of the strips it will test on the rest of its reversing curve
        (every 0.5 m): where the ego must not stand for the car to back out."""
        return np.array(
            [self._strip(float(s)) for s in [*np.arange(self.s, self.total, 0.5), self.total]]
        )

    def _strip(self, at: float | None = None) -> np.ndarray:
        """The strip (4, 2) it is about to back into at arc length ``at`` (default: now): its
        next ``WATCH`` metres behind it, ``WATCH_SIDE`` wider either side than the car; it waits
        while the ego is in it."""
        centre, heading = self._pose(at)
        ahead = centre - 0.5 * WATCH * np.array([math.cos(heading), math.sin(heading)])
        return _rect(ahead, heading, self.length + WATCH, self.width + 2 * WATCH_SIDE)

    @property
    def total(self) -> float:
        """Length of the reversing curve [m]."""
        return float(self._cum[-1])

    def update(self, sim: SumoAdapter, t: float, ego_rect: np.ndarray) -> None:
        """Advance the pull-out by one SUMO step at run time ``t`` [s]."""
        api = sim.api.vehicle
        dt = sim.step_length
        self.hidden = False
        if self.phase == "parked":
            if t < self.car.leave_time:
                return
            type_id = api.getTypeID(self.parked_id)
            sim.remove(self.parked_id)
            route_id = f"route_{self.twin_id}"
            sim.api.route.add(route_id, list(self.car.route))
            api.add(self.twin_id, route_id, typeID=type_id, depart="now")
            api.setSpeedMode(self.twin_id, 0)
            self.phase = "reversing"
            self.hidden = True  # SUMO shows the twin at its route's start until the next step
        if self.phase == "reversing":
            self.waiting = bool(overlaps(ego_rect, self._strip()[None])[0])
            if not self.waiting:  # a driver backing out waits for the ego
                self.s += REVERSE_SPEED * dt
            centre, heading = self._pose()
            front = centre + 0.5 * self.length * np.array([math.cos(heading), math.sin(heading)])
            angle = (90.0 - math.degrees(heading)) % 360.0
            api.moveToXY(self.twin_id, "", -1, float(front[0]), float(front[1]), angle, keepRoute=2)
            api.setSpeed(self.twin_id, 0.0)
            if self.s >= self.total:
                self.phase = "waiting"
                self.waiting = False
        elif self.phase == "waiting":
            self.wait += dt
            edge = api.getRoadID(self.twin_id)
            # hand over only on a normal edge: SUMO refuses a new route on a junction's
            # internal edge (ids starting with ':')
            if self.wait >= HANDOVER_PAUSE and edge and not edge.startswith(":"):
                route = list(self.car.route)
                if edge in route:
                    api.setRoute(self.twin_id, route[route.index(edge) :])
                else:  # mapped onto another edge than planned: let SUMO route to the last one
                    api.changeTarget(self.twin_id, route[-1])
                api.setSpeedMode(self.twin_id, 31)
                api.setSpeed(self.twin_id, -1.0)
                api.setMaxSpeed(self.twin_id, DRIVE_SPEED)
                self.phase = "driving"
            else:
                centre, heading = self._pose()
                front = centre + 0.5 * self.length * np.array(
                    [math.cos(heading), math.sin(heading)]
                )
                angle = (90.0 - math.degrees(heading)) % 360.0
                api.moveToXY(
                    self.twin_id, "", -1, float(front[0]), float(front[1]), angle, keepRoute=2
                )


def _rect(centre: np.ndarray, heading: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    return centre + local @ np.array([[c, s], [-s, c]])


def _foot(line: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of polyline ``line`` (k, 2) nearest to ``point`` and the unit direction of the
    segment it lies on."""
    a, b = line[:-1], line[1:]
    d = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    u = np.clip(np.einsum("ij,ij->i", point - a, d) / length2, 0.0, 1.0)
    feet = a + u[:, None] * d
    i = int(np.argmin(np.linalg.norm(feet - point, axis=1)))
    return feet[i], d[i] / math.sqrt(length2[i])
