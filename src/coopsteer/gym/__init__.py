"""Gymnasium environments: learn how to share steering authority with virtual participants.

Importing this package registers ``coopsteer/SharedSteering-v0`` (Scenario A-style overtakes,
torque action), ``coopsteer/SharedSteeringLaneChange-v0`` (one overtaking) and
``coopsteer/SharedSteeringGain-v0`` (overtakes, gain and target-lane action)::

    import gymnasium as gym
    import coopsteer.gym  # noqa: F401 - registers the environments

    env = gym.make("coopsteer/SharedSteering-v0")
    obs, info = env.reset(seed=1)

See ``docs/gym.md``.
"""

from gymnasium.envs.registration import register

from coopsteer.gym.env import SharedSteeringEnv
from coopsteer.gym.vector import SharedSteeringVectorEnv

ENTRY = "coopsteer.gym.env:SharedSteeringEnv"
#: The registered environments and their keyword arguments.
ENVIRONMENTS = {
    "coopsteer/SharedSteering-v0": {"scenario": "overtakes"},
    "coopsteer/SharedSteeringLaneChange-v0": {"scenario": "lane_change"},
    "coopsteer/SharedSteeringGain-v0": {"scenario": "overtakes", "action_mode": "gain_target"},
}
for _id, _kwargs in ENVIRONMENTS.items():
    register(
        id=_id,
        entry_point=ENTRY,
        kwargs=_kwargs,
        vector_entry_point="coopsteer.gym.vector:SharedSteeringVectorEnv",
    )

__all__ = ["ENVIRONMENTS", "SharedSteeringEnv", "SharedSteeringVectorEnv"]
