"""Gymnasium environments over the co-simulation (the optional extra ``parkcosim[gym]``).

Importing this package registers ``parkcosim/Parking-v0``, so both forms work::

    import cosim.envs, gymnasium as gym
    env = gym.make("parkcosim/Parking-v0", scenario="e2")
    env = gym.make("cosim.envs:parkcosim/Parking-v0")  # Gymnasium imports cosim.envs itself

See :class:`cosim.envs.parking.ParkingEnv` for the observation, action and reward.
"""

from __future__ import annotations

import gymnasium as gym

from cosim.envs.parking import ParkingEnv, RewardWeights, ScenarioSampler

ENV_ID = "parkcosim/Parking-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="cosim.envs.parking:ParkingEnv")

__all__ = ["ENV_ID", "ParkingEnv", "RewardWeights", "ScenarioSampler"]
