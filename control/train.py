"""Training of the NN tracker by imitation of pure pursuit with DAgger, and held-out evaluation.

Random car-park-like paths (straight aisle runs, 90 degree turns of radius >= 4 m, sometimes a
sharp corner the car has to round, a final 45/60/90 degree turn into a bay and a short straight
into it) are turned into orientation marks every 2 m. Round 0 rolls the expert out (with action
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
    "heldout_set",
    "main",
    "random_marks",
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


# --- configs and results -----------------------------------------------------------------------
@dataclass(frozen=True)
class TrainConfig:
    """What training does; stored in the weights' JSON file."""

    n_paths: int = 200  # random training paths per DAgger round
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
            if f.name in ("rounds", "n_eval"):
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


def evaluate(
    tracker: MarkTracker,
    paths: Sequence[FloatArray],
    starts: Sequence[VehicleState],
    params: VehicleParams | None = None,
    dt: float = 0.1,
    max_time: float = 90.0,
) -> EvalResult:
    """Drive every path with ``tracker.command`` and the vehicle model; measure how it tracks.

    Per path: ``max_cte``/``mean_cte`` (rear-axle distance to the marks polyline, with a straight
    approach to the first mark along its heading [m]),
    ``worst_mark_miss`` (largest over marks 1.. of the closest approach [m]), ``final_pos_err``
    [m], ``final_heading_err`` [rad] (to the last mark's heading), ``final_speed`` [m/s],
    ``done`` (1/0), ``time`` [s], ``steps``.
    """
    params = params if params is not None else tracker.params
    rows = []
    for marks, start in zip(paths, starts, strict=True):
        tracker.reset()
        line = _approach_polyline(marks)
        s = start
        ctes: list[float] = []
        traj = [(s.x, s.y)]
        done = False
        n_steps = int(max_time / dt)
        k = 0
        while k < n_steps:
            cmd, _, done = tracker.command(s, marks)
            if done:
                break
            k += 1
            s = step_vehicle(s, cmd, dt, params)
            traj.append((s.x, s.y))
            ctes.append(_polyline_distance(s.x, s.y, line))
        tr = np.array(traj)
        miss = np.sqrt(((tr[:, None, :] - marks[None, 1:, :2]) ** 2).sum(axis=2)).min(axis=0)
        rows.append(
            {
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
        )
    keys = rows[0].keys() if rows else []
    summary: dict[str, float] = {}
    for key in keys:
        vals = np.array([r[key] for r in rows])
        summary[f"{key}_mean"] = float(vals.mean())
        summary[f"{key}_max"] = float(vals.max())
    return EvalResult(rows=rows, summary=summary)


# --- rollouts ----------------------------------------------------------------------------------
def _rollout(
    paths: PathBatch,
    starts: list[VehicleState],
    policy: NNTracker | None,
    beta: float,
    cfg: TrainConfig,
    tcfg: TrackerConfig,
    params: VehicleParams,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """Roll out all paths at once; return visited features and expert labels (normalised)."""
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
        ts = track_state(paths, seg, x, y, psi, tcfg.reach_tol)
        seg = ts.seg
        done |= (v <= tcfg.stop_speed) & (ts.d_left <= tcfg.stop_tol)
        done |= np.abs(ts.cross) > 4.0  # lost: stop collecting junk states
        if done.all():
            break
        terminal = done | (ts.d_left <= 0.0)
        ex_steer, ex_accel = expert_command(paths, ts, x, y, psi, v, tcfg, params)
        f = features(paths, ts, x, y, psi, v, steer, params)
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
        c_steer = np.where(terminal, steer, c_steer)
        c_accel = np.where(terminal, -params.max_decel, c_accel)
        x, y, psi, v, steer = step_arrays(x, y, psi, v, steer, c_steer, c_accel, cfg.dt, params)
    return np.concatenate(feats_out), np.concatenate(labels_out)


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
            marks = [
                random_marks(rng_paths, sharp_prob=cfg.sharp_prob, jitter=cfg.mark_jitter)
                for _ in range(cfg.n_paths)
            ]
            starts = [random_start(rng_paths, m) for m in marks]
            f, lab = _rollout(
                PathBatch(marks), starts, policy, cfg.beta**rnd, cfg, tcfg, params, rng_noise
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
                "format": "parkcosim NN tracker v1",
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
            out.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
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
    """NN and pure pursuit on the same held-out sets: smooth turns, and with sharp corners."""
    out: dict[str, Any] = {}
    if cfg.n_eval == 0:
        return out
    for name, sharp in (("smooth", 0.0), ("sharp", 1.0)):
        paths, starts = heldout_set(seed, cfg.n_eval, sharp_prob=sharp)
        out[name] = {
            "nn": evaluate(tracker, paths, starts, params, cfg.dt).summary,
            "pure_pursuit": evaluate(
                PurePursuit(tcfg, params), paths, starts, params, cfg.dt
            ).summary,
        }
    return out


def format_table(metrics: dict[str, Any]) -> str:
    """Plain-text NN vs pure-pursuit table of the held-out metrics."""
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
    ]
    lines = []
    for name, res in metrics.items():
        lines.append(f"{name:>8}  {'metric':<30}{'NN':>10}{'pure pursuit':>14}")
        for key, label in keys:
            a, b = res["nn"][key], res["pure_pursuit"][key]
            if "heading" in key:
                a, b = math.degrees(a), math.degrees(b)
            lines.append(f"{'':>8}  {label:<30}{a:>10.3f}{b:>14.3f}")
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
