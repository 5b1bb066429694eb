"""The recorder: one plain tuple per SUMO step while a run goes on, the summary at its end.

Records are kept as tuples (cheap to append); pandas builds the DataFrames once, in
:mod:`cosim.runs.result`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cosim.drivers.base import Action
from cosim.world.observation import Events, Observation

STEP_COLUMNS = (
    "step",
    "t",
    "x",
    "y",
    "psi",
    "v",
    "steer",
    "accel",
    "steer_actual",
    "mode",
    "blend",
    "reason",
    "mark_index",
    "cross_track_error",
    "nearest_sonar",
    "nearest_wall_sonar",
    "clearance",
    "boundary_clearance",
    "conflict",
    "n_moving",
    "nn_steer",
    "nn_accel",
    "fc_steer",
    "fc_accel",
    "fc_fired",
    "position_error",
    "heading_error",
    "gear",
    "behaviour",
)
TRACK_COLUMNS = ("step", "t", "id", "x", "y", "psi", "speed", "parked", "kind")


class Recorder:
    """Collects the step log and the other cars' tracks (moving cars every step, parked once)."""

    def __init__(self) -> None:
        self.steps: list[tuple] = []
        self.tracks: list[tuple] = []
        self.min_person_clearance: float | None = None  # [m] over the run; None: nobody seen

    def record(self, obs: Observation, action: Action) -> None:
        """One step: what the world showed and what the driver did."""
        s, cmd, r = obs.ego, action.command, action.record
        t = round(obs.t, 6)
        self.steps.append(
            (
                obs.step,
                t,
                s.x,
                s.y,
                s.psi,
                s.v,
                cmd.steer,
                cmd.accel,
                s.steer,
                r.mode,
                r.blend,
                r.reason,
                r.mark_index,
                r.cross_track_error,
                float(obs.sonar_cars.min()),
                float(obs.sonar_walls.min()),
                obs.clearance,
                obs.boundary_clearance,
                r.conflict,
                int(obs.others.moving.sum()),
                r.nn_steer,
                r.nn_accel,
                r.fc_steer,
                r.fc_accel,
                r.fc_fired,
                obs.position_error,
                obs.heading_error,
                action.gear,
                r.behaviour,
            )
        )
        if obs.person_clearance is not None:
            prev = self.min_person_clearance
            self.min_person_clearance = min(
                obs.person_clearance, math.inf if prev is None else prev
            )
        cars = obs.others
        kinds = ("car",) * len(cars) if cars.kinds is None else tuple(cars.kinds.tolist())
        for i, vid in enumerate(cars.ids):
            if not cars.parked[i] or obs.step == 0:
                c = cars.centres[i]
                self.tracks.append(
                    (
                        obs.step,
                        t,
                        vid,
                        c[0],
                        c[1],
                        cars.headings[i],
                        cars.speeds[i],
                        bool(cars.parked[i]),
                        kinds[i],
                    )
                )

    def summary(self, events: Events, dt: float) -> dict[str, Any]:
        """Outcome and the step-log aggregates (the world and the driver add their own keys)."""
        c = {name: i for i, name in enumerate(STEP_COLUMNS)}
        steps = self.steps
        last = steps[-1]
        modes = [row[c["mode"]] for row in steps]
        acting = ["FC" if m != "NN" else "NN" for m in modes]
        switches = sum(1 for a, b in zip(acting, acting[1:], strict=False) if a != b)
        return {
            "outcome": events.outcome or "timeout",
            "collided_with": events.collision,
            "no_path_reason": events.no_path,
            "stalled": events.stalled,
            "steps": len(steps),
            "sim_time_s": round(len(steps) * dt, 6),
            "final_position_error_m": last[c["position_error"]],
            "final_heading_error_rad": last[c["heading_error"]],
            "switches": switches,
            "fc_steps": sum(1 for m in modes if m != "NN"),
            "min_clearance_m": min(row[c["clearance"]] for row in steps),
            "min_boundary_clearance_m": min(row[c["boundary_clearance"]] for row in steps),
            # [m] ego body to the nearest person over the run; None with no person in it
            "min_person_clearance_m": _finite(self.min_person_clearance),
            "conflict_steps": sum(1 for row in steps if row[c["conflict"]]),
            "fc_fallback_steps": sum(1 for row in steps if not row[c["fc_fired"]]),
            **_gear_use(steps, c),
        }


def _finite(value: float | None) -> float | None:
    """``value``, or None where it is None or infinite (JSON has no Infinity)."""
    return None if value is None or not math.isfinite(value) else value


def _gear_use(steps: list[tuple], c: dict[str, int]) -> dict[str, Any]:
    """Gear changes driven (``cusps``) and the distance driven in reverse [m]."""
    gears = [row[c["gear"]] for row in steps]
    cusps = sum(1 for a, b in zip(gears, gears[1:], strict=False) if a != b)
    back = 0.0
    for a, b in zip(steps, steps[1:], strict=False):
        if a[c["v"]] < 0.0 or b[c["v"]] < 0.0:
            back += float(np.hypot(b[c["x"]] - a[c["x"]], b[c["y"]] - a[c["y"]]))
    return {"cusps": cusps, "reverse_length_m": back}
