"""The world's road users round the ego: cars pulling out, cars arriving, traffic yielding to
the ego, and the book of who waits for whom.

One :class:`RoadUsers` per run. Within a step the world calls it twice: before ``simulationStep``
(:meth:`RoadUsers.yield_to`: hold or release the SUMO-driven cars for the ego's new footprint)
and after it (:meth:`RoadUsers.update`: advance the scripted pull-outs and arrivals), then reads
SUMO with :meth:`RoadUsers.hidden` skipped and :meth:`RoadUsers.add_parked` added.

Right of way (only where the scenario sets ``release_held_after``, T): a car held for the ego for
T seconds of the ego standing still is granted the right of way. From then on it is held only
while the ego's body itself is in its path (its body and next ``GRANT_REACH`` metres, widened by
``GRANT_WIDEN``), not the longer and wider corridor with the time gap. So a wait where the ego
stands for a held car that stands for it ends: the car drives past once the ego's body is out of
its way (``tests/cosim/test_arrivals.py::test_a_mutual_wait_with_a_held_car_ends``). A car that
already drives the aisle goes before one that pulls out or arrives (:class:`Arrival` waits for
moving cars; a pull-out waits for the ego only, as it always has).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cosim.config import RunConfig
from cosim.errors import SimulationError
from cosim.world.adapter import SumoAdapter, Traffic, rectangles
from cosim.world.arrivals import Arrival
from cosim.world.geometry import overlaps_compiled
from cosim.world.observation import OtherCars
from cosim.world.pullout import PullOut
from cosim.world.traffic import Yielding, blocked_cars, corridor
from sumo_net import LotGeometry, Scenario
from sumo_net.arrivals import arrival_edge

GRANT_REACH = 8.0  # [m] of its path a car with the right of way keeps clear of the ego's body
GRANT_WIDEN = 0.2  # [m] wider than the car, that path
GRANT_FORGET = 15.0  # [m] from the ego's body centre: a car this far has passed, its grant ends


@dataclass
class WaitBook:
    """Who waits for the ego and since when, and the run's totals."""

    since: dict[str, float] = field(default_factory=dict)  # id -> run time [s] it began to wait
    waits: int = 0  # wait episodes begun (a car that waits twice counts twice)
    wait_time: float = 0.0  # [s] summed over cars
    grants: int = 0  # right of way granted to held cars (mutual waits resolved)

    def update(self, waiting: set[str], t: float, dt: float) -> None:
        """The cars ``waiting`` at run time ``t`` [s], one step ``dt`` [s] long."""
        for vid in waiting - set(self.since):
            self.since[vid] = t
            self.waits += 1
        self.since = {vid: s for vid, s in self.since.items() if vid in waiting}
        self.wait_time += dt * len(waiting)


class RoadUsers:
    """The pull-outs, arrivals and yielding of one run (see the module docstring)."""

    def __init__(
        self, scenario: Scenario, geometry: LotGeometry, body: tuple[float, float]
    ) -> None:
        self.pullouts = [PullOut(car, geometry, *body) for car in scenario.leaving]
        self.arrivals = [
            Arrival(car, geometry, arrival_route(scenario, car.bay), body)
            for car in scenario.arriving
        ]
        self.yielding = Yielding()
        self.book = WaitBook()
        self.release_after = scenario.release_held_after  # [s] or None
        self.goal_bay = scenario.goal_bay
        self._held_still: dict[str, float] = {}  # id -> [s] held while the ego stood still
        self._granted: set[str] = set()
        self._for_arrivals: set[str] = set()  # cars held for a car turning into its bay

    def scripted(self) -> frozenset[str]:
        """Ids of the cars the world moves itself now (Yielding leaves them alone)."""
        return frozenset(
            [p.twin_id for p in self.pullouts if p.phase != "driving"]
            + [a.id for a in self.arrivals if a.scripted]
        )

    def yield_to(
        self, sim: SumoAdapter, cars: OtherCars, ego_rect: np.ndarray, config: RunConfig
    ) -> None:
        """Hold and release the SUMO-driven cars for the ego's new footprint (4, 2)."""
        scripted = self.scripted()
        if self.release_after is None:
            self.yielding.update(sim, cars, ego_rect, config, scripted)
        else:
            free = self._free_to_go(cars, sim, scripted)
            self.yielding.update(sim, cars, ego_rect, config, scripted, free)
        if self.arrivals:
            self._hold_for_arrivals(sim, cars, config, scripted)

    def _hold_for_arrivals(
        self, sim: SumoAdapter, cars: OtherCars, config: RunConfig, scripted: frozenset[str]
    ) -> None:
        """Hold the SUMO-driven cars whose corridor the body of a car turning into its bay
        blocks (SUMO's cars see it only while its front is mapped onto their lane), as they are
        held for the ego; let go those it no longer blocks and the ego does not hold."""
        held: set[str] = set()
        for a in self.arrivals:
            if a.scripted:
                centre, heading = a.pose()
                body = rectangles(
                    centre[None], np.array([heading]), np.array([a.length]), np.array([a.width])
                )[0]
                held |= blocked_cars(cars, body, config, sim.path_ahead, self._for_arrivals)
        held -= scripted
        for vid in held - self.yielding.held:  # again each step: Yielding may have let it go
            sim.hold(vid, True)
        for vid in self._for_arrivals - held - self.yielding.held:
            if vid in cars.ids:
                sim.hold(vid, False)
        self._for_arrivals = held

    def _free_to_go(
        self, cars: OtherCars, sim: SumoAdapter, scripted: frozenset[str]
    ) -> Callable[[np.ndarray], set[str]]:
        """For the granted cars SUMO drives: the function that says which of them the ego's body
        is not in the way of (they drive on). A car the world moves itself, or one that has
        parked and left SUMO (an arrival), has no way ahead in SUMO and is left out."""
        gone = {a.id for a in self.arrivals if a.phase == "parked"}
        granted = (self._granted & set(cars.ids)) - scripted - gone
        index = {vid: i for i, vid in enumerate(cars.ids)}

        def clear(ego_rect: np.ndarray) -> set[str]:
            out = set()
            for vid in granted:
                way = corridor(cars, index[vid], GRANT_REACH, sim.path_ahead, GRANT_WIDEN)
                if not overlaps_compiled(ego_rect, way).any():
                    out.add(vid)
            return out

        return clear

    def grant(self, cars: OtherCars, ego_rect: np.ndarray, ego_still: bool, dt: float) -> None:
        """Count the time [s] each held car has waited while the ego stood still (``dt`` per
        step); grant the right of way past ``release_after``. A grant ends once the car is
        GRANT_FORGET metres from the ego's body centre, or gone."""
        if self.release_after is None:
            return
        centre = ego_rect.mean(axis=0)
        index = {vid: i for i, vid in enumerate(cars.ids)}
        self._granted = {
            vid
            for vid in self._granted
            if vid in index
            and float(np.linalg.norm(cars.centres[index[vid]] - centre)) < GRANT_FORGET
        }
        self._held_still = {
            vid: self._held_still.get(vid, 0.0) + (dt if ego_still else 0.0)
            for vid in self.yielding.held - self._granted
        }
        for vid, waited in self._held_still.items():
            if waited >= self.release_after:
                self._granted.add(vid)
                self.book.grants += 1

    def update(
        self, sim: SumoAdapter, t: float, ego_rect: np.ndarray, cars: OtherCars | None
    ) -> None:
        """Advance the pull-outs and arrivals by one SUMO step at run time ``t`` [s]
        (``cars``: the cars of the step before, whose moving bodies an arrival gives way to)."""
        for po in self.pullouts:
            po.update(sim, t, ego_rect)
        if not self.arrivals:
            return
        for a in self.arrivals:
            if cars is None:
                moving = np.zeros((0, 4, 2))
            else:  # the others' bodies: its own is always in its strip
                mask = cars.moving & (np.asarray(cars.ids, dtype=object) != a.id)
                moving = cars.rects[mask]
            a.update(sim, t, ego_rect, moving)

    def hidden(self) -> set[str]:
        """Ids SUMO lists but that are not where SUMO shows them in this step."""
        return {p.twin_id for p in self.pullouts if p.hidden} | {
            a.id for a in self.arrivals if a.hidden
        }

    def add_parked(self, traffic: Traffic) -> Traffic:
        """``traffic`` with the arrivals that have parked (no longer in SUMO) added as parked
        cars."""
        parked = [a for a in self.arrivals if a.parked_body is not None]
        if not parked:
            return traffic
        centres = np.array([a.parked_body[0] for a in parked if a.parked_body is not None])
        headings = np.array([a.parked_body[1] for a in parked if a.parked_body is not None])
        n = len(parked)
        return Traffic(
            ids=(*traffic.ids, *(a.id for a in parked)),
            centres=np.concatenate([traffic.centres, centres]),
            headings=np.concatenate([traffic.headings, headings]),
            speeds=np.concatenate([traffic.speeds, np.zeros(n)]),
            lengths=np.concatenate([traffic.lengths, [a.length for a in parked]]),
            widths=np.concatenate([traffic.widths, [a.width for a in parked]]),
            parked=np.concatenate([traffic.parked, np.ones(n, dtype=bool)]),
        )

    def waiting_for_ego(self) -> dict[str, np.ndarray]:
        """The cars waiting for the ego and the way each will move (see Observation)."""
        out = dict(self.yielding.keep_out)
        for po in self.pullouts:
            if po.waiting:
                out[po.twin_id] = po.keep_out()
        for a in self.arrivals:
            if a.waiting:
                out[a.id] = a.keep_out()
        return out

    def goal_taken(self) -> str | None:
        """Id of an arrival that has begun to park in the ego's goal bay, if any."""
        for a in self.arrivals:
            if a.car.bay == self.goal_bay and a.started:
                return a.id
        return None

    def summary(self) -> dict[str, float | int]:
        """The run's waits of world cars for the ego (count, total time [s]) and the mutual
        waits the right-of-way rule ended."""
        return {
            "waits": self.book.waits,
            "wait_time_s": round(self.book.wait_time, 6),
            "deadlocks_resolved": self.book.grants,
        }


def arrival_route(scenario: Scenario, bay: str) -> tuple[str, ...]:
    """The edges from the access road ``in`` to the aisle lane an arrival for ``bay`` drives to
    (:func:`sumo_net.arrivals.arrival_edge`; the scenario checks there is one)."""
    lot = scenario.lot
    edge = None if lot is None else arrival_edge(lot, bay)
    if lot is None or edge is None:
        raise SimulationError(f"arriving car for bay {bay!r}: no aisle lane reaches the bay")
    return lot.layout.route("in", edge)
