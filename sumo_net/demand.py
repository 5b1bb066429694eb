"""Demand, not lists: road users drawn from rates per hour, and the rush-hour lots ``busy:SEED``.

:func:`apply_demand` turns a :class:`Demand` into ``[[arriving]]``, ``[[leaving]]`` and
``[[traffic]]`` entries by seeded Poisson draws (one ``numpy.random.Generator`` from
``Demand.seed``, used in a fixed order: arrivals, departures, cars driving through, then the
pedestrians' hook). :func:`busy_scenario` is ``random:SEED`` as it is drawn, with a rush hour added
from a second generator, so ``random:SEED`` itself draws exactly what it always drew.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from sumo_net.arrivals import ArrivingCar, Demand, arrival_edge
from sumo_net.errors import ScenarioError
from sumo_net.geometry import LotGeometry, analytic_geometry
from sumo_net.lot import LotSpec
from sumo_net.pedestrians import draw_pedestrians as draw_walkers
from sumo_net.random_gen import random_scenario
from sumo_net.scenario import LeavingCar, Scenario, TrafficCar

#: the pedestrians' hook: (scenario so far, demand, generator) -> the scenario with its people
#: added. ``Demand.pedestrians`` [1/h] is its rate; None: no one walks.
PedestrianDraw = Callable[[Scenario, Demand, np.random.Generator], Scenario]

ARRIVAL_SPEED = (1.5, 3.5)  # [m/s] range an arriving car's aisle speed is drawn from
THROUGH_SPEED = (1.5, 4.0)  # [m/s] the same for a car driving through (as random:SEED draws)
REVERSE_SHARE = 0.3  # share of arrivals that back into a perpendicular bay
SECONDS_PER_HOUR = 3600.0  # [s/h]

# busy:SEED: the rush hour drawn on top of random:SEED
BUSY_MOVEMENTS = (200.0, 600.0)  # [1/h] per 100 bays: arrivals + departures + through
BUSY_SHARES = (0.45, 0.30, 0.25)  # of the movements: arrivals, departures, through
BUSY_PEDESTRIANS = (100.0, 300.0)  # [1/h] people on foot (for the pedestrians' hook)
BUSY_HORIZON = 90.0  # [s] demand is drawn over the first 90 s of a run
BUSY_START = 5.0  # [s] and not before 5 s (the ego is leaving the entrance)
BUSY_RELEASE = 6.0  # [s] yielding.release_after of a busy lot
BUSY_STREAM = 0xB5  # second entry of the busy generator's seed: [seed, BUSY_STREAM]


def event_times(rate: float, demand: Demand, rng: np.random.Generator) -> list[float]:
    """Times [s] of a Poisson process of ``rate`` [1/h] over ``[demand.start, demand.horizon]``,
    sorted, rounded to 0.1 s."""
    span = demand.horizon - demand.start
    n = int(rng.poisson(rate * span / SECONDS_PER_HOUR))
    return sorted(round(float(t), 1) for t in rng.uniform(demand.start, demand.horizon, n))


def _goal_neighbours(scenario: Scenario, geom: LotGeometry) -> set[str]:
    if scenario.goal_bay is None:
        return set()
    g = geom.bay(scenario.goal_bay)
    return {b.id for b in geom.bays if b.row == g.row and abs(b.index - g.index) == 1}


def _arrivals(
    scenario: Scenario, lot: LotSpec, demand: Demand, geom: LotGeometry, rng: np.random.Generator
) -> list[ArrivingCar]:
    taken = {*scenario.occupied, *(a.bay for a in scenario.arriving)}
    banned = {scenario.goal_bay} | (
        set() if demand.goal_neighbours else _goal_neighbours(scenario, geom)
    )
    free = [
        b
        for b in lot.bay_ids
        if b not in taken and b not in banned and arrival_edge(lot, b) is not None
    ]
    times = event_times(demand.arrivals, demand, rng)
    bays = [free[i] for i in rng.permutation(len(free))[: len(times)].tolist()]
    square = abs(lot.bay_angle - np.pi / 2) < 1e-9
    out = []
    for t, bay in zip(times, bays, strict=False):
        speed = round(float(rng.uniform(*ARRIVAL_SPEED)), 2)
        back = square and bool(rng.random() < REVERSE_SHARE)
        out.append(ArrivingCar(bay, t, speed, "reverse" if back else "forward"))
    return out


def _departures(
    scenario: Scenario,
    lot: LotSpec,
    demand: Demand,
    geom: LotGeometry,
    rng: np.random.Generator,
    arriving: list[ArrivingCar],
) -> list[LeavingCar]:
    leaving = {lv.bay for lv in scenario.leaving} | {a.bay for a in arriving}
    banned = set() if demand.goal_neighbours else _goal_neighbours(scenario, geom)
    parked = [b for b in scenario.occupied if b not in leaving and b not in banned]
    times = event_times(demand.departures, demand, rng)
    bays = [parked[i] for i in rng.permutation(len(parked))[: len(times)].tolist()]
    out = []
    for t, bay in zip(times, bays, strict=False):
        route = lot.layout.route(geom.bay(bay).lane.rsplit("_", 1)[0], "out")
        if route:
            out.append(LeavingCar(bay, t, route))
    return out


def _through(
    scenario: Scenario, lot: LotSpec, demand: Demand, rng: np.random.Generator
) -> list[TrafficCar]:
    lay = lot.layout
    used = {c.id for c in scenario.traffic}
    out = []
    for n, t in enumerate(event_times(demand.through, demand, rng)):
        k = int(rng.integers(0, lot.n_aisles))
        via = f"a{k}{'e' if rng.random() < 0.5 else 'w'}"
        speed = round(float(rng.uniform(*THROUGH_SPEED)), 2)
        r1, r2 = lay.route("in", via), lay.route(via, "out")
        car_id = f"d{n}"
        if r1 and r2 and car_id not in used:
            out.append(TrafficCar(car_id, r1 + r2[1:], t, speed))
    return out


def people_from_demand(scenario: Scenario, demand: Demand, rng: np.random.Generator) -> Scenario:
    """``scenario`` with ``demand.pedestrians`` people per hour on foot added, starting over
    ``[demand.start, demand.horizon)`` s (:func:`sumo_net.pedestrians.draw_pedestrians`: walkers
    to the exit and back, crossings, people stepping out from between parked cars or standing by
    one, at the bays taken at the start)."""
    if scenario.lot is None:
        return scenario
    drawn = draw_walkers(
        rng,
        scenario.lot,
        demand.pedestrians,
        demand.horizon - demand.start,
        scenario.occupied,
        prefix="dp",
    )
    shifted = tuple(dataclasses.replace(p, start=round(p.start + demand.start, 3)) for p in drawn)
    return dataclasses.replace(scenario, pedestrians=(*scenario.pedestrians, *shifted))


def apply_demand(
    scenario: Scenario,
    demand: Demand,
    draw_pedestrians: PedestrianDraw | None = people_from_demand,
) -> Scenario:
    """``scenario`` with the road users ``demand`` draws added to those it lists.

    Arrivals park in bays free at the start (never the goal bay; its two neighbours only where
    ``demand.goal_neighbours``), departures leave from parked cars that do not leave already,
    cars driving through take the routes ``random:SEED`` gives them. ``draw_pedestrians`` (the
    pedestrians' hook, see :data:`PedestrianDraw`) is called last, with the same generator.
    """
    if not isinstance(demand, Demand):
        raise ScenarioError(f"demand = {demand!r} is not a Demand")
    lot = scenario.lot
    if lot is None:
        raise ScenarioError(
            "[demand] draws bays and aisle routes of a generated [lot]; a free area has none: "
            "remove [demand] or give a [lot]"
        )
    rng = np.random.default_rng(demand.seed)
    geom = analytic_geometry(lot)
    arriving = _arrivals(scenario, lot, demand, geom, rng)
    leaving = _departures(scenario, lot, demand, geom, rng, arriving)
    through = _through(scenario, lot, demand, rng)
    out = dataclasses.replace(
        scenario,
        arriving=(*scenario.arriving, *arriving),
        leaving=(*scenario.leaving, *leaving),
        traffic=(*scenario.traffic, *through),
    )
    if draw_pedestrians is not None and demand.pedestrians > 0:
        out = draw_pedestrians(out, demand, rng)
    return out


def busy_demand(seed: int, n_bays: int) -> Demand:
    """The rush hour of ``busy:SEED`` on a lot of ``n_bays`` bays: 200-600 movements per hour
    per 100 bays (arrivals, departures, cars driving through in BUSY_SHARES), 100-300 people on
    foot per hour, drawn from the generator ``[seed, BUSY_STREAM]``."""
    rng = np.random.default_rng([int(seed), BUSY_STREAM])
    movements = float(rng.uniform(*BUSY_MOVEMENTS)) * n_bays / 100.0
    people = float(rng.uniform(*BUSY_PEDESTRIANS))
    a, d, t = (round(movements * share, 1) for share in BUSY_SHARES)
    return Demand(
        arrivals=a,
        departures=d,
        through=t,
        pedestrians=round(people, 1),
        horizon=BUSY_HORIZON,
        start=BUSY_START,
        seed=int(rng.integers(0, 2**31)),
        goal_neighbours=True,
    )


def busy_scenario(
    seed: int, draw_pedestrians: PedestrianDraw | None = people_from_demand
) -> Scenario:
    """``random:SEED``'s lot, occupancy, start, goal and traffic, with a rush hour on top
    (:func:`busy_demand`) and the right-of-way rule on (``yielding.release_after`` =
    BUSY_RELEASE)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ScenarioError(f"busy scenario seed = {seed!r}; allowed an integer >= 0")
    base = random_scenario(int(seed))
    if base.lot is None:  # random:SEED always draws a lot
        raise ScenarioError(f"random:{seed} has no lot to put a rush hour in (a bug)")
    demand = busy_demand(int(seed), base.lot.n_bays)
    busy = dataclasses.replace(
        base, name=f"busy_{seed}", source=f"busy:{seed}", release_held_after=BUSY_RELEASE
    )
    return apply_demand(busy, demand, draw_pedestrians)
