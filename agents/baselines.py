"""Direct-optimisation baselines on the gait action space: random search and CMA-ES.

Both evaluate whole populations in one batched solve (``env.unwrapped.task.evaluate``) and
expose SB3's ``predict`` so that evaluation treats them like trained models. They optimise the
nominal context (the middle of the context ranges): the reference optimum RL agents are measured
against. On ``DiscreteControl-v0`` they optimise the gait held fixed period after period.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np


def _task(env_id: str, env_kwargs: dict | None):
    """The env's ``GaitTask`` (every crawler_env env has one): populations are scored through it."""
    return gym.make(env_id, **(env_kwargs or {})).unwrapped.task


@dataclass
class _Baseline:
    env_id: str
    env_kwargs: dict | None = None
    seed: int = 0
    context: np.ndarray | None = None  # [slope, friction_scale, mass_scale] to optimise at; None: the nominal one
    # scores a population (actions (B, d), contexts (B, 3)) -> rewards (B,); None: this process, one batched
    # solve; agents.distributed.RayPopulationScorer: sub-batches on Ray actors, the same rewards
    scorer: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    best_action: np.ndarray | None = None
    best_reward: float = -np.inf
    curve: list[tuple[int, float, float]] = field(default_factory=list)  # (evaluations, best reward, seconds)

    def _evaluate(self, actions: np.ndarray) -> np.ndarray:
        ctx = self._task.ranges.nominal if self.context is None else np.asarray(self.context, dtype=float)
        if self.scorer is not None:
            return np.asarray(self.scorer(actions, np.tile(ctx, (len(actions), 1))), dtype=float)
        return self._task.evaluate(actions, ctx).reward

    def _record(self, actions: np.ndarray, rewards: np.ndarray, evals: int, t0: float) -> None:
        j = int(np.argmax(rewards))
        if rewards[j] > self.best_reward:
            self.best_reward, self.best_action = float(rewards[j]), np.array(actions[j], dtype=np.float32)
        self.curve.append((evals, self.best_reward, time.perf_counter() - t0))

    def predict(self, observation: np.ndarray, state=None, episode_start=None, deterministic: bool = False):
        """SB3's signature: the best action found, for one observation or a batch."""
        if self.best_action is None:
            raise RuntimeError("call learn() before predict()")
        obs = np.asarray(observation)
        batched = obs.ndim > 1
        action = np.tile(self.best_action, (obs.shape[0], 1)) if batched else self.best_action.copy()
        return action, state


@dataclass
class RandomSearchBaseline(_Baseline):
    """Uniform random search over ``[-1, 1]^d`` in batches of ``batch`` gaits."""

    batch: int = 64

    def learn(self, total_timesteps: int) -> RandomSearchBaseline:
        """Score ``total_timesteps`` random gaits in batches; keep the best (``best_action``, ``curve``)."""
        self._task = _task(self.env_id, self.env_kwargs)
        rng = np.random.default_rng(self.seed)
        t0, evals = time.perf_counter(), 0
        while evals < total_timesteps:
            n = min(self.batch, total_timesteps - evals)
            actions = rng.uniform(-1, 1, (n, self._task.space.dim))
            evals += n
            self._record(actions, self._evaluate(actions), evals, t0)
        return self


@dataclass
class CMAESBaseline(_Baseline):
    """CMA-ES (``cma`` package) within the box ``[-1, 1]^d``; one generation per batched solve."""

    sigma0: float = 0.5
    popsize: int = 16

    def learn(self, total_timesteps: int) -> CMAESBaseline:
        """Run CMA-ES for ``total_timesteps`` gait evaluations, each generation one batched solve."""
        import cma

        self._task = _task(self.env_id, self.env_kwargs)
        d = self._task.space.dim
        es = cma.CMAEvolutionStrategy(
            np.zeros(d), self.sigma0, {"bounds": [-1, 1], "popsize": self.popsize, "seed": self.seed + 1, "verbose": -9}
        )
        t0, evals = time.perf_counter(), 0
        while evals < total_timesteps:
            actions = np.clip(np.array(es.ask()), -1, 1)
            rewards = self._evaluate(actions)
            es.tell(list(actions), list(-rewards))
            evals += len(actions)
            self._record(actions, rewards, evals, t0)
        return self
