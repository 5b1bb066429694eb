"""The one place that talks to SUMO: start, step, read vehicles, place the ego, close.

Our code uses the rear-axle centre and a heading counter-clockwise from +x in radians; SUMO uses
the front-bumper centre and navigational degrees (0 = north, clockwise). The conversion lives
here and nowhere else (see ../shared/SUMO_NOTES.md).
"""

from __future__ import annotations

import importlib
import math
import os
import shutil
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from control import VehicleParams, VehicleState
from cosim.errors import SimulationError
from cosim.world.parked import ParkedRows

EGO_ID = "ego"
EGO_TYPE = "ego_type"
EGO_ROUTE = "ego_route"
# TraCI variable ids (traci.constants) of what traffic() reads every step
VAR_SPEED = 0x40
VAR_POSITION = 0x42
VAR_ANGLE = 0x43
VAR_STOPSTATE = 0xB5
SUBSCRIBED = (VAR_POSITION, VAR_ANGLE, VAR_SPEED, VAR_STOPSTATE)
STOP_PARKING = 2  # bit of the stop state: parking (what vehicle.isStoppedParking tests)
IGNORE_EGO = ("carFollowModel.ignoreTypes", "junctionModel.ignoreTypes")  # vehicle parameters


def sumo_binary(name: str) -> str:
    """Path of a SUMO binary (``sumo``, ``sumo-gui``): PATH first, then the eclipse-sumo wheel."""
    found = shutil.which(name)
    if found:
        return found
    try:
        import sumo  # the eclipse-sumo wheel; imported lazily, never required at import time

        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    except ImportError:
        pass
    home = os.environ.get("SUMO_HOME")
    if home and (Path(home) / "bin" / name).exists():
        return str(Path(home) / "bin" / name)
    raise SimulationError(
        f"cannot find the SUMO binary {name!r}: install it with "
        "'pip install eclipse-sumo libsumo sumolib' (or put SUMO's bin folder on PATH)"
    )


def to_sumo_pose(state: VehicleState, params: VehicleParams) -> tuple[float, float, float]:
    """Rear-axle state → SUMO's (front-bumper x [m], y [m], navigational angle [deg])."""
    reach = params.rear_to_front
    fx = state.x + reach * math.cos(state.psi)
    fy = state.y + reach * math.sin(state.psi)
    angle = (90.0 - math.degrees(state.psi)) % 360.0
    return fx, fy, angle


def from_sumo_pose(
    front_x: float, front_y: float, angle_deg: float, params: VehicleParams
) -> tuple[float, float, float]:
    """SUMO's front-bumper point and navigational angle → rear-axle (x [m], y [m], psi [rad])."""
    psi = math.radians(90.0 - angle_deg)
    psi = math.atan2(math.sin(psi), math.cos(psi))
    reach = params.rear_to_front
    return front_x - reach * math.cos(psi), front_y - reach * math.sin(psi), psi


@dataclass(frozen=True)
class Traffic:
    """Every SUMO vehicle except the ego at one instant, as arrays (n = number of vehicles)."""

    ids: tuple[str, ...]
    centres: np.ndarray  # (n, 2) body centres [m]
    headings: np.ndarray  # (n,) [rad], counter-clockwise from +x
    speeds: np.ndarray  # (n,) [m/s] as SUMO reports them
    lengths: np.ndarray  # (n,) [m]
    widths: np.ndarray  # (n,) [m]
    parked: np.ndarray  # (n,) bool: standing in a parking area

    @property
    def rects(self) -> np.ndarray:
        """Body rectangles (n, 4, 2), corners counter-clockwise from rear-right."""
        return rectangles(self.centres, self.headings, self.lengths, self.widths)

    def __len__(self) -> int:
        return len(self.ids)


_CORNER_X = np.array([-1.0, 1.0, 1.0, -1.0])  # local corners: rear-right, front-right,
_CORNER_Y = np.array([-1.0, -1.0, 1.0, 1.0])  # front-left, rear-left (in half lengths / widths)


def rectangles(
    centres: np.ndarray, headings: np.ndarray, lengths: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    """Oriented rectangles (n, 4, 2) from centres (n, 2), headings [rad], lengths and widths [m].

    Corner = centre + R(heading) (+-length/2, +-width/2), written straight into the result
    (a sign times a half length is exactly the negated half length)."""
    c, s = np.cos(headings)[:, None], np.sin(headings)[:, None]
    lx = (lengths / 2.0)[:, None] * _CORNER_X
    ly = (widths / 2.0)[:, None] * _CORNER_Y
    out = np.empty((len(headings), 4, 2))
    np.subtract(centres[:, 0:1] + lx * c, ly * s, out=out[:, :, 0])
    np.add(centres[:, 1:2] + lx * s, ly * c, out=out[:, :, 1])
    return out


def check_display(environ: Mapping[str, str] | None = None, platform: str | None = None) -> None:
    """Raise :class:`SimulationError` when ``sumo-gui`` has no display to open.

    On Linux and the BSDs sumo-gui needs an X11 or Wayland display (``DISPLAY`` or
    ``WAYLAND_DISPLAY``); without one it cannot start, and traci waits for its connection
    forever. Windows and macOS always have one. The CLI calls it before it writes anything,
    :meth:`SumoAdapter.start` before it starts sumo-gui. Pinned by
    ``tests/cosim/test_cli_errors.py::test_gui_without_a_display_fails_at_once``.
    """
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    if plat.startswith(("win", "darwin", "cygwin")):
        return
    if not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        raise SimulationError(
            "--gui needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: run without "
            "--gui (RunConfig(gui=False)), or under a virtual display "
            "(xvfb-run parkcosim run ... --gui)"
        )


class SumoAdapter:
    """Context manager owning one SUMO simulation (libsumo, or sumo-gui through traci).

    Parameters
    ----------
    sumocfg:
        The ``.sumocfg`` written by :func:`sumo_net.build`.
    seed:
        Passed to SUMO as ``--seed``.
    step_length:
        SUMO step length [s].
    gui:
        Run ``sumo-gui`` through traci instead of libsumo, to watch a run.
    """

    def __init__(
        self,
        sumocfg: Path,
        *,
        seed: int = 0,
        step_length: float = 0.1,
        gui: bool = False,
        vehicle: VehicleParams | None = None,
    ) -> None:
        if not step_length > 0:
            raise SimulationError(f"step_length must be > 0 s, got {step_length!r}")
        self.sumocfg = Path(sumocfg)
        self.seed = int(seed)
        self.step_length = float(step_length)
        self.gui = gui
        self.vehicle = vehicle or VehicleParams()
        self._api: Any = None
        self._ego_added = False
        self._static: dict[str, tuple[float, float]] = {}  # id -> length, width [m]
        self._lane_shapes: dict[str, np.ndarray] = {}  # lane id -> centre line (k, 2) [m]
        self._parked = ParkedRows()

    # -- lifecycle -------------------------------------------------------------------------
    def command(self) -> list[str]:
        """The full SUMO command line (binary first)."""
        return [
            sumo_binary("sumo-gui" if self.gui else "sumo"),
            "-c",
            str(self.sumocfg),
            "--step-length",
            repr(self.step_length),
            "--seed",
            str(self.seed),
            "--collision.action",
            "warn",
            "--collision.check-junctions",
            "true",
            "--time-to-teleport",
            "-1",
            "--no-warnings",
            "true",
            "--no-step-log",
            "true",
            "--verbose",
            "false",
            "--duration-log.disable",
            "true",
        ] + (["--start", "--quit-on-end"] if self.gui else [])

    def __enter__(self) -> SumoAdapter:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Start SUMO; raises :class:`SimulationError` with SUMO's message on failure."""
        if not self.sumocfg.exists():
            raise SimulationError(f"SUMO configuration {self.sumocfg} does not exist: build first")
        if self.gui:
            check_display()  # sumo-gui without a display never connects: fail at once
        api: ModuleType = importlib.import_module("traci" if self.gui else "libsumo")
        try:
            api.start(self.command())
        except Exception as exc:  # libsumo raises its own TraCIException types
            raise SimulationError(
                f"SUMO failed to start with {self.sumocfg}: {exc}. Check the files sumo_net wrote."
            ) from exc
        self._api = api
        self._ego_added = False
        self._static = {}  # subscriptions end with the simulation
        self._lane_shapes = {}
        self._parked = ParkedRows()

    def close(self) -> None:
        """Close SUMO (harmless when already closed)."""
        if self._api is not None:
            try:
                self._api.close()
            finally:
                self._api = None

    @property
    def api(self) -> Any:
        """The libsumo (or traci) module of the running simulation."""
        if self._api is None:
            raise SimulationError("SUMO is not running: use the adapter as a context manager")
        return self._api

    # -- time --------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance SUMO by one step."""
        try:
            self.api.simulationStep()
        except Exception as exc:
            raise SimulationError(
                f"SUMO failed in simulationStep at t={self.time:.2f} s: {exc}"
            ) from exc
        self._parking_events()

    @property
    def time(self) -> float:
        """SUMO's clock [s]."""
        return float(self.api.simulation.getTime())

    def warm_up(self, parked_ids: set[str], max_time: float = 30.0) -> int:
        """Step until every vehicle in ``parked_ids`` stands in its bay; return steps taken."""
        api = self.api
        steps = 0
        while True:
            present = set(api.vehicle.getIDList())
            if parked_ids <= present and all(api.vehicle.isStoppedParking(v) for v in parked_ids):
                return steps
            if steps * self.step_length > max_time:
                missing = sorted(
                    v for v in parked_ids if v not in present or not api.vehicle.isStoppedParking(v)
                )
                raise SimulationError(
                    f"after {max_time:.0f} s of warm-up {len(missing)} parked cars are not parked "
                    f"yet (e.g. {missing[:3]}); check the route file's stops"
                )
            self.step()
            steps += 1

    # -- reading -------------------------------------------------------------------------------
    def traffic(self, skip: set[str] | frozenset[str] = frozenset()) -> Traffic:
        """Every vehicle but the ego (and ``skip``): body centres, headings in our convention.

        A moving car is read every call from libsumo subscriptions (one call for all of them;
        each car is subscribed when first seen). A parked car is read once and kept
        (:mod:`cosim.world.parked`) until SUMO reports the end of its parking. Length and width
        are read once per vehicle. The values are those the single getters return
        (``tests/cosim/test_parked_read_once.py`` compares them step by step).
        """
        api = self.api.vehicle
        every = api.getIDList()
        ids = tuple(v for v in every if v != EGO_ID and v not in skip)
        rows, parked = self._parked.rows_of(ids, every)
        parked = parked.copy()
        moving = np.flatnonzero(~parked)
        if len(moving):
            results = api.getAllSubscriptionResults()
            for k in moving.tolist():
                parked[k] = self._read_moving(ids[k], results.get(ids[k]), rows, k)
        return Traffic(
            ids,
            rows[:, 0:2].copy(),
            rows[:, 2].copy(),
            rows[:, 3].copy(),
            rows[:, 4].copy(),
            rows[:, 5].copy(),
            parked,
        )

    def _read_moving(self, vid: str, r: dict[int, Any] | None, rows: np.ndarray, k: int) -> bool:
        """Fill ``rows[k]`` from ``vid``'s subscription results ``r`` (subscribing it when
        first seen); a car standing in a parking area is kept and unsubscribed (it is not read
        again until SUMO ends its parking). Whether it is parked."""
        if r is None:
            r = self._subscribe(vid)
        length, width = self._static[vid]
        fx, fy = r[VAR_POSITION]
        psi = math.radians(90.0 - r[VAR_ANGLE])
        row = (
            fx - 0.5 * length * math.cos(psi),
            fy - 0.5 * length * math.sin(psi),
            psi,
            r[VAR_SPEED],
            length,
            width,
        )
        rows[k] = row
        if (r[VAR_STOPSTATE] & STOP_PARKING) != STOP_PARKING:
            return False
        if self._parked.may_keep(vid):
            self._parked.keep(vid, row)
            self.api.vehicle.unsubscribe(vid)
        return True

    def _parking_events(self) -> None:
        """After a step: cars whose parking ended are read again from now on (and are kept
        again only after SUMO reports a new start of parking)."""
        sim = self.api.simulation
        for vid in sim.getParkingEndingVehiclesIDList():
            self._parked.parking_ended(vid)
        for vid in sim.getParkingStartingVehiclesIDList():
            self._parked.parking_started(vid)

    def _subscribe(self, vid: str) -> dict[int, Any]:
        """Subscribe ``vid`` to the per-step variables; its current values."""
        api = self.api.vehicle
        api.subscribe(vid, SUBSCRIBED)
        if vid not in self._static:
            # SUMO would see the ego only through its lane mapping, its body stretched back
            # along that lane whatever its angle (see ../shared/SUMO_NOTES.md): a car could then
            # stop behind an ego beside the lane, or wait at a junction the ego's front point is
            # mapped onto. Background cars ignore it; the world makes them yield in 2-D
            # (cosim.world.traffic)
            for model in IGNORE_EGO:
                api.setParameter(vid, model, EGO_TYPE)
            self._static[vid] = (api.getLength(vid), api.getWidth(vid))
        return api.getSubscriptionResults(vid)

    # -- the ego -------------------------------------------------------------------------------
    def add_ego(self, state: VehicleState, edge: str) -> None:
        """Insert the ego (length/width from the vehicle params) and place it at ``state``."""
        api = self.api
        p = self.vehicle
        api.route.add(EGO_ROUTE, [edge])
        api.vehicletype.copy("DEFAULT_VEHTYPE", EGO_TYPE)
        api.vehicletype.setLength(EGO_TYPE, p.length)
        api.vehicletype.setWidth(EGO_TYPE, p.width)
        api.vehicletype.setMinGap(EGO_TYPE, 0.0)
        api.vehicletype.setColor(EGO_TYPE, (220, 30, 30, 255))
        api.vehicle.add(EGO_ID, EGO_ROUTE, typeID=EGO_TYPE, depart="now")
        api.vehicle.setSpeedMode(EGO_ID, 0)
        self._ego_added = True
        self.place_ego(state)

    def place_ego(self, state: VehicleState) -> None:
        """``moveToXY`` the ego to ``state`` (must be called in every single step)."""
        x, y, angle = to_sumo_pose(state, self.vehicle)
        api = self.api.vehicle
        api.moveToXY(EGO_ID, "", -1, x, y, angle, keepRoute=2)
        api.setSpeed(EGO_ID, abs(state.v))

    def ego_pose(self) -> tuple[float, float, float]:
        """The ego's rear-axle pose as SUMO holds it (x [m], y [m], psi [rad])."""
        api = self.api.vehicle
        fx, fy = api.getPosition(EGO_ID)
        return from_sumo_pose(fx, fy, api.getAngle(EGO_ID), self.vehicle)

    # -- other vehicles --------------------------------------------------------------------------
    def remove(self, vid: str) -> None:
        """Take a background car out of the simulation (its subscription first: SUMO's step
        fails on a subscription to a vehicle that is gone)."""
        api = self.api.vehicle
        if vid not in self._parked:  # a kept parked car has no subscription
            api.unsubscribe(vid)
        api.remove(vid)
        self._static.pop(vid, None)
        self._parked.removed(vid)

    def path_ahead(self, vid: str, distance: float) -> np.ndarray | None:
        """The centre line (k, 2) a SUMO-driven car will follow over its next ``distance`` [m]
        from its front bumper: the rest of its lane, then the junction lanes and lanes of its
        next links. None for a car on no lane (one placed off the road by ``moveToXY``)."""
        api = self.api
        lane = api.vehicle.getLaneID(vid)
        if not lane:
            return None
        pieces = [_cut(self._lane_shape(lane), api.vehicle.getLanePosition(vid))]
        left = distance - _length(pieces[0])
        while lane.startswith(":") and left > 0:  # a junction lane: on to the lane it enters
            links = api.lane.getLinks(lane)
            if not links:
                break
            lane = links[0][0]
            pieces.append(self._lane_shape(lane))
            left -= _length(pieces[-1])
        for link in api.vehicle.getNextLinks(vid):
            if left <= 0:
                break
            for nxt in (link[4], link[0]):  # the junction lane (if any), then the lane after it
                if nxt:
                    pieces.append(self._lane_shape(nxt))
                    left -= _length(pieces[-1])
        return _truncate(np.concatenate(pieces), distance)

    def _lane_shape(self, lane: str) -> np.ndarray:
        shape = self._lane_shapes.get(lane)
        if shape is None:
            shape = np.asarray(self.api.lane.getShape(lane), dtype=float)
            self._lane_shapes[lane] = shape
        return shape

    def hold(self, vid: str, hold: bool) -> None:
        """Make a background car stop for the ego (``hold``) or drive on by itself again."""
        api = self.api.vehicle
        if hold:
            api.setSpeed(vid, 0.0)
        else:
            api.setSpeed(vid, -1.0)


def _length(line: np.ndarray) -> float:
    """Length of polyline ``line`` (k, 2) [m]."""
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def _cum(line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment lengths (k-1,) and cumulative arc length (k,) [m] of polyline ``line`` (k, 2)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    return seg, np.concatenate([[0.0], np.cumsum(seg)])


def _point_at(line: np.ndarray, s: float) -> tuple[int, np.ndarray]:
    """The segment of polyline ``line`` (k, 2) that arc length ``s`` [m] (0 < s < its length)
    falls on, and the point there."""
    seg, cum = _cum(line)
    i = int(np.searchsorted(cum, s, side="right")) - 1
    u = (s - cum[i]) / max(seg[i], 1e-12)
    return i, line[i] + u * (line[i + 1] - line[i])


def _cut(line: np.ndarray, s: float) -> np.ndarray:
    """The part of polyline ``line`` (k, 2) beyond arc length ``s`` [m]."""
    if s <= 0:
        return line
    if s >= _cum(line)[1][-1]:
        return line[-1:]
    i, p = _point_at(line, s)
    return np.vstack([p, line[i + 1 :]])


def _truncate(line: np.ndarray, s: float) -> np.ndarray:
    """The first ``s`` [m] of polyline ``line`` (k, 2)."""
    if s >= _cum(line)[1][-1]:
        return line
    i, p = _point_at(line, s)
    return np.vstack([line[: i + 1], p])
