"""Per-step cost of reading the world from SUMO on a big lot: every car read every step (the
reading before parked cars were kept) side by side with :meth:`SumoAdapter.traffic` (parked cars
read once, moving cars every step), in one run.

Run ``python bench/step_cost.py`` (``--rows``, ``--bays`` per row, ``--fraction`` taken,
``--steps`` per round, ``--rounds``; rounds alternate old and new so both see the same machine
load). The lot is a TOML-style ``[lot]`` of ``rows`` x ``bays`` bays at 90 degrees, its taken
bays a seeded fill, and a few cars driving the aisles. Each round starts SUMO (libsumo, one
simulation per process at a time), warms up until every parked car is parked, then times
``steps`` steps of ``simulationStep`` plus one reading. Printed: milliseconds per step (SUMO's
step and the reading apart, and both), the ratio old / new, and whether both readings gave the
same bits in every step.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from cosim.world.adapter import (  # noqa: E402
    EGO_ID,
    EGO_TYPE,
    IGNORE_EGO,
    STOP_PARKING,
    SUBSCRIBED,
    VAR_ANGLE,
    VAR_POSITION,
    VAR_SPEED,
    VAR_STOPSTATE,
    SumoAdapter,
    Traffic,
)
from sumo_net.build import build, warmup_time  # noqa: E402
from sumo_net.scenario import scenario_from_dict  # noqa: E402


def serpentine(aisles: int) -> list[str]:
    """A route through the aisles in turn (east along even ones, west along odd ones) to ``out``."""
    route = ["in", "a0e"]
    last = (aisles - 1) - (aisles - 1) % 2  # the last eastbound aisle
    for k in range(1, last + 1):
        route += [f"ce{k - 1}n", f"a{k}w"] if k % 2 else [f"cw{k - 1}n", f"a{k}e"]
    route += [f"ce{k}n" for k in range(last, aisles - 1)]
    return route + ["out"]


def big_lot(rows: int, bays: int, fraction: float, seed: int, cars: int) -> dict[str, Any]:
    """A scenario table: ``rows`` x ``bays`` bays, ``fraction`` of them taken (a seeded fill),
    ``cars`` cars driving the aisles one after another."""
    route = serpentine((rows + 1) // 2)
    traffic = [
        {"id": f"t{k}", "route": route, "depart": 1.0 + 3.0 * k, "speed": 3.0} for k in range(cars)
    ]
    return {
        "name": f"lot_{rows}x{bays}",
        "timeout": 600.0,
        "lot": {"rows": rows, "bays_per_row": bays},
        "ego": {"start": "entrance", "goal_bay": "r1b4"},
        "occupancy": {"fraction": fraction, "seed": seed},
        "traffic": traffic,
    }


class EveryCar:
    """The reading that reads every vehicle from its subscription in every step."""

    def __init__(self, adapter: SumoAdapter) -> None:
        self.adapter = adapter
        self.static: dict[str, tuple[float, float]] = {}

    def step(self) -> None:
        self.adapter.api.simulationStep()

    def traffic(self) -> Traffic:
        api = self.adapter.api.vehicle
        ids = tuple(v for v in api.getIDList() if v != EGO_ID)
        n = len(ids)
        centres = np.empty((n, 2))
        headings = np.empty(n)
        speeds = np.empty(n)
        lengths = np.empty(n)
        widths = np.empty(n)
        parked = np.zeros(n, dtype=bool)
        results = api.getAllSubscriptionResults()
        for k, vid in enumerate(ids):
            r = results.get(vid)
            if r is None:
                api.subscribe(vid, SUBSCRIBED)
                for model in IGNORE_EGO:
                    api.setParameter(vid, model, EGO_TYPE)
                self.static[vid] = (api.getLength(vid), api.getWidth(vid))
                r = api.getSubscriptionResults(vid)
            length, width = self.static[vid]
            fx, fy = r[VAR_POSITION]
            psi = math.radians(90.0 - r[VAR_ANGLE])
            centres[k] = fx - 0.5 * length * math.cos(psi), fy - 0.5 * length * math.sin(psi)
            headings[k] = psi
            speeds[k] = r[VAR_SPEED]
            lengths[k] = length
            widths[k] = width
            parked[k] = (r[VAR_STOPSTATE] & STOP_PARKING) == STOP_PARKING
        return Traffic(ids, centres, headings, speeds, lengths, widths, parked)


class KeptParked:
    """The adapter's own reading (parked cars read once)."""

    def __init__(self, adapter: SumoAdapter) -> None:
        self.adapter = adapter

    def step(self) -> None:
        self.adapter.step()

    def traffic(self) -> Traffic:
        return self.adapter.traffic()


def digest(t: Traffic) -> bytes:
    """The bits of one reading."""
    h = hashlib.sha256("\n".join(t.ids).encode())
    for a in (t.centres, t.headings, t.speeds, t.lengths, t.widths, t.parked):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.digest()


def one_round(
    sumocfg: Path, parked: set[str], warm: float, reader: type, steps: int
) -> tuple[float, float, list[bytes], int]:
    """SUMO step and reading time [s] over ``steps`` steps, the digests, the vehicle count."""
    adapter = SumoAdapter(sumocfg)
    adapter.start()
    try:
        adapter.warm_up(parked, warm)
        r = reader(adapter)
        r.traffic()  # first reading (subscriptions made) outside the timing
        t_step = t_read = 0.0
        digests = []
        n = 0
        for _ in range(steps):
            t0 = time.perf_counter()
            r.step()
            t1 = time.perf_counter()
            tr = r.traffic()
            t2 = time.perf_counter()
            t_step += t1 - t0
            t_read += t2 - t1
            digests.append(digest(tr))
            n = len(tr)
        return t_step, t_read, digests, n
    finally:
        adapter.close()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", type=int, default=12)
    ap.add_argument("--bays", type=int, default=60)
    ap.add_argument("--fraction", type=float, default=0.85)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cars", type=int, default=8, help="cars driving the aisles")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    scenario = scenario_from_dict(big_lot(a.rows, a.bays, a.fraction, a.seed, a.cars), "bench")
    parked = {f"parked_{b}" for b in scenario.occupied}
    with tempfile.TemporaryDirectory() as d:
        built = build(scenario, d)
        warm = warmup_time(scenario) + 30.0
        tally = {"every car": [0.0, 0.0], "parked once": [0.0, 0.0]}
        same = True
        n = 0
        for _ in range(a.rounds):
            ref: list[bytes] | None = None
            for name, reader in (("every car", EveryCar), ("parked once", KeptParked)):
                t_step, t_read, digests, n = one_round(
                    built.sumocfg_file, parked, warm, reader, a.steps
                )
                tally[name][0] += t_step
                tally[name][1] += t_read
                if ref is None:
                    ref = digests
                else:
                    same = same and digests == ref
    total = a.rounds * a.steps
    print(
        f"lot {a.rows} x {a.bays} bays, {len(parked)} parked, {n} vehicles at the end; "
        f"{a.rounds} rounds x {a.steps} steps each"
    )
    print("| reading | SUMO step [ms] | reading [ms] | both [ms] |")
    print("|---|---|---|---|")
    per = {}
    for name, (s, r) in tally.items():
        per[name] = (1e3 * s / total, 1e3 * r / total)
        print(f"| {name} | {per[name][0]:.3f} | {per[name][1]:.3f} | {sum(per[name]):.3f} |")
    old, new = per["every car"], per["parked once"]
    print(
        f"ratio old / new: reading {old[1] / new[1]:.1f}x, step + reading "
        f"{sum(old) / sum(new):.2f}x; same bits in every step: {same}"
    )


if __name__ == "__main__":
    main()
