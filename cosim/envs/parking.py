"""``parkcosim/Parking-v0``: the co-simulation's world (:class:`cosim.world.ParkingSim`) as a
Gymnasium environment, one SUMO step per environment step.

Observation: a flat ``Box`` (float32), in the order :func:`obs_fields` names:

- 0-1 ``x``, ``y``: the ego's rear-axle centre in the lot frame [m];
- 2-3 ``cos_psi``, ``sin_psi``: its heading psi (counter-clockwise from +x);
- 4 ``v``: its speed [m/s], negative when reversing; 5 ``steer``: its front-wheel angle [rad];
- 6-7 ``goal_dx``, ``goal_dy``: the goal's rear-axle position, ego frame (x ahead, y left) [m];
- 8-9 ``goal_cos``, ``goal_sin``: goal heading minus ego heading;
- 10.. ``sonar_i``: the sonar ranges [m] (cars and lot walls), beams as ``SonarConfig.beam_angles``.

Action: ``Box([-max_steer, -max_decel], [max_steer, max_accel])`` (float32): commanded front-wheel
angle [rad] and signed acceleration [m/s^2]; the speed stays in ``[-max_reverse_speed, max_speed]``
(braking past a standstill reverses), as ``ParkingSim.step(command, gear=None)`` does it.

Reward (weights in :class:`RewardWeights`, all >= 0) per step::

    progress * (position error before - after)        [1/m]   towards the goal bay's centre
  + heading  * (heading error before - after)         [1/rad]
  - time                                              per step
  - proximity * max(0, margin - nearest clearance)    [1/m]   a car or the lot edge too close
  + goal (reached) - collision (hit) - no_path (driver gave up)   once, at the end

``terminated`` at the goal, on a collision or on ``no_path``; ``truncated`` at the scenario's
timeout or when the ego stood still for ``RunConfig.stall_time`` while no car moved within
``RunConfig.stall_radius`` of it (the world's :class:`Events`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from control import Command
from cosim.config import RunConfig
from cosim.errors import CosimError, SimulationError
from cosim.world.observation import Events, Observation
from cosim.world.sim import ParkingSim, wrap
from sumo_net import Scenario, random_scenario, resolve_scenario

STATE_FIELDS = (
    "x",
    "y",
    "cos_psi",
    "sin_psi",
    "v",
    "steer",
    "goal_dx",
    "goal_dy",
    "goal_cos",
    "goal_sin",
)
SEED_HIGH = 2**31 - 1  # exclusive upper bound of the seeds drawn for SUMO and random lots


def obs_fields(n_beams: int) -> tuple[str, ...]:
    """Names of the observation vector's entries for ``n_beams`` sonar beams."""
    return STATE_FIELDS + tuple(f"sonar_{i}" for i in range(n_beams))


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the module docstring); every weight is >= 0."""

    progress: float = 1.0  # [1/m] per metre the goal comes closer
    heading: float = 0.5  # [1/rad] per radian the heading error shrinks
    time: float = 0.01  # per step, to prefer short manoeuvres
    proximity: float = 0.5  # [1/m] per metre closer than `margin` to a car or the lot boundary
    margin: float = 0.3  # [m] clearance below which the proximity penalty starts
    goal: float = 10.0  # once, on reaching the goal
    collision: float = 10.0  # once, on hitting a car or the lot boundary
    no_path: float = 5.0  # once, when the run ends as no_path

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise CosimError(
                    f"RewardWeights.{name} must be a finite number >= 0, got {value!r}"
                )

    def reward(self, before: Observation, after: Observation, events: Events) -> float:
        """The reward of the step from ``before`` to ``after`` that ended with ``events``."""
        r = self.progress * (before.position_error - after.position_error)
        r += self.heading * (before.heading_error - after.heading_error)
        r -= self.time
        nearest = min(after.clearance, after.boundary_clearance)
        r -= self.proximity * max(0.0, self.margin - nearest)
        if events.reached_goal:
            r += self.goal
        if events.collision is not None:
            r -= self.collision
        if events.no_path is not None:
            r -= self.no_path
        return float(r)


@dataclass(frozen=True)
class ScenarioSampler:
    """The lot of each episode: one fixed scenario, or (``scenario=None``) a new
    :func:`sumo_net.random_scenario` per episode, its seed drawn from the episode's generator."""

    scenario: Scenario | None = None

    @classmethod
    def from_ref(cls, ref: str | Path | Scenario | None) -> ScenarioSampler:
        """``"random"`` (or None): a random lot per episode; a :class:`Scenario` or anything
        :func:`sumo_net.resolve_scenario` takes (``"e2"``, ``"random:7"``, a file): that one."""
        if ref is None or ref == "random":
            return cls(None)
        if isinstance(ref, Scenario):
            return cls(ref)
        return cls(resolve_scenario(ref))

    def sample(self, rng: np.random.Generator) -> Scenario:
        """The scenario of the next episode."""
        if self.scenario is not None:
            return self.scenario
        return random_scenario(int(rng.integers(0, SEED_HIGH)))


def _spaces(config: RunConfig) -> tuple[spaces.Box, spaces.Box]:
    """Observation and action spaces for the vehicle and sonar of ``config``."""
    p, n = config.vehicle, config.sonar.n_beams
    inf = np.inf
    low = [-inf, -inf, -1.0, -1.0, -p.max_reverse_speed, -p.max_steer, -inf, -inf, -1.0, -1.0]
    high = [inf, inf, 1.0, 1.0, p.max_speed, p.max_steer, inf, inf, 1.0, 1.0]
    obs_low = np.array(low + [0.0] * n, dtype=np.float32)
    obs_high = np.array(high + [config.sonar.max_range] * n, dtype=np.float32)
    observation = spaces.Box(obs_low, obs_high, dtype=np.float32)
    action = spaces.Box(
        np.array([-p.max_steer, -p.max_decel], dtype=np.float32),
        np.array([p.max_steer, p.max_accel], dtype=np.float32),
        dtype=np.float32,
    )
    return observation, action


def observation_vector(obs: Observation) -> np.ndarray:
    """The flat observation (:func:`obs_fields` order) of one world observation (float32)."""
    s, g = obs.ego, obs.goal
    c, si = math.cos(s.psi), math.sin(s.psi)
    dx, dy = g.x - s.x, g.y - s.y
    dpsi = wrap(g.psi - s.psi)
    state = (s.x, s.y, c, si, s.v, s.steer, c * dx + si * dy, -si * dx + c * dy)
    head = (math.cos(dpsi), math.sin(dpsi))
    return np.concatenate([state, head, obs.sonar]).astype(np.float32)


class ParkingEnv(gym.Env[np.ndarray, np.ndarray]):
    """The ego in a SUMO car park, driven by an agent's (steer, accel) (see the module docstring).

    Parameters
    ----------
    scenario:
        ``"e2"`` (default), any reference :func:`sumo_net.resolve_scenario` takes, a
        :class:`Scenario`, or ``"random"``: one random lot per episode.
    config:
        The world's :class:`RunConfig` (step length, vehicle, sonar, goal tolerances, stall time).
        Its ``seed`` seeds the first ``reset()`` that is given no seed.
    reward:
        The reward's weights.
    cache_size:
        How many scenarios keep their built SUMO files (a fixed scenario is built once).

    libsumo runs one simulation per process: use one environment per process (Gymnasium's
    ``AsyncVectorEnv`` for several).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: str | Path | Scenario | None = "e2",
        config: RunConfig | None = None,
        reward: RewardWeights | None = None,
        render_mode: str | None = None,
        cache_size: int = 4,
    ) -> None:
        if render_mode is not None:
            raise CosimError(f"render_mode {render_mode!r} is not supported: leave it None")
        if not (isinstance(cache_size, int) and cache_size >= 1):
            raise CosimError(f"cache_size must be an integer >= 1, got {cache_size!r}")
        self.config = config or RunConfig()
        self.sampler = ScenarioSampler.from_ref(scenario)
        self.weights = reward or RewardWeights()
        self.cache_size = cache_size
        self.observation_space, action_space = _spaces(self.config)
        self.action_space = action_space
        self._low, self._high = action_space.low, action_space.high
        self.fields = obs_fields(self.config.sonar.n_beams)
        self._sims: OrderedDict[str, ParkingSim] = OrderedDict()
        self._sim: ParkingSim | None = None
        self._last: Observation | None = None
        self._seeded = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode: draw the scenario and SUMO's seed from the episode generator, restart
        SUMO, settle the parked cars; the first observation and its info."""
        if seed is None and not self._seeded:
            seed = self.config.seed  # deterministic by default
        super().reset(seed=seed)
        self._seeded = True
        scenario = self.sampler.sample(self.np_random)
        sumo_seed = int(self.np_random.integers(0, SEED_HIGH))
        sim = self._sim_for(scenario)
        self._last = sim.reset(seed=sumo_seed)
        return observation_vector(self._last), self._info(self._last, sim.events)

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One SUMO step with the action's (steer [rad], accel [m/s^2]), clipped to the space."""
        if self._sim is None or self._last is None:
            raise CosimError("the environment has not been reset: call env.reset() first")
        a = np.clip(np.asarray(action, dtype=float).reshape(2), self._low, self._high)
        obs, events = self._sim.step(Command(float(a[0]), float(a[1])), gear=None)
        reward = self.weights.reward(self._last, obs, events)
        self._last = obs
        terminated = events.terminated
        truncated = events.truncated and not terminated
        return observation_vector(obs), reward, terminated, truncated, self._info(obs, events)

    def close(self) -> None:
        """Close SUMO and remove every built scenario's files."""
        while self._sims:
            _, sim = self._sims.popitem()
            sim.close()
        self._sim = self._last = None

    @property
    def sim(self) -> ParkingSim:
        """The world of the current episode (valid after :meth:`reset`)."""
        if self._sim is None:
            raise CosimError("the environment has not been reset: call env.reset() first")
        return self._sim

    def _sim_for(self, scenario: Scenario) -> ParkingSim:
        """The (cached) world of ``scenario``; the previous episode's SUMO is closed first."""
        if self._sim is not None:
            try:
                self._sim.adapter.close()  # libsumo holds one simulation per process
            except SimulationError:
                pass  # not running
        key = scenario.name
        sim = self._sims.pop(key, None)
        if sim is None or sim.scenario != scenario:
            if sim is not None:
                sim.close()
            sim = ParkingSim(scenario, self.config)
        self._sims[key] = sim
        while len(self._sims) > self.cache_size:
            _, old = self._sims.popitem(last=False)
            old.close()
        self._sim = sim
        return sim

    def _info(self, obs: Observation, events: Events) -> dict[str, Any]:
        """Deterministic per-step extras (no wall times)."""
        return {
            "scenario": self.sim.scenario.name,
            "t": obs.t,
            "outcome": events.outcome,
            "is_success": events.reached_goal,
            "position_error": obs.position_error,
            "heading_error": obs.heading_error,
            "clearance": obs.clearance,
            "boundary_clearance": obs.boundary_clearance,
        }
