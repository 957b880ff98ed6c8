"""The shells every gait env shares: a one-step env and a native vector env over a ``GaitTask``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..tasks import GaitTask


def action_space(task: GaitTask) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, (task.dim,), np.float32)


def context_space(task: GaitTask) -> spaces.Box:
    return spaces.Box(*task.ranges.box(), (3,), np.float32)


class GaitEnv(gym.Env):
    """One episode, one step: the action is a whole gait, the reward its asymptotic average velocity.

    ``task`` (public) is the env's ``GaitTask``: agents reach the physics through it, and
    ``context`` is the context drawn at the last reset (the observation, as float64).
    Subclasses give the task and the rendering details.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}
    title = "gait"

    def __init__(self, task: GaitTask, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task = task
        self.action_space = action_space(task)
        self.observation_space = context_space(task)
        self.render_mode = render_mode
        self._context = task.ranges.nominal
        self._last: tuple[np.ndarray, float] | None = None

    @property
    def context(self) -> np.ndarray:
        """``[slope, friction_scale, mass_scale]`` of the current episode, shape (3,)."""
        return self._context.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._context = self.task.ranges.draw(self.np_random)
        self._last = None
        return self._context.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = self.task.space.check_actions(action)
        if a.shape[0] != 1:
            raise ValueError(f"action must have shape ({self.task.dim},), got {np.shape(action)}")
        res = self.task.evaluate(a, self._context)
        info = res.item(0)
        info.update(self._extra_info(a[0]))
        self._last = (a[0], info["velocity"])
        if self.render_mode == "human":
            self.render()
        return self._context.astype(np.float32), float(res.reward[0]), True, False, info

    def _extra_info(self, action: np.ndarray) -> dict:
        return {}

    def _grips(self, action: np.ndarray) -> np.ndarray | None:
        return None

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from .render import cycle_frame, show

        action = self._last[0] if self._last else np.zeros(self.task.dim)
        velocity = self._last[1] if self._last else float("nan")
        sampled = self.task.sample(action, self._context)
        v0 = velocity if np.isfinite(velocity) else 0.0
        title = f"{self.title}, context {np.round(self._context, 3).tolist()}"
        frame = cycle_frame(sampled, v0, self._grips(action), velocity, title)
        if self.render_mode == "human":
            show(frame)
            return None
        return frame


class GaitVectorEnv(VectorEnv):
    """Native vector version of a one-step gait env: the whole batch in one batched solve.

    Same numbers as ``num_envs`` single envs seeded ``seed, seed + 1, ...``. Autoreset mode is
    ``SAME_STEP`` (every episode is one step): the returned observation is the next episode's
    context and ``info["final_obs"]`` holds the finished one's.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}
    make_task: Callable[..., GaitTask]

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None, **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError("max_episode_steps must be >= 1")
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps  # every episode lasts one step, within any limit
        self.task = type(self).make_task(**kwargs)
        self.render_mode = render_mode
        self.single_action_space = action_space(self.task)
        self.single_observation_space = context_space(self.task)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self._contexts = np.tile(self.task.ranges.nominal, (self.num_envs, 1))

    @property
    def contexts(self) -> np.ndarray:
        """The current episodes' contexts, shape (num_envs, 3)."""
        return self._contexts.copy()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if seed is not None:
            seeds = seed if isinstance(seed, (list, tuple)) else [seed + i for i in range(self.num_envs)]
            self._rngs = [gym.utils.seeding.np_random(s)[0] for s in seeds]
            self.np_random = self._rngs[0]
        self._contexts = np.stack([self.task.ranges.draw(r) for r in self._rngs])
        return self._contexts.astype(np.float32), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, self.task.dim):
            raise ValueError(f"actions must have shape {(self.num_envs, self.task.dim)}, got {actions.shape}")
        res = self.task.evaluate(actions, self._contexts)
        final = self._contexts.astype(np.float32)
        self._contexts = np.stack([self.task.ranges.draw(r) for r in self._rngs])
        info = res.info()
        info["final_obs"] = np.array(list(final), dtype=object)
        info["_final_obs"] = np.ones(self.num_envs, dtype=bool)
        done = np.ones(self.num_envs, dtype=bool)
        return self._contexts.astype(np.float32), res.reward.astype(np.float64), done, np.zeros(self.num_envs, dtype=bool), info
