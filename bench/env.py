"""Environment steps per second with a random policy: ``parkcosim/Parking-v0`` on e2's car park
(SUMO step 0.1 s) side by side with HighwayEnv's ``parking-v0`` (5 Hz policy), in one run.

Run ``python bench/env.py`` (``--seconds`` of wall time per environment and round, ``--rounds``
rounds, interleaved so that both see the same machine load). Both environments get uniform
random actions from their seeded action space and are reset whenever an episode ends; resets
count in the wall time. Printed per environment: steps, episodes, wall time, steps per second,
simulated seconds per wall-clock second (steps x the environment's step period), our step rate
without the resets, and the ratio of the simulated seconds per wall second, ours / HighwayEnv's.

HighwayEnv (``highway-env``) is a benchmark-only dependency; it is not in pyproject.toml.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402

import cosim.envs  # noqa: E402, F401  (registers parkcosim/Parking-v0)
from cosim import RunConfig  # noqa: E402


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
    hz = theirs.unwrapped.config["policy_frequency"]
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
