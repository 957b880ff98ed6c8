"""Simulation and the Poincare map: thin, validated wrappers over the compiled kernels.

Every entry point accepts a crawler (``DiscreteCrawler`` / ``ContinuousCrawler``), a
sequence of crawlers of one structure, or an already ``SampledCrawler`` batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Union

import numpy as np

from . import _kernels as K
from . import tiers
from . import validation as check
from .models import DEFAULT_STEPS, ContinuousCrawler, DiscreteCrawler
from .sampled import SampledCrawler, stack_sampled

__all__ = ["Trajectory", "PoincareResult", "simulate", "poincare", "as_sampled", "CrawlerLike", "SolverError"]

Crawler = Union[DiscreteCrawler, ContinuousCrawler]
CrawlerLike = Union[Crawler, Sequence[Crawler], SampledCrawler]


class SolverError(RuntimeError):
    """A bounded computation did not finish (reported instead of looping forever)."""


def as_sampled(crawler: CrawlerLike, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
    """Sample one crawler or stack several of one structure into a batch."""
    if isinstance(crawler, SampledCrawler):
        return crawler
    if isinstance(crawler, (DiscreteCrawler, ContinuousCrawler)):
        return crawler.sample(n_steps)
    items = list(crawler)
    if not items or not all(isinstance(c, (DiscreteCrawler, ContinuousCrawler)) for c in items):
        raise ValueError("expected a crawler, a non-empty sequence of crawlers, or a SampledCrawler")
    return stack_sampled([c.sample(n_steps) for c in items])


def _velocities(v0: np.ndarray | float, name: str = "v0") -> np.ndarray:
    arr = np.atleast_1d(np.asarray(v0, dtype=float))
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a number or a 1-dimensional array of velocities (m/s)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class PoincareResult:
    """``Phi(v0) = v(T; v0)`` for pairs (gait, v0).

    Attributes:
        gait: gait index of each pair, shape (m,).
        v0: initial velocities, m/s, shape (m,).
        v_end: ``Phi(v0)``, m/s, shape (m,).
        displacement: ``xbar(T) - xbar(0)``, m, shape (m,).
        derivative: ``Phi'(v0)`` (0 once a contact sticks), shape (m,).
    """

    gait: np.ndarray
    v0: np.ndarray
    v_end: np.ndarray
    displacement: np.ndarray
    derivative: np.ndarray


def poincare_pairs(sampled: SampledCrawler, gait: np.ndarray, v0: np.ndarray) -> PoincareResult:
    """The batched Poincare map on explicit (gait, v0) pairs (the one path all callers share)."""
    gait = np.ascontiguousarray(gait, dtype=np.int64)
    v0 = np.ascontiguousarray(v0, dtype=float)
    vT, dx, dv, st = tiers.call(K.period_map_batch, gait, v0, sampled.tables)
    if np.any(st != K.STATUS_OK):
        raise SolverError("event bound exceeded in a step: the sampled data are not finite or not monotone")
    return PoincareResult(gait, v0, vT, dx, dv)


def poincare(crawler: CrawlerLike, v0: np.ndarray | float, n_steps: int = DEFAULT_STEPS) -> PoincareResult:
    """Poincare map for every gait of ``crawler`` and every initial velocity of ``v0`` (m/s)."""
    sampled = as_sampled(crawler, n_steps)
    v0 = _velocities(v0)
    G = sampled.n_gaits
    return poincare_pairs(sampled, np.repeat(np.arange(G), v0.size), np.tile(v0, G))


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion, sampled at every step end.

    Attributes:
        t: times, s, shape (S,) with S = periods * n_steps + 1.
        velocity: barycentre velocity ``v``, m/s, shape (S,).
        position: barycentre position ``xbar`` (0 at t = 0), m, shape (S,).
        points: positions of the masses (or body nodes), m, shape (S, Q).
        stuck: whether each point contact sticks (zero slip) at that time, shape (S, P).
        period: T, s.
    """

    t: np.ndarray
    velocity: np.ndarray
    position: np.ndarray
    points: np.ndarray
    stuck: np.ndarray
    period: float

    @property
    def period_velocities(self) -> np.ndarray:
        """``v`` at the start of each period and at the end: the Poincare orbit, shape (periods + 1,)."""
        n = (self.t.size - 1) // max(1, int(round(self.t[-1] / self.period)))
        return self.velocity[::n]

    @property
    def average_velocities(self) -> np.ndarray:
        """Average velocity over each simulated period, m/s, shape (periods,)."""
        n = (self.t.size - 1) // max(1, int(round(self.t[-1] / self.period)))
        return np.diff(self.position[::n]) / self.period


def simulate(crawler: Crawler | SampledCrawler, v0: float, periods: int, n_steps: int = DEFAULT_STEPS) -> Trajectory:
    """Simulate one crawler from barycentre velocity ``v0`` (m/s) at t = 0 for ``periods`` periods."""
    sampled = as_sampled(crawler, n_steps)
    if sampled.n_gaits != 1:
        raise ValueError("simulate takes a single crawler; use poincare for batches")
    periods = check.count("periods", periods, 1, max(1, 10**8 // sampled.n_steps))
    v = float(_velocities(v0)[0])
    vs, xs, stuck, st = tiers.call(K.trajectory, v, periods, sampled.gait(0))
    if st != K.STATUS_OK:
        raise SolverError("event bound exceeded in a step")
    T = float(sampled.period[0])
    t0 = sampled.t[0]
    t = np.concatenate([T * p + t0[:-1] for p in range(periods)] + [[periods * T]])
    z = sampled.z[0]
    zz = np.concatenate([np.tile(z[:-1], (int(periods), 1)), z[-1:]], axis=0)
    return Trajectory(t, vs, xs, xs[:, None] + zz, stuck, T)
