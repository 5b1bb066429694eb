"""The Gymnasium environment in real SUMO: the env checker, a random policy, reproducible
resets, what ends an episode, the reward and the scenario sampler."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterator

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from cosim import RunConfig  # noqa: E402
from cosim.envs import ENV_ID, ParkingEnv, RewardWeights  # noqa: E402
from cosim.errors import CosimError  # noqa: E402
from cosim.world.observation import Events  # noqa: E402

pytestmark = pytest.mark.sumo


@pytest.fixture
def env() -> Iterator[ParkingEnv]:
    e = ParkingEnv("e2")
    yield e
    e.close()


def test_the_env_passes_gymnasiums_checker(env: ParkingEnv) -> None:
    with warnings.catch_warnings():
        # the checker's advice (normalised actions, finite position bounds) is not an error
        warnings.simplefilter("ignore", UserWarning)
        check_env(env)


def test_gym_make_in_the_module_form_builds_our_env() -> None:
    made = gym.make(f"cosim.envs:{ENV_ID}", scenario="e1")
    try:
        assert isinstance(made.unwrapped, ParkingEnv)
        obs, info = made.reset(seed=0)
        n_beams = RunConfig().sonar.n_beams
        assert obs.shape == (10 + n_beams,) and obs.dtype == np.float32
        assert made.action_space.shape == (2,)
        assert info["scenario"] == "e1"
    finally:
        made.close()


def test_a_random_policy_runs_hundreds_of_steps_in_sumo(env: ParkingEnv) -> None:
    env.action_space.seed(0)
    obs, _ = env.reset(seed=1)
    episodes, outcomes = 0, set()
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert math.isfinite(float(reward))
        if terminated or truncated:
            episodes += 1
            outcomes.add(info["outcome"])
            assert terminated != truncated
            assert terminated == (info["outcome"] in ("collision", "reached_goal", "no_path"))
            obs, _ = env.reset()
    assert episodes >= 1  # the random ego does end episodes (into a car or the lot edge)
    assert outcomes <= {"collision", "reached_goal", "timeout", "no_path"}


def test_reset_with_a_seed_repeats_the_episode_exactly(env: ParkingEnv) -> None:
    actions = np.random.default_rng(5).uniform(env.action_space.low, env.action_space.high, (40, 2))

    def episode(seed: int) -> list[np.ndarray]:
        obs, _ = env.reset(seed=seed)
        seen = [obs]
        for a in actions:
            obs, _r, terminated, truncated, _ = env.step(a.astype(np.float32))
            seen.append(obs)
            if terminated or truncated:
                break
        return seen

    first = episode(7)
    sumo_seed = env.sim.adapter.seed
    again = episode(7)
    assert len(first) == len(again)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    env.reset(seed=8)
    assert env.sim.adapter.seed != sumo_seed  # another episode seed, another SUMO seed


def test_driving_into_the_lot_edge_terminates_with_the_collision_penalty() -> None:
    weights = RewardWeights()
    env = ParkingEnv("e1", reward=weights)
    try:
        env.reset(seed=0)
        full_left = np.array([env.action_space.high[0], env.action_space.high[1]], np.float32)
        for _ in range(400):
            _obs, reward, terminated, truncated, info = env.step(full_left)
            if terminated or truncated:
                break
        assert terminated and not truncated
        assert info["outcome"] == "collision"
        assert float(reward) < -weights.collision + 1.0
        with pytest.raises(Exception, match="reset"):  # the world refuses a step after the end
            env.step(full_left)
    finally:
        env.close()


def test_standing_still_truncates_at_the_stall_time() -> None:
    env = ParkingEnv("e1", config=RunConfig(stall_time=1.0))
    try:
        env.reset(seed=0)
        stop = np.zeros(2, dtype=np.float32)
        for k in range(1, 100):  # noqa: B007 (k is checked after the loop)
            _obs, _r, terminated, truncated, info = env.step(stop)
            if terminated or truncated:
                break
        assert truncated and not terminated
        assert info["outcome"] == "timeout"
        assert k == pytest.approx(10, abs=1)  # 1 s of 0.1 s steps
    finally:
        env.close()


def test_reward_terms_follow_the_weights(env: ParkingEnv) -> None:
    env.reset(seed=0)
    obs = env.sim.reset(seed=0)  # a world observation to vary
    closer = dataclasses.replace(obs, position_error=obs.position_error - 0.5)
    w = RewardWeights(progress=2.0, heading=0.0, time=0.1, proximity=0.0)
    assert w.reward(obs, closer, Events()) == pytest.approx(2.0 * 0.5 - 0.1)
    assert w.reward(obs, obs, Events(reached_goal=True)) == pytest.approx(w.goal - 0.1)
    assert w.reward(obs, obs, Events(collision="car")) == pytest.approx(-w.collision - 0.1)
    touching = dataclasses.replace(obs, clearance=0.1)
    near = RewardWeights(time=0.0, proximity=1.0, margin=0.3)
    assert near.reward(obs, touching, Events()) == pytest.approx(-0.2)
    with pytest.raises(CosimError, match="RewardWeights.goal"):
        RewardWeights(goal=-1.0)


def test_the_random_sampler_draws_one_lot_per_episode_from_the_seed() -> None:
    env = ParkingEnv("random")
    try:
        names = [env.reset(seed=s)[1]["scenario"] for s in (3, 4, 3)]
        assert names[0] == names[2] != names[1]
        assert all(n.startswith("random_") for n in names)
    finally:
        env.close()
