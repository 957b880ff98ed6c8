"""The convergence check: does a gait reach the same cycle from every initial state?"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crawler_env import SampledCrawler, converge, limit_cycle


@dataclass(frozen=True)
class ConvergenceCheck:
    """Where a gait goes from initial velocities spread over and beyond its attractor.

    Attributes:
        v0: initial velocities, m/s, shape (m,).
        limit: phase-0 velocity of the cycle reached, m/s, shape (m,).
        average_velocity: that cycle's average velocity, m/s, shape (m,).
        periods: periods taken, shape (m,).
        finite_time: reached exactly in finite time, shape (m,).
        alpha, beta: the attractor from ``limit_cycle``, m/s.
        unique: ``limit_cycle``'s verdict.
        agrees: every orbit converged and the spread of limits agrees with ``[alpha, beta]``.
        converges_regardless: unique verdict AND every orbit reached that one cycle.
        verdict: the same in words, as ``ClosedLoopCheck.verdict``: one cycle from every state; undecided
            where an orbit did not settle within the period budget (a map that barely contracts); else
            depends on the initial state.
    """

    v0: np.ndarray
    limit: np.ndarray
    average_velocity: np.ndarray
    periods: np.ndarray
    finite_time: np.ndarray
    alpha: float
    beta: float
    unique: bool
    agrees: bool
    converges_regardless: bool
    verdict: str

    def to_dict(self) -> dict:
        """The check as JSON-ready values (arrays as lists)."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


def convergence_check(sampled: SampledCrawler, n_states: int = 21, spread: float = 3.0, tol: float = 1e-6) -> ConvergenceCheck:
    """Simulate one gait from ``n_states`` velocities covering ``[alpha, beta]`` widened ``spread`` times.

    Args:
        sampled: one gait (``SampledCrawler`` with one gait, or any crawler's ``sample()``).
        tol: agreement tolerance relative to the gait's velocity scale.
    """
    lc = limit_cycle(sampled)
    scale = float(sampled.velocity_scale[0])
    span = max(lc.beta - lc.alpha, scale)
    v0 = np.linspace(lc.alpha - spread * span, lc.beta + spread * span, n_states)
    v0 = np.unique(np.concatenate([v0, [lc.alpha, lc.beta, 0.5 * (lc.alpha + lc.beta)]]))
    rep = converge(sampled, v0, lc)
    eps = tol * scale
    inside = (rep.limit >= lc.alpha - eps) & (rep.limit <= lc.beta + eps)
    spread_ok = rep.limit.max() - rep.limit.min() <= (lc.beta - lc.alpha) + 2 * eps
    agrees = bool(rep.all_converged and inside.all() and spread_ok)
    regardless = bool(lc.unique and agrees and np.ptp(rep.limit) <= 2 * eps)
    if regardless:
        verdict = "one cycle from every state"
    elif not rep.all_converged:
        verdict = f"undecided: {int(np.sum(~rep.converged))} of {v0.size} orbits did not settle within the period budget"
    else:
        verdict = f"depends on the initial state: limits over [{rep.limit.min():.6g}, {rep.limit.max():.6g}] m/s"
    return ConvergenceCheck(
        v0,
        rep.limit,
        rep.average_velocity,
        rep.periods,
        rep.finite_time,
        lc.alpha,
        lc.beta,
        lc.unique,
        agrees,
        regardless,
        verdict,
    )
