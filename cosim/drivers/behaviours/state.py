"""The state the behaviours share: one typed object the driver builds at ``reset`` and hands to
every behaviour, monitor and route operation.

What one behaviour alone needs lives in that behaviour (the wait's clock, the pose to make room
at); what several read or write lives here: the controllers, the plan, the car's progress along
the route, the last action, the counts the run summary reports and the ids of the cars the
monitors see.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from control import Command, FuzzyAvoider, Supervisor, VehicleParams
from control.pursuit import MarkTracker
from cosim.config import RunConfig
from cosim.drivers.base import Action
from cosim.drivers.plan import Plan
from cosim.drivers.refresh import FieldRefresher
from cosim.world.observation import Context, OtherCars
from planner import CarShape, Field, FootprintChecker


@dataclass
class MarkClearance:
    """Per mark of one route: the clearance [m] of the car's rectangle to the plan's true
    obstacles, and the arc length [m] along the marks (see
    :func:`cosim.drivers.behaviours.drive.mark_clearance`)."""

    route: object = None  # the route these are for
    checker: FootprintChecker | None = None
    clear: np.ndarray = field(default_factory=lambda: np.zeros(0))
    arc: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class DriverState:
    """What the behaviours share (see the module docstring)."""

    config: RunConfig
    context: Context
    params: VehicleParams
    beam_angles: np.ndarray
    tracker: MarkTracker
    avoider: FuzzyAvoider
    supervisor: Supervisor
    plan: Plan
    base_field: Field  # the field of the parked cars alone (policy replan refreshes from it)
    refresher: FieldRefresher | None
    walls: np.ndarray  # the lot's wall segments, those of the stopping check
    car: CarShape  # the car's body for the stopping check
    timers: dict[str, float] = field(
        default_factory=lambda: {"planner": 0.0, "controllers": 0.0}
    )  # [s]
    progress: int = 0  # the route pose the ego has reached
    action: Action = field(default_factory=lambda: Action(Command(0.0, 0.0)))  # the last action
    give_up: str | None = None  # why no drivable route is left (the run ends as no_path)
    corrections: int = 0  # new routes from a standstill
    make_ways: int = 0  # manoeuvres that made room for a car waiting for the ego
    room_for: frozenset[str] = frozenset()  # the cars the last such manoeuvre makes room for
    planned_around: frozenset[str] = frozenset()  # standing cars the route avoids
    blockers: frozenset[str] = frozenset()  # ids of the cars across the route ahead
    # ids of the road users (cars, people) the ego had to avoid over the run: across the route
    # ahead, or predicted onto the path ahead (the summary's ``users_avoided``)
    avoided: dict[str, str] = field(default_factory=dict)  # id -> kind ("car" | "person")
    block_seen: float = -math.inf  # [s] when the route was last seen blocked
    still_since: float | None = None  # [s] standing still (the standstill watch) since
    rejoined: float = -math.inf  # [s] when the route was last joined again after avoiding
    guarded: object = None  # the route the stopping check stopped the car on
    clearance: MarkClearance = field(default_factory=MarkClearance)

    @contextmanager
    def planning(self) -> Iterator[None]:
        """Count the time spent inside as planner time, not controller time (the driver counts
        the whole step as controller time)."""
        t_p = time.perf_counter()
        try:
            yield
        finally:
            spent = time.perf_counter() - t_p
            self.timers["planner"] += spent
            self.timers["controllers"] -= spent

    def note_avoided(self, cars: OtherCars, which: np.ndarray) -> None:
        """Add the road users ``which`` (indices or bool (n,) into ``cars``) to
        :attr:`avoided`, with their kinds."""
        kinds = np.full(len(cars), "car", dtype=object) if cars.kinds is None else cars.kinds
        ids = np.asarray(cars.ids, dtype=object)
        self.avoided.update(zip(ids[which].tolist(), kinds[which].tolist(), strict=True))

    def new_route(self) -> None:
        """The tracker drives a new route from its start."""
        self.progress = 0
        self.tracker.reset()
