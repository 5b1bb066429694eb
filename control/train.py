"""Training of the NN tracker by imitation of pure pursuit with DAgger, and held-out evaluation.

Random car-park-like paths (straight aisle runs, 90 degree turns of radius >= 4 m, sometimes a
sharp corner the car has to round, a final 45/60/90 degree turn into a bay and a short straight
into it) are turned into orientation marks every 2 m. Each round adds such paths as marks with
gears (all forward: tracked as a manoeuvre, see :mod:`control.pursuit`), reverse segments (such
paths driven backwards, and short manoeuvre pieces at 0.5 m marks: straights, arcs at the minimum
turning radius, S-curves) and short forward manoeuvre pieces that start at the car, as after a
cusp; reverse is learned in the travel frame with the ``gear`` feature (see
:mod:`control.pursuit`). Round 0 rolls the expert out (with action
noise, labels without it); every later round rolls the current network out (mixed with the expert
with probability ``beta ** round``), labels the visited states with the expert and retrains on the
aggregate (DAgger). The loss is the mean squared error of the normalised turning angle and
acceleration, minimised by back-propagation (Adam).

``python -m control.train --seed N --out FILE`` writes ``FILE`` (torch ``state_dict``) and
``FILE`` with suffix ``.json`` (architecture, configs, losses, held-out metrics).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.errors import ControlError
from control.nn import FEATURE_NAMES, NNTracker, features
from control.pursuit import (
    APPROACH,
    MarkTracker,
    PathBatch,
    PurePursuit,
    TrackerConfig,
    expert_command,
    split_segments,
    to_travel_frame,
    track_state,
    wrap_angle,
)
from control.types import VehicleParams, VehicleState
from control.vehicle import step_arrays, step_vehicle

__all__ = [
    "EvalResult",
    "TrainConfig",
    "TrainResult",
    "evaluate",
    "backin_marks",
    "cusp_set",
    "heldout_set",
    "main",
    "manoeuvre_marks",
    "random_marks",
    "reverse_set",
    "short_marks",
    "train",
]

FloatArray = NDArray[np.float64]


# --- random paths ------------------------------------------------------------------------------
def random_marks(
    rng: np.random.Generator, spacing: float = 2.0, sharp_prob: float = 0.15, jitter: float = 0.0
) -> FloatArray:
    """One random car-park path as orientation marks ``(m, 3)`` every ``spacing`` [m].

    0-2 intermediate turns (90 degrees, sometimes 30-90; radius 4-8 m, or with ``sharp_prob`` a
    0.5-2.5 m corner sharper than the car can turn), then a final turn of 90/60/45 degrees of
    radius 4-6 m into a bay and a 1-3 m straight into it; final heading = bay axis.
    ``jitter`` [m] adds Gaussian noise to the mark positions (a grid path is not smooth).
    """
    pieces: list[tuple[float, float]] = []  # (length [m], curvature [1/m])
    for _ in range(int(rng.integers(0, 3))):
        pieces.append((float(rng.uniform(3.0, 15.0)), 0.0))
        angle = math.pi / 2 if rng.random() < 0.8 else float(rng.uniform(math.pi / 6, math.pi / 2))
        sharp = rng.random() < sharp_prob
        radius = float(rng.uniform(0.5, 2.5) if sharp else rng.uniform(4.0, 8.0))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        pieces.append((angle * radius, sign / radius))
    pieces.append((float(rng.uniform(2.0, 12.0)), 0.0))
    bay_turn = float(rng.choice([math.pi / 2, math.pi / 2, math.pi / 3, math.pi / 4]))
    radius = float(rng.uniform(4.0, 6.0))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    pieces.append((bay_turn * radius, sign / radius))
    pieces.append((float(rng.uniform(1.0, 3.0)), 0.0))

    ds = 0.02  # [m] integration step of the dense path
    kappa = np.concatenate([np.full(max(1, round(length / ds)), k) for length, k in pieces])
    psi0 = float(rng.uniform(-math.pi, math.pi))
    psi = psi0 + np.concatenate([[0.0], np.cumsum(kappa * ds)])
    mid = 0.5 * (psi[1:] + psi[:-1])
    x = np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))]) + rng.uniform(-20, 20)
    y = np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))]) + rng.uniform(-20, 20)
    total = ds * len(kappa)
    # like planner.orientation_marks: marks at spacing, 2 spacing, ... (none closer than
    # spacing / 2 to the end) and one at the end; the path itself starts at the car
    s_marks = np.arange(spacing, total - 0.5 * spacing, spacing)
    s_marks = np.append(s_marks, total)
    i = np.minimum(np.round(s_marks / ds).astype(int), len(psi) - 1)
    marks = np.stack([x[i], y[i], wrap_angle(psi[i])], axis=1)
    if jitter > 0:
        marks[:, :2] += rng.normal(0.0, jitter, (len(marks), 2))
    return marks


def random_start(rng: np.random.Generator, marks: FloatArray, spacing: float = 2.0) -> VehicleState:
    """Start 0.25-1.75 spacings behind the first mark (the planner's path starts at the car,
    its first mark is one spacing ahead), lateral offset up to 0.4 m, heading error up to
    0.3 rad, standing."""
    x0, y0, h0 = marks[0]
    back = float(rng.uniform(0.25 * spacing, 1.75 * spacing))
    lat = float(rng.uniform(-0.4, 0.4))
    c, s = math.cos(h0), math.sin(h0)
    return VehicleState(
        x=float(x0 - back * c - lat * s),
        y=float(y0 - back * s + lat * c),
        psi=float(wrap_angle(h0 + rng.uniform(-0.3, 0.3))),
        v=0.0,
        steer=0.0,
    )


def heldout_set(
    seed: int, n: int, sharp_prob: float = 0.0
) -> tuple[list[FloatArray], list[VehicleState]]:
    """``n`` random paths and starts from a seed stream disjoint from training's."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7919]))
    marks = [random_marks(rng, sharp_prob=sharp_prob) for _ in range(n)]
    return marks, [random_start(rng, m) for m in marks]


# --- manoeuvres: reverse segments and cusps ----------------------------------------------------
R_MIN = VehicleParams().min_turning_radius  # [m] 2.7 / tan(0.6) = 3.96 m


def manoeuvre_marks(
    x0: float,
    y0: float,
    psi0: float,
    legs: Sequence[tuple[int, Sequence[tuple[float, float]]]],
    spacing: float = 0.5,
) -> FloatArray:
    """Marks ``(m, 4)`` [x, y, heading, gear] of a manoeuvre from the pose (x0, y0, psi0).

    ``legs`` is a list of ``(gear, pieces)``; a piece is ``(length [m], curvature [1/m])`` of the
    rear axle's path in the direction of travel (positive: turning left as seen by a driver
    looking the way the car moves). Each leg gets marks every ``spacing`` [m] and one at its end
    (the cusp); headings are where the car faces (``gear`` convention of
    :mod:`control.pursuit`).
    """
    x, y, psi = x0, y0, psi0
    out = []
    for gear, pieces in legs:
        theta = psi if gear > 0 else psi + math.pi  # direction of travel
        ds = 0.01  # [m]
        kappa = np.concatenate([np.full(max(1, round(ln / ds)), k) for ln, k in pieces])
        th = theta + np.concatenate([[0.0], np.cumsum(kappa * ds)])
        mid = 0.5 * (th[1:] + th[:-1])
        xs = x + np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))])
        ys = y + np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))])
        total = ds * len(kappa)
        s_marks = np.append(np.arange(spacing, total - 0.5 * spacing, spacing), total)
        i = np.minimum(np.round(s_marks / ds).astype(int), len(th) - 1)
        heading = th[i] if gear > 0 else th[i] - math.pi
        out.append(np.stack([xs[i], ys[i], wrap_angle(heading), np.full(len(i), gear)], axis=1))
        x, y, psi = float(xs[-1]), float(ys[-1]), float(th[-1] if gear > 0 else th[-1] - math.pi)
    return np.concatenate(out)


def backin_marks(rng: np.random.Generator, spacing: float = 0.5) -> FloatArray:
    """A random bay manoeuvre with cusps ``(m, 4)``, starting at the origin heading +x.

    Kinds: back-in (forward along the aisle past the bay, possibly turning away from it, stop,
    reverse into the bay along an arc of radius ``R_MIN``-``R_MIN + 1.5`` m and a straight);
    back-in and a short pull forward to straighten; a three-point turn (forward arc, reverse arc
    the other way, forward arc).
    """
    side = 1.0 if rng.random() < 0.5 else -1.0  # bay on the left / right
    r = float(rng.uniform(R_MIN, R_MIN + 1.5))
    kind = int(rng.integers(0, 3))
    if kind < 2:
        away = float(rng.uniform(0.0, 0.4))  # [rad] turn away from the bay before the cusp
        fwd = [(float(rng.uniform(3.0, 10.0)), 0.0)]
        if away > 0.05:
            fwd.append((away * r, -side / r))
        rev = [((math.pi / 2 - away) * r, -side / r), (float(rng.uniform(1.0, 4.0)), 0.0)]
        legs: list[tuple[int, list[tuple[float, float]]]] = [(1, fwd), (-1, rev)]
        if kind == 1:
            legs.append((1, [(float(rng.uniform(0.8, 2.0)), 0.0)]))
    else:
        a1, a2 = float(rng.uniform(0.8, 1.5)), float(rng.uniform(0.6, 1.2))  # [rad]
        legs = [
            (1, [(float(rng.uniform(1.0, 4.0)), 0.0), (a1 * r, side / r)]),
            (-1, [(a2 * r, side / r)]),
            (1, [(float(rng.uniform(0.6, 1.2)) * r, side / r), (2.0, 0.0)]),
        ]
    return manoeuvre_marks(0.0, 0.0, 0.0, legs, spacing)


def short_marks(
    rng: np.random.Generator, gear: int, spacing: float = 0.5, corrections: bool = False
) -> FloatArray:
    """One short single-gear segment ``(m, 4)`` as a manoeuvre has them, its first mark at the
    car (like a segment after a cusp): a straight, an arc at ``R_MIN``-``R_MIN + 1`` m, an
    S-curve, an arc and a straight, or (with ``corrections``) a short correction of 0.2-1 m."""
    r = float(rng.uniform(R_MIN, R_MIN + 1.0))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    kind = int(rng.integers(0, 5 if corrections else 4))
    pieces: list[tuple[float, float]]
    if kind == 4:  # a short correction
        pieces = [(float(rng.uniform(0.2, 1.0)), float(rng.choice([0.0, sign / r])))]
    elif kind == 0:
        pieces = [(float(rng.uniform(1.5, 10.0)), 0.0)]
    elif kind == 1:
        pieces = [(float(rng.uniform(0.4, 2.5)) * r, sign / r)]
    elif kind == 2:
        a = float(rng.uniform(0.3, 1.0))
        pieces = [(a * r, sign / r), (float(rng.uniform(0.0, 2.0)), 0.0), (a * r, -sign / r)]
    else:
        pieces = [(float(rng.uniform(0.5, 1.6)) * r, sign / r), (float(rng.uniform(1.0, 4.0)), 0.0)]
    psi0 = float(rng.uniform(-math.pi, math.pi))
    x0, y0 = (float(v) for v in rng.uniform(-20, 20, 2))
    body = manoeuvre_marks(x0, y0, psi0, [(gear, pieces)], spacing)
    return np.vstack([[x0, y0, psi0, gear], body])


def segment_start(
    rng: np.random.Generator, marks: FloatArray, back_max: float = 0.5
) -> VehicleState:
    """A standing start near the first mark of a single-gear segment ``(m, 4)``: up to
    ``back_max`` [m] before it along the direction of travel, 0.2 m aside, 0.1 rad off."""
    x0, y0, h0, gear = marks[0]
    th = h0 if gear > 0 else h0 + math.pi
    back = float(rng.uniform(0.0, back_max))
    lat = float(rng.uniform(-0.2, 0.2))
    c, s = math.cos(th), math.sin(th)
    return VehicleState(
        x=float(x0 - back * c - lat * s),
        y=float(y0 - back * s + lat * c),
        psi=float(wrap_angle(h0 + rng.uniform(-0.1, 0.1))),
    )


def reverse_marks(
    rng: np.random.Generator, jitter: float = 0.0, corrections: bool = False
) -> tuple[FloatArray, bool]:
    """A reverse segment ``(m, 4)``: half the time a random car-park path driven backwards
    (marks every 2 m, a start behind the first mark), else a short manoeuvre piece (marks every
    0.5 m from the car). Returns the marks and whether the start is at the first mark."""
    if rng.random() < 0.5:
        m = random_marks(rng, sharp_prob=0.0, jitter=jitter)
        m[:, 2] = wrap_angle(m[:, 2] + math.pi)  # the car faces against the direction of travel
        return np.column_stack([m, -np.ones(len(m))]), False
    return short_marks(rng, -1, corrections=corrections), True


def reverse_set(seed: int, n: int) -> tuple[list[FloatArray], list[VehicleState]]:
    """``n`` held-out reverse segments and standing starts (seed stream apart from training)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7919, 1]))
    marks, starts = [], []
    for _ in range(n):
        m, at_mark = reverse_marks(rng)
        marks.append(m)
        starts.append(segment_start(rng, m) if at_mark else _reverse_start(rng, m))
    return marks, starts


def cusp_set(seed: int, n: int) -> tuple[list[FloatArray], list[VehicleState]]:
    """``n`` held-out bay manoeuvres with cusps (:func:`backin_marks`) and standing starts."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7919, 2]))
    marks = [backin_marks(rng) for _ in range(n)]
    starts = []
    for _ in marks:
        lat, dpsi = rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1)
        back = float(rng.uniform(0.0, 1.0))  # [m] behind the manoeuvre's start, standing
        starts.append(VehicleState(x=-back, y=float(lat), psi=float(dpsi)))
    return marks, starts


def _reverse_start(rng: np.random.Generator, marks: FloatArray) -> VehicleState:
    """:func:`random_start` for a reverse path: in the travel frame, then facing back."""
    travel = marks[:, :3].copy()
    travel[:, 2] = wrap_angle(travel[:, 2] + math.pi)
    s = random_start(rng, travel)
    return VehicleState(x=s.x, y=s.y, psi=float(wrap_angle(s.psi + math.pi)))


# --- configs and results -----------------------------------------------------------------------
@dataclass(frozen=True)
class TrainConfig:
    """What training does; stored in the weights' JSON file."""

    n_paths: int = 200  # random training paths per DAgger round
    n_forward_manoeuvre: int = 100  # random forward paths as marks with gears, per round
    n_reverse: int = 100  # random reverse segments per DAgger round
    n_short_forward: int = 40  # short forward manoeuvre segments (after a cusp) per round
    rounds: int = 6  # DAgger rounds after the expert round
    epochs_first: int = 12  # epochs after the expert round
    epochs_per_round: int = 6  # epochs after every later round
    batch_size: int = 512
    lr: float = 3e-3  # Adam learning rate
    lr_final: float = 3e-4  # cosine-decayed to this
    hidden: tuple[int, ...] = (64, 64)
    beta: float = 0.5  # expert mixing probability, beta ** round
    steer_noise: float = 0.1  # [rad] action noise in the expert round
    accel_noise: float = 0.4  # [m/s^2]
    sharp_prob: float = 0.3  # probability of a sharp corner per turn in training paths
    mark_jitter: float = 0.05  # [m] noise on training mark positions
    dt: float = 0.1  # [s] controller period
    max_steps: int = 900  # per rollout
    n_eval: int = 40  # held-out paths per evaluation set
    threads: int = 2  # torch.set_num_threads

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "hidden":
                if not (value and all(isinstance(h, int) and h > 0 for h in value)):
                    raise ControlError(f"TrainConfig.hidden must be positive ints, got {value!r}")
                continue
            if f.name in (
                "rounds",
                "n_eval",
                "n_reverse",
                "n_short_forward",
                "n_forward_manoeuvre",
            ):
                ok = isinstance(value, int) and value >= 0
            elif f.name in ("steer_noise", "accel_noise", "sharp_prob", "mark_jitter"):
                ok = math.isfinite(value) and value >= 0
            else:
                ok = math.isfinite(value) and value > 0
            if not ok:
                raise ControlError(f"TrainConfig.{f.name} has an invalid value {value!r}")
        if self.beta > 1 or self.sharp_prob > 1:
            raise ControlError("TrainConfig.beta and sharp_prob are probabilities in [0, 1]")


@dataclass
class EvalResult:
    """Per-path rows and their summary (max/mean over paths)."""

    rows: list[dict[str, float]]
    summary: dict[str, float]


@dataclass
class TrainResult:
    """Losses per epoch (training MSE), the round of each epoch, held-out metrics."""

    losses: list[float]
    epoch_round: list[int]
    metrics: dict[str, Any]
    n_samples: int
    seconds: float
    weights: Path | None = None
    tracker: NNTracker | None = field(default=None, repr=False)


# --- evaluation --------------------------------------------------------------------------------
def _approach_polyline(marks: FloatArray) -> FloatArray:
    """Marks ``(m, 2)`` with a point 5 m before the first (against its heading) prepended."""
    h0 = marks[0, 2]
    back = marks[0, :2] - APPROACH * np.array([math.cos(h0), math.sin(h0)])
    return np.vstack([back, marks[:, :2]])


def _polyline_distance(px: float, py: float, line: FloatArray) -> float:
    a = line[:-1]
    e = line[1:] - a
    ln2 = np.maximum((e * e).sum(axis=1), 1e-12)
    t = np.clip(((px - a[:, 0]) * e[:, 0] + (py - a[:, 1]) * e[:, 1]) / ln2, 0.0, 1.0)
    dx = px - a[:, 0] - t * e[:, 0]
    dy = py - a[:, 1] - t * e[:, 1]
    return float(np.sqrt((dx * dx + dy * dy).min()))


def _reference_lines(marks: FloatArray) -> list[FloatArray]:
    """Per single-gear segment, the polyline the rear axle should follow (the first segment with
    its straight approach along the direction of travel)."""
    segs = split_segments(marks)
    lines = [seg.marks[:, :2] for seg in segs]
    lines[0] = _approach_polyline(segs[0].marks)
    return [line if len(line) > 1 else np.vstack([line, line]) for line in lines]


def evaluate(
    tracker: MarkTracker,
    paths: Sequence[FloatArray],
    starts: Sequence[VehicleState],
    params: VehicleParams | None = None,
    dt: float = 0.1,
    max_time: float = 90.0,
) -> EvalResult:
    """Drive every path with ``tracker.command`` and the vehicle model (stepped in
    ``tracker.gear``); measure how it tracks.

    Per path: ``max_cte``/``mean_cte`` (rear-axle distance to the polyline of the segment being
    tracked; the first with a straight approach to its first mark along the direction of travel
    [m]), ``worst_mark_miss`` (largest over marks 1.. of the closest approach [m]),
    ``final_pos_err`` [m], ``final_heading_err`` [rad] (to the last mark's heading),
    ``final_speed`` [m/s], ``done`` (1/0), ``time`` [s], ``steps``; for marks with gear also
    ``cusp_speed`` (largest ``|v|`` when the gear changed [m/s]), ``cusp_pos_err`` (largest
    distance from the cusp mark then [m]) and ``reverse_speed`` (largest reverse speed [m/s]).
    """
    params = params if params is not None else tracker.params
    rows = [_evaluate_one(tracker, m, s0, params, dt, max_time) for m, s0 in zip(
        paths, starts, strict=True)]  # fmt: skip
    keys = rows[0].keys() if rows else []
    summary: dict[str, float] = {}
    for key in keys:
        vals = np.array([r[key] for r in rows])
        summary[f"{key}_mean"] = float(vals.mean())
        summary[f"{key}_max"] = float(vals.max())
    return EvalResult(rows=rows, summary=summary)


def _evaluate_one(
    tracker: MarkTracker,
    marks: FloatArray,
    start: VehicleState,
    params: VehicleParams,
    dt: float,
    max_time: float,
) -> dict[str, float]:
    """One closed-loop run of :func:`evaluate`."""
    tracker.reset()
    lines = _reference_lines(marks)
    cusps = [seg.marks[0, :2] for seg in split_segments(marks)]
    s = start
    ctes: list[float] = []
    traj = [(s.x, s.y)]
    cusp_speed = cusp_err = rev_speed = 0.0
    done = False
    n_steps = int(max_time / dt)
    k = 0
    gear = 1
    while k < n_steps:
        cmd, _, done = tracker.command(s, marks)
        if tracker.segment_index > 0 and tracker.gear != gear:  # the gear changed at a cusp
            cusp = cusps[tracker.segment_index]
            cusp_speed = max(cusp_speed, abs(s.v))
            cusp_err = max(cusp_err, math.hypot(s.x - cusp[0], s.y - cusp[1]))
        gear = tracker.gear
        if done:
            break
        k += 1
        s = step_vehicle(s, cmd, dt, params, gear=gear)
        rev_speed = max(rev_speed, -s.v)
        traj.append((s.x, s.y))
        ctes.append(_polyline_distance(s.x, s.y, lines[tracker.segment_index]))
    tr = np.array(traj)
    miss = np.sqrt(((tr[:, None, :] - marks[None, 1:, :2]) ** 2).sum(axis=2)).min(axis=0)
    row = {
        "max_cte": max(ctes) if ctes else 0.0,
        "mean_cte": float(np.mean(ctes)) if ctes else 0.0,
        "worst_mark_miss": float(miss.max()) if len(miss) else 0.0,
        "final_pos_err": math.hypot(s.x - marks[-1, 0], s.y - marks[-1, 1]),
        "final_heading_err": abs(float(wrap_angle(s.psi - marks[-1, 2]))),
        "final_speed": abs(s.v),
        "done": float(done),
        "time": k * dt,
        "steps": float(k),
    }
    if marks.shape[1] == 4:
        row.update(cusp_speed=cusp_speed, cusp_pos_err=cusp_err, reverse_speed=rev_speed)
    return row


# --- rollouts ----------------------------------------------------------------------------------
def _rollout(
    paths: PathBatch,
    gears: FloatArray,
    manoeuvre: NDArray[np.bool_],
    starts: list[VehicleState],
    policy: NNTracker | None,
    beta: float,
    cfg: TrainConfig,
    tcfg: TrackerConfig,
    params: VehicleParams,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """Roll out all single-gear paths at once (``paths`` in their travel frames, ``gears`` (N,),
    ``manoeuvre`` (N,): tracked as marks with gears, real starts); return visited features and
    expert labels (normalised, travel frame)."""
    n = paths.n
    x = np.array([s.x for s in starts])
    y = np.array([s.y for s in starts])
    psi = np.array([s.psi for s in starts])
    v = np.array([s.v for s in starts])
    steer = np.array([s.steer for s in starts])
    seg = np.zeros(n, dtype=np.int64)
    done = np.zeros(n, dtype=bool)
    feats_out, labels_out = [], []
    for _ in range(cfg.max_steps):
        psi_t, v_t, steer_t = to_travel_frame(psi, v, steer, gears)
        ts = track_state(paths, seg, x, y, psi_t, tcfg.reach_tol)
        seg = ts.seg
        tol = np.where(manoeuvre, tcfg.manoeuvre_stop_tol, tcfg.stop_tol)  # [m]
        done |= (v_t <= tcfg.stop_speed) & (ts.d_left <= tol)
        done |= np.abs(ts.cross) > 4.0  # lost: stop collecting junk states
        if done.all():
            break
        terminal = done | (ts.d_left <= 0.0)
        ex_steer, ex_accel = expert_command(
            paths, ts, x, y, psi_t, v_t, tcfg, params, gears, manoeuvre
        )
        f = features(paths, ts, x, y, psi_t, v_t, steer_t, params, gears, manoeuvre)
        active = ~terminal
        feats_out.append(f[active])
        labels_out.append(
            np.stack([ex_steer / params.max_steer, ex_accel / tcfg.accel_scale], axis=1)[active]
        )
        if policy is None:
            c_steer = ex_steer + rng.normal(0.0, cfg.steer_noise, n)
            c_accel = ex_accel + rng.normal(0.0, cfg.accel_noise, n)
        else:
            nn_steer, nn_accel = policy.predict(f)
            use_expert = rng.random(n) < beta
            c_steer = np.where(use_expert, ex_steer, nn_steer)
            c_accel = np.where(use_expert, ex_accel, nn_accel)
        c_steer = np.where(terminal, steer_t, c_steer) * gears  # back to the car's wheel angle
        c_accel = np.where(terminal, -params.max_decel, c_accel)
        x, y, psi, v, steer = step_arrays(
            x, y, psi, v, steer, c_steer, c_accel, cfg.dt, params, gear=gears
        )
    return np.concatenate(feats_out), np.concatenate(labels_out)


def _round_paths(
    rng: np.random.Generator, cfg: TrainConfig
) -> tuple[PathBatch, FloatArray, NDArray[np.bool_], list[VehicleState]]:
    """One DAgger round's paths: ``n_paths`` forward car-park paths (``(m, 3)`` marks), then as
    marks with gears (tracked as manoeuvres) ``n_forward_manoeuvre`` more such paths, ``n_reverse``
    reverse segments and ``n_short_forward`` short forward segments (starting at the car);
    returns paths, gears, manoeuvre flags, starts."""
    marks: list[FloatArray] = []
    gears: list[float] = []
    starts: list[VehicleState] = []
    for _ in range(cfg.n_paths + cfg.n_forward_manoeuvre):
        m = random_marks(rng, sharp_prob=cfg.sharp_prob, jitter=cfg.mark_jitter)
        marks.append(m)
        gears.append(1.0)
        starts.append(random_start(rng, m))
    for _ in range(cfg.n_reverse):
        m, at_mark = reverse_marks(rng, jitter=cfg.mark_jitter, corrections=True)
        marks.append(split_segments(m)[0].marks)
        gears.append(-1.0)
        starts.append(segment_start(rng, m) if at_mark else _reverse_start(rng, m))
    for _ in range(cfg.n_short_forward):
        m = short_marks(rng, 1, corrections=True)
        marks.append(split_segments(m)[0].marks)
        gears.append(1.0)
        starts.append(segment_start(rng, m))
    manoeuvre = np.arange(len(marks)) >= cfg.n_paths
    return PathBatch(marks, arc_end=manoeuvre), np.array(gears), manoeuvre, starts


# --- training ----------------------------------------------------------------------------------
def _build_net(hidden: tuple[int, ...]) -> Any:
    import torch

    class TrackerNet(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            layers: list[torch.nn.Module] = []
            width = len(FEATURE_NAMES)
            for h in hidden:
                layers += [torch.nn.Linear(width, h), torch.nn.Tanh()]
                width = h
            layers.append(torch.nn.Linear(width, 2))
            self.net = torch.nn.Sequential(*layers)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return self.net(x)

    return TrackerNet()


def _numpy_layers(net: Any) -> list[tuple[FloatArray, FloatArray]]:
    mods = [m for m in net.net if hasattr(m, "weight")]
    return [
        (m.weight.detach().double().numpy().copy(), m.bias.detach().double().numpy().copy())
        for m in mods
    ]


def train(
    config: TrainConfig | None = None,
    seed: int = 0,
    out: Path | None = None,
    progress: bool = True,
    tracker_config: TrackerConfig | None = None,
    params: VehicleParams | None = None,
) -> TrainResult:
    """Train the tracker reproducibly for ``seed``; write ``out`` (+ ``.json``) if given."""
    import torch
    from tqdm import tqdm

    cfg = config if config is not None else TrainConfig()
    tcfg = tracker_config if tracker_config is not None else TrackerConfig()
    params = params if params is not None else VehicleParams()
    t0 = time.perf_counter()
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True)
    try:
        torch.manual_seed(seed)
        ss = np.random.SeedSequence(seed)
        rng_paths, rng_noise, rng_batches = (np.random.default_rng(s) for s in ss.spawn(3))
        net = _build_net(cfg.hidden).double()
        opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
        total_epochs = cfg.epochs_first + cfg.rounds * cfg.epochs_per_round
        losses: list[float] = []
        epoch_round: list[int] = []
        feats_all: list[FloatArray] = []
        labels_all: list[FloatArray] = []
        bar = tqdm(total=total_epochs, desc="train-nn", unit="epoch", disable=not progress)
        policy: NNTracker | None = None
        epoch = 0
        for rnd in range(cfg.rounds + 1):
            batch, gears, man, starts = _round_paths(rng_paths, cfg)
            f, lab = _rollout(
                batch, gears, man, starts, policy, cfg.beta**rnd, cfg, tcfg, params, rng_noise
            )
            feats_all.append(f)
            labels_all.append(lab)
            xs = torch.from_numpy(np.concatenate(feats_all))
            ys = torch.from_numpy(np.concatenate(labels_all))
            n_epochs = cfg.epochs_first if rnd == 0 else cfg.epochs_per_round
            for _ in range(n_epochs):
                frac = epoch / max(1, total_epochs - 1)
                lr = cfg.lr_final + 0.5 * (cfg.lr - cfg.lr_final) * (1 + math.cos(math.pi * frac))
                for g in opt.param_groups:
                    g["lr"] = lr
                perm = torch.from_numpy(rng_batches.permutation(len(xs)))
                total, count = 0.0, 0
                for i in range(0, len(xs), cfg.batch_size):
                    idx = perm[i : i + cfg.batch_size]
                    pred = net(xs[idx])
                    loss = torch.mean((pred - ys[idx]) ** 2)
                    opt.zero_grad()
                    loss.backward()
                    opt.step()
                    total += float(loss.detach()) * len(idx)
                    count += len(idx)
                losses.append(total / count)
                epoch_round.append(rnd)
                epoch += 1
                bar.update(1)
                bar.set_postfix(round=rnd, loss=f"{losses[-1]:.4g}", samples=len(xs))
            policy = NNTracker(_numpy_layers(net), tcfg, params)
        bar.close()
        if policy is None:  # pragma: no cover - the loop always runs at least once
            raise ControlError("training produced no network")
        n_samples = int(sum(len(f) for f in feats_all))
        metrics = heldout_metrics(policy, cfg, seed, tcfg, params)
        seconds = time.perf_counter() - t0
        result = TrainResult(
            losses=losses,
            epoch_round=epoch_round,
            metrics=metrics,
            n_samples=n_samples,
            seconds=seconds,
            tracker=policy,
        )
        if out is not None:
            out = Path(out)
            out.parent.mkdir(parents=True, exist_ok=True)
            state = {k: v.detach().float().clone() for k, v in net.state_dict().items()}
            torch.save(state, out)
            # the same arrays for loading without torch (see NNTracker.load_default)
            np.savez(out.with_suffix(".npz"), **{k: v.numpy() for k, v in state.items()})
            meta = {
                "format": "parkcosim NN tracker v2 (gear feature)",
                "features": list(FEATURE_NAMES),
                "hidden": list(cfg.hidden),
                "activation": "tanh",
                "outputs": ["steer/max_steer", "accel/accel_scale"],
                "seed": seed,
                "train_config": asdict(cfg),
                "tracker_config": tcfg.to_dict(),
                "vehicle_params": asdict(params),
                "losses": losses,
                "epoch_round": epoch_round,
                "n_samples": n_samples,
                "train_seconds": round(seconds, 1),
                "metrics": metrics,
            }
            text = json.dumps(_strict_json(meta), indent=2, allow_nan=False)
            out.with_suffix(".json").write_text(text + "\n")
            result.weights = out
        return result
    finally:
        torch.set_num_threads(old_threads)
        torch.use_deterministic_algorithms(old_det)


def heldout_metrics(
    tracker: NNTracker,
    cfg: TrainConfig,
    seed: int,
    tcfg: TrackerConfig,
    params: VehicleParams,
) -> dict[str, Any]:
    """NN and pure pursuit on the same held-out sets: forward paths with smooth turns and with
    sharp corners; for weights that take the gear also the smooth ones as marks with gears
    (``fwd_gear``, tracked as a manoeuvre), reverse segments (:func:`reverse_set`) and bay
    manoeuvres with cusps (:func:`cusp_set`)."""
    out: dict[str, Any] = {}
    if cfg.n_eval == 0:
        return out
    sets = [
        ("smooth", heldout_set(seed, cfg.n_eval, sharp_prob=0.0)),
        ("sharp", heldout_set(seed, cfg.n_eval, sharp_prob=1.0)),
    ]
    if tracker.uses_gear:
        fwd, fwd_starts = heldout_set(seed, cfg.n_eval, sharp_prob=0.0)
        gear_marks = [np.column_stack([m, np.ones(len(m))]) for m in fwd]
        sets += [
            ("fwd_gear", (gear_marks, fwd_starts)),
            ("reverse", reverse_set(seed, cfg.n_eval)),
            ("cusp", cusp_set(seed, cfg.n_eval)),
        ]
    for name, (paths, starts) in sets:
        out[name] = {
            "nn": evaluate(tracker, paths, starts, params, cfg.dt).summary,
            "pure_pursuit": evaluate(
                PurePursuit(tcfg, params), paths, starts, params, cfg.dt
            ).summary,
        }
    return out


def format_table(metrics: dict[str, Any]) -> str:
    """Plain-text NN vs pure-pursuit table of the held-out metrics (the cusp rows where the set
    has cusps, the reverse speed where it reverses)."""
    keys = [
        ("max_cte_max", "max CTE [m] (worst path)"),
        ("mean_cte_mean", "mean CTE [m]"),
        ("worst_mark_miss_max", "worst mark miss [m]"),
        ("final_pos_err_max", "final pos err max [m]"),
        ("final_pos_err_mean", "final pos err mean [m]"),
        ("final_heading_err_max", "final heading err max [deg]"),
        ("final_speed_max", "final speed max [m/s]"),
        ("done_mean", "stopped (done) fraction"),
        ("time_mean", "time mean [s]"),
        ("reverse_speed_max", "reverse speed max [m/s]"),
        ("cusp_speed_max", "speed at gear change max [m/s]"),
        ("cusp_pos_err_max", "pos err at gear change max [m]"),
    ]
    lines = []
    for name, res in metrics.items():
        lines.append(f"{name:>8}  {'metric':<32}{'NN':>10}{'pure pursuit':>14}")
        for key, label in keys:
            if key not in res["nn"] or (key.startswith("cusp") and name != "cusp"):
                continue
            a, b = res["nn"][key], res["pure_pursuit"][key]
            if "heading" in key:
                a, b = math.degrees(a), math.degrees(b)
            lines.append(f"{'':>8}  {label:<32}{a:>10.3f}{b:>14.3f}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m control.train --seed N --out FILE``."""
    ap = argparse.ArgumentParser(prog="python -m control.train", description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("tracker.pt"))
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        res = train(TrainConfig(), seed=args.seed, out=args.out, progress=not args.no_progress)
    except ControlError as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    print(f"trained in {res.seconds:.1f} s on {res.n_samples} samples; wrote {res.weights}")
    print(format_table(res.metrics))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def _strict_json(value: Any) -> Any:
    """``value`` with every non-finite float as ``None`` (strict JSON has no NaN or Infinity),
    recursively through dicts, lists and tuples; the tracker's metadata holds nothing else."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict_json(v) for v in value]
    return value
