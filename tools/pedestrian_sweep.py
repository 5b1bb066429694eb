"""What the current driver does with people: one JSON line per run.

``python tools/pedestrian_sweep.py e1``: e1 with one person crossing (from r2b2, r2b4, r2b6,
r3b3, r3b5) or stepping out (from r2b2, r2b4, r3b2, r3b5) at t = 22, 25 or 28 s, smooth policy
(27 runs). ``python tools/pedestrian_sweep.py random``: ``random:0-11`` with people drawn by
``draw_pedestrians`` at 300 per hour over the first 60 s, smooth and paper policies.

Per run: the outcome, what was hit, ``min_person_clearance_m``, the min clearance to anything,
the switches, and ``stood_near_person``: whether the ego stood (|v| <= 0.05 m/s, before its last
2 s) while a person was within 6 m of its rear axle (None: no person came that near).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from typing import Any

import numpy as np

from cosim import RunConfig
from cosim.runs.loop import run_scenario
from sumo_net import Scenario, builtin_scenario, draw_pedestrians, random_scenario
from sumo_net.pedestrians import Pedestrian

NEAR = 6.0  # [m] a person this close to the ego's rear axle counts as near


def run(sc: Scenario, policy: str) -> dict[str, Any]:
    raw = run_scenario(sc, RunConfig(seed=0, policy=policy))
    s = raw.summary
    ego = {r[0]: (r[2], r[3], r[5]) for r in raw.steps}
    last = max(ego)
    stood: bool | None = None
    for r in raw.tracks:
        if r[-1] != "person" or r[0] not in ego:
            continue
        x, y, v = ego[r[0]]
        if np.hypot(r[3] - x, r[4] - y) < NEAR:
            stood = bool(stood) or (abs(v) <= 0.05 and r[0] < last - 20)
    return {
        "name": sc.name,
        "policy": policy,
        "outcome": s["outcome"],
        "hit": s["collided_with"],
        "min_person_clearance_m": s["min_person_clearance_m"],
        "min_clearance_m": s["min_clearance_m"],
        "switches": s["switches"],
        "stood_near_person": stood,
        "people": len(sc.pedestrians),
    }


def main(which: str) -> None:
    if which == "e1":
        e1 = builtin_scenario("e1")
        cases = [("crossing", b) for b in ("r2b2", "r2b4", "r2b6", "r3b3", "r3b5")]
        cases += [("step_out", b) for b in ("r2b2", "r2b4", "r3b2", "r3b5")]
        for kind, bay in cases:
            for t0 in (22.0, 25.0, 28.0):
                name = f"e1-{kind}-{bay}-{t0:.0f}"
                people = (Pedestrian("x", kind, t0, bay),)
                sc = dataclasses.replace(e1, name=name, pedestrians=people)
                print(json.dumps(run(sc, "smooth")), flush=True)
        return
    for seed in range(12):
        base = random_scenario(seed)
        assert base.lot is not None
        people = draw_pedestrians(np.random.default_rng(seed), base.lot, 300.0, 60.0, base.occupied)
        sc = dataclasses.replace(base, name=f"random-{seed}-people", pedestrians=people)
        for policy in ("smooth", "paper"):
            print(json.dumps(run(sc, policy)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "e1")
