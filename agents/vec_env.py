"""stable-baselines3 ``VecEnv`` over a Gymnasium vector env (native one when the id has it)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv


class NativeVecEnv(VecEnv):
    """Adapter: a Gymnasium ``VectorEnv`` with ``SAME_STEP`` autoreset as an SB3 ``VecEnv``.

    SB3 resets finished envs in the same step and passes their last observation as
    ``info["terminal_observation"]``: exactly Gymnasium's ``SAME_STEP`` mode with
    ``info["final_obs"]``.
    """

    def __init__(self, venv: gym.vector.VectorEnv):
        mode = venv.metadata.get("autoreset_mode")
        if mode != gym.vector.AutoresetMode.SAME_STEP:
            raise ValueError(f"NativeVecEnv needs a SAME_STEP vector env, got autoreset_mode={mode!r}")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos: list[dict[str, Any]] = []
        finished = info.get("final_info", {})  # SAME_STEP: a finished episode's step info lives here
        for i in range(self.num_envs):
            item = {k: v[i] for k, v in info.items() if not k.startswith("_") and k not in ("final_obs", "final_info")}
            item.update({k: v[i] for k, v in finished.items() if not k.startswith("_") and finished["_" + k][i]})
            if done[i]:
                item["terminal_observation"] = info["final_obs"][i]
                item["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos.append(item)
        return obs, rew.astype(np.float32), done, infos

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


def make_sb3_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any] | None = None) -> VecEnv:
    """The native vector env when ``env_id`` has one, else SB3's ``DummyVecEnv`` of single envs."""
    env_kwargs = env_kwargs or {}
    spec = gym.spec(env_id)
    if spec.vector_entry_point is not None:
        venv = NativeVecEnv(gym.make_vec(env_id, num_envs=n_envs, **env_kwargs))
    else:
        from stable_baselines3.common.env_util import make_vec_env

        venv = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    venv.seed(seed)
    return venv
