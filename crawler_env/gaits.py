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
(invertible: ``encode``) wherever ``max |f| <= 1``.

``waveform="piecewise_linear"``: ``s_j`` and ``r_i`` interpolate linearly through
``K`` equally spaced knots per period whose values are the action entries (identity,
always invertible). Triangle waves are included: with ``grip_min = 0`` this reproduces
``ex:dry``-like non-unique gaits, which the verdict reports.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import validation as check
from .friction import anisotropic_dry
from .models import DEFAULT_STEPS, GRAVITY, DiscreteCrawler, chain_positions, gravity_force
from .sampled import SampledCrawler, build_sampled
from .schedules import Affine, Fourier, PiecewiseLinear

__all__ = ["Context", "DiscreteGaitSpace", "DecodedGait"]

_PEAK_POINTS = 512


@functools.lru_cache(maxsize=64)
def _grid(period: float, grid: str, n_steps: int) -> np.ndarray:
    """Times of one period, s, read-only: ``"nodes"`` the n_steps + 1 step ends, ``"midpoints"`` the
    step midpoints, ``"peak"`` the ``_PEAK_POINTS`` times a series' peak is taken at."""
    if grid == "peak":
        t = np.linspace(0.0, period, _PEAK_POINTS, endpoint=False)
    else:
        t = np.linspace(0.0, period, n_steps + 1)
        t = 0.5 * (t[1:] + t[:-1]) if grid == "midpoints" else t
    t.flags.writeable = False
    return t


@functools.lru_cache(maxsize=64)
def _fourier_basis(period: float, harmonics: int, with_mean: bool, grid: str, n_steps: int) -> np.ndarray:
    """``[1,] cos(2 pi k t / T), sin(2 pi k t / T)``, k = 1 ... H, on ``_grid(period, grid, n_steps)``:
    shape (n, D), read-only. Built once per grid: every decode of a batch or a single env step reuses it."""
    t = _grid(period, grid, n_steps)
    ph = 2 * np.pi * np.outer(t, np.arange(1, harmonics + 1)) / period
    basis = np.concatenate([np.ones((t.size, 1))] * with_mean + [np.cos(ph), np.sin(ph)], axis=1)
    basis.flags.writeable = False
    return basis


@njit(cache=True)
def _bounded_series(coeffs, basis_peak, basis):
    """Fourier series ``coeffs`` (B, C, D) on ``basis`` (n, D), each divided by its peak over
    ``basis_peak`` when that exceeds 1: (B, n, C). One pass, no temporaries per gait."""
    B, C, D = coeffs.shape
    n = basis.shape[0]
    out = np.empty((B, n, C))
    for b in range(B):
        for c in range(C):
            peak = 1.0
            for p in range(basis_peak.shape[0]):
                s = 0.0
                for d in range(D):
                    s += coeffs[b, c, d] * basis_peak[p, d]
                if abs(s) > peak:
                    peak = abs(s)
            for p in range(n):
                s = 0.0
                for d in range(D):
                    s += coeffs[b, c, d] * basis[p, d]
                out[b, p, c] = s / peak
    return out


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

    def check_actions(self, actions: np.ndarray) -> np.ndarray:
        """Validate a batch of actions, shape (B, d) or (d,); NaN or infinite entries raise; clipped."""
        return check.actions(actions, self.dim)

    def _signals(self, coeffs: np.ndarray, grid: str, n_steps: int, with_mean: bool) -> np.ndarray:
        """Bounded signals |s| <= 1 on ``_grid(period, grid, n_steps)``, coeffs (B, C, D) -> (B, n, C)."""
        t = _grid(self.period, grid, n_steps)
        if self.waveform == "piecewise_linear":
            tk = np.linspace(0.0, self.period, self.knots + 1)
            vals = np.concatenate([coeffs, coeffs[..., :1]], axis=-1)
            tt = np.mod(t, self.period)
            j = np.minimum((tt / self.period * self.knots).astype(int), self.knots - 1)
            frac = (tt - tk[j]) / (tk[1] - tk[0])
            return np.moveaxis(vals[..., j] * (1 - frac) + vals[..., j + 1] * frac, -1, 1)

        H = (coeffs.shape[2] - (1 if with_mean else 0)) // 2
        peak = _fourier_basis(self.period, H, with_mean, "peak", 0)
        return _bounded_series(coeffs, peak, _fourier_basis(self.period, H, with_mean, grid, n_steps))

    def _split(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n_l = self.n_links * self.link_dim
        return a[:, :n_l].reshape(-1, self.n_links, self.link_dim), a[:, n_l:].reshape(-1, self.n_masses, self.grip_dim)

    def decode(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> DecodedGait:
        """Link lengths and grips of each action on the solver grid."""
        a = self.check_actions(actions)
        lc, gc = self._split(a)
        links = self.rest_length + self.stroke * self._signals(lc, "nodes", n_steps, with_mean=False)
        grips = self.grip_min + (1 - self.grip_min) * 0.5 * (1 + self._signals(gc, "midpoints", n_steps, with_mean=True))
        return DecodedGait(_grid(self.period, "nodes", n_steps).copy(), links, grips)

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

    def sample(self, actions: np.ndarray, context: np.ndarray | None = None, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
        """The batch of crawlers of these actions, ready for the solver.

        Args:
            actions: shape (B, d) or (d,).
            context: per gait ``[slope, friction_scale, mass_scale]``, shape (B, 3) or (3,).
        """
        gait = self.decode(actions, n_steps)
        B = gait.links.shape[0]
        ctx = check.contexts(Context().as_array() if context is None else context, B)
        slope, fscale, mscale = ctx[:, 0], ctx[:, 1], ctx[:, 2]
        m = self.mass * mscale
        z = chain_positions(gait.links, np.ones(self.n_masses))
        weight = (m * GRAVITY * fscale)[:, None, None]
        mu_p = self.mu_forward * weight * gait.grips
        mu_m = self.mu_backward * weight * gait.grips
        zero = np.zeros(mu_p.shape)
        M = m * self.n_masses
        load = np.repeat(gravity_force(M, slope)[:, None], n_steps, axis=1)
        return build_sampled(np.full(B, self.period), M, load, z, mu_p, mu_m, zero, zero)

    def actuation_cost(self, actions: np.ndarray, n_steps: int = DEFAULT_STEPS) -> np.ndarray:
        """Mean over the period of ``sum_j (l_j' / (stroke / T))^2`` (dimensionless), shape (B,)."""
        gait = self.decode(actions, n_steps)
        rate = np.diff(gait.links, axis=1) / (self.period / n_steps) / self.velocity_unit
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
        grips = [Affine(s, half, self.grip_min + half) for s in self._schedules(gc[0], with_mean=True)]
        weight = self.mass * mscale * GRAVITY * fscale
        laws = [anisotropic_dry(Affine(g, self.mu_forward * weight), Affine(g, self.mu_backward * weight)) for g in grips]
        masses = (self.mass * mscale,) * self.n_masses
        return DiscreteCrawler(masses=masses, friction=laws, period=self.period, links=links, slope=float(slope))

    def _schedules(self, coeffs: np.ndarray, with_mean: bool) -> list:
        """The bounded signals of ``_signals`` as schedules, coeffs (C, D)."""
        T = self.period
        if self.waveform == "piecewise_linear":
            tk = tuple(np.linspace(0.0, T, self.knots + 1)[:-1])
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
