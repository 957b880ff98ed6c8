"""Gait parameterisation: action vectors in ``[-1, 1]^d`` <-> periodic shape and grip schedules.

One module, reused by every env and agent (through ``crawler_env.tasks.GaitTask``, which solves
the gaits; this layer only builds them). Decoding always yields a valid gait:

* **shape** (link lengths, m): ``l_j(t) = rest + stroke * s_j(t)`` with ``|s_j| <= 1``,
  so links stay in ``[rest - stroke, rest + stroke]`` (positive since ``stroke < rest``);
* **grip** of each mass (dimensionless, scales its friction coefficients):
  ``g_i(t) = grip_min + (1 - grip_min) * (1 + r_i(t)) / 2`` with ``|r_i| <= 1``.

``waveform="smooth"``: ``s_j`` and ``r_i`` are Fourier series; an action holds, per link,
``H`` cosine then ``H`` sine coefficients, and per mass a mean and ``Hg`` cosine then
``Hg`` sine coefficients. A raw series ``f`` whose peak over the period exceeds 1 is
divided by that peak (measured on 512 points), so the map is the identity
(invertible: ``encode``) wherever ``max |f| <= 1``. Between the 512 points the series may exceed
1 by up to ``(pi H / 512)^2 / 2`` of its peak (Bernstein's inequality: 7.5e-5 for H = 2), so links
and grips may leave their ranges by that much of the stroke and the grip span; a grip is never
below 0 (clipped there: at ``grip_min = 0`` it would otherwise turn a friction law negative).

``waveform="piecewise_linear"``: ``s_j`` and ``r_i`` interpolate linearly through
``K`` equally spaced knots per period whose values are the action entries (identity,
always invertible). Triangle waves are included: with ``grip_min = 0`` this reproduces
``ex:dry``-like non-unique gaits, which the verdict reports.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from . import _kernels as K
from . import tiers
from . import validation as check
from ._numba_cache import prune_outdated
from ._threads import run_blocks
from .friction import anisotropic_dry
from .limit_cycle import LimitCycleBatch, Tolerances, certified_batch
from .models import DEFAULT_STEPS, GRAVITY, MAX_STEPS, DiscreteCrawler, chain_row, gravity_force, kinks_at, step_ends
from .sampled import SampledCrawler, dry_point_batch, one_allocation
from .schedules import Affine, Clipped, Fourier, PiecewiseLinear

__all__ = ["Context", "DiscreteGaitSpace", "DecodedGait"]

_PEAK_POINTS = 512


@functools.lru_cache(maxsize=64)
def _grid(period: float, grid: str, n_steps: int, knots: int = 0) -> np.ndarray:
    """Times of one period, s, read-only: ``"nodes"`` the step ends, ``"midpoints"`` the step midpoints,
    ``"peak"`` the ``_PEAK_POINTS`` times a series' peak is taken at.

    The step ends are ``n_steps`` equal steps; with ``knots`` K > 0 (a piecewise-linear space, whose
    shape and grips have kinks at the K knots ``j T / K``) the node nearest each knot moves onto it (or
    the knot is added as a node), as ``DiscreteCrawler.sample`` puts its schedules' kinks on the grid:
    the integrator is exact for piecewise-linear shapes only with their kinks on nodes."""
    if grid == "peak":
        t = np.linspace(0.0, period, _PEAK_POINTS, endpoint=False)
    else:
        t = step_ends(period, n_steps, _knot_times(period, knots))  # no knots: n_steps equal steps
        t = 0.5 * (t[1:] + t[:-1]) if grid == "midpoints" else t
    t.flags.writeable = False
    return t


def _knot_times(period: float, knots: int) -> np.ndarray:
    """The knots of a piecewise-linear space's signals, ``j T / K`` for j = 0 ... K - 1, s (none for K = 0)."""
    return np.linspace(0.0, period, knots + 1)[:-1]


@functools.lru_cache(maxsize=64)
def _step_lengths(period: float, n_steps: int, knots: int = 0) -> np.ndarray:
    """The step lengths of ``_grid(period, "nodes", n_steps, knots)``, s, read-only: ``T / n_steps`` each
    on the uniform grid, the differences of the step ends where knots moved them (``DiscreteCrawler``'s)."""
    h = np.full(n_steps, period / n_steps) if knots == 0 else np.diff(_grid(period, "nodes", n_steps, knots))
    h.flags.writeable = False
    return h


@functools.lru_cache(maxsize=64)
def _fourier_basis(period: float, harmonics: int, with_mean: bool, grid: str, n_steps: int) -> np.ndarray:
    """``[1,] cos(2 pi k t / T), sin(2 pi k t / T)``, k = 1 ... H, on ``_grid(period, grid, n_steps)``:
    shape (n, D), read-only. Built once per grid: every decode of a batch or a single env step reuses it."""
    t = _grid(period, grid, n_steps)
    ph = 2 * np.pi * np.outer(t, np.arange(1, harmonics + 1)) / period
    basis = np.concatenate([np.ones((t.size, 1))] * with_mean + [np.cos(ph), np.sin(ph)], axis=1)
    basis.flags.writeable = False
    return basis


@functools.lru_cache(maxsize=64)
def _shape_kinks(period: float, n_steps: int, knots: int) -> np.ndarray:
    """Which step starts of ``_grid(period, "nodes", n_steps, knots)`` lie on a kink of the shape, bool,
    read-only: a piecewise-linear space's knots (``knots`` > 0), as ``DiscreteCrawler.sample`` marks its
    schedules' breakpoints; none for smooth shapes. The integrator neither carries a stuck contact nor
    takes a slip offset's slope across a kink."""
    t = _grid(period, "nodes", n_steps, knots)
    kinks = kinks_at(t, _knot_times(period, knots), period)
    kinks.flags.writeable = False
    return kinks


class _Waveform(NamedTuple):
    """How the signals of one kind (links at the step ends, or grips at mid-step) are evaluated on one
    grid of n times: a smooth space's Fourier bases, or a piecewise-linear space's knot interpolation.

    Attributes:
        basis: the series basis on the grid, transposed, (D, n) (smooth; (0, 0) otherwise).
        peak: the basis on the ``_PEAK_POINTS`` times a series' peak is taken at, transposed, (D, 512).
        knot: the knot before each time, (n,) (piecewise linear; (0,) otherwise).
        frac: where each time lies between that knot and the next, in [0, 1), (n,).
        peak_on_grid: the grid's first 512 times are the peak times, bit for bit, and ``basis`` there is
            ``peak`` (the links at the step ends of 512 equal steps, the default): the series' values on the
            grid give its peak too, with no second pass over the peak grid.
    """

    basis: np.ndarray
    peak: np.ndarray
    knot: np.ndarray
    frac: np.ndarray
    peak_on_grid: bool


@functools.lru_cache(maxsize=64)
def _waveform(period: float, waveform: str, dim: int, with_mean: bool, grid: str, n_steps: int) -> _Waveform:
    """The ``_Waveform`` of signals of ``dim`` coefficients on ``_grid(period, grid, n_steps)`` (a
    piecewise-linear one's ``dim`` knots on that grid's nodes), built once."""
    if waveform == "piecewise_linear":
        t = _grid(period, grid, n_steps, dim)
        tk = np.linspace(0.0, period, dim + 1)
        tt = np.mod(t, period)
        j = np.minimum((tt / period * dim).astype(np.int64), dim - 1)
        frac = (tt - tk[j]) / (tk[1] - tk[0])
        return _Waveform(np.zeros((0, 0)), np.zeros((0, 0)), j, frac, False)
    H = (dim - (1 if with_mean else 0)) // 2
    basis = np.ascontiguousarray(_fourier_basis(period, H, with_mean, grid, n_steps).T)
    peak = np.ascontiguousarray(_fourier_basis(period, H, with_mean, "peak", 0).T)
    on_grid = basis.shape[1] >= _PEAK_POINTS and np.array_equal(basis[:, :_PEAK_POINTS], peak)
    return _Waveform(basis, peak, np.zeros(0, dtype=np.int64), np.zeros(0), bool(on_grid))


@njit(cache=True)
def _signal(coeffs, wave, out):
    """One bounded signal ``|s| <= 1`` from its coefficients (D,) on the waveform's grid into ``out`` (n,):
    a Fourier series divided by its peak where that exceeds 1, or the knots' linear interpolation."""
    n = out.shape[0]
    if wave.knot.shape[0] > 0:
        K = coeffs.shape[0]
        for p in range(n):
            j = wave.knot[p]
            f = wave.frac[p]
            nxt = j + 1 if j + 1 < K else 0
            out[p] = coeffs[j] * (1 - f) + coeffs[nxt] * f
        return
    n_peak = wave.peak.shape[1]
    _series(coeffs, wave.basis, out)
    if wave.peak_on_grid:  # the same sums at the same times: the peak grid's values are out's first 512
        peak = _abs_max(out[:n_peak], 1.0)
    else:
        s = np.empty(n_peak)
        _series(coeffs, wave.peak, s)
        peak = _abs_max(s, 1.0)
    for p in range(n):
        out[p] /= peak


@njit(cache=True, inline="always")
def _series(coeffs, basis, out):
    """A series' values ``sum_d coeffs[d] basis[d, p]`` into ``out`` (n,), term by term: each point's sum in the
    order d = 0 ... D - 1, as a point-by-point sum would add them, which vectorises over the points."""
    out[:] = 0.0
    for d in range(basis.shape[0]):
        c = coeffs[d]
        for p in range(out.shape[0]):
            out[p] += c * basis[d, p]


@njit(cache=True, inline="always")
def _abs_max(x, floor):
    """max(floor, max |x|) over x (n,), in four running maxima (one is a chain of dependent compares;
    the maximum of finite values does not depend on the order they are taken in)."""
    m0 = m1 = m2 = m3 = floor
    n = x.shape[0]
    q = 0
    while q + 4 <= n:
        a0, a1, a2, a3 = abs(x[q]), abs(x[q + 1]), abs(x[q + 2]), abs(x[q + 3])
        m0 = a0 if a0 > m0 else m0
        m1 = a1 if a1 > m1 else m1
        m2 = a2 if a2 > m2 else m2
        m3 = a3 if a3 > m3 else m3
        q += 4
    for p in range(q, n):
        a0 = abs(x[p])
        m0 = a0 if a0 > m0 else m0
    m0 = m1 if m1 > m0 else m0
    m2 = m3 if m3 > m2 else m2
    return m2 if m2 > m0 else m0


class _Chains(NamedTuple):
    """What the compiled sampler needs of a discrete gait space and a batch's contexts.

    Attributes:
        links, grips: the ``_Waveform`` of the links (at the N + 1 step ends) and of the grips (at mid-step).
        rest, stroke, grip_min: the space's link rest length and stroke (m) and lowest grip.
        masses: each mass relative to the others (the barycentre's weights), (n,).
        mu_plus, mu_minus: per gait the dry force at full grip resisting forward / backward slip, N, (B,).
        load: per gait the external force on the whole crawler (gravity along the slope), N, (B,).
        mass: per gait the total mass, kg, (B,).
        period: the period, s.
        h: the step lengths, s, (N,) (``_step_lengths``: equal, or the grid's with a piecewise-linear
            space's knots on nodes).
    """

    links: _Waveform
    grips: _Waveform
    rest: float
    stroke: float
    grip_min: float
    masses: np.ndarray
    mu_plus: np.ndarray
    mu_minus: np.ndarray
    load: np.ndarray
    mass: np.ndarray
    period: float
    h: np.ndarray


@njit(cache=True)
def _decode_one(lc, gc, chains, links, grips):
    """One gait's link lengths (N + 1, n - 1) and grips (N, n) from its coefficients (n - 1, D) and (n, Dg)."""
    sig = np.empty(links.shape[0])
    for j in range(lc.shape[0]):
        _signal(lc[j], chains.links, sig)
        for k in range(links.shape[0]):
            links[k, j] = chains.rest + chains.stroke * sig[k]
    sig = np.empty(grips.shape[0])
    half = (1 - chains.grip_min) * 0.5
    for i in range(gc.shape[0]):
        _signal(gc[i], chains.grips, sig)
        for k in range(grips.shape[0]):
            grips[k, i] = max(0.0, chains.grip_min + half * (1 + sig[k]))  # a grip never pulls (see the module docstring)


@njit(cache=True)
def _grid_size(wave):
    return max(wave.basis.shape[1], wave.knot.shape[0])


@njit(cache=True)
def _decode_chains(lc, gc, chains):
    """Link lengths (B, N + 1, n - 1) and grips (B, N, n) of a batch of coefficients (one thread: decoding
    is for reports and the actuation cost; the solver's path is ``_sample_block``)."""
    B = lc.shape[0]
    links = np.empty((B, _grid_size(chains.links), lc.shape[1]))
    grips = np.empty((B, _grid_size(chains.grips), gc.shape[1]))
    for b in range(B):
        _decode_one(lc[b], gc[b], chains, links[b], grips[b])
    return links, grips


@njit(cache=True, nogil=True)
def _sample_block(start, stop, coeffs, chains, out):
    """The solver arrays of gaits ``start ... stop - 1`` of a batch of coefficients ``(links (B, n - 1, D),
    grips (B, n, Dg))``, into ``out`` (``_ChainArrays``); run on every thread by ``_threads.run_blocks``."""
    n_steps, n = out.w.shape[1], out.w.shape[2]
    links = np.empty((n_steps + 1, n - 1))
    grips = np.empty((n_steps, n))
    total = _total(chains.masses)
    for b in range(start, stop):
        _sample_gait(b, b, coeffs, chains, out, links, grips, total)
        _constants(b, out)


@njit(cache=True, inline="always")
def _total(masses):
    """The masses' sum, in order, as numpy's pairwise ``sum`` would not (both tiers: ``tiers``)."""
    total = 0.0
    for m in masses:
        total += m
    return total


@njit(cache=True, nogil=True)
def _sample_gait(b, row, coeffs, chains, out, links, grips, total):
    """Gait b's arrays of ``_ChainArrays`` that depend on the gait into row ``row`` of ``out`` (the constant
    ones: ``_constants``), with ``links`` (N + 1, n - 1) and ``grips`` (N, n) as scratch and ``total`` the
    masses' sum."""
    n_steps, n = out.w.shape[1], out.w.shape[2]
    _decode_one(coeffs[0][b], coeffs[1][b], chains, links, grips)
    for k in range(n_steps + 1):
        chain_row(links[k], chains.masses, total, out.z[row, k])
    full_plus, full_minus = chains.mu_plus[b], chains.mu_minus[b]
    w, mu_p, mu_m = out.w[row], out.mu_plus[row], out.mu_minus[row]
    finite = np.isfinite(full_plus) and np.isfinite(full_minus)
    finite = finite and np.isfinite(chains.load[b]) and np.isfinite(chains.mass[b])
    for k in range(n_steps):
        # scalar loops: whole-array expressions here cost a second of compilation
        h = chains.h[k]
        out.load[row, k] = chains.load[b]
        out.h[row, k] = h
        for i in range(n):
            w[k, i] = (out.z[row, k + 1, i] - out.z[row, k, i]) / h
            finite = finite and np.isfinite(w[k, i])
            mu_p[k, i] = full_plus * grips[k, i]
            mu_m[k, i] = full_minus * grips[k, i]
    out.period[row] = chains.period
    out.finite[row] = 1.0 if finite else 0.0


@njit(cache=True, nogil=True)
def _constants(row, out):
    """Row ``row``'s arrays of ``_ChainArrays`` that are the same for every chain gait: no viscous part, a
    unit Stribeck scale and an unused Stribeck table per contact (knots -1, 1; values 0), as
    ``build_sampled`` pads it."""
    n_steps, n = out.w.shape[1], out.w.shape[2]
    for k in range(n_steps):
        for i in range(n):
            out.zero[row, k, i] = 0.0
            out.psi_scale[row, k, i] = 1.0
    for i in range(n):
        out.psi_u[row, i, 0], out.psi_u[row, i, 1] = -1.0, 1.0
        out.psi_v[row, i, 0], out.psi_v[row, i, 1] = 0.0, 0.0


class _ChainArrays(NamedTuple):
    """The solver arrays of a batch of B chain gaits of n masses on N steps.

    Attributes:
        z: positions relative to the barycentre at the step ends, m, (B, N + 1, n).
        w: slip offsets, m/s, (B, N, n).
        mu_plus, mu_minus: dry forces resisting forward / backward slip, N, (B, N, n).
        load: external force at each step, N, (B, N).
        h: step lengths, s, (B, N).
        zero: zeros (the viscous coefficients), (B, N, n).
        psi_scale: ones (no Stribeck part), (B, N, n).
        period: periods, s, (B,).
        finite: 1 where the gait's arrays are finite (its forces, load, mass and slip offsets did not
            overflow float64), else 0, (B,).
        psi_u, psi_v: an unused Stribeck table per contact (knots -1, 1; values 0), (B, n, 2).
    """

    z: np.ndarray
    w: np.ndarray
    mu_plus: np.ndarray
    mu_minus: np.ndarray
    load: np.ndarray
    h: np.ndarray
    zero: np.ndarray
    psi_scale: np.ndarray
    period: np.ndarray
    finite: np.ndarray
    psi_u: np.ndarray
    psi_v: np.ndarray


@njit(cache=True, nogil=True, error_model="numpy")
def _solve_chain_block(start, stop, coeffs, chains, kinks, tol, certified, summary, out):
    """Chain gaits ``start ... stop - 1`` of a batch, each sampled (``_sample_gait``), bounded
    (``_kernels._summary_block``) and searched from rest (``_kernels._attractor_block``) in turn, in one scratch
    gait whose arrays stay in cache: the arrays ``sample`` and ``limit_cycles`` compute for them, bit for bit
    (the same kernels, on a batch of one), without the Python between the kernels nor a batch's arrays in
    memory; run on every thread by ``_threads.run_blocks`` (``DiscreteGaitSpace.solve_certified``).

    Args:
        coeffs: the gaits' coefficients ``(links (B, n - 1, D), grips (B, n, Dg))``.
        chains: the space's ``_Chains`` of these gaits.
        kinks: the shape's kinks at the step starts, (N,) bool (``_shape_kinks``).
        tol: ``Tolerances``' ``(residual, noise, width, max_periods)``.
        certified: out, per gait whether its search certified one cycle (``limit_cycle.certified_batch``): its
            arrays finite (``_ChainArrays``; a gait that is not is neither bounded nor searched), monotone, both
            dissipation bounds, and a finished search with ``alpha == beta``, bool (B,).
        summary: out, the gaits' ``_kernels.Summary`` (fields (B,), ``far_force`` (B, 2)).
        out: out, the gaits' ``_kernels.AttractorBatch``, with status -1 where the gait was not searched (not
            finite, a dissipation bound missing, or not monotone: ``limit_cycles`` reports those).
    """
    N, n = chains.h.shape[0], chains.masses.shape[0]
    one = (1, N, n)
    # scalar loops and np.empty only: a slice assignment or np.zeros costs this kernel seconds of compilation
    arrays = _ChainArrays(
        np.empty((1, N + 1, n)), np.empty(one), np.empty(one), np.empty(one), np.empty((1, N)), np.empty((1, N)),
        np.empty(one), np.empty(one), np.empty(1), np.empty(1), np.empty((1, n, 2)), np.empty((1, n, 2)),
    )  # fmt: skip
    kink = np.empty((1, N), dtype=np.bool_)
    for k in range(N):
        kink[0, k] = kinks[k]
    psi_n = np.empty((1, n), dtype=np.int64)
    for i in range(n):
        psi_n[0, i] = 0
    mass = np.empty(1)
    no_ramps = np.empty((1, N, 0))
    # ``dry_point_batch``'s batch of one: point contacts with dry friction only (the plain path)
    raw = K.Raw(
        arrays.period, mass, arrays.load, arrays.w, arrays.mu_plus, arrays.mu_minus, arrays.zero, arrays.zero,
        arrays.psi_scale, arrays.psi_u, arrays.psi_v, psi_n, no_ramps, no_ramps, no_ramps, no_ramps, arrays.h, kink, None,
        None,
    )  # fmt: skip
    links = np.empty((N + 1, n - 1))
    grips = np.empty((N, n))
    total = _total(chains.masses)
    bounds = K.Summary(np.empty(1), np.empty(1), np.empty((1, 2)), np.empty(1), np.empty(1, dtype=np.bool_))
    search = K.Searches(np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1), tol[3])
    ints = np.empty((2, 1), dtype=np.int64)
    found = K.AttractorBatch(np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1), ints[0], ints[1])
    # the scratch gait's rows as int64 values: literal 0 and 1 would compile second sampler, bounds and search kernels
    first = start - start
    last = first + 1
    _constants(first, arrays)
    for b in range(start, stop):
        _sample_gait(b, first, coeffs, chains, arrays, links, grips, total)
        mass[0] = chains.mass[b]
        certified[b] = False
        out.status[b] = -1
        if arrays.finite[0] == 0.0:
            continue
        K._summary_block(first, last, raw, bounds)
        lo, hi, scale = bounds.v_minus[0], bounds.v_plus[0], bounds.velocity_scale[0]
        summary.v_minus[b], summary.v_plus[b], summary.velocity_scale[b] = lo, hi, scale
        summary.far_force[b, 0], summary.far_force[b, 1] = bounds.far_force[0, 0], bounds.far_force[0, 1]
        summary.monotone[b] = bounds.monotone[0]
        if not (np.isfinite(lo) and np.isfinite(hi) and bounds.monotone[0]):
            continue
        search.v_start[0], search.v_lo[0], search.v_hi[0] = 0.0, lo, hi
        search.v_tol[0], search.g_tol[0], search.width_tol[0] = tol[0] * scale, tol[1] * scale, tol[2] * scale
        K._attractor_block(first, last, search, raw, found)
        out.alpha[b], out.beta[b] = found.alpha[0], found.beta[0]
        out.dx_alpha[b], out.dx_beta[b] = found.dx_alpha[0], found.dx_beta[0]
        out.derivative[b], out.residual[b] = found.derivative[0], found.residual[0]
        out.periods[b], out.status[b] = found.periods[0], found.status[0]
        a = found.alpha[0]
        certified[b] = found.status[0] == K.STATUS_OK and np.isfinite(a) and a == found.beta[0]


def _prune_outdated_kernels() -> None:
    """Drop the cached code of this module's kernels that hold other files' kernels, where those files are
    newer (``_numba_cache.prune_outdated``: numba checks only a kernel's own file): the sampler inlines
    ``models.chain_row``, the chain block holds the sampler's, the bounds' and the search's machine code."""
    models = chain_row.py_func.__code__.co_filename
    prune_outdated(_sample_block, [models])
    prune_outdated(_solve_chain_block, [K.__file__, models])


_prune_outdated_kernels()  # before any of them is loaded from the cache

COMPILE_AFTER = 1000
"""Chain gaits a process solves through ``limit_cycles`` before it compiles ``_solve_chain_block`` (3-5 s, once
per install: then cached): a few evaluations (a training run's checks) never pay for it, a run that solves
thousands of gaits does, after a fraction of a second of them."""

_fused = {"solved": 0}


def _compiled_fused(args: tuple, n_gaits: int) -> bool:
    """Whether ``solve_certified`` runs ``_solve_chain_block(*args)`` (args: its whole argument list) on a
    batch of ``n_gaits``. As every kernel (``tiers``): where it has machine code, in memory or in numba's cache
    (which holds the search's too: nothing to compile); not while it has none and the ordinary search runs in
    Python (within the process's budget: the ordinary path then runs in Python, as it did). Where it would have to
    compile (3-5 s, once per install) and the ordinary search runs compiled (past the budget, or its machine code
    in memory, as after a change to the kernels, whose cached search loads while this kernel's cache is stale),
    only once this process has solved ``COMPILE_AFTER`` chain gaits that way. (A rehearsal records the kernel
    instead: ``tiers.record``.)"""
    # no argument types: only machine code in memory (or no budget) makes the search run compiled
    search_in_python = tiers.prefers_python(K._attractor_block, ())
    if search_in_python and tiers.prefers_python(_solve_chain_block, args):
        return False
    if _solve_chain_block.overloads or tiers.in_cache(_solve_chain_block, args):  # (the index read once: ``tiers``)
        return True
    if search_in_python:
        return False
    _fused["solved"] += n_gaits
    return _fused["solved"] > COMPILE_AFTER


@dataclass(frozen=True)
class Context:
    """Terrain and body variations (what context randomisation draws).

    Attributes:
        slope: ground inclination, rad (positive: crawling uphill).
        friction_scale: factor on every friction coefficient.
        mass_scale: factor on every mass (and on the normal loads, hence dry friction).
    """

    slope: float = 0.0
    friction_scale: float = 1.0
    mass_scale: float = 1.0

    def as_array(self) -> np.ndarray:
        """``[slope, friction_scale, mass_scale]``, shape (3,)."""
        return np.array([self.slope, self.friction_scale, self.mass_scale])


def _as_array(context: Context | np.ndarray) -> np.ndarray:
    return context.as_array() if isinstance(context, Context) else np.asarray(context, dtype=float)


@dataclass(frozen=True)
class DecodedGait:
    """Schedules of a batch of gaits on the solver grid (human-readable, for reports).

    Attributes:
        t: step ends over one period, s, shape (N + 1,).
        links: link lengths at ``t``, m, shape (B, N + 1, n - 1).
        grips: grips at mid-step, shape (B, N, n).
    """

    t: np.ndarray
    links: np.ndarray
    grips: np.ndarray

    def to_dict(self, g: int = 0) -> dict:
        """Gait g as JSON-ready lists: ``t`` (N + 1,), ``links_m`` (N + 1, links), ``grips`` (N, masses)."""
        return {"t": self.t.tolist(), "links_m": self.links[g].tolist(), "grips": self.grips[g].tolist()}


@dataclass(frozen=True)
class DiscreteGaitSpace:
    """Gaits of an n-mass crawler with anisotropic dry friction and grip control.

    Attributes:
        n_masses: number of masses.
        mass: each mass, kg.
        mu_forward, mu_backward: dry friction coefficients (times ``m g``) resisting
            forward / backward slip at full grip.
        period: actuation period T, s.
        rest_length: link rest length, m.
        stroke: largest link deviation from rest, m (``< rest_length``).
        harmonics: Fourier harmonics of each link (smooth waveform).
        grip_harmonics: Fourier harmonics of each grip (smooth waveform).
        grip_min: lowest grip (0 lifts the foot).
        waveform: ``"smooth"`` or ``"piecewise_linear"``.
        knots: knots per period (piecewise-linear waveform).
    """

    n_masses: int = 3
    mass: float = 0.1
    mu_forward: float = 0.2
    mu_backward: float = 0.5
    period: float = 0.5
    rest_length: float = 0.03
    stroke: float = 0.01
    harmonics: int = 2
    grip_harmonics: int = 1
    grip_min: float = 0.1
    waveform: str = "smooth"
    knots: int = 4

    def __post_init__(self) -> None:
        # every parameter through the validation module, stored as the checked value
        checked = {
            "n_masses": check.count("n_masses", self.n_masses, 2, 10_000),
            "mass": check.positive("mass", self.mass),
            "period": check.period(self.period),
            "rest_length": check.positive("rest_length", self.rest_length),
            "stroke": check.positive("stroke", self.stroke),
            "mu_forward": check.non_negative("mu_forward", self.mu_forward),
            "mu_backward": check.non_negative("mu_backward", self.mu_backward),
            "harmonics": check.count("harmonics", self.harmonics, 1, 64),
            "grip_harmonics": check.count("grip_harmonics", self.grip_harmonics, 0, 64),
            "grip_min": check.unit_interval("grip_min", self.grip_min),
            "waveform": check.choice("waveform", self.waveform, ("smooth", "piecewise_linear")),
            "knots": check.count("knots", self.knots, 2, 4096),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        if not self.stroke < self.rest_length:
            raise ValueError("stroke must be below rest_length so that links stay positive")

    @property
    def n_links(self) -> int:
        """Links in the chain, ``n_masses - 1``."""
        return self.n_masses - 1

    @property
    def link_dim(self) -> int:
        """Action entries per link (its stroke's coefficients)."""
        return 2 * self.harmonics if self.waveform == "smooth" else self.knots

    @property
    def grip_dim(self) -> int:
        """Action entries per mass (its grip's mean and harmonics)."""
        return 1 + 2 * self.grip_harmonics if self.waveform == "smooth" else self.knots

    @property
    def dim(self) -> int:
        """Length d of an action vector."""
        return self.n_links * self.link_dim + self.n_masses * self.grip_dim

    @property
    def velocity_unit(self) -> float:
        """``stroke / period`` (m/s): the scale of gait velocities, used to normalise rewards."""
        return self.stroke / self.period

    @property
    def max_shape_speed(self) -> float:
        """A bound on ``max |w|`` over every gait of the space (m/s): a link rate is at most
        ``stroke`` times the largest rate of a bounded signal (Bernstein: ``2 pi H / T`` for a series of
        ``H`` harmonics; ``2 K / T`` through ``K`` knots in ``[-1, 1]``), and mass i's position relative
        to the barycentre of equal masses is ``sum_j c_ij l_j`` with ``c_ij = [j < i] - (n - 1 - j) / n``."""
        rate = 2 * np.pi * self.harmonics / self.period if self.waveform == "smooth" else 2 * self.knots / self.period
        i, j = np.meshgrid(np.arange(self.n_masses), np.arange(self.n_links), indexing="ij")
        c = (j < i) - (self.n_masses - 1 - j) / self.n_masses
        return float(np.abs(c).sum(axis=1).max()) * self.stroke * rate

    @property
    def max_actuation_cost(self) -> float:
        """A bound on ``actuation_cost`` over every gait: each link's normalised rate squared, at most
        ``(2 pi H)^2`` (or ``(2 K)^2``), summed over the links."""
        rate = 2 * np.pi * self.harmonics if self.waveform == "smooth" else 2 * self.knots
        return self.n_links * rate**2

    @property
    def _grid_knots(self) -> int:
        """The knots the solver grid's nodes are put on (``_grid``): the piecewise-linear waveform's, else none."""
        return self.knots if self.waveform == "piecewise_linear" else 0

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """Validate a batch of actions, shape (B, d) or (d,); NaN or infinite entries raise; clipped."""
        return check.actions(actions, self.dim)

    def _chains(self, n_steps: int, mu_plus: np.ndarray, mu_minus: np.ndarray, load: np.ndarray, mass: np.ndarray) -> _Chains:
        """The compiled sampler's view of this space on ``n_steps`` steps, with per-gait dry forces, loads
        and total masses (B,)."""
        links = _waveform(self.period, self.waveform, self.link_dim, False, "nodes", n_steps)
        grips = _waveform(self.period, self.waveform, self.grip_dim, True, "midpoints", n_steps)
        h = _step_lengths(self.period, n_steps, self._grid_knots)
        masses = np.ones(self.n_masses)
        return _Chains(
            links, grips, self.rest_length, self.stroke, self.grip_min, masses, mu_plus, mu_minus, load, mass, self.period, h
        )

    def _context_chains(self, ctx: np.ndarray, n_steps: int) -> _Chains:
        """``_chains`` with each gait's forces, load and mass from its context ``[slope, friction_scale,
        mass_scale]`` (B, 3), checked; an overflow of float64 shows in the sampled arrays (``finite``)."""
        slope, fscale, mscale = ctx[:, 0], ctx[:, 1], ctx[:, 2]
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow raises where it shows, with the reason
            m = self.mass * mscale
            weight = m * GRAVITY * fscale
            M = m * self.n_masses
            return self._chains(n_steps, self.mu_forward * weight, self.mu_backward * weight, gravity_force(M, slope), M)

    def _split(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n_l = self.n_links * self.link_dim
        lc = np.ascontiguousarray(a[:, :n_l]).reshape(-1, self.n_links, self.link_dim)
        return lc, np.ascontiguousarray(a[:, n_l:]).reshape(-1, self.n_masses, self.grip_dim)

    def decode(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> DecodedGait:
        """Link lengths and grips of each action on the solver grid."""
        a = self.check_actions(actions)
        lc, gc = self._split(a)
        unused = np.zeros(a.shape[0])  # decoding needs no forces
        links, grips = tiers.call(_decode_chains, lc, gc, self._chains(n_steps, unused, unused, unused, unused))
        return DecodedGait(_grid(self.period, "nodes", n_steps, self._grid_knots).copy(), links, grips)

    def encode(self, link_coeffs: np.ndarray, grip_coeffs: np.ndarray) -> np.ndarray:
        """Inverse of ``decode`` where it is the identity: normalised coefficients -> action (d,).

        Args:
            link_coeffs: per link the ``link_dim`` normalised coefficients, shape (n - 1, link_dim).
            grip_coeffs: per mass the ``grip_dim`` coefficients, shape (n, grip_dim).
        """
        a = np.concatenate([np.asarray(link_coeffs, float).ravel(), np.asarray(grip_coeffs, float).ravel()])
        if a.size != self.dim or np.any(np.abs(a) > 1):
            raise ValueError(f"coefficients must fill d = {self.dim} entries within [-1, 1]")
        return a

    def sample(
        self, actions: np.ndarray, context: np.ndarray | None = None, n_steps: int = DEFAULT_STEPS, validate: bool = True
    ) -> SampledCrawler:
        """The batch of crawlers of these actions, ready for the solver.

        Args:
            actions: shape (B, d) or (d,).
            context: per gait ``[slope, friction_scale, mass_scale]``, shape (B, 3) or (3,).
            validate: False for actions (B, d), contexts (B, 3) and ``n_steps`` already checked
                (``check_actions``, ``validation.contexts``), as ``GaitTask`` passes them.
        """
        a = self.check_actions(actions) if validate else actions
        B = a.shape[0]
        if validate:
            n_steps = check.count("n_steps", n_steps, 4, MAX_STEPS)
            ctx = check.contexts(Context().as_array() if context is None else context, B)
        else:
            ctx = context
        chains = self._context_chains(ctx, n_steps)
        M = chains.mass
        N = chains.h.shape[0]  # n_steps, or more where a knot was added as a node (``_grid``)
        steps, masses = (B, N, self.n_masses), self.n_masses
        arrays = one_allocation(
            {"z": (B, N + 1, masses), **dict.fromkeys(("w", "mu_plus", "mu_minus", "zero", "psi_scale"), steps),
             "load": (B, N), "h": (B, N), "period": (B,), "finite": (B,), "psi_u": (B, masses, 2),
             "psi_v": (B, masses, 2)}
        )  # fmt: skip
        lc, gc = self._split(a)
        out = _ChainArrays(**arrays)
        run_blocks(_sample_block, B, ((lc, gc), chains, out), min_rows=8)
        # the inputs are checked, so the arrays are valid by construction but for float64 overflow: of the
        # per-gait forces (mu = force * grip, grips bounded: module docstring), loads and masses, or of the slip
        # offsets w = dz / h (z, bounded link lengths, cannot overflow)
        if np.count_nonzero(out.finite) < B:  # (ndarray.all's dispatch costs a single gait more)
            raise ValueError(
                "the gaits' forces or slip offsets overflow float64: mass, mass_scale, friction_scale, the "
                "friction coefficients or the period are too extreme"
            )
        kink = np.empty((B, N), dtype=bool)
        kink[...] = _shape_kinks(self.period, n_steps, self._grid_knots)
        return dry_point_batch(
            out.period, M, out.load, out.z, out.w, out.mu_plus, out.mu_minus, out.zero, out.psi_scale, out.psi_u, out.psi_v,
            out.h, kink,
        )  # fmt: skip

    def solve_certified(
        self, actions: np.ndarray, contexts: np.ndarray, n_steps: int, tol: Tolerances
    ) -> tuple[LimitCycleBatch, np.ndarray] | None:
        """The ``limit_cycles`` batch of these gaits where each is sampled, bounded and searched in compiled
        code, one gait after another on every thread (``_solve_chain_block``: no batch of arrays, no Python
        between the kernels), with the mask of the gaits whose search certified a unique cycle (the common
        case). The other gaits' rows hold nothing yet: the caller solves them the ordinary way (``sample``,
        ``limit_cycles``), which gives every other outcome and every error, and writes them in
        (``LimitCycleBatch.put``). None while the kernel has no machine code and this process has solved
        fewer than ``COMPILE_AFTER`` chain gaits, while the search runs in Python (``tiers``), and for a
        subclass that overrides ``sample`` (its gaits are what its ``sample`` gives).

        Args:
            actions: checked actions, shape (B, d) (``check_actions``).
            contexts: their checked contexts, shape (B, 3) (``validation.contexts``).
            n_steps: solver steps per period, checked.
            tol: the search's tolerances.

        Returns:
            ``(batch, certified)``: a ``LimitCycleBatch`` of B gaits and a bool mask (B,), or None.

        Raises:
            ValueError: for arrays of other shapes.
        """
        B = np.shape(actions)[0] if np.ndim(actions) == 2 else -1
        if np.shape(actions) != (B, self.dim) or np.shape(contexts) != (B, 3):
            raise ValueError(
                f"solve_certified takes checked actions (B, {self.dim}) and their contexts (B, 3), "
                f"got {np.shape(actions)} and {np.shape(contexts)}"
            )
        if B == 0 or type(self).sample is not DiscreteGaitSpace.sample:  # a subclass's own sampling: its own path
            return None
        kinks = _shape_kinks(self.period, n_steps, self._grid_knots)
        tols = (tol.residual, tol.noise, tol.width, tol.max_periods)
        chains = self._context_chains(contexts, n_steps)
        certified = np.empty(B, dtype=np.bool_)
        summary = K.Summary(np.empty(B), np.empty(B), np.empty((B, 2)), np.empty(B), np.empty(B, dtype=np.bool_))
        floats, ints = np.empty((6, B)), np.empty((2, B), dtype=np.int64)  # rows: two allocations, not eight
        out = K.AttractorBatch(*floats, *ints)
        args = (self._split(actions), chains, kinks, tols, certified, summary, out)
        if tiers.record(_solve_chain_block, (0, B, *args)) or not _compiled_fused((0, B, *args), B):
            return None  # (a warm-up's rehearsal records the kernel, and compiles it: ``envs.warmup``)
        if B == 1:  # no thread to start
            _solve_chain_block(0, 1, *args)
        else:
            if not _solve_chain_block.overloads:
                _solve_chain_block(0, 0, *args)  # compiled (or loaded) once, here, not by every thread
            run_blocks(_solve_chain_block, B, args, per_thread=4)
        return certified_batch(certified, summary, out, self.period, chains.h.shape[0]), certified

    def solve_one(self, actions: np.ndarray, contexts: np.ndarray, n_steps: int, tol: Tolerances) -> LimitCycleBatch | None:
        """``solve_certified`` of one gait: its batch where the search certified a unique cycle, else None
        (the caller solves it the ordinary way).

        Args:
            actions: one checked action, shape (1, d) (``check_actions``).
            contexts: its checked context, shape (1, 3) (``validation.contexts``).
            n_steps: solver steps per period, checked.
            tol: the search's tolerances.

        Raises:
            ValueError: for arrays of other shapes (``GaitTask.solve`` takes any batch).
        """
        if np.shape(actions) != (1, self.dim) or np.shape(contexts) != (1, 3):
            raise ValueError(
                f"solve_one takes one checked action (1, {self.dim}) and its context (1, 3), "
                f"got {np.shape(actions)} and {np.shape(contexts)}"
            )
        got = self.solve_certified(actions, contexts, n_steps, tol)
        return got[0] if got is not None and got[1][0] else None

    def actuation_cost(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> np.ndarray:
        """Mean over the period of ``sum_j (l_j' / (stroke / T))^2`` (dimensionless), shape (B,)."""
        gait = self.decode(actions, n_steps)
        h = _step_lengths(self.period, n_steps, self._grid_knots)
        rate = np.diff(gait.links, axis=1) / h[None, :, None] / self.velocity_unit
        return (rate**2).sum(axis=2).mean(axis=1)

    def crawler(self, action: np.ndarray, context: Context | np.ndarray | None = None) -> DiscreteCrawler:
        """One gait as the ``DiscreteCrawler`` it decodes to, schedule for schedule (Fourier series or
        piecewise-linear knots, bounded as in ``decode``): its ``sample`` equals this space's."""
        a = self.check_actions(action)
        if a.shape[0] != 1:
            raise ValueError("crawler takes one action")
        slope, fscale, mscale = check.contexts(Context().as_array() if context is None else _as_array(context), 1)[0]
        lc, gc = self._split(a)
        links = [Affine(s, self.stroke, self.rest_length) for s in self._schedules(lc[0], with_mean=False)]
        half = 0.5 * (1 - self.grip_min)
        grips = [Clipped(Affine(s, half, self.grip_min + half), 0.0, np.inf) for s in self._schedules(gc[0], with_mean=True)]
        weight = self.mass * mscale * GRAVITY * fscale
        laws = [anisotropic_dry(Affine(g, self.mu_forward * weight), Affine(g, self.mu_backward * weight)) for g in grips]
        masses = (self.mass * mscale,) * self.n_masses
        return DiscreteCrawler(masses=masses, friction=laws, period=self.period, links=links, slope=float(slope))

    def _schedules(self, coeffs: np.ndarray, with_mean: bool) -> list:
        """The bounded signals of ``_signal`` as schedules, coeffs (C, D)."""
        T = self.period
        if self.waveform == "piecewise_linear":
            tk = tuple(_knot_times(T, self.knots))  # where the batch path's grid puts its kinks too
            return [PiecewiseLinear(T, tk, tuple(c)) for c in coeffs]
        H = (coeffs.shape[1] - (1 if with_mean else 0)) // 2
        peak_t = _grid(T, "peak", 0)
        out = []
        for c in coeffs:
            mean, rest = (c[0], c[1:]) if with_mean else (0.0, c)
            raw = Fourier(T, mean, cos=tuple(rest[:H]), sin=tuple(rest[H:]))
            peak = max(1.0, float(np.max(np.abs(raw(peak_t)))))
            out.append(Fourier(T, mean / peak, cos=tuple(rest[:H] / peak), sin=tuple(rest[H:] / peak)))
        return out

    def to_crawler(self, action: np.ndarray, context: Context | None = None, n_knots: int = 1024) -> DiscreteCrawler:
        """One gait as a ``DiscreteCrawler`` (schedules tabulated on ``n_knots`` points)."""
        ctx = context or Context()
        gait = self.decode(action, n_knots)
        tk = tuple(gait.t[:-1])
        links = [PiecewiseLinear(self.period, tk, tuple(gait.links[0, :-1, j])) for j in range(self.n_links)]
        tm = tuple(0.5 * (gait.t[1:] + gait.t[:-1]))
        weight = self.mass * ctx.mass_scale * GRAVITY * ctx.friction_scale
        laws = []
        for i in range(self.n_masses):
            grip = PiecewiseLinear(self.period, tm, tuple(gait.grips[0, :, i]))
            laws.append(anisotropic_dry(Affine(grip, self.mu_forward * weight), Affine(grip, self.mu_backward * weight)))
        return DiscreteCrawler(
            masses=(self.mass * ctx.mass_scale,) * self.n_masses, friction=laws, period=self.period, links=links, slope=ctx.slope
        )
