"""Road users a scenario lists besides the parked cars: cars that arrive and park, and the demand
(rates per hour) that draws arrivals, departures and cars driving through.

Only the dataclasses live here, so that :mod:`sumo_net.scenario` can hold them; the draws from a
demand are in :mod:`sumo_net.demand`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sumo_net.checks import checked_number as _check_number
from sumo_net.errors import ScenarioError
from sumo_net.lot import LotSpec

ARRIVAL_PARK_MODES = ("forward", "reverse")
MAX_ARRIVAL_SPEED = 10.0  # [m/s] fastest an arriving car may drive the aisles
MAX_RATE = 1.0e4  # [1/h] largest demand rate accepted


@dataclass(frozen=True)
class ArrivingCar:
    """A car (SUMO id ``arrive_{bay}``) that enters the lot at ``depart`` [s], drives the aisles
    at up to ``speed`` [m/s] to its ``bay`` and parks in it, nose-in (``park = "forward"``) or
    backed in (``"reverse"``)."""

    bay: str
    depart: float  # [s] after the ego's start
    speed: float = 2.5  # [m/s]
    park: str = "forward"

    def __post_init__(self) -> None:
        if not isinstance(self.bay, str) or not self.bay:
            raise ScenarioError(f"arriving.bay = {self.bay!r} is not a bay id like 'r1b4'")
        key = f"arriving {self.bay!r}"
        object.__setattr__(
            self, "depart", _check_number(self.depart, 0.0, 1e5, key + " depart", "s")
        )
        speed = _check_number(self.speed, 0.5, MAX_ARRIVAL_SPEED, key + " speed", "m/s")
        object.__setattr__(self, "speed", speed)
        if self.park not in ARRIVAL_PARK_MODES:
            raise ScenarioError(
                f"{key} park = {self.park!r} is invalid; allowed {ARRIVAL_PARK_MODES}"
            )

    @property
    def vehicle_id(self) -> str:
        """Its SUMO id."""
        return f"arrive_{self.bay}"


@dataclass(frozen=True)
class Demand:
    """Rates [1/h] of road users over the first ``horizon`` [s] of a run, drawn as Poisson
    processes from ``seed`` (:func:`sumo_net.demand.apply_demand`).

    ``arrivals``: cars that enter and park in a free bay; ``departures``: parked cars that pull
    out and leave; ``through``: cars that drive in, along an aisle and out; ``pedestrians``:
    people on foot (drawn by the function given to ``apply_demand`` as ``draw_pedestrians``).
    Events are drawn in ``[start, horizon]``; ``goal_neighbours`` lets arrivals and departures
    use the two bays beside the ego's goal (the goal bay itself is never drawn).
    """

    arrivals: float = 0.0  # [1/h]
    departures: float = 0.0  # [1/h]
    through: float = 0.0  # [1/h]
    pedestrians: float = 0.0  # [1/h]
    horizon: float = 120.0  # [s]
    start: float = 5.0  # [s] no road user is drawn before this (the ego leaves the entrance)
    seed: int = 0
    goal_neighbours: bool = True

    def __post_init__(self) -> None:
        for name in ("arrivals", "departures", "through", "pedestrians"):
            v = _check_number(getattr(self, name), 0.0, MAX_RATE, f"demand.{name}", "per hour")
            object.__setattr__(self, name, v)
        horizon = _check_number(self.horizon, 1.0, 1e5, "demand.horizon", "s")
        object.__setattr__(self, "horizon", horizon)
        start = _check_number(self.start, 0.0, horizon, "demand.start", "s (up to the horizon)")
        object.__setattr__(self, "start", start)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError(f"demand.seed = {self.seed!r}; allowed an integer >= 0")
        if not isinstance(self.goal_neighbours, bool):
            raise ScenarioError(
                f"demand.goal_neighbours = {self.goal_neighbours!r}; allowed true or false"
            )

    @property
    def movements_per_hour(self) -> float:
        """Cars entering, leaving or crossing the lot per hour [1/h]."""
        return self.arrivals + self.departures + self.through


def arrival_edge(lot: LotSpec, bay: str) -> str | None:
    """The aisle edge an arriving car drives to for ``bay``: the lane that serves the bay where
    a route from the entrance reaches it, else (perpendicular bays only: they can be entered from
    either direction) the aisle's other lane; None where neither is reached."""
    lay = lot.layout
    edge = next(b.lane for b in lay.bays if b.id == bay).rsplit("_", 1)[0]
    if lay.route("in", edge):
        return edge
    other = edge[:-1] + ("w" if edge.endswith("e") else "e")
    if abs(lot.bay_angle - math.pi / 2) < 1e-9 and other in lay.successors:
        if lay.route("in", other):
            return other
    return None
