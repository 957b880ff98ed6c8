"""Gymnasium environments (the only layer, with registration, that imports gymnasium)."""

from gymnasium.envs.registration import register, registry

from .continuous_gait import ContinuousGaitEnv
from .discrete_control import DiscreteControlEnv
from .discrete_gait import DiscreteGaitEnv, DiscreteGaitVectorEnv

__all__ = ["DiscreteGaitEnv", "DiscreteGaitVectorEnv", "ContinuousGaitEnv", "DiscreteControlEnv", "ENV_IDS"]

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
    register(id=ENV_IDS[1], entry_point="crawler_env.envs.continuous_gait:ContinuousGaitEnv", max_episode_steps=1)
    register(id=ENV_IDS[2], entry_point="crawler_env.envs.discrete_control:DiscreteControlEnv", max_episode_steps=50)


_register()
