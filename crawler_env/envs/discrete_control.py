"""``crawler_env/DiscreteControl-v0``: closed loop, one actuation period per step."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .. import validation as check
from .discrete_gait import discrete_gait_task
from .gait_env import action_space


class DiscreteControlEnv(gym.Env):
    """
    ## Description
    The crawler of ``DiscreteGait-v0`` in closed loop: every step is one actuation period
    with the gait chosen for it, starting from the barycentre velocity the previous period
    left. Holding one gait fixed, the per-step reward converges to that gait's asymptotic
    average velocity (the Poincare orbit converges to the limit cycle, ``th:Abs_gen``).

    ## Action Space
    As ``DiscreteGait-v0``: ``Box(-1, 1, (d,), float32)``, clipped; NaN raises ``ValueError``.

    ## Observation Space
    ``Box(low, high, (4,), float32)`` (velocity within +-(100 + 10 max|initial range|)):

    | index | quantity | unit |
    |---|---|---|
    | 0 | barycentre velocity at the start of the period / (stroke / period) | - |
    | 1 | ground slope | rad |
    | 2 | friction scale | - |
    | 3 | mass scale | - |

    ## Rewards
    The period's average velocity ``(xbar(T) - xbar(0)) / T`` over ``stroke / period``, minus
    ``actuation_cost_weight`` times the actuation cost.

    ## Starting State
    Velocity uniform in ``initial_velocity_range`` (in units of ``stroke / period``) and a
    context drawn as in ``DiscreteGait-v0``, both from ``np_random``.

    ## Episode End
    Never terminates; truncated by ``TimeLimit`` (``max_episode_steps=50`` at registration).

    ## Arguments
    Those of ``DiscreteGait-v0`` (except the reward mode), and `initial_velocity_range`
    (float, float), default (-1, 1).

    ## The task
    ``env.unwrapped.task`` is the ``crawler_env.tasks.GaitTask`` of ``DiscreteGait-v0``; each step is
    its ``task.period(action, context, v)``. ``env.unwrapped.context`` and ``.velocity`` are the state.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, initial_velocity_range: tuple[float, float] = (-1.0, 1.0), **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        pair = check.finite_array("initial_velocity_range", initial_velocity_range)
        if pair.shape != (2,) or pair[0] > pair[1]:
            raise ValueError(f"initial_velocity_range must be a (low, high) pair, low <= high; got {initial_velocity_range!r}")
        lo, hi = float(pair[0]), float(pair[1])
        self.v_range = (lo, hi)
        self.task = discrete_gait_task(**kwargs)
        self.action_space = action_space(self.task)
        bound = 100.0 + 10 * max(abs(lo), abs(hi))
        c_low, c_high = self.task.ranges.box()
        low = np.concatenate([[-bound], c_low]).astype(np.float32)
        high = np.concatenate([[bound], c_high]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, (4,), np.float32)
        self.render_mode = render_mode
        self._v = 0.0
        self._context = self.task.ranges.nominal
        self._action = np.zeros(self.task.dim)

    @property
    def context(self) -> np.ndarray:
        """``[slope, friction_scale, mass_scale]`` of the current episode, shape (3,)."""
        return self._context.copy()

    @property
    def velocity(self) -> float:
        """Barycentre velocity at the start of the next period, m/s."""
        return self._v

    def _obs(self) -> np.ndarray:
        return np.concatenate([[self._v / self.task.space.velocity_unit], self._context]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._v = float(self.np_random.uniform(*self.v_range)) * self.task.space.velocity_unit
        self._context = self.task.ranges.draw(self.np_random)
        return self._obs(), {"velocity": self._v}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = self.task.space.check_actions(action)
        if a.shape[0] != 1:
            raise ValueError(f"action must have shape ({self.task.dim},), got {np.shape(action)}")
        self._action = a[0]
        res = self.task.period(a, self._context, self._v)
        self._v = res.v_end
        info = {
            "valid": res.valid,
            "velocity": self._v,
            "average_velocity": res.average_velocity,
            "reward_forward": res.reward_forward,
            "reward_ctrl": res.reward_ctrl,
            "actuation_cost": res.actuation_cost,
        }
        return self._obs(), res.reward, False, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode")
            return None
        from .render import cycle_frame

        sampled = self.task.sample(self._action, self._context)
        grips = self.task.space.decode(self._action, self.task.n_steps).grips[0]
        return cycle_frame(sampled, self._v, grips, float("nan"), "DiscreteControl-v0", periods=1)
