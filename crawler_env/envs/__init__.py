"""Gymnasium environments (the only layer, with registration, that imports gymnasium)."""

from gymnasium.envs.registration import register, registry

from .continuous_gait import ContinuousGaitEnv, ContinuousGaitVectorEnv, body_gait_task
from .discrete_control import DiscreteControlEnv
from .discrete_gait import DiscreteGaitEnv, DiscreteGaitVectorEnv, discrete_gait_task
from .gait_env import GaitEnv, GaitVectorEnv

__all__ = [
    "DiscreteGaitEnv",
    "DiscreteGaitVectorEnv",
    "ContinuousGaitEnv",
    "ContinuousGaitVectorEnv",
    "DiscreteControlEnv",
    "GaitEnv",
    "GaitVectorEnv",
    "discrete_gait_task",
    "body_gait_task",
    "ENV_IDS",
]

ENV_IDS = ("crawler_env/DiscreteGait-v0", "crawler_env/ContinuousGait-v0", "crawler_env/DiscreteControl-v0")


def _register() -> None:
    if ENV_IDS[0] in registry:
        return
    register(
        id=ENV_IDS[0],
        entry_point="crawler_env.envs.discrete_gait:DiscreteGaitEnv",
        vector_entry_point="crawler_env.envs.discrete_gait:DiscreteGaitVectorEnv",
        max_episode_steps=1,
    )
    register(
        id=ENV_IDS[1],
        entry_point="crawler_env.envs.continuous_gait:ContinuousGaitEnv",
        vector_entry_point="crawler_env.envs.continuous_gait:ContinuousGaitVectorEnv",
        max_episode_steps=1,
    )
    register(id=ENV_IDS[2], entry_point="crawler_env.envs.discrete_control:DiscreteControlEnv", max_episode_steps=50)


_register()
