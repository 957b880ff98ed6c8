"""Policy pieces for crawler envs: observations scaled by the ranges they are drawn from.

A context ``[slope, friction_scale, mass_scale]`` drawn from, say, ``slope_range [0, 0.2]`` and
``friction_scale_range [0.7, 1.3]`` varies by a few tenths around offsets of 0 and 1: fed raw to
an MLP, the policy barely sees which terrain it is on. ``RangeScaler`` maps each entry from its
range to ``[-1, 1]`` (an entry whose range has no width is centred), inside the policy, so a saved
model predicts from raw observations and every evaluation path sees the same thing.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


class RangeScaler(BaseFeaturesExtractor):
    """Features ``(obs - centre) / half_width`` per entry, from the ranges ``low``, ``high`` (shape (n,))."""

    def __init__(self, observation_space: gym.spaces.Box, low: list[float], high: list[float]):
        super().__init__(observation_space, features_dim=int(np.prod(observation_space.shape)))
        lo, hi = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        if lo.shape != observation_space.shape or hi.shape != lo.shape or np.any(hi < lo):
            raise ValueError(f"RangeScaler needs low <= high of shape {observation_space.shape}, got {lo}, {hi}")
        half = np.where(hi > lo, 0.5 * (hi - lo), 1.0)
        self.register_buffer("centre", torch.as_tensor(0.5 * (lo + hi), dtype=torch.float32))
        self.register_buffer("half_width", torch.as_tensor(half, dtype=torch.float32))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return (observations.flatten(1) - self.centre) / self.half_width


def observation_ranges(env: gym.Env) -> tuple[list[float], list[float]]:
    """The ranges a crawler env's observations are drawn from: its task's context ranges, and for a
    closed-loop env (``DiscreteControl-v0``, velocity first, in units of ``stroke / period``) its
    initial velocity range widened to the unit."""
    base = env.unwrapped
    r = base.task.ranges.array
    low, high = list(r[:, 0]), list(r[:, 1])
    if base.observation_space.shape[0] == len(low) + 1:
        v_lo, v_hi = getattr(base, "v_range", (-1.0, 1.0))
        low, high = [min(v_lo, -1.0), *low], [max(v_hi, 1.0), *high]
    return [float(x) for x in low], [float(x) for x in high]
