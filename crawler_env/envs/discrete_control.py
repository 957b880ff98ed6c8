"""``crawler_env/DiscreteControl-v0``: closed loop, one actuation period per step."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..solver import poincare_pairs
from .discrete_gait import _GaitTask
from .evaluation import draw_context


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

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, initial_velocity_range: tuple[float, float] = (-1.0, 1.0), **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        lo, hi = (float(x) for x in initial_velocity_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise ValueError("initial_velocity_range must be a finite (low, high) pair")
        self.v_range = (lo, hi)
        self.task = _GaitTask(**kwargs)
        self.action_space = self.task.action_space
        bound = 100.0 + 10 * max(abs(lo), abs(hi))
        low = np.array([-bound, -np.pi / 2, 0.0, 0.0], dtype=np.float32)
        high = np.array(
            [bound, np.pi / 2, max(10.0, self.task.ranges[1, 1]), max(10.0, self.task.ranges[2, 1])], dtype=np.float32
        )
        self.observation_space = spaces.Box(low, high, (4,), np.float32)
        self.render_mode = render_mode
        self._v = 0.0
        self._context = self.task.ranges.mean(axis=1)
        self._action = np.zeros(self.task.space.dim)

    def _obs(self) -> np.ndarray:
        return np.concatenate([[self._v / self.task.space.velocity_unit], self._context]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._v = float(self.np_random.uniform(*self.v_range)) * self.task.space.velocity_unit
        self._context = draw_context(self.np_random, self.task.ranges)
        return self._obs(), {"velocity": self._v}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        space, n = self.task.space, self.task.n_steps
        a = space.check_actions(action)
        self._action = a[0]
        sampled = space.sample(a, self._context[None], n)
        lo, hi = sampled.dissipation_bounds(strict=False)
        v0 = self._v
        if not (np.isfinite(lo[0]) and np.isfinite(hi[0])):
            return self._obs(), self.task.failure_reward, False, False, {"valid": False, "velocity": v0}
        res = poincare_pairs(sampled, np.zeros(1, dtype=np.int64), np.array([v0]))
        self._v = float(res.v_end[0])
        average = float(res.displacement[0]) / space.period
        cost = float(space.actuation_cost(a, n)[0]) if self.task.cost_weight else 0.0
        forward = average / space.velocity_unit
        info = {
            "valid": True,
            "velocity": self._v,
            "average_velocity": average,
            "reward_forward": forward,
            "reward_ctrl": -self.task.cost_weight * cost,
        }
        return self._obs(), forward - self.task.cost_weight * cost, False, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode")
            return None
        from .render import cycle_frame

        sampled = self.task.space.sample(self._action, self._context, self.task.n_steps)
        grips = self.task.space.decode(self._action, self.task.n_steps).grips[0]
        return cycle_frame(sampled, self._v, grips, float("nan"), "DiscreteControl-v0", periods=1)
