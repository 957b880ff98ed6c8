"""Contextual evaluation: one policy across terrains, against the per-context optimum.

For an env whose task randomises its context, a fixed grid of held-out contexts (slope x friction
scale x mass scale, spanning the ranges); in each, the reward of the policy's gait (it sees the
context), of CMA-ES run at that context with a stated budget (the per-context optimum), of the
context-blind gait (CMA-ES at the nominal context, deployed everywhere) and the mean of random gaits;
and the **normalised score** ``(r - r_random) / (r_opt - r_random)``, 1 at the optimum (above 1 where
the policy beats CMA-ES's budget), 0 at chance.
Rewards are velocities over ``velocity_unit`` (minus costs), ``failure_reward`` for a gait without
attractor, so a plain ratio to the optimum would be undefined where no gait climbs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .baselines import CMAESBaseline


@dataclass(frozen=True)
class ContextualReport:
    """Per held-out context (rows, shape (K,) unless noted) and the summary.

    Attributes:
        contexts: the grid, shape (K, 3) as ``[slope, friction_scale, mass_scale]``.
        policy, optimum, blind, random_mean: rewards of the policy's gait, per-context CMA-ES, the
            context-blind gait and the random gaits' mean.
        policy_velocity, optimum_velocity: guaranteed velocities (m/s; NaN where the gait is invalid).
        score: normalised score of the policy.
        mean_score, worst_score: over the grid.
        beats_blind: the policy is at least as good as the blind gait in every context where they differ.
        blind_is_optimum: per context, the blind gait does at least as well as CMA-ES run there: always
            at the nominal context, where both are the same CMA-ES run (so there ``beats_blind`` asks the
            policy to match CMA-ES's optimum exactly), and wherever the budget left CMA-ES short of it.
        beats_blind_elsewhere: ``beats_blind`` over the other contexts (where reading the context wins
            something over the blind gait).
        budget: CMA-ES evaluations per context; random_gaits: gaits averaged for ``random_mean``.
    """

    contexts: np.ndarray
    policy: np.ndarray
    optimum: np.ndarray
    blind: np.ndarray
    random_mean: np.ndarray
    policy_velocity: np.ndarray
    optimum_velocity: np.ndarray
    score: np.ndarray
    mean_score: float
    worst_score: float
    beats_blind: bool
    blind_is_optimum: np.ndarray
    beats_blind_elsewhere: bool
    budget: int
    random_gaits: int

    def to_dict(self) -> dict:
        """The report as JSON-ready values (arrays as lists), as in ``metrics.json``."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


def context_grid(ranges, per_axis: tuple[int, int, int] = (3, 3, 2)) -> np.ndarray:
    """A fixed grid over the context ranges (an axis without width gets one point), shape (K, 3)."""
    r = ranges.array
    axes = [np.linspace(lo, hi, n) if hi > lo else np.array([lo]) for (lo, hi), n in zip(r, per_axis)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def contextual_evaluation(
    policy, env_id: str, env_kwargs: dict | None, budget: int = 512, random_gaits: int = 256, seed: int = 0, grid=None
) -> ContextualReport:
    """Evaluate ``policy`` (SB3's ``predict``; it observes the context) on the held-out grid of ``env_id``."""
    import gymnasium as gym

    env = gym.make(env_id, **(env_kwargs or {}))
    task = env.unwrapped.task
    contexts = context_grid(task.ranges) if grid is None else np.asarray(grid, dtype=float)
    if contexts.ndim != 2 or contexts.shape[1] != task.ranges.array.shape[0]:
        raise ValueError("contexts must be rows [slope, friction_scale, mass_scale]")
    if env.observation_space.shape[0] == contexts.shape[1]:  # a gait env: the policy picks a gait per context
        actions, _ = policy.predict(contexts.astype(np.float32), deterministic=True)
        mine = task.evaluate(np.asarray(actions, dtype=float).reshape(len(contexts), -1), contexts)
        mine_reward, mine_velocity = mine.reward, np.where(mine.valid, mine.velocity, np.nan)
    else:  # the closed loop (DiscreteControl-v0): its asymptotic reward per period, from rest
        runs = [closed_loop_from_rest(policy, task, ctx) for ctx in contexts]
        mine_reward, mine_velocity = np.array([r[0] for r in runs]), np.array([r[1] for r in runs])
    blind_gait = CMAESBaseline(env_id, env_kwargs, seed).learn(budget).best_action
    blind = task.evaluate(np.tile(blind_gait, (len(contexts), 1)), contexts).reward
    rng = np.random.default_rng(seed)
    optimum, optimum_v, random_mean = (np.empty(len(contexts)) for _ in range(3))
    for k, ctx in enumerate(contexts):
        best = CMAESBaseline(env_id, env_kwargs, seed, context=ctx).learn(budget)
        res = task.evaluate(best.best_action, ctx)
        optimum[k], optimum_v[k] = res.reward[0], res.velocity[0] if res.valid[0] else np.nan
        random_mean[k] = task.evaluate(rng.uniform(-1, 1, (random_gaits, task.dim)), ctx).reward.mean()
    span = optimum - random_mean
    score = np.where(span > 0, (mine_reward - random_mean) / np.where(span > 0, span, 1.0), 1.0)
    differ = ~_same(mine_reward, blind)
    optimal = _same(optimum, blind) | (blind > optimum)
    return ContextualReport(
        contexts,
        mine_reward,
        optimum,
        blind,
        random_mean,
        mine_velocity,
        optimum_v,
        score,
        float(score.mean()),
        float(score.min()),
        bool(np.all(mine_reward[differ] >= blind[differ])),
        optimal,
        bool(np.all(mine_reward[differ & ~optimal] >= blind[differ & ~optimal])),
        int(budget),
        int(random_gaits),
    )


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rewards equal to round-off (the same gait evaluated in two batches)."""
    return np.abs(a - b) <= 1e-9 * np.maximum(1.0, np.abs(b))


def closed_loop_from_rest(policy, task, context: np.ndarray, periods: int = 40, tail: int = 10) -> tuple[float, float]:
    """The policy in closed loop from rest at ``context``: mean reward and average velocity (m/s) of the
    last ``tail`` of ``periods`` periods (its regime, whose per-period reward is what CMA-ES's fixed
    gaits are scored on, asymptotically)."""
    unit, v = task.space.velocity_unit, 0.0
    rewards, velocities = [], []
    for _ in range(periods):
        obs = np.concatenate([[v / unit], context]).astype(np.float32)
        action, _ = policy.predict(obs, deterministic=True)
        r = task.period(np.asarray(action, dtype=float).reshape(-1), context, v)
        v = r.v_end
        rewards.append(r.reward)
        velocities.append(r.average_velocity if r.valid else np.nan)
    return float(np.mean(rewards[-tail:])), float(np.mean(velocities[-tail:]))
