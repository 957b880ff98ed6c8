"""Friction laws of a contact's slip velocity ``u`` (m/s), forces in newtons.

One family covers every law of the paper (DESIGN.md section 1)::

    F(t, u) = -mu_plus(t)  - c_plus(t)  u + s(t) psi(u)    for u > 0
    F(t, u) =  mu_minus(t) - c_minus(t) u + s(t) psi(u)    for u < 0
    F(t, 0) = [-mu_plus(t), mu_minus(t)] + s(t) psi(0)     (set-valued: sticking)

``mu`` are dry (Coulomb) forces, ``c`` viscous coefficients (N s/m), ``psi`` a
Lipschitz, possibly non-monotone part (Stribeck) stored as a piecewise-linear table and
``s(t)`` its periodic scale. Every coefficient may be a periodic ``Schedule``: a grip
that lifts a foot sets them to zero for part of the cycle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from . import validation as check
from .schedules import Affine, Constant, Schedule, ScheduleLike, minimum_over

__all__ = [
    "FrictionLaw",
    "StribeckTable",
    "viscous",
    "anisotropic_viscous",
    "dry",
    "anisotropic_dry",
    "bingham",
    "stribeck",
    "frictionless",
]


def _coefficient(name: str, value: ScheduleLike) -> Schedule:
    if isinstance(value, Schedule):
        sched = value
    elif callable(value):
        raise ValueError(f"{name}: wrap a time-dependent coefficient in a Schedule (e.g. FunctionSchedule(f, T))")
    else:
        try:
            sched = Constant(float(value))
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a finite number or a Schedule, got {value!r}") from None
    period = sched.period or 1.0
    low = minimum_over(sched, period)
    if low < -1e-12 * max(1.0, abs(float(sched(np.zeros(1))[0]))):
        raise ValueError(f"friction coefficient {name} must be non-negative, its minimum is {low:g}")
    return sched


@dataclass(frozen=True)
class StribeckTable:
    """The Lipschitz part ``psi(u)`` as linear interpolation through knots.

    Beyond the knots ``psi`` is constant (its end values). ``psi(0)`` may be nonzero.

    Args:
        u: knots in m/s, strictly increasing, shape (L,).
        values: ``psi`` at the knots in newtons, shape (L,).
    """

    u: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        u = check.finite_array("Stribeck table knots", self.u)
        val = check.finite_array("Stribeck table values", self.values)
        if u.ndim != 1 or val.ndim != 1:
            raise ValueError(f"a Stribeck table takes 1-dimensional knots and values, got shapes {u.shape} and {val.shape}")
        if u.size < 2 or u.size != val.size:
            raise ValueError("a Stribeck table needs at least two knots and one value per knot")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(val))):
            raise ValueError("Stribeck table knots and values must be finite")
        if np.any(np.diff(u) <= 0):
            raise ValueError("Stribeck table knots must increase strictly")
        object.__setattr__(self, "u", tuple(u.tolist()))
        object.__setattr__(self, "values", tuple(val.tolist()))

    @classmethod
    def from_function(
        cls, func: Callable[[np.ndarray], np.ndarray], u_min: float, u_max: float, knots: int = 2001
    ) -> StribeckTable:
        """Tabulate a vectorised ``psi(u)`` on ``knots`` equally spaced points of ``[u_min, u_max]``."""
        u = np.linspace(u_min, u_max, knots)
        return cls(tuple(u), tuple(np.asarray(func(u), dtype=float)))

    def __call__(self, u: np.ndarray | float) -> np.ndarray:
        return np.interp(u, self.u, self.values)

    def mirrored(self) -> StribeckTable:
        """``-psi(-u)``: the table of the mirrored contact."""
        return StribeckTable(tuple(-np.asarray(self.u[::-1])), tuple(-np.asarray(self.values[::-1])))


@dataclass(frozen=True)
class FrictionLaw:
    """One contact's friction law (see the module docstring for the formula).

    Attributes:
        mu_plus: dry force resisting forward slip (u > 0), N.
        mu_minus: dry force resisting backward slip (u < 0), N.
        c_plus: viscous coefficient for u > 0, N s/m.
        c_minus: viscous coefficient for u < 0, N s/m.
        psi: optional non-monotone Lipschitz part (Stribeck), N.
        psi_scale: periodic scale of ``psi`` (dimensionless).
    """

    mu_plus: ScheduleLike = 0.0
    mu_minus: ScheduleLike = 0.0
    c_plus: ScheduleLike = 0.0
    c_minus: ScheduleLike = 0.0
    psi: StribeckTable | None = None
    psi_scale: ScheduleLike = 1.0

    def __post_init__(self) -> None:
        if self.psi is not None and not isinstance(self.psi, StribeckTable):
            raise TypeError(f"psi must be a StribeckTable (e.g. StribeckTable.from_function(f, u_min, u_max)), got {self.psi!r}")
        for name in ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale"):
            object.__setattr__(self, name, _coefficient(name, getattr(self, name)))

    @property
    def schedules(self) -> dict[str, Schedule]:
        """The coefficients that are periodic schedules (their periods must agree with the crawler's)."""
        return {n: getattr(self, n) for n in ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale")}

    @property
    def is_monotone(self) -> bool:
        """True when ``psi`` is absent: the law is maximal monotone (``cond:Dmono``)."""
        return self.psi is None

    def mirrored(self) -> FrictionLaw:
        """The law seen in a mirror (x -> -x): plus and minus swap, ``psi(u) -> -psi(-u)``."""
        return replace(
            self,
            mu_plus=self.mu_minus,
            mu_minus=self.mu_plus,
            c_plus=self.c_minus,
            c_minus=self.c_plus,
            psi=None if self.psi is None else self.psi.mirrored(),
        )

    def scaled(self, factor: float) -> FrictionLaw:
        """Every coefficient (and ``psi``) multiplied by a constant ``factor >= 0``."""
        if not np.isfinite(factor) or factor < 0:
            raise ValueError(f"friction scale must be a non-negative finite number, got {factor!r}")

        def sc(s: Schedule) -> Schedule:
            return Constant(s.value * factor) if isinstance(s, Constant) else Affine(s, factor)

        psi = None if self.psi is None else StribeckTable(self.psi.u, tuple(np.asarray(self.psi.values) * factor))
        return FrictionLaw(sc(self.mu_plus), sc(self.mu_minus), sc(self.c_plus), sc(self.c_minus), psi, self.psi_scale)


def viscous(c: ScheduleLike) -> FrictionLaw:
    """Isotropic viscous friction ``F = -c u``."""
    return FrictionLaw(c_plus=c, c_minus=c)


def anisotropic_viscous(c_plus: ScheduleLike, c_minus: ScheduleLike) -> FrictionLaw:
    """Viscous friction with different coefficients for forward and backward slip."""
    return FrictionLaw(c_plus=c_plus, c_minus=c_minus)


def dry(mu: ScheduleLike) -> FrictionLaw:
    """Isotropic dry (Coulomb) friction ``F in -mu sign(u)``, set-valued at ``u = 0``."""
    return FrictionLaw(mu_plus=mu, mu_minus=mu)


def anisotropic_dry(mu_plus: ScheduleLike, mu_minus: ScheduleLike) -> FrictionLaw:
    """Dry friction resisting forward slip with ``mu_plus`` and backward with ``mu_minus``."""
    return FrictionLaw(mu_plus=mu_plus, mu_minus=mu_minus)


def bingham(mu: ScheduleLike, c: ScheduleLike) -> FrictionLaw:
    """Bingham friction ``F in -mu sign(u) - c u`` (strictly monotone, ``th:Dstrict``)."""
    return FrictionLaw(mu_plus=mu, mu_minus=mu, c_plus=c, c_minus=c)


def stribeck(mu_static: float, mu_kinetic: float, v_stribeck: float, c: ScheduleLike = 0.0, knots: int = 97) -> FrictionLaw:
    """Stribeck friction: static level ``mu_static`` at rest, decaying to ``mu_kinetic``.

    ``F(u) = -sign(u) (mu_k + (mu_s - mu_k) exp(-(u / v_s)^2)) - c u``, written as dry
    friction ``mu_s`` plus ``psi(u) = sign(u) (mu_s - mu_k) (1 - exp(-(u / v_s)^2))``,
    tabulated on ``knots`` points of ``[-4 v_s, 4 v_s]`` placed where ``psi`` curves (spacing
    as ``|psi''|^(-1/2)``, which equidistributes the interpolation error) and one at zero slip.
    The solver integrates the table exactly, a knot is an event: 97 knots keep ``psi`` within
    2.5e-4 of the drop ``mu_s - mu_k``; beyond the table ``psi`` is constant (off by ``exp(-16)``).
    """
    mu_static, mu_kinetic = check.finite("mu_static", mu_static), check.finite("mu_kinetic", mu_kinetic)
    if not 0 <= mu_kinetic <= mu_static:
        raise ValueError("stribeck needs finite 0 <= mu_kinetic <= mu_static")
    v_stribeck = check.positive("v_stribeck", v_stribeck)
    n = check.count("knots", knots, 3, 100_001)
    delta = mu_static - mu_kinetic
    x = np.linspace(-4.0, 4.0, 8001)
    density = np.sqrt(2.0 * np.abs(1.0 - 2.0 * x**2) * np.exp(-(x**2)) + 0.02)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(x))])
    u = np.interp(np.linspace(0.0, cdf[-1], n + 1 - n % 2), cdf, x)  # symmetric, odd: the middle knot is 0
    u[u.size // 2] = 0.0
    u = np.unique(u) * v_stribeck
    table = StribeckTable(tuple(u), tuple(np.sign(u) * delta * (1.0 - np.exp(-((u / v_stribeck) ** 2)))))
    return FrictionLaw(mu_plus=mu_static, mu_minus=mu_static, c_plus=c, c_minus=c, psi=table)


def frictionless() -> FrictionLaw:
    """No friction at all (a lifted foot for the whole cycle)."""
    return FrictionLaw()
