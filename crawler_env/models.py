"""Crawler models of the paper: a chain of masses (section 3) and a continuous body (section 4).

Both are frozen dataclasses validated at construction (``ValueError`` naming the
parameter and the violated condition) and both reduce, via ``sample(n_steps)``, to the
``SampledCrawler`` arrays every solver path shares.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .friction import FrictionLaw
from .sampled import SampledCrawler, build_sampled
from .schedules import Affine, Constant, Schedule, ScheduleLike, as_schedule

__all__ = ["DiscreteCrawler", "ContinuousCrawler", "GRAVITY", "DEFAULT_STEPS"]

GRAVITY = 9.81
"""Gravitational acceleration, m/s^2."""

DEFAULT_STEPS = 256
"""Default steps per period of the solver (measured: 1e-4 relative on the default crawler)."""

_CHECK_STEPS = 1024


def _finite_scalar(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _period(value: float) -> float:
    out = _finite_scalar("period", value)
    if out <= 0:
        raise ValueError(f"period must be positive (seconds), got {value!r}")
    return out


def _grid(period: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    if int(n_steps) != n_steps or n_steps < 4:
        raise ValueError(f"n_steps must be an integer >= 4, got {n_steps!r}")
    t = np.linspace(0.0, period, int(n_steps) + 1)
    return t, 0.5 * (t[1:] + t[:-1])


def _friction_arrays(laws: Sequence[FrictionLaw], tm: np.ndarray) -> dict[str, np.ndarray]:
    names = ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale")
    return {n: np.stack([getattr(law, n)(tm) for law in laws], axis=-1)[None] for n in names}


def _load_schedule(load: ScheduleLike, slope: float, mass: float, period: float) -> Schedule:
    base = as_schedule(load, period, "load")
    if slope == 0.0:
        return base
    grav = -mass * GRAVITY * np.sin(slope)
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
        load: external force ``B(t)`` on the barycentre, N.
        slope: ground inclination (rad); adds ``-M g sin(slope)`` to the load.
    """

    masses: Sequence[float]
    friction: FrictionLaw | Sequence[FrictionLaw]
    period: float
    links: Sequence[ScheduleLike] | None = None
    positions: Sequence[ScheduleLike] | None = None
    load: ScheduleLike = 0.0
    slope: float = 0.0

    def __post_init__(self) -> None:
        masses = np.asarray([_finite_scalar("masses", m) for m in self.masses], dtype=float)
        if masses.size < 1 or np.any(masses < 0):
            raise ValueError(f"masses must be non-negative, got {masses.tolist()}")
        if masses.sum() <= 0:
            raise ValueError("the total mass must be positive (masses are all zero)")
        object.__setattr__(self, "masses", tuple(masses.tolist()))
        period = _period(self.period)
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
        object.__setattr__(self, "slope", _finite_scalar("slope", self.slope))
        if not -np.pi / 2 < self.slope < np.pi / 2:
            raise ValueError(f"slope must lie in (-pi/2, pi/2) rad, got {self.slope!r}")
        object.__setattr__(self, "load", _load_schedule(self.load, self.slope, float(masses.sum()), period))
        self.sample(_CHECK_STEPS).dissipation_bounds()

    def _set_shape(self, n: int, period: float) -> None:
        if (self.links is None) == (self.positions is None):
            raise ValueError("give the shape as exactly one of links (n - 1 lengths) or positions (n)")
        if self.links is not None:
            links = tuple(as_schedule(s, period, f"links[{j}]") for j, s in enumerate(self.links))
            if len(links) != n - 1:
                raise ValueError(f"links must hold n - 1 = {n - 1} schedules, got {len(links)}")
            t = np.linspace(0.0, period, 2049)
            for j, s in enumerate(links):
                low = float(np.min(s(t))) if len(t) else 1.0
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
        return len(self.masses)

    @property
    def total_mass(self) -> float:
        return float(sum(self.masses))

    @property
    def is_monotone(self) -> bool:
        return all(f.is_monotone for f in self.friction)

    def relative_positions(self, t: np.ndarray) -> np.ndarray:
        """``z_i(t)``: positions relative to the barycentre, m, shape (len(t), n)."""
        t = np.asarray(t, dtype=float)
        if self.links is not None:
            lengths = np.stack([s(t) for s in self.links], axis=-1)
            x = np.concatenate([np.zeros(t.shape + (1,)), np.cumsum(lengths, axis=-1)], axis=-1)
        else:
            x = np.stack([s(t) for s in self.positions], axis=-1)
        m = np.asarray(self.masses)
        return x - (x @ m / m.sum())[..., None]

    def sample(self, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
        """The crawler on ``n_steps`` steps per period (see ``sampled.py``)."""
        t, tm = _grid(self.period, n_steps)
        fr = _friction_arrays(self.friction, tm)
        tables = [[None if f.psi is None else (np.asarray(f.psi.u), np.asarray(f.psi.values)) for f in self.friction]]
        return build_sampled(
            np.array([self.period]),
            np.array([self.total_mass]),
            self.load(tm)[None],
            self.relative_positions(t)[None],
            fr["mu_plus"],
            fr["mu_minus"],
            fr["c_plus"],
            fr["c_minus"],
            fr["psi_scale"],
            tables,
        )

    def mirrored(self) -> DiscreteCrawler:
        """The crawler seen in a mirror: positions and load change sign, friction laws mirror."""
        pos = [Affine(s, -1.0) for s in _positions_as_schedules(self)]
        return replace(
            self, links=None, positions=pos, friction=[f.mirrored() for f in self.friction], load=Affine(self.load, -1.0)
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

    def __post_init__(self) -> None:
        a, b = (_finite_scalar("body", x) for x in self.body)
        if not b > a:
            raise ValueError(f"body must be an interval (xi_a, xi_b) with xi_a < xi_b, got {self.body!r}")
        object.__setattr__(self, "body", (a, b))
        object.__setattr__(self, "period", _period(self.period))
        if int(self.cells) != self.cells or self.cells < 1:
            raise ValueError(f"cells must be a positive integer, got {self.cells!r}")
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
        object.__setattr__(self, "slope", _finite_scalar("slope", self.slope))
        if not -np.pi / 2 < self.slope < np.pi / 2:
            raise ValueError(f"slope must lie in (-pi/2, pi/2) rad, got {self.slope!r}")
        object.__setattr__(self, "load", _load_schedule(self.load, self.slope, self.total_mass, self.period))
        self.sample(_CHECK_STEPS).dissipation_bounds()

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
        rho = _finite_scalar("density", self.density)
        return np.full(self._mid.shape, rho)

    def _field(self, name: str, f: float | DensityFunc, t: np.ndarray) -> np.ndarray:
        xi = self._mid[None, :]
        if callable(f):
            out = np.broadcast_to(np.asarray(f(t, xi), dtype=float), (t.shape[0], xi.shape[1]))
        else:
            out = np.full((t.shape[0], xi.shape[1]), _finite_scalar(name, f))
        if not np.all(np.isfinite(out)):
            raise ValueError(f"{name} returned non-finite values")
        return out

    @property
    def total_mass(self) -> float:
        return float((self._cell_density() * np.diff(self._edges)).sum())

    @property
    def is_monotone(self) -> bool:
        return True

    def node_positions(self, t: np.ndarray) -> np.ndarray:
        """Cell-edge positions relative to the barycentre, m, shape (len(t), cells + 1)."""
        t = np.asarray(t, dtype=float)[:, None]
        dxi = np.diff(self._edges)[None, :]
        phi = self._field("stretch", self.stretch, t)
        x = np.concatenate([np.zeros((t.shape[0], 1)), np.cumsum(phi * dxi, axis=1)], axis=1)
        cm = self._cell_density()[None, :] * dxi
        xbar = (cm * 0.5 * (x[:, 1:] + x[:, :-1])).sum(axis=1) / cm.sum()
        return x - xbar[:, None]

    def sample(self, n_steps: int = DEFAULT_STEPS) -> SampledCrawler:
        """Ramp cells carry the dry friction; viscous friction acts at cell midpoints."""
        t, tm = _grid(self.period, n_steps)
        z = self.node_positions(t)
        dxi = np.diff(self._edges)[None, :]
        cols = {n: self._field(n, getattr(self, n), tm[:, None]) * dxi for n in ("mu_plus", "mu_minus", "c_plus", "c_minus")}
        zero = np.zeros_like(cols["c_plus"])
        zmid = 0.5 * (z[:, 1:] + z[:, :-1])
        return build_sampled(
            np.array([self.period]),
            np.array([self.total_mass]),
            self.load(tm)[None],
            zmid[None],
            zero[None],
            zero[None],
            cols["c_plus"][None],
            cols["c_minus"][None],
            ramp_z=(z[None, :, :-1], z[None, :, 1:]),
            ramp_mu=(cols["mu_plus"][None], cols["mu_minus"][None]),
            z_tracked=z[None],
        )
