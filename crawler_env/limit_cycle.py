"""Limit cycles, the attractor ``[alpha, beta]`` and the gait verdict (paper, section 2).

For monotone friction (no Stribeck part) ``g = Phi - id`` is non-increasing
(``th:Abs_weakmon``): a safeguarded Newton iteration on ``g`` finds a fixed point in a
few periods, two probes at ``+-width_tol / 2`` certify that the fixed points (an
interval) are narrower than ``width_tol`` (a probe whose side a Newton point already
decides is not run: ``Phi`` is non-decreasing), and otherwise both edges ``alpha`` and
``beta`` are searched. A non-unique verdict narrower than ``BORDERLINE`` times the
velocity scale is confirmed at 4x and 16x the steps: a window that shrinks with the
step is a discretisation artefact (DESIGN.md section 3), a real family keeps its width.

With a Stribeck part ``g`` may touch 0 without changing sign (``ex:strib``), so the
attractor is found by iterating ``Phi`` from both dissipation bounds and every cycle
inside by iterating from probes spread over ``[alpha, beta]``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from . import _kernels as K
from . import tiers
from . import validation as check
from .models import DEFAULT_STEPS, ContinuousCrawler, DiscreteCrawler
from .sampled import SampledCrawler, stack_sampled
from .solver import CrawlerLike, SolverError, as_sampled, poincare_pairs, simulate

__all__ = [
    "Tolerances",
    "Cycle",
    "CycleProfile",
    "LimitCycle",
    "LimitCycleBatch",
    "ConvergenceReport",
    "limit_cycle",
    "limit_cycles",
    "converge",
    "contraction_bound",
    "stribeck_band",
]

Resampler = Callable[[int, int], SampledCrawler]

BORDERLINE = 1e-2
"""Non-unique verdicts narrower than this (relative to the velocity scale) are re-checked finer."""


@dataclass(frozen=True)
class Tolerances:
    """Tolerances relative to the gait's velocity scale ``max |w|``.

    Attributes:
        residual: Newton's stop: ``|g| = |Phi(v) - v|`` at most this, and the point this close to the fixed
            point, ``|g| / (1 - Phi') <= residual``, unless ``|g|`` is within ``noise`` (round-off: no step gets
            closer; then up to ``noise / (1 - Phi')`` away), the bracket is within twice it, or ``Phi' >= 1``.
        noise: ``|g|`` below this counts as 0 (round-off of one period).
        width: attractor width below which the gait is unique.
        max_periods: bound on simulated periods per search (reported, never exceeded).
    """

    residual: float = 1e-10
    noise: float = 1e-11
    width: float = 1e-6
    max_periods: int = 400

    def __post_init__(self) -> None:
        for name in ("residual", "noise", "width"):
            object.__setattr__(self, name, check.finite(name, getattr(self, name)))
        if not (0 < self.noise <= self.residual < self.width < 1):
            raise ValueError("tolerances must satisfy 0 < noise <= residual < width < 1")
        object.__setattr__(self, "max_periods", check.count("max_periods", self.max_periods, 8, 10**7))


@dataclass(frozen=True)
class Cycle:
    """One T-periodic solution.

    Attributes:
        v0: its velocity at phase 0, m/s.
        average_velocity: ``(1/T) * integral of v`` over the cycle, m/s.
        stability: ``"stable"``, ``"semistable"``, ``"unstable"``, or ``"edge"`` (an end of
            a neutral family of monotone friction, every point of which is a cycle).
    """

    v0: float
    average_velocity: float
    stability: str


@dataclass(frozen=True)
class CycleProfile:
    """A cycle over one period: ``t`` (s), ``velocity`` (m/s), ``position`` (m), shape (N + 1,)."""

    t: np.ndarray
    velocity: np.ndarray
    position: np.ndarray


@dataclass(frozen=True)
class LimitCycle:
    """The gait of one crawler.

    Attributes:
        alpha, beta: smallest and largest fixed points of the Poincare map, m/s.
        unique: ``beta - alpha`` below tolerance: every motion converges to the same cycle.
        average_velocity: asymptotic average velocity, m/s (when not unique: of the cycle
            reached from rest, ``v0 = 0``).
        velocity_range: average velocities of the cycles from alpha and beta, m/s: every
            cycle's average lies in it.
        cycles: the cycles found (one if unique; the two edges of a neutral family; every
            cycle of a non-monotone law).
        derivative: ``Phi'(alpha)`` (0: reached in finite time; 1: neutral).
        bounds: dissipation bounds ``(v_-, v_+)`` the search started from, m/s.
        periods: Poincare-map evaluations behind this result (after the first, an evaluation stops
            where its motion meets the previous one, so most cost a few steps, not a period).
        residual: ``max |Phi(v) - v|`` at the reported fixed points, m/s.
        n_steps: steps per period of the verdict (finer when a borderline one was re-checked).
        monotone: whether the friction is monotone.
        converged: whether every bounded search finished.
        message: how the verdict was obtained.
        profile: the cycle from ``alpha`` over one period (None in fast batch mode).
        basins: for a non-monotone law, ``(v0, index of the cycle reached)`` of every probe.
    """

    alpha: float
    beta: float
    unique: bool
    average_velocity: float
    velocity_range: tuple[float, float]
    cycles: tuple[Cycle, ...]
    derivative: float
    bounds: tuple[float, float]
    periods: int
    residual: float
    n_steps: int
    monotone: bool
    converged: bool
    message: str
    profile: CycleProfile | None = None
    basins: tuple[tuple[float, int], ...] = ()

    @property
    def guaranteed_velocity(self) -> float:
        """The lowest average velocity over all cycles, m/s (what every initial state gets at least)."""
        return self.velocity_range[0]

    @property
    def width(self) -> float:
        """``beta - alpha``, m/s: 0 for a unique cycle."""
        return self.beta - self.alpha


_CERTIFIED = "certified by probes at +-width/2"
_EDGES = "edges searched"
_UNRESOLVED = (
    "not resolved: the map contracts by only 1 - Phi' = {:.3g} per period, so the window {:.3g} m/s is the round-off "
    "tolerance's (2 noise / (1 - Phi')), not a resolved family of cycles; the attractor lies in it"
)
_UNFINISHED = "search did not finish within max_periods"
_NO_ATTRACTOR = "no attractor: the friction cannot hold the load (cond:Dcoer fails)"

STATUS_OK = K.STATUS_OK  # the gait's search finished (``message`` says how it was certified)
STATUS_EVENTS = K.STATUS_EVENTS  # a step met more events than it has breakpoints (cannot happen exactly)
STATUS_PERIODS = K.STATUS_PERIODS  # the search ran out of ``max_periods``
STATUS_NO_ATTRACTOR = 3  # the friction cannot hold the load: nothing to search


@dataclass(frozen=True)
class LimitCycleBatch:
    """Limit cycles of G gaits as arrays (shape (G,)); index it for ``LimitCycle`` objects.

    The arrays are the fields of ``LimitCycle`` (``velocity_low``/``velocity_high`` are
    ``velocity_range``, ``v_minus``/``v_plus`` are ``bounds``); ``special`` holds the gaits
    whose result needs more than these arrays (several cycles of a non-monotone law, a
    re-checked verdict, a cycle profile). Other items are built when indexed. As scipy's
    ``OdeResult``, each gait has a ``status`` (``STATUS_OK``, ``STATUS_EVENTS``, ``STATUS_PERIODS``,
    ``STATUS_NO_ATTRACTOR``) beside its ``message``.
    """

    alpha: np.ndarray
    beta: np.ndarray
    unique: np.ndarray
    average_velocity: np.ndarray
    velocity_low: np.ndarray
    velocity_high: np.ndarray
    derivative: np.ndarray
    residual: np.ndarray
    periods: np.ndarray
    converged: np.ndarray
    v_minus: np.ndarray
    v_plus: np.ndarray
    n_steps: np.ndarray
    monotone: np.ndarray
    message: np.ndarray
    status: np.ndarray
    special: dict[int, LimitCycle] = field(default_factory=dict)

    @classmethod
    def _unsolved(cls, sampled: SampledCrawler, lo: np.ndarray, hi: np.ndarray) -> LimitCycleBatch:
        """The batch the solvers fill in place (its arrays): every gait without an attractor until one says otherwise."""
        G = sampled.n_gaits
        # one array per type, its rows the fields (a dozen allocations were a tenth of a single gait's solve)
        floats = np.full((7, G), np.nan)
        floats[6] = np.inf
        ints = np.zeros((3, G), dtype=np.int64)
        ints[1], ints[2] = sampled.n_steps, STATUS_NO_ATTRACTOR
        flags = np.zeros((2, G), dtype=bool)
        return cls(
            alpha=floats[0],
            beta=floats[1],
            unique=flags[0],
            average_velocity=floats[2],
            velocity_low=floats[3],
            velocity_high=floats[4],
            derivative=floats[5],
            residual=floats[6],
            periods=ints[0],
            converged=flags[1],
            v_minus=lo,
            v_plus=hi,
            n_steps=ints[1],
            monotone=sampled.monotone.copy(),
            message=np.full(G, _NO_ATTRACTOR, dtype=object),
            status=ints[2],
        )

    def _store(self, g: int, item: LimitCycle) -> None:
        """Write one ``LimitCycle`` into the arrays (and keep it whole)."""
        self.alpha[g], self.beta[g], self.unique[g] = item.alpha, item.beta, item.unique
        self.average_velocity[g] = item.average_velocity
        self.velocity_low[g], self.velocity_high[g] = item.velocity_range
        self.derivative[g], self.residual[g], self.periods[g] = item.derivative, item.residual, item.periods
        self.converged[g], self.n_steps[g], self.monotone[g] = item.converged, item.n_steps, item.monotone
        self.v_minus[g], self.v_plus[g] = item.bounds
        self.message[g] = item.message
        self.status[g] = STATUS_OK if item.converged else STATUS_PERIODS
        self.special[g] = item

    def __len__(self) -> int:
        return int(self.alpha.shape[0])

    def __getitem__(self, g: int) -> LimitCycle:
        g = int(g)
        if not -len(self) <= g < len(self):
            raise IndexError(f"gait {g} out of range for a batch of {len(self)}")
        g %= len(self)
        if g in self.special:
            return self.special[g]
        a, b, lo, hi = (float(x[g]) for x in (self.alpha, self.beta, self.velocity_low, self.velocity_high))
        unique, ok = bool(self.unique[g]), bool(self.converged[g])
        cycles = ((Cycle(a, lo, "stable"),) if unique else (Cycle(a, lo, "edge"), Cycle(b, hi, "edge"))) if ok else ()
        return LimitCycle(
            alpha=a,
            beta=b,
            unique=unique,
            average_velocity=float(self.average_velocity[g]),
            velocity_range=(lo, hi),
            cycles=cycles,
            derivative=float(self.derivative[g]),
            bounds=(float(self.v_minus[g]), float(self.v_plus[g])),
            periods=int(self.periods[g]),
            residual=float(self.residual[g]),
            n_steps=int(self.n_steps[g]),
            monotone=bool(self.monotone[g]),
            converged=ok,
            message=str(self.message[g]),
        )

    @property
    def items(self) -> tuple[LimitCycle, ...]:
        """The batch as a list of ``LimitCycle`` (one per gait)."""
        return tuple(self[g] for g in range(len(self)))

    @staticmethod
    def empty() -> LimitCycleBatch:
        """A batch of no gaits."""
        arrays = {
            f.name: np.zeros(0, dtype=object if f.name == "message" else float)
            for f in fields(LimitCycleBatch)
            if f.name != "special"
        }
        for name in ("unique", "converged", "monotone"):
            arrays[name] = np.zeros(0, dtype=bool)
        for name in ("periods", "n_steps", "status"):
            arrays[name] = np.zeros(0, dtype=np.int64)
        return LimitCycleBatch(**arrays)

    def take(self, idx: np.ndarray) -> LimitCycleBatch:
        """The gaits idx (integer indices, shape (K,)) as a batch, in that order."""
        idx = np.asarray(idx, dtype=np.int64)
        where = {int(g): j for j, g in enumerate(idx)}
        special = {where[g]: item for g, item in self.special.items() if g in where}
        arrays = {f.name: getattr(self, f.name)[idx] for f in fields(LimitCycleBatch) if f.name != "special"}
        return LimitCycleBatch(**arrays, special=special)

    def put(self, idx: np.ndarray, other: LimitCycleBatch) -> None:
        """Write batch ``other``'s gaits into rows ``idx`` (integer indices, shape (len(other),)), in place."""
        idx = np.asarray(idx, dtype=np.int64)
        if idx.shape != (len(other),):
            raise ValueError(f"put needs one row per gait of the other batch ({len(other)}), got {idx.shape}")
        for f in fields(LimitCycleBatch):
            if f.name != "special":
                getattr(self, f.name)[idx] = getattr(other, f.name)
        for g in idx.tolist():
            self.special.pop(g, None)
        self.special.update({int(idx[j]): item for j, item in other.special.items()})

    @staticmethod
    def concatenate(parts: Sequence[LimitCycleBatch]) -> LimitCycleBatch:
        """One batch from several, in order (one batch comes back as it is: no copy of its arrays)."""
        if not parts:
            raise ValueError("nothing to concatenate")
        if len(parts) == 1:
            return parts[0]
        offsets = np.cumsum([0] + [len(p) for p in parts])
        special = {int(o) + g: item for o, p in zip(offsets, parts) for g, item in p.special.items()}
        arrays = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(LimitCycleBatch) if f.name != "special"
        }
        return LimitCycleBatch(**arrays, special=special)


def limit_cycles(
    crawler: CrawlerLike,
    n_steps: int = DEFAULT_STEPS,
    tol: Tolerances | None = None,
    profile: bool = False,
    from_rest: bool = True,
    resample: Resampler | None = None,
    strict: bool = True,
) -> LimitCycleBatch:
    """Limit cycles and verdicts of every gait of a batch (one compiled path for all).

    Args:
        crawler: crawlers of one structure, or a ``SampledCrawler`` batch.
        n_steps: steps per period.
        tol: tolerances (defaults: ``Tolerances()``).
        profile: also record each cycle over one period.
        from_rest: for non-unique gaits, find the cycle reached from ``v0 = 0``.
        resample: ``resample(g, n_steps)`` returns gait g sampled finer, to confirm
            borderline verdicts (built automatically when crawlers are given).
        strict: raise for a gait without attractor; else report it (``converged=False``,
            NaN velocities) and solve the others.
    Raises:
        ValueError: if the friction cannot hold the load (no attractor).
    """
    tol = tol or Tolerances()
    sampled = None
    if not isinstance(crawler, (SampledCrawler, DiscreteCrawler, ContinuousCrawler)):
        crawler = list(crawler)
        if crawler and all(isinstance(c, (DiscreteCrawler, ContinuousCrawler)) for c in crawler):
            samples = [c.sample(n_steps) for c in crawler]
            if len({_structure(p) for p in samples}) > 1:
                return _by_structure(crawler, samples, n_steps, tol, profile, from_rest, resample, strict)
            sampled = stack_sampled(samples)
    sampled = sampled or as_sampled(crawler, n_steps)
    lo, hi = sampled.dissipation_bounds(strict)
    scale = sampled.velocity_scale
    G = sampled.n_gaits
    r = LimitCycleBatch._unsolved(sampled, lo, hi)  # built once, its arrays filled in place
    valid = np.isfinite(lo) & np.isfinite(hi)
    idx = np.flatnonzero(r.monotone & valid)
    if resample is None and not isinstance(crawler, SampledCrawler):
        sources = [crawler] if isinstance(crawler, (DiscreteCrawler, ContinuousCrawler)) else list(crawler)
        resample = lambda g, n: sources[g].sample(n)  # noqa: E731
    if idx.size:
        _monotone(r, idx, _subset(sampled, idx), tol, from_rest, resample)
    for g in np.flatnonzero(~r.monotone & valid) if idx.size < G else ():  # none when every gait is monotone
        r._store(int(g), _non_monotone(sampled.select([g]), float(lo[g]), float(hi[g]), float(scale[g]), tol))
    if profile:  # every gait kept whole, with its cycle's profile
        r.special.update({g: _with_profile(r[g], sampled.select([g])) for g in range(G)})
    return r


def _structure(p: SampledCrawler) -> tuple[int, int, int, int]:
    """What gaits batched together must share: steps, contacts, ramp cells, tracked points."""
    return p.n_steps, p.w.shape[2], p.ramp_wa.shape[2], p.z.shape[2]


def _by_structure(crawlers: list, samples: list, n_steps: int, tol, profile, from_rest, resample, strict) -> LimitCycleBatch:
    """Limit cycles of crawlers whose samples differ in structure (a kink that added a grid node,
    other contact or cell counts): each group of one structure is solved as a batch, the results
    come back in the crawlers' order."""
    groups: dict[tuple, list[int]] = {}
    for g, p in enumerate(samples):
        groups.setdefault(_structure(p), []).append(g)
    parts, order = [], []
    for members in groups.values():
        sub = stack_sampled([samples[g] for g in members])
        own = (lambda g, n, m=members: resample(m[g], n)) if resample else (lambda g, n, m=members: crawlers[m[g]].sample(n))
        parts.append(limit_cycles(sub, n_steps, tol, profile, from_rest, own, strict))
        order += members
    return LimitCycleBatch.concatenate(parts).take(np.argsort(order, kind="stable"))


def _subset(sampled: SampledCrawler, idx: np.ndarray) -> SampledCrawler:
    return sampled if idx.size == sampled.n_gaits else sampled.select(idx)


def limit_cycle(
    crawler: DiscreteCrawler | ContinuousCrawler | SampledCrawler,
    n_steps: int = DEFAULT_STEPS,
    tol: Tolerances | None = None,
) -> LimitCycle:
    """The gait of one crawler: attractor, verdict, average velocity, cycles and profile."""
    result = limit_cycles(crawler, n_steps, tol, profile=True)
    if len(result) != 1:
        raise ValueError("limit_cycle takes one crawler; use limit_cycles for a batch")
    return result[0]


def _run_monotone(sampled: SampledCrawler, lo, hi, scale, tol: Tolerances) -> K.AttractorBatch:
    searches = K.Searches(
        v_start=np.zeros(sampled.n_gaits),  # from rest: one period usually lands on the cycle
        v_lo=np.ascontiguousarray(lo, dtype=float),
        v_hi=np.ascontiguousarray(hi, dtype=float),
        v_tol=tol.residual * scale,
        g_tol=tol.noise * scale,
        width_tol=tol.width * scale,
        max_periods=int(tol.max_periods),
    )
    return K.monotone_attractor_batch(searches, sampled.raw())


def _monotone(
    r: LimitCycleBatch, idx: np.ndarray, sampled: SampledCrawler, tol: Tolerances, from_rest: bool, resample: Resampler | None
) -> None:
    """Attractors of the monotone gaits ``idx`` (``sampled`` holds exactly those), into the arrays r."""
    at = slice(None) if idx.size == len(r) else idx  # every gait (the common case): a view, no fancy indexing
    lo, hi = r.v_minus[at], r.v_plus[at]
    scale = sampled.velocity_scale
    out = _run_monotone(sampled, lo, hi, scale, tol)
    st = out.status
    width_tol = tol.width * scale
    refined: dict[int, str] = {}
    searched = out.beta != out.alpha
    if np.count_nonzero(searched) and sampled.viscous:  # a window the probes could not close: a weak contraction?
        for j in np.flatnonzero(searched & (st == K.STATUS_OK) & np.isfinite(out.alpha)):
            why = _contracted(j, sampled, out, tol)
            if why is not None:
                refined[int(idx[j])] = why
    if resample is not None:
        width = out.beta - out.alpha
        wide = width > width_tol
        if np.count_nonzero(wide):  # a narrow window may be a step artefact: re-checked on finer samplings
            for j in np.flatnonzero(wide & (st == K.STATUS_OK) & (width < BORDERLINE * scale)):
                g = int(idx[j])
                verdict = _refine(g, sampled.n_steps, resample, lo[j : j + 1], hi[j : j + 1], scale[j : j + 1], tol, width[j])
                if verdict is not None:
                    fine, r.n_steps[g], refined[g] = verdict  # the others keep the batch's steps
                    for mine, finer in zip(out, fine):
                        mine[j] = finer[0]
    ok = (st == K.STATUS_OK) & np.isfinite(out.alpha)
    T = sampled.period
    # every field as if each search had finished, then the few that did not (numpy calls, not gaits, are what a
    # single env's step pays for here)
    r.alpha[at], r.beta[at] = out.alpha, out.beta
    r.unique[at] = ok & (out.beta - out.alpha <= width_tol)
    r.velocity_low[at], r.velocity_high[at] = out.dx_alpha / T, out.dx_beta / T
    r.derivative[at], r.residual[at], r.periods[at] = out.derivative, out.residual, out.periods
    r.converged[at] = ok
    r.status[at] = st
    r.message[at] = np.where(out.alpha == out.beta, _CERTIFIED, _EDGES)
    searched = out.alpha != out.beta
    if np.count_nonzero(searched):
        # a window no wider than the round-off tolerance allows where the map barely contracts is not a family
        # (inside a family Phi' = 1): the map dissipates too little per period for double precision to resolve it
        noise = tol.noise * scale
        width = out.beta - out.alpha
        for j in np.flatnonzero(searched & ok & (out.derivative < 1.0) & (width > width_tol)):
            if width[j] <= 2.5 * noise[j] / (1.0 - out.derivative[j]):
                r.message[int(idx[j])] = _UNRESOLVED.format(1.0 - out.derivative[j], width[j])
    for g, why in refined.items():
        r.message[g] = why
    unfinished = ~ok
    if np.count_nonzero(unfinished):
        failed = idx[unfinished]
        r.velocity_low[failed] = r.velocity_high[failed] = np.nan
        r.message[failed] = _UNFINISHED
        r.status[idx[unfinished & (st == K.STATUS_OK)]] = STATUS_PERIODS  # "finished" without a finite edge
    r.average_velocity[at] = r.velocity_low[at]
    if from_rest:
        for j in np.flatnonzero(ok & ~r.unique[at]):
            g = int(idx[j])
            rep = _iterate(sampled.select([j]), np.array([0.0]), tol.residual * scale[j], tol.max_periods, accelerate=True)
            if rep.converged[0]:
                r.average_velocity[g] = rep.average_velocity[0]


def certified_batch(
    certified: np.ndarray, summary: K.Summary, out: K.AttractorBatch, period: float, n_steps: int
) -> LimitCycleBatch:
    """The batch ``limit_cycles(..., strict=False)`` returns for B gaits in the rows of those whose search
    certified one cycle (``certified``: monotone, finite, with both dissipation bounds, their search finished with
    ``alpha == beta``: its probes closed the window), from each gait's bounds (``summary``) and search from rest
    (``out``). The other rows hold placeholders: ``limit_cycles`` solves those gaits, and only it reports,
    refines or re-checks (``LimitCycleBatch.put``).

    Args:
        certified: the certified gaits, bool (B,).
        summary, out: the gaits' ``_kernels.Summary`` and ``_kernels.AttractorBatch``, fields of shape (B,).
        period: their period, s.
        n_steps: their steps per period (the sampled batch's).
    """
    B = certified.shape[0]
    # the fields ``_unsolved`` and ``_monotone`` give such a gait: unique (its width 0 is below any width tolerance),
    # nothing to refine or re-check
    velocity_low = out.dx_alpha / period
    return LimitCycleBatch(
        alpha=out.alpha,
        beta=out.beta,
        unique=certified.copy(),
        average_velocity=velocity_low.copy(),
        velocity_low=velocity_low,
        velocity_high=out.dx_beta / period,
        derivative=out.derivative,
        residual=out.residual,
        periods=out.periods,
        converged=certified.copy(),
        v_minus=summary.v_minus,
        v_plus=summary.v_plus,
        n_steps=np.full(B, n_steps, dtype=np.int64),
        monotone=summary.monotone,
        message=np.full(B, _CERTIFIED, dtype=object),
        status=out.status,
    )


def contraction_bound(sampled: SampledCrawler) -> np.ndarray:
    """A bound on the Poincare map's slope per gait, shape (G,): ``exp(-integral of sum_i min(c_i^+, c_i^-) / M dt)``.

    Monotone friction without a Stribeck part is one-sided Lipschitz in the velocity with constant
    ``-sum_i min(c_i^+, c_i^-) / M`` (its dry and ramp parts only jump down), so two motions approach at
    least that fast, sticking included: with a viscous part the map is a contraction by this factor and
    has exactly one fixed point, however weakly it contracts. 1 without a viscous part or with a
    Stribeck part (whose rising stretches can undo the viscous slope)."""
    rate = np.einsum("gnp,gn->g", np.minimum(sampled.c_plus, sampled.c_minus), sampled.h) / sampled.mass
    rate = np.where(sampled.psi_n.any(axis=1), 0.0, rate)
    return np.exp(-rate)


def stribeck_band(sampled: SampledCrawler, v_lo: float, v_hi: float) -> tuple[float, float]:
    """Start velocities (m/s) of one gait from which some contact's slip may reach its Stribeck table within
    a period, as ``(low, high)``; ``(inf, -inf)`` (empty) without a Stribeck part.

    Beyond its table a Stribeck part is constant, so from outside the band the friction acts as a monotone
    law for a whole period and ``g = Phi - id`` is non-increasing there (``th:Abs_weakmon``): a Newton jump
    that keeps the map's direction cannot have passed over a fixed point. Inside, g may rise and fall
    (``ex:strib``) and a narrow cycle could be skipped. From a start in ``[v_lo, v_hi]`` the velocity moves
    within a period by at most ``E = T (A + C (V + E))`` (A: the largest load, dry and Stribeck force over M;
    C: the largest viscous coefficients over M; V: the start's and the shape's largest speeds): slips
    ``v + w_i`` then stay within ``E`` of the start's. ``(-inf, inf)`` where E has no bound (``T C >= 1``)."""
    s = sampled
    n = s.psi_n[0]
    if not np.any(n > 0) or not np.any(s.psi_scale[0]):
        return np.inf, -np.inf
    M, T = float(s.mass[0]), float(s.period[0])
    psi_max = np.array([np.max(np.abs(s.psi_v[0, i, : n[i]])) if n[i] > 0 else 0.0 for i in range(n.size)])
    dry = np.maximum(s.mu_plus[0], s.mu_minus[0]) + np.abs(s.psi_scale[0]) * psi_max
    ramps = np.maximum(s.ramp_mu_plus[0], s.ramp_mu_minus[0]).sum(axis=1)
    A = float(np.max(np.abs(s.load[0]) + dry.sum(axis=1) + ramps)) / M
    C = float(np.max(np.maximum(s.c_plus[0], s.c_minus[0]).sum(axis=1))) / M
    w = s.w[0]
    V = max(abs(v_lo), abs(v_hi)) + float(np.max(np.abs(w)))
    if not (np.isfinite(V) and T * C < 1.0):
        return -np.inf, np.inf
    E = T * (A + C * V) / (1.0 - T * C)
    edges = [(s.psi_u[0, i, 0] - w[:, i].max(), s.psi_u[0, i, n[i] - 1] - w[:, i].min()) for i in range(n.size) if n[i] > 0]
    return float(min(e[0] for e in edges) - E), float(max(e[1] for e in edges) + E)


def _contracted(j: int, sampled: SampledCrawler, out: K.AttractorBatch, tol: Tolerances) -> str | None:
    """Gait j's window ``[alpha, beta]`` when its map is a contraction (``contraction_bound`` < 1): the one
    fixed point lies in the window (its edges are where ``|g|`` leaves the round-off tolerance), so the
    window is the round-off's, not a family of cycles. Newton inside the window locates the point; ``out``
    gets it as alpha = beta. Returns how, or None (no contraction: the window stands)."""
    one = sampled.select([j])
    kappa = float(contraction_bound(one)[0])
    if not kappa < 1.0:
        return None
    lo, hi = float(out.alpha[j]), float(out.beta[j])
    v_tol = tol.residual * float(sampled.velocity_scale[j])
    budget = max(int(tol.max_periods - out.periods[j]), 1)  # the search's bound holds for it too
    at = np.zeros(1, dtype=np.int64)
    v = 0.5 * (lo + hi)
    p, used = poincare_pairs(one, at, np.array([v])), 1
    while used < budget:
        d = float(p.derivative[0])
        step = (p.v_end[0] - v) / (1.0 - d) if d < 1.0 else 0.0
        nxt = min(max(v + step, lo), hi)
        if abs(nxt - v) <= v_tol:
            break
        v = nxt
        p, used = poincare_pairs(one, at, np.array([v])), used + 1
    d = float(p.derivative[0])
    out.periods[j] += used
    out.alpha[j] = out.beta[j] = v
    out.dx_alpha[j] = out.dx_beta[j] = p.displacement[0]
    out.derivative[j] = d
    out.residual[j] = abs(p.v_end[0] - v)
    return (
        f"unique by contraction: Phi' <= {kappa:.12g} per period (the viscous part); the probes' window "
        f"{hi - lo:.3g} m/s is round-off, Newton located the cycle in it"
    )


def _refine(
    g: int, n_steps: int, resample: Resampler, lo, hi, scale, tol: Tolerances, width: float
) -> tuple[K.AttractorBatch, int, str] | None:
    """Re-check a narrow non-unique verdict of gait g at 4x and 16x the steps: (the attractor found
    there, its steps, why), or None when the window stands."""
    widths = [width]
    for factor in (4, 16):
        fine = _run_monotone(resample(g, n_steps * factor), lo, hi, scale, tol)
        if fine.status[0] != K.STATUS_OK:
            return None
        w = fine.beta[0] - fine.alpha[0]
        widths.append(w)
        if w <= tol.width * scale[0]:
            return fine, n_steps * factor, f"window {width:.3g} m/s was a step artefact: unique at {n_steps * factor} steps"
    if widths[2] < widths[0] / 6:
        fine.beta[0] = fine.alpha[0]
        return fine, n_steps * 16, f"window shrinks with the step ({widths[0]:.3g} -> {widths[2]:.3g}): step artefact"
    return None


def _with_profile(item: LimitCycle, one: SampledCrawler) -> LimitCycle:
    if not item.converged:
        return item
    traj = simulate(one, item.alpha, 1)
    return LimitCycle(**{**item.__dict__, "profile": CycleProfile(traj.t, traj.velocity, traj.position)})


@dataclass(frozen=True)
class ConvergenceReport:
    """Where each initial state of a gait ends up.

    Attributes:
        v0: initial barycentre velocities at phase 0, m/s, shape (m,).
        limit: phase-0 velocity of the cycle each reaches, m/s, shape (m,); where ``converged`` is False,
            where the orbit stood after ``max_periods`` periods.
        average_velocity: that cycle's average velocity, m/s, shape (m,); NaN where ``converged`` is False
            (no cycle reached: from far beyond the dissipation bounds dry friction slows a crawler by at
            most its friction per mass, so an orbit may need more periods than the budget).
        periods: periods until within tolerance of the limit (exactly on it if finite-time).
        finite_time: reached exactly, in finite time (a contact sticks on the way).
        converged: within ``max_periods``.
        cycle: index into ``attractor.cycles`` of the cycle reached, -1 for a cycle inside a
            neutral family (or if no attractor was given).
    """

    v0: np.ndarray
    limit: np.ndarray
    average_velocity: np.ndarray
    periods: np.ndarray
    finite_time: np.ndarray
    converged: np.ndarray
    cycle: np.ndarray

    @property
    def all_converged(self) -> bool:
        """Every initial state's orbit converged within the period budget."""
        return bool(np.all(self.converged))


def _iterate(
    sampled: SampledCrawler, v0: np.ndarray, v_tol: float, max_periods: int, accelerate: bool = False
) -> ConvergenceReport:
    """Iterate Phi from every v0 of one gait until the orbit settles (``_kernels.iterate_orbits``, compiled).

    Without ``accelerate`` these are the true orbits and ``periods`` says how fast each gets
    within tolerance of its limit (exactly on it when reached in finite time)."""
    scale = float(sampled.velocity_scale[0])
    v0 = np.ascontiguousarray(v0, dtype=float)
    lo, hi = (float(np.nan_to_num(x[0], nan=sign * np.inf)) for x, sign in zip(sampled.dissipation_bounds(False), (-1, 1)))
    band = stribeck_band(sampled, lo, hi) if accelerate else (np.inf, -np.inf)
    search = K.OrbitSearch(lo, hi, float(v_tol), K.ROUNDOFF * scale, int(max_periods), bool(accelerate), *band)
    orbits = tiers.call(K.iterate_orbits, v0, search, sampled.gait(0))
    if orbits.status != K.STATUS_OK:
        raise SolverError("event bound exceeded in a step: the sampled data are not finite")
    vbar = orbits.displacement / sampled.period[0]
    periods = orbits.periods
    if not accelerate:
        tol_reached = np.where(orbits.exact, K.ROUNDOFF * scale, 10 * v_tol)[:, None]
        close = np.abs(orbits.history - orbits.limit[:, None]) <= tol_reached
        periods = np.where(orbits.settled, np.argmax(close, axis=1), orbits.periods)
    return ConvergenceReport(v0, orbits.limit, vbar, periods, orbits.exact, orbits.settled, np.full(v0.size, -1))


def converge(
    crawler: DiscreteCrawler | ContinuousCrawler | SampledCrawler,
    v0: np.ndarray,
    attractor: LimitCycle | None = None,
    n_steps: int = DEFAULT_STEPS,
    tol: Tolerances | None = None,
) -> ConvergenceReport:
    """Simulate from every initial velocity ``v0`` (m/s) until each reaches its cycle.

    With ``attractor`` (from ``limit_cycle``) each limit is matched to one of its cycles.
    """
    tol = tol or Tolerances()
    sampled = as_sampled(crawler, n_steps)
    if sampled.n_gaits != 1:
        raise ValueError("converge takes a single crawler")
    v0 = np.atleast_1d(np.asarray(v0, dtype=float))
    if v0.ndim != 1 or not np.all(np.isfinite(v0)):
        raise ValueError("v0 must be a finite number or 1-dimensional array (m/s)")
    scale = float(sampled.velocity_scale[0])
    rep = _iterate(sampled, v0, tol.residual * scale, tol.max_periods)
    if attractor is not None and attractor.cycles:
        ref = np.array([c.v0 for c in attractor.cycles])
        dist = np.abs(rep.limit[:, None] - ref[None, :])
        near = dist.min(axis=1) <= max(1e3 * tol.residual * scale, tol.width * scale)
        cyc = np.where(near, dist.argmin(axis=1), -1)
        if attractor.unique:
            cyc = np.where(rep.converged, 0, -1)
        rep = ConvergenceReport(**{**rep.__dict__, "cycle": cyc})
    return rep


def _non_monotone(one: SampledCrawler, lo: float, hi: float, scale: float, tol: Tolerances, probes: int = 17) -> LimitCycle:
    """Attractor and every cycle of a non-monotone (Stribeck) law by iteration from probes."""
    v_tol = tol.residual * scale
    ends = _iterate(one, np.array([lo, hi]), v_tol, tol.max_periods, accelerate=True)
    alpha, beta = (float(x) for x in ends.limit)
    inner = np.linspace(alpha, beta, probes + 2)[1:-1] if beta - alpha > tol.width * scale else np.array([])
    starts = np.concatenate([[lo, hi], inner])
    rep = _iterate(one, starts, v_tol, tol.max_periods, accelerate=True) if inner.size else ends
    cycles_v: list[float] = []
    cycles_bar: list[float] = []
    label = np.full(starts.size, -1)  # -1: the orbit did not settle within max_periods (no cycle found from it)
    for j in np.argsort(rep.limit):
        if not rep.converged[j]:
            continue
        if cycles_v and abs(rep.limit[j] - cycles_v[-1]) <= max(1e-7 * scale, 1e3 * v_tol):
            label[j] = len(cycles_v) - 1
            continue
        cycles_v.append(float(rep.limit[j]))
        cycles_bar.append(float(rep.average_velocity[j]))
        label[j] = len(cycles_v) - 1
    cycles = []
    for c, (v, vb) in enumerate(zip(cycles_v, cycles_bar)):
        below = np.any((starts < v) & (label == c))
        above = np.any((starts > v) & (label == c))
        stab = "stable" if below and above else ("semistable" if below or above else "unstable")
        cycles.append(Cycle(v, vb, stab))
    rest = _iterate(one, np.array([0.0]), v_tol, tol.max_periods, accelerate=True)
    ok = bool(rep.all_converged and rest.converged[0])
    unique = ok and len(cycles) == 1 and beta - alpha <= tol.width * scale
    unsettled = int(np.sum(~rep.converged)) + int(not rest.converged[0])
    basins = tuple((float(s), int(lab)) for s, lab in sorted(zip(starts, label)))
    res = poincare_pairs(one, np.zeros(1, dtype=np.int64), np.array([alpha]))
    return LimitCycle(
        alpha=alpha,
        beta=beta,
        unique=unique,
        average_velocity=float(rest.average_velocity[0]),
        velocity_range=(min(cycles_bar), max(cycles_bar)) if ok else (np.nan, np.nan),
        cycles=tuple(cycles),
        derivative=float(res.derivative[0]),
        bounds=(lo, hi),
        periods=int(rep.periods.sum() + rest.periods.sum()),
        residual=float(abs(res.v_end[0] - alpha)),
        n_steps=one.n_steps,
        monotone=False,
        converged=ok,
        message=f"iterated from the bounds and {inner.size} probes; {len(cycles)} cycle(s)"
        + (f"; {unsettled} orbit(s) did not settle within max_periods" if unsettled else ""),
        basins=basins,
    )
