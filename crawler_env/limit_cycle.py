"""Limit cycles, the attractor ``[alpha, beta]`` and the gait verdict (paper, section 2).

For monotone friction (no Stribeck part) ``g = Phi - id`` is non-increasing
(``th:Abs_weakmon``): a safeguarded Newton iteration on ``g`` finds a fixed point in a
few periods, two probes at ``+-width_tol / 2`` certify that the fixed points (an
interval) are narrower than ``width_tol``, and otherwise both edges ``alpha`` and
``beta`` are searched. A non-unique verdict narrower than ``BORDERLINE`` times the
velocity scale is confirmed at 4x and 16x the steps: a window that shrinks with the
step is a discretisation artefact (DESIGN.md section 3), a real family keeps its width.

With a Stribeck part ``g`` may touch 0 without changing sign (``ex:strib``), so the
attractor is found by iterating ``Phi`` from both dissipation bounds and every cycle
inside by iterating from probes spread over ``[alpha, beta]``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _kernels as K
from .models import DEFAULT_STEPS, ContinuousCrawler, DiscreteCrawler
from .sampled import SampledCrawler
from .solver import CrawlerLike, as_sampled, poincare_pairs, simulate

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
]

Resampler = Callable[[int, int], SampledCrawler]

BORDERLINE = 1e-2
"""Non-unique verdicts narrower than this (relative to the velocity scale) are re-checked finer."""


@dataclass(frozen=True)
class Tolerances:
    """Tolerances relative to the gait's velocity scale ``max |w|``.

    Attributes:
        residual: fixed-point residual ``|Phi(v) - v|`` accepted by Newton.
        noise: ``|g|`` below this counts as 0 (round-off of one period).
        width: attractor width below which the gait is unique.
        max_periods: bound on simulated periods per search (reported, never exceeded).
    """

    residual: float = 1e-10
    noise: float = 1e-11
    width: float = 1e-6
    max_periods: int = 400

    def __post_init__(self) -> None:
        if not (0 < self.noise <= self.residual < self.width < 1):
            raise ValueError("tolerances must satisfy 0 < noise <= residual < width < 1")
        if int(self.max_periods) != self.max_periods or self.max_periods < 8:
            raise ValueError("max_periods must be an integer >= 8")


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
        periods: periods simulated to obtain this result.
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
        return self.beta - self.alpha


@dataclass(frozen=True)
class LimitCycleBatch:
    """Limit cycles of G gaits as arrays (shape (G,)); index it for ``LimitCycle`` objects."""

    alpha: np.ndarray
    beta: np.ndarray
    unique: np.ndarray
    velocity_low: np.ndarray
    velocity_high: np.ndarray
    derivative: np.ndarray
    residual: np.ndarray
    periods: np.ndarray
    converged: np.ndarray
    v_minus: np.ndarray
    v_plus: np.ndarray
    n_steps: np.ndarray
    items: tuple[LimitCycle, ...]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, g: int) -> LimitCycle:
        return self.items[g]


def limit_cycles(
    crawler: CrawlerLike,
    n_steps: int = DEFAULT_STEPS,
    tol: Tolerances | None = None,
    profile: bool = False,
    from_rest: bool = True,
    resample: Resampler | None = None,
    strict: bool = True,
    extrapolate: bool = True,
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
        extrapolate: for gaits with dry friction, Richardson-extrapolate average
            velocities from ``n_steps / 2`` and ``n_steps`` (stick-slip makes the solver
            first order, with a regular error: measured 4.8e-4 -> 4.9e-5 relative at 256
            steps on the default crawler; viscous gaits are second order and left alone).

    Raises:
        ValueError: if the friction cannot hold the load (no attractor).
    """
    tol = tol or Tolerances()
    sampled = as_sampled(crawler, n_steps)
    lo, hi = sampled.dissipation_bounds(strict)
    scale = sampled.velocity_scale
    mono = sampled.monotone
    valid = np.isfinite(lo) & np.isfinite(hi)
    items: list[LimitCycle | None] = [None] * sampled.n_gaits
    for g in np.flatnonzero(~valid):
        items[g] = _no_attractor(float(lo[g]), float(hi[g]), sampled.n_steps, bool(mono[g]))
    mono = mono & valid
    idx = np.flatnonzero(mono)
    if resample is None and not isinstance(crawler, SampledCrawler):
        sources = [crawler] if isinstance(crawler, (DiscreteCrawler, ContinuousCrawler)) else list(crawler)
        resample = lambda g, n: sources[g].sample(n)  # noqa: E731
    if idx.size:
        sub = None if resample is None else (lambda j, n: resample(int(idx[j]), n))
        for g, item in zip(idx, _monotone(sampled.select(idx), lo[idx], hi[idx], scale[idx], tol, from_rest, sub)):
            items[g] = item
    for g in np.flatnonzero(~mono & valid):
        items[g] = _non_monotone(sampled.select([g]), float(lo[g]), float(hi[g]), float(scale[g]), tol)
    # only stick-slip (dry friction) makes the scheme first order; viscous gaits are second order already
    dry = np.any(sampled.mu_plus + sampled.mu_minus > 0, axis=(1, 2)) | np.any(
        sampled.ramp_mu_plus + sampled.ramp_mu_minus > 0, axis=(1, 2)
    )
    if extrapolate and sampled.n_steps % 2 == 0 and dry.any():
        coarse = limit_cycles(sampled.coarsened(), sampled.n_steps // 2, tol, False, False, None, False, False)
        items = [_extrapolated(f, c) if d else f for f, c, d in zip(items, coarse.items, dry)]
    if profile:
        items = [_with_profile(it, sampled.select([g])) for g, it in enumerate(items)]
    return _batch(items)


def _extrapolated(fine: LimitCycle, coarse: LimitCycle) -> LimitCycle:
    """Richardson step ``2 v(N) - v(N / 2)`` on the average velocities of a first-order scheme."""
    if not (fine.converged and coarse.converged) or len(fine.cycles) != len(coarse.cycles):
        return fine
    lo = 2 * fine.velocity_range[0] - coarse.velocity_range[0]
    hi = 2 * fine.velocity_range[1] - coarse.velocity_range[1]
    cycles = tuple(
        Cycle(f.v0, 2 * f.average_velocity - c.average_velocity, f.stability) for f, c in zip(fine.cycles, coarse.cycles)
    )
    avg = 2 * fine.average_velocity - coarse.average_velocity
    return LimitCycle(
        **{
            **fine.__dict__,
            "velocity_range": (lo, hi),
            "cycles": cycles,
            "average_velocity": avg,
            "periods": fine.periods + coarse.periods,
            "message": fine.message + "; Richardson-extrapolated",
        }
    )


def limit_cycle(
    crawler: DiscreteCrawler | ContinuousCrawler | SampledCrawler,
    n_steps: int = DEFAULT_STEPS,
    tol: Tolerances | None = None,
    extrapolate: bool = True,
) -> LimitCycle:
    """The gait of one crawler: attractor, verdict, average velocity, cycles and profile."""
    result = limit_cycles(crawler, n_steps, tol, profile=True, extrapolate=extrapolate)
    if len(result) != 1:
        raise ValueError("limit_cycle takes one crawler; use limit_cycles for a batch")
    return result[0]


def _no_attractor(lo: float, hi: float, n_steps: int, monotone: bool) -> LimitCycle:
    nan = float("nan")
    return LimitCycle(
        alpha=nan,
        beta=nan,
        unique=False,
        average_velocity=nan,
        velocity_range=(nan, nan),
        cycles=(),
        derivative=nan,
        bounds=(lo, hi),
        periods=0,
        residual=float("inf"),
        n_steps=n_steps,
        monotone=monotone,
        converged=False,
        message="no attractor: the friction cannot hold the load (cond:Dcoer fails)",
    )


def _batch(items: list[LimitCycle]) -> LimitCycleBatch:
    def arr(f):
        return np.array([f(it) for it in items])

    return LimitCycleBatch(
        alpha=arr(lambda i: i.alpha),
        beta=arr(lambda i: i.beta),
        unique=arr(lambda i: i.unique),
        velocity_low=arr(lambda i: i.velocity_range[0]),
        velocity_high=arr(lambda i: i.velocity_range[1]),
        derivative=arr(lambda i: i.derivative),
        residual=arr(lambda i: i.residual),
        periods=arr(lambda i: i.periods),
        converged=arr(lambda i: i.converged),
        v_minus=arr(lambda i: i.bounds[0]),
        v_plus=arr(lambda i: i.bounds[1]),
        n_steps=arr(lambda i: i.n_steps),
        items=tuple(items),
    )


def _run_monotone(sampled: SampledCrawler, lo, hi, scale, tol: Tolerances):
    start = np.zeros(sampled.n_gaits)  # from rest: one period usually lands on the cycle
    out, used, st = K.monotone_attractor_batch(
        start,
        np.ascontiguousarray(lo),
        np.ascontiguousarray(hi),
        tol.residual * scale,
        tol.noise * scale,
        tol.width * scale,
        int(tol.max_periods),
        *sampled.kernel_args(),
    )
    return out, used, st


def _monotone(
    sampled: SampledCrawler, lo, hi, scale, tol: Tolerances, from_rest: bool, resample: Resampler | None
) -> list[LimitCycle]:
    out, used, st = _run_monotone(sampled, lo, hi, scale, tol)
    n_steps = np.full(sampled.n_gaits, sampled.n_steps)
    messages = ["certified by probes at +-width/2" if a == b else "edges searched" for a, b in out[:, :2]]
    width = out[:, 1] - out[:, 0]
    borderline = np.flatnonzero((st == K.STATUS_OK) & (width > tol.width * scale) & (width < BORDERLINE * scale))
    for g in borderline if resample is not None else ():
        verdict = _refine(int(g), sampled.n_steps, resample, lo[g : g + 1], hi[g : g + 1], scale[g : g + 1], tol, width[g])
        if verdict is not None:
            out[g], used[g], n_steps[g], messages[g] = verdict
    items = []
    T = sampled.period
    for g in range(sampled.n_gaits):
        a, b, dxa, dxb, da, res = out[g]
        ok = st[g] == K.STATUS_OK and np.isfinite(a)
        unique = bool(ok and b - a <= tol.width * scale[g])
        vlo, vhi = dxa / T[g], dxb / T[g]
        if not ok:
            messages[g] = "search did not finish within max_periods"
            vlo = vhi = np.nan
        cycles = (Cycle(a, vlo, "stable"),) if unique else (Cycle(a, vlo, "edge"), Cycle(b, vhi, "edge"))
        items.append(
            LimitCycle(
                alpha=float(a),
                beta=float(b),
                unique=unique,
                average_velocity=float(vlo),
                velocity_range=(float(vlo), float(vhi)),
                cycles=cycles if ok else (),
                derivative=float(da),
                bounds=(float(lo[g]), float(hi[g])),
                periods=int(used[g]),
                residual=float(res),
                n_steps=int(n_steps[g]),
                monotone=True,
                converged=bool(ok),
                message=messages[g],
            )
        )
    if from_rest:
        items = [
            _rest_velocity(it, sampled.select([g]), scale[g], tol) if it.converged and not it.unique else it
            for g, it in enumerate(items)
        ]
    return items


def _refine(g: int, n_steps: int, resample: Resampler, lo, hi, scale, tol: Tolerances, width: float):
    """Re-check a narrow non-unique verdict of gait g at 4x and 16x the steps."""
    widths = [width]
    for factor in (4, 16):
        fine = resample(g, n_steps * factor)
        out, used, st = _run_monotone(fine, lo, hi, scale, tol)
        if st[0] != K.STATUS_OK:
            return None
        w = out[0, 1] - out[0, 0]
        widths.append(w)
        if w <= tol.width * scale[0]:
            return (
                out[0],
                used[0],
                n_steps * factor,
                f"window {width:.3g} m/s was a step artefact: unique at {n_steps * factor} steps",
            )
    if widths[2] < widths[0] / 6:
        out[0, 1] = out[0, 0]
        return out[0], used[0], n_steps * 16, f"window shrinks with the step ({widths[0]:.3g} -> {widths[2]:.3g}): step artefact"
    return None


def _rest_velocity(item: LimitCycle, one: SampledCrawler, scale: float, tol: Tolerances) -> LimitCycle:
    rep = _iterate(one, np.array([0.0]), tol.residual * scale, tol.max_periods)
    vbar = float(rep.average_velocity[0]) if rep.converged[0] else item.velocity_range[0]
    return LimitCycle(**{**item.__dict__, "average_velocity": vbar})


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
        limit: phase-0 velocity of the cycle each reaches, m/s, shape (m,).
        average_velocity: that cycle's average velocity, m/s, shape (m,).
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
        return bool(np.all(self.converged))


def _iterate(sampled: SampledCrawler, v0: np.ndarray, v_tol: float, max_periods: int) -> ConvergenceReport:
    """Iterate Phi from every v0 of one gait until the orbit settles (bounded by max_periods)."""
    m = v0.size
    hist = [v0.copy()]
    v = v0.copy()
    done = np.zeros(m, dtype=bool)
    finite = np.zeros(m, dtype=bool)
    vbar = np.full(m, np.nan)
    stop = np.full(m, max_periods)
    gait = np.zeros(m, dtype=np.int64)
    for p in range(1, max_periods + 1):
        res = poincare_pairs(sampled, gait, v)
        g = res.v_end - v
        exact = (g == 0.0) & (res.derivative == 0.0)
        dist = np.abs(g) / np.maximum(1.0 - np.minimum(res.derivative, 1.0), 1e-6)
        new = ~done & (exact | (dist <= v_tol))
        finite[new] = exact[new]
        vbar[new] = res.displacement[new] / sampled.period[0]
        stop[new] = p
        done |= new
        v = np.where(done, v, res.v_end)
        hist.append(v.copy())
        if done.all():
            break
    H = np.array(hist)
    limit = v
    periods = np.argmax(np.abs(H - limit) <= np.where(finite, 0.0, 10 * v_tol), axis=0)
    periods = np.where(done, periods, stop)
    return ConvergenceReport(v0, limit, vbar, periods, finite, done, np.full(m, -1))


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
    ends = _iterate(one, np.array([lo, hi]), v_tol, tol.max_periods)
    alpha, beta = (float(x) for x in ends.limit)
    inner = np.linspace(alpha, beta, probes + 2)[1:-1] if beta - alpha > tol.width * scale else np.array([])
    starts = np.concatenate([[lo, hi], inner])
    rep = _iterate(one, starts, v_tol, tol.max_periods) if inner.size else ends
    cycles_v: list[float] = []
    cycles_bar: list[float] = []
    label = np.empty(starts.size, dtype=int)
    for j in np.argsort(rep.limit):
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
    rest = _iterate(one, np.array([0.0]), v_tol, tol.max_periods)
    unique = len(cycles) == 1 and beta - alpha <= tol.width * scale
    ok = bool(rep.all_converged and rest.converged[0])
    basins = tuple((float(s), int(lab)) for s, lab in sorted(zip(starts, label)))
    res = poincare_pairs(one, np.zeros(1, dtype=np.int64), np.array([alpha]))
    return LimitCycle(
        alpha=alpha,
        beta=beta,
        unique=unique,
        average_velocity=float(rest.average_velocity[0]),
        velocity_range=(min(cycles_bar), max(cycles_bar)),
        cycles=tuple(cycles),
        derivative=float(res.derivative[0]),
        bounds=(lo, hi),
        periods=int(rep.periods.sum() + rest.periods.sum()),
        residual=float(abs(res.v_end[0] - alpha)),
        n_steps=one.n_steps,
        monotone=False,
        converged=ok,
        message=f"iterated from the bounds and {inner.size} probes; {len(cycles)} cycle(s)",
        basins=basins,
    )
