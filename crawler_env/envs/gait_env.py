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
    """``Box(-1, 1, (dim,), float32)``: every action of a task's gait space."""
    return spaces.Box(-1.0, 1.0, (task.dim,), np.float32)


def context_space(task: GaitTask) -> spaces.Box:
    """The box of contexts ``[slope, friction_scale, mass_scale]`` a task draws from, float32."""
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
        res = self.task.evaluate(a, self._context[None], validate=False)  # a checked above, the context drawn in its ranges
        info = res.item(0)
        self._last = (a[0], info["velocity"])
        if self.render_mode == "human":
            self.render()
        return self._context.astype(np.float32), float(res.reward[0]), True, False, info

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

    Same numbers, and the same ``info`` layout, as Gymnasium's ``SyncVectorEnv`` over ``num_envs``
    single envs seeded ``seed, seed + 1, ...``, in each of Gymnasium's autoreset modes (chosen with
    ``gym.make_vec(id, n, autoreset_mode=...)``):

    - ``SAME_STEP`` (default, what stable-baselines3 expects): every episode is one step, so each step
      returns the next episodes' contexts, and ``info["final_obs"]`` (object array, shape (n,)) and
      ``info["final_info"]`` (a dict of arrays of shape (n,), with ``_key`` masks) the finished ones'.
    - ``NEXT_STEP``: a step returns the finished episodes' observations and step info; the next step
      resets them (reward 0, not terminated) and ignores their actions.
    - ``DISABLED``: the caller resets finished envs with ``reset(options={"reset_mask": mask})``;
      stepping one that was not reset raises ``RuntimeError``.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.SAME_STEP}
    make_task: Callable[..., GaitTask]
    env_class: type[GaitEnv] = GaitEnv

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        **kwargs: Any,
    ):
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError("max_episode_steps must be >= 1")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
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
        self._randomised = self.task.ranges.randomised
        self._done = np.zeros(self.num_envs, dtype=bool)  # finished, not reset yet (NEXT_STEP, DISABLED)
        self._last_actions = np.zeros((self.num_envs, self.task.dim))  # what render draws (zeros: the rest gait)
        self._last_velocity = np.full(self.num_envs, np.nan)
        self._last_contexts = self._contexts.copy()

    @property
    def contexts(self) -> np.ndarray:
        """The current episodes' contexts, shape (num_envs, 3)."""
        return self._contexts.copy()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        mask = np.ones(self.num_envs, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) with a True value")
        if seed is not None:
            seeds = list(seed) if isinstance(seed, (list, tuple)) else [seed + i for i in range(self.num_envs)]
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset needs {self.num_envs} seeds, got {len(seeds)}")
            for i in np.flatnonzero(mask):
                self._rngs[i] = gym.utils.seeding.np_random(seeds[i])[0]
            self.np_random = self._rngs[0]
        self._redraw(mask)
        self._done[mask] = False
        return self._contexts.astype(np.float32), {}

    def _redraw(self, mask: np.ndarray) -> None:
        if not self._randomised:  # every draw is the nominal context (a few us per env and step saved)
            return
        for i in np.flatnonzero(mask):
            self._contexts[i] = self.task.ranges.draw(self._rngs[i])

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, self.task.dim):
            raise ValueError(f"actions must have shape {(self.num_envs, self.task.dim)}, got {actions.shape}")
        n = self.num_envs
        if self.autoreset_mode == AutoresetMode.DISABLED and self._done.any():
            raise RuntimeError(
                f"envs {np.flatnonzero(self._done).tolist()} finished: reset them with reset(options={{'reset_mask': mask}})"
            )
        run = ~self._done if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.ones(n, dtype=bool)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        info: dict[str, Any] = {}
        if run.any():
            every = bool(run.all())
            a = self.task.space.check_actions(actions if every else actions[run])  # validated (and clipped) once
            ctx = self._contexts if every else self._contexts[run]
            res = self.task.evaluate(a, ctx, validate=False)  # the contexts drawn in their ranges
            rewards[run] = res.reward
            terminated[run] = True
            step_info = _masked(res.info(), run)
            self._last_actions[run] = a
            self._last_velocity[run] = res.velocity
            self._last_contexts[run] = self._contexts[run]
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            final = self._contexts.astype(np.float32)
            self._redraw(run)
            final_obs = np.fromiter(final, dtype=object, count=n)  # each env's row, as SyncVectorEnv gives them
            info = {"final_obs": final_obs, "_final_obs": run.copy(), "final_info": step_info, "_final_info": run.copy()}
        else:
            reset = self._done.copy()
            if reset.any():  # NEXT_STEP: the finished envs start their next episode now
                self._redraw(reset)
            if run.any():
                info = step_info
            self._done = run.copy()
        # as TimeLimit flags a single env: with max_episode_steps=1 (the registration) the one step is also the limit
        truncated = terminated & (self.max_episode_steps == 1)
        return self._contexts.astype(np.float32), rewards, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per env of its last gait (``render_mode="rgb_array"``), as ``SyncVectorEnv`` returns."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array' to make_vec")
            return None
        env = self.env_class.__new__(self.env_class)  # a single env of this task, to draw with
        GaitEnv.__init__(env, self.task, "rgb_array")
        frames = []
        for i in range(self.num_envs):
            env._context = self._last_contexts[i]
            env._last = (self._last_actions[i], float(self._last_velocity[i]))
            frames.append(env.render())
        return tuple(frames)


def _autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """An ``AutoresetMode``, its value (``"SameStep"``) or its name in any case (``"same_step"``)."""
    if isinstance(mode, AutoresetMode):
        return mode
    key = str(mode).replace("_", "").lower()
    for m in AutoresetMode:
        if key in (m.value.lower(), m.name.replace("_", "").lower()):
            return m
    raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, got {mode!r}")


def _masked(info: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """Per-env info arrays of the envs in ``mask`` laid out as Gymnasium's vector envs do: arrays of shape
    (num_envs,) with zeros elsewhere, each with its ``_key`` mask."""
    out: dict[str, np.ndarray] = {}
    if mask.all():  # every env stepped (the common case): the arrays as they are, fresh from the step
        for key, values in info.items():
            out[key] = values
            out["_" + key] = mask.copy()
        return out
    for key, values in info.items():
        full = np.zeros(mask.shape[0], dtype=values.dtype)
        full[mask] = values
        out[key] = full
        out["_" + key] = mask.copy()
    return out
