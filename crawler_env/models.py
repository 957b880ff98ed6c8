"""Crawler models of the paper: a chain of masses (section 3) and a continuous body (section 4).

Both are frozen dataclasses validated at construction (``ValueError`` naming the
parameter and the violated condition) and both reduce, via ``sample(n_steps)``, to the
``SampledCrawler`` arrays every solver path shares.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

from . import tiers
from . import validation as check
from ._threads import run_blocks
from .friction import FrictionLaw
from .sampled import SampledCrawler, build_sampled, one_allocation
from .schedules import Affine, Constant, Schedule, ScheduleLike, as_schedule, breakpoints_over, minimum_over

__all__ = ["DiscreteCrawler", "ContinuousCrawler", "GRAVITY", "DEFAULT_STEPS"]

GRAVITY = 9.81
"""Gravitational acceleration, m/s^2."""

DEFAULT_STEPS = 256
"""Default steps per period of the solver (measured: 1e-4 relative on the default crawler)."""

_CHECK_STEPS = 1024


MAX_STEPS = 1 << 20
"""Most steps per period accepted by ``sample``."""


def step_ends(period: float, n_steps: int, breaks: np.ndarray | None = None) -> np.ndarray:
    """Step ends over one period: ``n_steps`` equal steps, with the grid node nearest each breakpoint
    moved onto it (or, when that node is taken, the breakpoint added as one more node). Shape (N + 1,)."""
    n = check.count("n_steps", n_steps, 4, MAX_STEPS)
    t = np.linspace(0.0, period, n + 1)
    h = period / n
    taken = np.zeros(n + 1, dtype=bool)
    taken[[0, n]] = True
    extra = []
    for b in np.unique(np.mod(np.zeros(0) if breaks is None else breaks, period)):
        j = int(round(b / h))
        if abs(b - t[j]) <= 1e-9 * h and (j in (0, n) or not taken[j]):
            taken[j] = True
            if 0 < j < n:
                t[j] = b
            continue
        j = min(max(j, 1), n - 1)
        if taken[j]:
            extra.append(b)
        else:
            t[j] = b
            taken[j] = True
    return np.sort(np.concatenate([t, extra])) if extra else t


def kinks_at(t: np.ndarray, breaks: np.ndarray, period: float) -> np.ndarray:
    """Which step starts ``t[:-1]`` lie on a kink of the shape, shape (N,)."""
    if breaks.size == 0:
        return np.zeros(t.size - 1, dtype=bool)
    dist = np.abs(t[:-1, None] - np.mod(breaks, period)[None, :])
    return np.any((dist <= 1e-9 * period) | (np.abs(dist - period) <= 1e-9 * period), axis=1)


def _friction_arrays(laws: Sequence[FrictionLaw], tm: np.ndarray) -> dict[str, np.ndarray]:
    names = ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale")
    return {n: np.stack([getattr(law, n)(tm) for law in laws], axis=-1)[None] for n in names}


def gravity_force(mass: np.ndarray | float, slope: np.ndarray | float) -> np.ndarray:
    """Gravity's pull along the ground on a mass (kg) on a slope (rad, positive uphill): ``-m g sin(slope)``, N.

    The one formula every path uses: crawlers' ``total_load`` and the gait spaces' batched sampling."""
    return -np.asarray(mass, dtype=float) * GRAVITY * np.sin(slope)


def chain_positions(lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """Positions relative to the barycentre of masses joined in a chain by links of these lengths:
    shape (..., n - 1) -> (..., n). Linear, so the links' rates give the masses' relative rates.

    The one chain formula every path uses (``chain_row``): ``DiscreteCrawler`` and the discrete gait
    space's compiled batches."""
    lengths = np.ascontiguousarray(lengths, dtype=float)
    m = np.ascontiguousarray(masses, dtype=float)
    rows = lengths.reshape(int(np.prod(lengths.shape[:-1])), lengths.shape[-1])  # (0,)-wide rows for one mass
    out = np.empty((rows.shape[0], m.size))
    tiers.call(_chain_rows, rows, m, float(m.sum()), out)
    return out.reshape(lengths.shape[:-1] + (m.size,))


def relative_to_barycentre(x: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """Positions (or rates) of masses in any frame, shape (..., n), as seen from their barycentre."""
    x = np.ascontiguousarray(x, dtype=float)
    m = np.ascontiguousarray(masses, dtype=float)
    out = np.empty_like(x)
    rows = (int(np.prod(x.shape[:-1])), m.size)
    tiers.call(_barycentric_rows, x.reshape(rows), m, float(m.sum()), out.reshape(rows))
    return out


@njit(cache=True, inline="always")
def chain_row(lengths, masses, total, out):
    """One chain: links ``lengths`` (n - 1,) joining ``masses`` (n,) of sum ``total`` -> positions relative
    to their barycentre, written into ``out`` (n,), m. Called by the compiled gait batches too."""
    x = 0.0
    out[0] = 0.0
    for j in range(lengths.shape[0]):
        x += lengths[j]
        out[j + 1] = x
    barycentric_row(out, masses, total)


@njit(cache=True, inline="always")
def barycentric_row(x, masses, total):
    """Positions ``x`` (n,) of ``masses`` (n,) of sum ``total`` made relative to their barycentre, in place."""
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * masses[i]
    c = s / total
    for i in range(x.shape[0]):
        x[i] -= c


@njit(cache=True)
def _chain_rows(lengths, masses, total, out):
    for r in range(lengths.shape[0]):
        chain_row(lengths[r], masses, total, out[r])


@njit(cache=True)
def _barycentric_rows(x, masses, total, out):
    for r in range(x.shape[0]):
        out[r] = x[r]
        barycentric_row(out[r], masses, total)


def _load_schedule(load: ScheduleLike, slope: float, mass: float, period: float) -> Schedule:
    base = as_schedule(load, period, "load")
    if slope == 0.0:
        return base
    grav = float(gravity_force(mass, slope))
    if isinstance(base, Constant):
        return Constant(base.value + grav)
    return Affine(base, 1.0, grav)


@dataclass(frozen=True)
class DiscreteCrawler:
    """n point masses on a line with a prescribed T-periodic shape (paper, section 3).

    Give the shape either as ``links`` (n - 1 link lengths ``x_{j+1} - x_j``, positive,
    m) or as ``positions`` (n positions in any body frame, m); the barycentre frame
    ``z_i`` follows from the masses.

    Attributes:
        masses: ``m_i >= 0`` in kg, total M > 0 (zero masses are massless feet).
        friction: one ``FrictionLaw`` per mass, or one law for all.
        period: T in seconds.
        links: link-length schedules (m), or None.
        positions: position schedules (m), or None.
        load: external force on the barycentre besides gravity, N.
        slope: ground inclination (rad); ``total_load`` adds ``-M g sin(slope)`` to ``load``.
    """

    masses: Sequence[float]
    friction: FrictionLaw | Sequence[FrictionLaw]
    period: float
    links: Sequence[ScheduleLike] | None = None
    positions: Sequence[ScheduleLike] | None = None
    load: ScheduleLike = 0.0
    slope: float = 0.0

    def __post_init__(self) -> None:
        masses = np.asarray([check.finite("masses", m) for m in self.masses], dtype=float)
        if masses.size < 1 or np.any(masses < 0):
            raise ValueError(f"masses must be non-negative, got {masses.tolist()}")
        if masses.sum() <= 0:
            raise ValueError("the total mass must be positive (masses are all zero)")
        object.__setattr__(self, "masses", tuple(masses.tolist()))
        period = check.period(self.period)
        object.__setattr__(self, "period", period)
        n = masses.size
        laws = (self.friction,) * n if isinstance(self.friction, FrictionLaw) else tuple(self.friction)
        if len(laws) != n or not all(isinstance(f, FrictionLaw) for f in laws):
            raise ValueError(f"friction must be one FrictionLaw or one per mass ({n}), got {self.friction!r}")
        object.__setattr__(self, "friction", laws)
        for law in laws:
            for name, sched in law.schedules.items():
                as_schedule(sched, period, f"friction.{name}")
        self._set_shape(n, period)
        object.__setattr__(self, "slope", check.slope(self.slope))
        object.__setattr__(self, "load", as_schedule(self.load, period, "load"))
        self.sample(_CHECK_STEPS).dissipation_bounds()

    def _set_shape(self, n: int, period: float) -> None:
        if (self.links is None) == (self.positions is None):
            raise ValueError("give the shape as exactly one of links (n - 1 lengths) or positions (n)")
        if self.links is not None:
            links = tuple(as_schedule(s, period, f"links[{j}]") for j, s in enumerate(self.links))
            if len(links) != n - 1:
                raise ValueError(f"links must hold n - 1 = {n - 1} schedules, got {len(links)}")
            for j, s in enumerate(links):
                low = minimum_over(s, period)
                if low <= 0:
                    raise ValueError(f"links[{j}] must stay positive (a link length), its minimum is {low:g} m")
            object.__setattr__(self, "links", links)
        else:
            pos = tuple(as_schedule(s, period, f"positions[{j}]") for j, s in enumerate(self.positions))
            if len(pos) != n:
                raise ValueError(f"positions must hold n = {n} schedules, got {len(pos)}")
            object.__setattr__(self, "positions", pos)

    @property
    def n_masses(self) -> int:
        """Number of masses."""
        return len(self.masses)

    @property
    def total_mass(self) -> float:
        """Sum of the masses M, kg."""
        return float(sum(self.masses))

    @property
    def is_monotone(self) -> bool:
        """No Stribeck part anywhere: the Poincare map is monotone and its fixed points form ``[alpha, beta]``."""
        return all(f.is_monotone for f in self.friction)

    @property
    def total_load(self) -> Schedule:
        """``load`` plus gravity along the slope, ``-M g sin(slope)``, N."""
        return _load_schedule(self.load, self.slope, self.total_mass, self.period)

    @property
    def _shape_schedules(self) -> tuple[Schedule, ...]:
        return tuple(self.links if self.links is not None else self.positions)

    def breakpoints(self) -> tuple[np.ndarray, np.ndarray]:
        """Kinks over one period, s: of the shape, and of every schedule (shape, friction, load)."""
        T = self.period
        shape = [breakpoints_over(s, T) for s in self._shape_schedules]
        other = [breakpoints_over(s, T) for law in self.friction for s in law.schedules.values()]
        other.append(breakpoints_over(self.load, T))
        shape_b = np.unique(np.concatenate([np.zeros(0), *shape]))
        return shape_b, np.unique(np.concatenate([shape_b, *other]))

    def relative_rates(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """``w_i``: mean rates of the positions relative to the barycentre over each ``[t0, t1]``, m/s, shape (K, n).

        Built from each schedule's own ``rate`` (exact slopes of piecewise-linear pieces), never from
        differences of absolute positions, so masses that move together get bit-identical offsets."""
        t0 = np.asarray(t0, dtype=float)
        t1 = np.asarray(t1, dtype=float)
        rates = np.stack([s.rate(t0, t1) for s in self._shape_schedules] or [np.zeros(t0.shape)], axis=-1)
        if self.links is not None and not self.links:  # one mass: nothing moves relative to it
            rates = rates[:, :0]
        if self.links is not None:
            return chain_positions(rates, self.masses)
        return relative_to_barycentre(rates, self.masses)

    def relative_positions(self, t: np.ndarray) -> np.ndarray:
        """``z_i(t)``: positions relative to the barycentre, m, shape (len(t), n)."""
        t = np.asarray(t, dtype=float)
        if self.links is not None:
            lengths = np.stack([s(t) for s in self.links], axis=-1) if self.links else np.zeros(t.shape + (0,))
            return chain_positions(lengths, self.masses)
        return relative_to_barycentre(np.stack([s(t) for s in self.positions], axis=-1), self.masses)

    def sample(self, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
        """The crawler on ``n_steps`` steps per period (see ``sampled.py``).

        Every kink of a schedule (``Schedule.breakpoints``) is a grid node: the nearest node moves
        onto it, or it is added (then the grid has more than ``n_steps`` steps).
        """
        shape_b, all_b = self.breakpoints()
        t = step_ends(self.period, n_steps, all_b)
        tm = 0.5 * (t[1:] + t[:-1])
        fr = _friction_arrays(self.friction, tm)
        tables = [[None if f.psi is None else (np.asarray(f.psi.u), np.asarray(f.psi.values)) for f in self.friction]]
        return build_sampled(
            np.array([self.period]),
            np.array([self.total_mass]),
            self.total_load(tm)[None],
            self.relative_positions(t)[None],
            fr["mu_plus"],
            fr["mu_minus"],
            fr["c_plus"],
            fr["c_minus"],
            fr["psi_scale"],
            tables,
            w=self.relative_rates(t[:-1], t[1:])[None],
            h=np.diff(t)[None],
            kink=kinks_at(t, shape_b, self.period)[None],
        )

    def mirrored(self) -> DiscreteCrawler:
        """The crawler seen in a mirror: positions, load and slope change sign, friction laws mirror."""
        pos = [Affine(s, -1.0) for s in _positions_as_schedules(self)]
        return replace(
            self,
            links=None,
            positions=pos,
            friction=[f.mirrored() for f in self.friction],
            load=Affine(self.load, -1.0),
            slope=-self.slope,
        )


@dataclass(frozen=True)
class _Column(Schedule):
    crawler: DiscreteCrawler
    index: int

    @property
    def period(self) -> float:  # type: ignore[override]
        return self.crawler.period

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return self.crawler.relative_positions(t.ravel())[:, self.index].reshape(t.shape)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.crawler.breakpoints()[0])

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        t0, t1 = np.broadcast_arrays(np.asarray(t0, dtype=float), np.asarray(t1, dtype=float))
        return self.crawler.relative_rates(t0.ravel(), t1.ravel())[:, self.index].reshape(t0.shape)


def _positions_as_schedules(crawler: DiscreteCrawler) -> list[Schedule]:
    if crawler.positions is not None:
        return list(crawler.positions)
    return [_Column(crawler, i) for i in range(crawler.n_masses)]


StretchFunc = Callable[[np.ndarray, np.ndarray], np.ndarray]
DensityFunc = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ContinuousCrawler:
    """A continuous body ``[xi_a, xi_b]`` with prescribed stretch (paper, section 4).

    Functions of ``(t, xi)`` are vectorised and broadcast (``t`` of shape (K, 1), ``xi``
    of shape (1, C)); they must be T-periodic in ``t``.

    Attributes:
        body: reference interval ``(xi_a, xi_b)``, m.
        density: ``rho(xi)`` in kg/m (a number or a function of xi).
        stretch: ``phi(t, xi) = dx/dxi``, dimensionless, bounded away from 0.
        mu_plus, mu_minus: dry friction per unit reference length, N/m (number or f(t, xi)).
        c_plus, c_minus: viscous friction per unit length, N s/m^2 (number or f(t, xi)).
        period: T in seconds.
        load, slope: as for ``DiscreteCrawler``.
        cells: cells of the body discretisation (stretch and coefficients are cell
            averages; dry friction over each cell is integrated exactly).
        check_attractor: refuse at construction a body whose friction cannot hold its load (no
            attractor). Batched callers that report that per gait (``limit_cycles(...,
            strict=False)``, the gait tasks) pass False and skip the check's 1024-step sampling.
    """

    body: tuple[float, float]
    density: float | Callable[[np.ndarray], np.ndarray]
    stretch: StretchFunc
    period: float
    mu_plus: float | DensityFunc = 0.0
    mu_minus: float | DensityFunc = 0.0
    c_plus: float | DensityFunc = 0.0
    c_minus: float | DensityFunc = 0.0
    load: ScheduleLike = 0.0
    slope: float = 0.0
    cells: int = 48
    check_attractor: bool = True

    def __post_init__(self) -> None:
        a, b = (check.finite("body", x) for x in self.body)
        if not b > a:
            raise ValueError(f"body must be an interval (xi_a, xi_b) with xi_a < xi_b, got {self.body!r}")
        object.__setattr__(self, "body", (a, b))
        object.__setattr__(self, "period", check.period(self.period))
        object.__setattr__(self, "cells", check.count("cells", self.cells, 1, 1 << 16))
        rho = self._cell_density()
        if np.any(rho < 0) or not np.all(np.isfinite(rho)):
            raise ValueError("density must be finite and non-negative")
        if rho.sum() <= 0:
            raise ValueError("the total mass must be positive (density is zero everywhere)")
        t = np.linspace(0.0, self.period, 257)[:, None]
        phi = self._field("stretch", self.stretch, t)
        if phi.min() <= 0:
            raise ValueError(f"stretch must stay bounded away from 0 (cond:Czreg), its minimum is {phi.min():g}")
        if np.max(np.abs(self._field("stretch", self.stretch, t + self.period) - phi)) > 1e-9 * max(1.0, np.abs(phi).max()):
            raise ValueError(f"stretch is not {self.period}-periodic in t")
        for name in ("mu_plus", "mu_minus", "c_plus", "c_minus"):
            vals = self._field(name, getattr(self, name), t)
            if vals.min() < 0:
                raise ValueError(f"friction coefficient {name} must be non-negative, its minimum is {vals.min():g}")
        object.__setattr__(self, "slope", check.slope(self.slope))
        object.__setattr__(self, "load", as_schedule(self.load, self.period, "load"))
        if self.check_attractor:
            self.sample(_CHECK_STEPS).dissipation_bounds()

    @property
    def total_load(self) -> Schedule:
        """``load`` plus gravity along the slope, ``-M g sin(slope)``, N."""
        return _load_schedule(self.load, self.slope, self.total_mass, self.period)

    @cached_property
    def _edges(self) -> np.ndarray:
        return np.linspace(self.body[0], self.body[1], int(self.cells) + 1)

    @property
    def _mid(self) -> np.ndarray:
        e = self._edges
        return 0.5 * (e[1:] + e[:-1])

    def _cell_density(self) -> np.ndarray:
        if callable(self.density):
            return np.asarray(self.density(self._mid), dtype=float) * np.ones_like(self._mid)
        rho = check.finite("density", self.density)
        return np.full(self._mid.shape, rho)

    def _field(self, name: str, f: float | DensityFunc, t: np.ndarray) -> np.ndarray:
        xi = self._mid[None, :]
        if callable(f):
            out = np.broadcast_to(np.asarray(f(t, xi), dtype=float), (t.shape[0], xi.shape[1]))
        else:
            out = np.full((t.shape[0], xi.shape[1]), check.finite(name, f))
        if not np.all(np.isfinite(out)):
            raise ValueError(f"{name} returned non-finite values")
        return out

    @property
    def total_mass(self) -> float:
        """The body's mass, density times length, kg."""
        return float((self._cell_density() * np.diff(self._edges)).sum())

    @property
    def is_monotone(self) -> bool:
        """No Stribeck part: the Poincare map is monotone."""
        return True

    def node_positions(self, t: np.ndarray) -> np.ndarray:
        """Cell-edge positions relative to the barycentre, m, shape (len(t), cells + 1)."""
        t = np.asarray(t, dtype=float)[:, None]
        phi = self._field("stretch", self.stretch, t)
        return body_node_positions(phi[None], (self._cell_density() * np.diff(self._edges))[None], np.diff(self._edges))[0]

    def sample(self, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
        """Ramp cells carry the dry friction; viscous friction acts at cell midpoints."""
        t = step_ends(self.period, n_steps)
        tm = 0.5 * (t[1:] + t[:-1])
        dxi = np.diff(self._edges)
        phi = self._field("stretch", self.stretch, t[:, None])
        cols = [self._field(n, getattr(self, n), tm[:, None])[None] for n in ("mu_plus", "mu_minus", "c_plus", "c_minus")]
        cell_mass = (self._cell_density() * dxi)[None]
        return sample_bodies(np.array([self.period]), t, dxi, cell_mass, phi[None], *cols, self.total_load(tm)[None])


@njit(cache=True, inline="always")
def body_row(phi, cell_mass, dxi, total, out):
    """One body shape: stretch ``phi`` (C,) of cells of reference widths ``dxi`` (C,) and masses ``cell_mass``
    (C,) of sum ``total`` -> cell-edge positions relative to the barycentre, written into ``out`` (C + 1,), m.
    The one body formula every path uses (``body_node_positions``, the sampler ``sample_bodies``)."""
    x = 0.0
    out[0] = 0.0
    for c in range(phi.shape[0]):
        x += phi[c] * dxi[c]
        out[c + 1] = x
    s = 0.0
    for c in range(phi.shape[0]):
        s += cell_mass[c] * 0.5 * (out[c + 1] + out[c])
    xbar = s / total
    for c in range(out.shape[0]):
        out[c] -= xbar


@njit(cache=True, inline="always")
def body_shape(phi, cell_mass, dxi, out):
    """One body at K times: ``body_row`` of each stretch ``phi`` (K, C) into ``out`` (K, C + 1), m.
    Returns the body's mass (kg), its cells' masses summed in order (numpy's pairwise ``sum`` would
    round differently in the Python tier, ``tiers``)."""
    total = 0.0
    for m in cell_mass:
        total += m
    for k in range(phi.shape[0]):
        body_row(phi[k], cell_mass, dxi, total, out[k])
    return total


@njit(cache=True)
def _body_rows(phi, cell_mass, dxi, out):
    for b in range(phi.shape[0]):
        body_shape(phi[b], cell_mass[b], dxi, out[b])


def body_node_positions(phi: np.ndarray, cell_mass: np.ndarray, dxi: np.ndarray) -> np.ndarray:
    """Cell-edge positions relative to the barycentre of bodies with stretch ``phi`` (B, K, C) on cells
    of reference widths ``dxi`` (C,) and masses ``cell_mass`` (B, C): shape (B, K, C + 1), m."""
    phi, cell_mass, dxi = (np.ascontiguousarray(a, dtype=float) for a in (phi, cell_mass, dxi))
    out = np.empty(phi.shape[:2] + (phi.shape[2] + 1,))
    tiers.call(_body_rows, phi, cell_mass, dxi, out)
    return out


class _BodyFields(NamedTuple):
    """What the compiled body sampler reads (``sample_bodies``' arguments, C-contiguous float64)."""

    period: np.ndarray
    dxi: np.ndarray
    cell_mass: np.ndarray
    phi: np.ndarray
    mu_plus: np.ndarray
    mu_minus: np.ndarray
    c_plus: np.ndarray
    c_minus: np.ndarray
    load: np.ndarray


class _BodyArrays(NamedTuple):
    """The solver arrays of B bodies of C cells on N steps, P = C midpoint contacts (viscous friction) or
    none; ``SampledCrawler``'s fields of the same names, with ``finite`` (B,): 1 where a gait's arrays
    did not overflow float64, else 0."""

    z: np.ndarray  # (B, N + 1, C + 1): the cell edges, tracked
    ramp_wa: np.ndarray  # (B, N, C) each: the ramps' ends' slip offsets and dry forces
    ramp_wb: np.ndarray
    ramp_mu_plus: np.ndarray
    ramp_mu_minus: np.ndarray
    z_mid: np.ndarray  # (B, N + 1, P): the midpoint contacts
    w: np.ndarray  # (B, N, P) each
    c_plus: np.ndarray
    c_minus: np.ndarray
    zero: np.ndarray
    psi_scale: np.ndarray
    load: np.ndarray  # (B, N)
    h: np.ndarray  # (B, N)
    mass: np.ndarray  # (B,)
    period: np.ndarray  # (B,)
    finite: np.ndarray  # (B,)


@njit(cache=True, nogil=True)
def _body_block(start, stop, f, out):
    """The solver arrays of bodies ``start ... stop - 1`` (``_BodyFields``) into ``out`` (``_BodyArrays``);
    run on every thread by ``_threads.run_blocks``. Scalar loops only: whole-array expressions in a
    kernel cost seconds of compilation."""
    N, C, P = out.ramp_wa.shape[1], out.ramp_wa.shape[2], out.w.shape[2]
    for b in range(start, stop):
        z = out.z[b]
        total = body_shape(f.phi[b], f.cell_mass[b], f.dxi, z)
        h = f.period[b] / N
        finite = np.isfinite(total) and np.isfinite(h)
        for k in range(N):
            out.load[b, k] = f.load[b, k]
            out.h[b, k] = h
            finite = finite and np.isfinite(f.load[b, k])
            for c in range(C):
                wa = out.ramp_wa[b, k, c] = (z[k + 1, c] - z[k, c]) / h
                wb = out.ramp_wb[b, k, c] = (z[k + 1, c + 1] - z[k, c + 1]) / h
                mp = out.ramp_mu_plus[b, k, c] = f.mu_plus[b, k, c] * f.dxi[c]
                mm = out.ramp_mu_minus[b, k, c] = f.mu_minus[b, k, c] * f.dxi[c]
                finite = finite and np.isfinite(wa) and np.isfinite(wb) and np.isfinite(mp) and np.isfinite(mm)
        for k in range(N + 1):
            for c in range(P):
                out.z_mid[b, k, c] = 0.5 * (z[k, c + 1] + z[k, c])
        for k in range(N):
            for c in range(P):
                w = out.w[b, k, c] = (out.z_mid[b, k + 1, c] - out.z_mid[b, k, c]) / h
                cp = out.c_plus[b, k, c] = f.c_plus[b, k, c] * f.dxi[c]
                cm = out.c_minus[b, k, c] = f.c_minus[b, k, c] * f.dxi[c]
                out.zero[b, k, c] = 0.0
                out.psi_scale[b, k, c] = 1.0
                finite = finite and np.isfinite(w) and np.isfinite(cp) and np.isfinite(cm)
        out.mass[b] = total
        out.period[b] = f.period[b]
        out.finite[b] = 1.0 if finite else 0.0


def sample_bodies(
    period: np.ndarray,
    t: np.ndarray,
    dxi: np.ndarray,
    cell_mass: np.ndarray,
    phi: np.ndarray,
    mu_plus: np.ndarray,
    mu_minus: np.ndarray,
    c_plus: np.ndarray,
    c_minus: np.ndarray,
    load: np.ndarray,
) -> SampledCrawler:
    """The sampled batch of B continuous bodies: the one path ``ContinuousCrawler.sample`` and the body
    gait space share, one compiled pass per body into one allocation (``_body_block``). Ramp cells carry
    the dry friction, viscous friction acts at cell midpoints (left out where no body has any: the table
    and the step cost are then the ramps' alone).

    Args:
        period: (B,), s. t: step ends (N + 1,), s, equally spaced (bodies have no kinks on the grid).
        dxi: reference cell widths (C,), m.
        cell_mass: (B, C), kg. phi: stretch at ``t``, (B, N + 1, C).
        mu_plus, mu_minus: dry friction per unit length at mid-step, (B, N, C), non-negative.
        c_plus, c_minus: viscous friction per unit length at mid-step, non-negative, broadcastable to (B, N, C)
            (a scalar 0 for bodies without).
        load: total load at mid-step (gravity included), (B, N), N.

    Raises:
        ValueError: where the forces or slip offsets overflow float64.
    """
    B, C, N = phi.shape[0], phi.shape[2], t.shape[0] - 1
    P = C if np.any(c_plus) or np.any(c_minus) else 0  # the midpoint contacts, only where there is viscosity
    c_plus, c_minus = (np.broadcast_to(c, (B, N, C))[:, :, :P] for c in (c_plus, c_minus))
    given = (period, dxi, cell_mass, phi, mu_plus, mu_minus, c_plus, c_minus, load)
    f = _BodyFields(*(np.ascontiguousarray(a, dtype=float) for a in given))
    # the kernel indexes unchecked: every array must have its shape
    expected = _BodyFields((B,), (C,), (B, C), (B, N + 1, C), (B, N, C), (B, N, C), (B, N, P), (B, N, P), (B, N))
    for name, array, shape in zip(_BodyFields._fields, f, expected):
        if array.shape != shape:
            raise ValueError(f"sample_bodies: {name} must have shape {shape}, got {array.shape}")
    cells, contacts = (B, N, C), (B, N, P)
    arrays = one_allocation(
        {"z": (B, N + 1, C + 1), **dict.fromkeys(("ramp_wa", "ramp_wb", "ramp_mu_plus", "ramp_mu_minus"), cells),
         "z_mid": (B, N + 1, P), **dict.fromkeys(("w", "c_plus", "c_minus", "zero", "psi_scale"), contacts),
         "load": (B, N), "h": (B, N), "mass": (B,), "period": (B,), "finite": (B,)}
    )  # fmt: skip
    out = _BodyArrays(**arrays)
    run_blocks(_body_block, B, (f, out), min_rows=4)
    if not out.finite.all():
        raise ValueError("the bodies' forces or slip offsets overflow float64: density, friction or stretch too extreme")
    return build_sampled(
        out.period, out.mass, out.load, out.z_mid, out.zero, out.zero, out.c_plus, out.c_minus, out.psi_scale,
        ramp_w=(out.ramp_wa, out.ramp_wb), ramp_mu=(out.ramp_mu_plus, out.ramp_mu_minus), z_tracked=out.z, w=out.w,
        h=out.h, validate=False,
    )  # fmt: skip
