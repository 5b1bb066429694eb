"""Random car-park scenarios for batch tests (``random:SEED``), start and goal connected."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from sumo_net.errors import ScenarioError
from sumo_net.geometry import LotGeometry, analytic_geometry, occupancy_mask, parked_footprints
from sumo_net.lot import EGO_WIDTH, LotSpec, Pose
from sumo_net.scenario import LeavingCar, Scenario, TrafficCar

SAFETY_MARGIN = 0.1  # [m] added to the ego half-width when checking solvability
CHECK_RESOLUTION = 0.1  # [m] grid used for the solvability check
MAX_ATTEMPTS = 60
MIN_OCCUPANCY = 0.30  # fraction of the other bays with a parked car, drawn uniformly
MAX_OCCUPANCY = 0.95


def connected(
    geometry: LotGeometry,
    occupied: tuple[str, ...] | list[str],
    start: tuple[float, float],
    goal: tuple[float, float],
    inflation: float = EGO_WIDTH / 2 + SAFETY_MARGIN,
    resolution: float = CHECK_RESOLUTION,
) -> bool:
    """True if ``start`` and ``goal`` lie in one free component of the inflated grid."""
    obstacles = parked_footprints(geometry, occupied) if occupied else None
    occ, origin = occupancy_mask(geometry, resolution, obstacles, inflation)
    labels, _ = ndimage.label(~occ)
    cells = []
    for x, y in (start, goal):
        i = int(math.floor((x - origin[0]) / resolution))
        j = int(math.floor((y - origin[1]) / resolution))
        if not (0 <= j < occ.shape[0] and 0 <= i < occ.shape[1]) or occ[j, i]:
            return False
        cells.append(labels[j, i])
    return bool(cells[0] == cells[1])


def is_solvable(scenario: Scenario, geometry: LotGeometry | None = None) -> bool:
    """Start and the goal bay's parked pose connected in the grid inflated by the ego's
    half-width plus SAFETY_MARGIN. Whether the car can turn into the bay (forward, reversing or
    in several moves) is the manoeuvre planner's question, not the generator's."""
    if scenario.lot is None or scenario.goal_bay is None:
        raise ScenarioError(
            f"is_solvable checks a goal bay in a generated lot, not {scenario.name!r}"
        )
    geom = geometry if geometry is not None else analytic_geometry(scenario.lot)
    goal = geom.bay(scenario.goal_bay).parked_pose()
    start = (scenario.ego_start.x, scenario.ego_start.y)
    return connected(geom, scenario.occupied, start, (goal.x, goal.y))


def _lot(rng: np.random.Generator) -> LotSpec:
    angle = float(rng.choice([90.0, 60.0, 45.0], p=[0.5, 0.25, 0.25]))
    return LotSpec(
        rows=int(rng.integers(2, 7)),
        bays_per_row=int(rng.integers(6, 19)),
        bay_width=round(float(rng.uniform(2.4, 2.8)), 2),
        bay_length=round(float(rng.uniform(4.9, 5.5)), 2),
        aisle_width=round(float(rng.uniform(6.0, 7.5)), 2),
        bay_angle=math.radians(angle),
        entrance=str(rng.choice(["west", "east"])),
        exit=str(rng.choice(["west", "east"])),
    )


MIN_START_DISTANCE = 15.0  # [m] an aisle start at least this far before the goal bay's entry


def _aisle_start(lot: LotSpec, goal: str, rng: np.random.Generator) -> Pose | None:
    """A start on the goal's aisle, heading towards the bay and at least MIN_START_DISTANCE
    before its entry, from where a forward-only car can swing in (angled bays lean the way it
    drives); None where the aisle leaves no room for one."""
    lay = lot.layout
    bay = analytic_geometry(lot).bay(goal)
    headings = [psi for psi in (0.0, math.pi) if math.cos(bay.heading - psi) >= -1e-9]
    psi = headings[int(rng.integers(0, len(headings)))]
    lo, hi = lay.x_west + lot.aisle_width, lay.x_east - lot.aisle_width
    if psi == 0.0:
        hi = min(hi, float(bay.entry[0]) - MIN_START_DISTANCE)
    else:
        lo = max(lo, float(bay.entry[0]) + MIN_START_DISTANCE)
    if hi <= lo:
        return None
    return Pose(round(float(rng.uniform(lo, hi)), 2), round(lay.aisle_y[bay.aisle], 3), psi)


def _draw(seed: int, rng: np.random.Generator) -> Scenario:
    lot = _lot(rng)
    lay = lot.layout
    ids = lot.bay_ids
    goal = str(ids[int(rng.integers(0, len(ids)))])
    start = (None if rng.random() < 0.6 else _aisle_start(lot, goal, rng)) or lay.entrance_pose
    frac = float(rng.uniform(MIN_OCCUPANCY, MAX_OCCUPANCY))
    cands = [b for b in ids if b != goal]
    n = int(round(frac * len(cands)))
    picked = set(rng.choice(len(cands), size=n, replace=False).tolist())
    occupied = [b for i, b in enumerate(cands) if i in picked]  # as drawn: neighbours too
    geom = analytic_geometry(lot)
    g = geom.bay(goal)
    traffic = []
    for t in range(int(rng.integers(0, 4))):
        k = int(rng.integers(0, lot.n_aisles))
        via = f"a{k}{'e' if rng.random() < 0.5 else 'w'}"
        r1, r2 = lay.route("in", via), lay.route(via, "out")
        if r1 and r2:
            traffic.append(
                TrafficCar(
                    id=str(t),
                    route=r1 + r2[1:],
                    depart=round(float(rng.uniform(8.0, 40.0)), 1),  # not onto the ego
                    speed=round(float(rng.uniform(1.5, 4.0)), 2),
                )
            )
    leaving = []
    movable = [
        b for b in occupied if geom.bay(b).row != g.row or abs(geom.bay(b).index - g.index) > 1
    ]
    for b in rng.permutation(movable)[: int(rng.integers(0, 3))].tolist():
        bay = geom.bay(b)
        first = bay.lane.rsplit("_", 1)[0]
        route = lay.route(first, "out")
        if route:
            leaving.append(LeavingCar(b, round(float(rng.uniform(0.0, 40.0)), 1), route))
    return Scenario(
        name=f"random_{seed}",
        lot=lot,
        ego_start=start,
        goal_bay=goal,
        occupied=tuple(occupied),
        traffic=tuple(traffic),
        leaving=tuple(leaving),
        timeout=180.0,
        source=f"random:{seed}",
    )


def random_scenario(seed: int) -> Scenario:
    """A varied scenario (layout, bay angle, occupancy, start, goal, traffic) from ``seed``.

    Occupancy is drawn as it falls (30-95 % of the other bays, the goal's neighbours as likely
    as any), so a goal between two parked cars is common, as in real car parks. The only check
    is connectivity: start and goal connected in the occupancy grid inflated by the ego
    half-width plus 0.1 m (:func:`is_solvable`); draws that fail are redrawn from the same
    generator.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ScenarioError(f"random scenario seed = {seed!r}; allowed an integer >= 0")
    rng = np.random.default_rng(int(seed))
    for _ in range(MAX_ATTEMPTS):
        try:
            scenario = _draw(int(seed), rng)
        except ScenarioError:
            continue
        if is_solvable(scenario):
            return scenario
    raise ScenarioError(f"random:{seed}: no solvable scenario in {MAX_ATTEMPTS} draws (a bug)")
