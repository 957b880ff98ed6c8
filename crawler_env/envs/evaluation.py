"""One evaluation path for every gait env: actions -> batched solve -> rewards and info arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gaits import DiscreteGaitSpace
from ..limit_cycle import LimitCycleBatch, Tolerances, converge, limit_cycles
from ..models import DEFAULT_STEPS
from ..sampled import SampledCrawler

REWARD_MODES = ("guaranteed", "from_state")


@dataclass(frozen=True)
class GaitEvaluation:
    """Per-gait results, each array of shape (B,); velocities in m/s."""

    velocity: np.ndarray
    velocity_low: np.ndarray
    velocity_high: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    unique: np.ndarray
    periods: np.ndarray
    residual: np.ndarray
    valid: np.ndarray


def evaluate_sampled(
    sampled: SampledCrawler, reward_mode: str, initial_velocity: float, n_steps: int = DEFAULT_STEPS, max_periods: int = 400
) -> GaitEvaluation:
    """Limit cycles of a batch; ``velocity`` is what the reward pays.

    ``guaranteed``: the lowest average velocity over all cycles; ``from_state``: the
    velocity of the cycle reached from ``initial_velocity`` (m/s). Gaits without an
    attractor or whose search ran out of ``max_periods`` get ``valid = False``.
    """
    _check_mode(reward_mode)
    tol = Tolerances(max_periods=max_periods)
    lc = limit_cycles(sampled, n_steps, tol, from_rest=False, strict=False)
    return _evaluation(lc, lambda g: sampled.select([g]), reward_mode, initial_velocity, n_steps, tol)


def evaluate_actions(
    space: DiscreteGaitSpace,
    actions: np.ndarray,
    contexts: np.ndarray,
    reward_mode: str,
    initial_velocity: float,
    n_steps: int,
    max_periods: int = 400,
) -> GaitEvaluation:
    """``evaluate_sampled`` of the gaits of these actions, through ``space.limit_cycles`` (chunked)."""
    _check_mode(reward_mode)
    tol = Tolerances(max_periods=max_periods)
    acts = space.check_actions(actions)
    ctx = np.broadcast_to(np.asarray(contexts, dtype=float), (acts.shape[0], 3))
    lc = space.limit_cycles(acts, ctx, n_steps, tol, from_rest=False, strict=False)
    one = lambda g: space.sample(acts[g], ctx[g], n_steps)  # noqa: E731
    return _evaluation(lc, one, reward_mode, initial_velocity, n_steps, tol)


def _check_mode(reward_mode: str) -> None:
    if reward_mode not in REWARD_MODES:
        raise ValueError(f"reward_mode must be one of {REWARD_MODES}, got {reward_mode!r}")


def _evaluation(lc: LimitCycleBatch, one, reward_mode: str, initial_velocity: float, n_steps: int, tol: Tolerances):
    valid = lc.converged & np.isfinite(lc.velocity_low)
    velocity = lc.velocity_low.copy()
    if reward_mode == "from_state":
        for g in np.flatnonzero(valid & ~lc.unique):
            rep = converge(one(int(g)), [initial_velocity], lc[int(g)], n_steps, tol)
            velocity[g] = rep.average_velocity[0] if rep.converged[0] else np.nan
            valid[g] = bool(rep.converged[0])
    return GaitEvaluation(
        velocity, lc.velocity_low, lc.velocity_high, lc.alpha, lc.beta, lc.unique, lc.periods, lc.residual, valid
    )


def draw_context(rng: np.random.Generator, ranges: np.ndarray) -> np.ndarray:
    """One context ``[slope, friction_scale, mass_scale]`` uniformly within ``ranges`` (3, 2).

    The same numbers as ``rng.uniform(ranges[:, 0], ranges[:, 1])``, without its per-call cost.
    """
    return ranges[:, 0] + (ranges[:, 1] - ranges[:, 0]) * rng.random(3)


def context_ranges(slope_range, friction_scale_range, mass_scale_range) -> np.ndarray:
    r = np.array([slope_range, friction_scale_range, mass_scale_range], dtype=float)
    if r.shape != (3, 2) or not np.all(np.isfinite(r)) or np.any(r[:, 0] > r[:, 1]):
        raise ValueError("context ranges must be finite (low, high) pairs with low <= high")
    if np.any(np.abs(r[0]) >= np.pi / 2) or np.any(r[1:] <= 0):
        raise ValueError("slopes must lie in (-pi/2, pi/2) rad and scales must be positive")
    return r


def context_box_bounds(ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Observation bounds of a context: what is physically admissible, covering the ranges."""
    low = np.array([-np.pi / 2, 0.0, 0.0], dtype=np.float32)
    high = np.array([np.pi / 2, max(10.0, ranges[1, 1]), max(10.0, ranges[2, 1])], dtype=np.float32)
    return low, high
