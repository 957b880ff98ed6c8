"""Evaluate any policy (SB3 model or baseline) on a gait env: velocity, range, convergence check."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from crawler_env import limit_cycles
from crawler_env.envs import DiscreteControlEnv

from .closed_loop import ClosedLoopCheck, closed_loop_check
from .convergence import ConvergenceCheck, convergence_check


@dataclass(frozen=True)
class GaitReport:
    """A policy's gait on one env.

    Attributes:
        action: the deterministic action (the gait), shape (d,).
        guaranteed_velocity: lowest average velocity over all cycles, m/s.
        velocity_range: (low, high) over all cycles, m/s.
        reward: the env's reward for the gait.
        check: the convergence check of the gait held fixed (open loop).
        closed_loop: on a closed-loop env (``DiscreteControl-v0``), the closed-loop check of the
            policy itself; None elsewhere.
    """

    action: np.ndarray
    guaranteed_velocity: float
    velocity_range: tuple[float, float]
    reward: float
    check: ConvergenceCheck
    closed_loop: ClosedLoopCheck | None = None

    @property
    def converges_regardless(self) -> bool:
        """One regime from every initial state: the closed loop's where there is one, else the gait's."""
        return self.closed_loop.converges_regardless if self.closed_loop else self.check.converges_regardless


def evaluate_gait(policy, env_id: str, env_kwargs: dict | None = None, seed: int = 0) -> GaitReport:
    """Run one deterministic episode step of ``policy`` and check the gait it chose."""
    env = gym.make(env_id, **(env_kwargs or {}))
    obs, _ = env.reset(seed=seed)
    action, _ = policy.predict(obs, deterministic=True)
    action = np.asarray(action, dtype=np.float64).reshape(-1)
    _, reward, _, _, info = env.step(action)
    base = env.unwrapped
    sampled = base.task.sample(action, base.context)
    check = convergence_check(sampled)
    if "velocity_low" in info:
        low, high = float(info["velocity_low"]), float(info["velocity_high"])
    else:  # a closed-loop env rewards one period: the chosen gait held fixed, as a gait env would report it
        lc = limit_cycles(sampled, strict=False)[0]
        low, high = lc.velocity_range
    closed = None
    if isinstance(base, DiscreteControlEnv):
        closed = closed_loop_check(policy, base.task, base.context)
    return GaitReport(action, low, (low, high), float(reward), check, closed)
