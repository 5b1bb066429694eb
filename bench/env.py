"""Environment steps per second with a random policy: ``parkcosim/Parking-v0`` on e2's car park
(SUMO step 0.1 s) side by side with HighwayEnv's ``parking-v0`` (5 Hz policy), in one run.

Run ``python bench/env.py`` (``--seconds`` of wall time per environment and round, ``--rounds``
rounds, interleaved so that both see the same machine load). Both environments get uniform
random actions from their seeded action space and are reset whenever an episode ends; resets
count in the wall time. Printed per environment: steps, episodes, wall time, steps per second,
simulated seconds per wall-clock second (steps x the environment's step period), our step rate
without the resets, and the ratio of the simulated seconds per wall second, ours / HighwayEnv's.

Then the world's two compiled parts against their numpy references on scenes recorded from our
environment (the ego's states, the cars and the lot's walls of a few random episodes): the sonar
scan (``sonar_scan`` vs ``sonar_scan_reference``, cars and walls as the world scans them) and the
kinematic step (``step_vehicle`` vs ``step_arrays``), microseconds per call and the ratio; each
pair is also checked to give the same bits.

HighwayEnv (``highway-env``) is a benchmark-only dependency; it is not in pyproject.toml.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import cosim.envs  # noqa: E402, F401  (registers parkcosim/Parking-v0)
from control import Command, VehicleState, step_vehicle  # noqa: E402
from control.sonar import sonar_scan, sonar_scan_reference  # noqa: E402
from control.vehicle import step_arrays  # noqa: E402
from cosim import RunConfig  # noqa: E402
from cosim.world.sim import polygon_edges  # noqa: E402


@dataclass
class Tally:
    """Steps, episodes and wall time [s] of one environment over all rounds."""

    name: str
    period: float  # [s] simulated time per environment step
    steps: int = 0
    episodes: int = 0
    wall: float = 0.0  # [s] all of it, resets included
    reset_wall: float = 0.0  # [s] in reset() alone

    def row(self) -> str:
        """One line of the printed table."""
        rate = self.steps / self.wall
        step_only = self.steps / (self.wall - self.reset_wall)
        return (
            f"| {self.name} | {self.period:.3f} | {self.steps} | {self.episodes} | "
            f"{self.wall:.2f} | {rate:.0f} | {rate * self.period:.1f} | {step_only:.0f} |"
        )

    @property
    def sim_per_wall(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.steps * self.period / self.wall


def run_for(env: gym.Env, tally: Tally, seconds: float, seed: int) -> None:
    """Random actions for ``seconds`` of wall time, resetting at every episode end."""
    env.action_space.seed(seed)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    tally.reset_wall += time.perf_counter() - t0
    while time.perf_counter() - t0 < seconds:
        _obs, _r, terminated, truncated, _info = env.step(env.action_space.sample())
        tally.steps += 1
        if terminated or truncated:
            tally.episodes += 1
            t_r = time.perf_counter()
            env.reset()
            tally.reset_wall += time.perf_counter() - t_r
    tally.wall += time.perf_counter() - t0


def make_envs() -> tuple[gym.Env, Tally, gym.Env, Tally]:
    """Ours on e2 and HighwayEnv's parking, both warmed up (imports, JIT, first reset)."""
    import highway_env  # noqa: F401  (registers parking-v0)

    config = RunConfig(step_length=0.1, control_period=0.1)
    ours = gym.make("parkcosim/Parking-v0", scenario="e2", config=config)
    theirs = gym.make("parking-v0")
    hz = theirs.unwrapped.config["policy_frequency"]  # type: ignore[attr-defined]
    for env in (ours, theirs):
        env.reset(seed=0)
        for _ in range(20):
            env.step(env.action_space.sample())
    return (
        ours,
        Tally("parkcosim/Parking-v0 (e2)", config.step_length),
        theirs,
        Tally("highway_env parking-v0", 1.0 / hz),
    )


Scene = tuple[VehicleState, Command, np.ndarray, np.ndarray]  # state, action, car rects, walls


def record_scenes(env: gym.Env, n: int, seed: int) -> list[Scene]:
    """``n`` (state, action, car rectangles, wall segments) of random episodes in ``env``."""
    env.action_space.seed(seed)
    env.reset(seed=seed)
    scenes: list[Scene] = []
    while len(scenes) < n:
        sim = env.unwrapped.sim  # type: ignore[attr-defined]
        geometry = sim.context.geometry
        walls = np.concatenate(
            [
                np.asarray(geometry.boundary_segments(), dtype=float),
                polygon_edges([np.asarray(o, dtype=float) for o in geometry.obstacles]),
            ]
        )
        a = env.action_space.sample()
        cmd = Command(float(a[0]), float(a[1]))
        obs = sim.step(cmd, gear=None)[0]
        scenes.append((obs.ego, cmd, obs.others.rects, walls))
        if sim.events.done:
            env.reset()
    return scenes


def per_call_us(fn: Callable[[Scene], object], scenes: list[Scene], repeat: int) -> float:
    """Best of ``repeat`` passes over ``scenes``: microseconds per call of ``fn``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for scene in scenes:
            fn(scene)
        best = min(best, time.perf_counter() - t0)
    return best / len(scenes) * 1e6


def parts_table(env: gym.Env, config: RunConfig, seed: int) -> list[str]:
    """Rows: compiled sonar and scalar kinematics against their numpy references (us/call)."""
    scenes = record_scenes(env, 400, seed)
    p, sonar, dt = config.vehicle, config.sonar, config.step_length

    def scan(f: Callable[..., np.ndarray]) -> Callable[[Scene], np.ndarray]:
        return lambda s: np.concatenate(
            [f(s[0], p, s[2], None, sonar, None), f(s[0], p, None, s[3], sonar, None)]
        )

    def new_step(s: Scene) -> tuple[float, ...]:
        v = step_vehicle(s[0], s[1], dt, p, allow_reverse=True)
        return (v.x, v.y, v.psi, v.v, v.steer)

    def old_step(s: Scene) -> tuple[float, ...]:
        e, c = s[0], s[1]
        out = step_arrays(
            e.x, e.y, e.psi, e.v, e.steer, c.steer, c.accel, dt, p, allow_reverse=True
        )
        return tuple(float(u) for u in out)

    rows = []
    for name, ref, fast in (
        ("sonar, cars + walls (2 scans)", scan(sonar_scan_reference), scan(sonar_scan)),
        ("kinematic step", old_step, new_step),
    ):
        same = all(
            np.array_equal(np.asarray(ref(s)).view(np.int64), np.asarray(fast(s)).view(np.int64))
            for s in scenes
        )
        t_ref, t_fast = per_call_us(ref, scenes, 5), per_call_us(fast, scenes, 5)
        rows.append(
            f"| {name} | {t_ref:.1f} | {t_fast:.1f} | {t_ref / t_fast:.1f}x | "
            f"{'yes' if same else 'NO'} |"
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table and the ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="wall time per env and round [s]")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")  # the env checker's advice on bounds, HighwayEnv's notices
    ours, ours_t, theirs, theirs_t = make_envs()
    try:
        for r in range(args.rounds):
            run_for(ours, ours_t, args.seconds, args.seed + r)
            run_for(theirs, theirs_t, args.seconds, args.seed + r)
        parts = parts_table(ours, ours.unwrapped.config, args.seed)  # type: ignore[attr-defined]
    finally:
        ours.close()
        theirs.close()
    print(
        "| environment | step [s] | steps | episodes | wall [s] | steps/s | sim s / wall s | "
        "steps/s without resets |"
    )
    print("|---|---|---|---|---|---|---|---|")
    print(ours_t.row())
    print(theirs_t.row())
    ratio = ours_t.sim_per_wall / theirs_t.sim_per_wall
    print(f"\nsimulated seconds per wall second, ours / HighwayEnv's: {ratio:.2f}x")
    head = (
        "| part (400 recorded scenes) | numpy reference [us] | compiled [us] | ratio | same bits |"
    )
    print("\n" + head)
    print("|---|---|---|---|---|")
    print("\n".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
