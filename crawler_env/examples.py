"""The paper's examples (with their exact answers in the docstrings) and the default crawler.

Each function returns a ready crawler; tests, the README and the benchmarks use them.
"""

from __future__ import annotations

import numpy as np

from .friction import FrictionLaw, StribeckTable, anisotropic_dry, dry, viscous
from .models import GRAVITY, ContinuousCrawler, DiscreteCrawler
from .schedules import Fourier, FunctionSchedule, triangle_wave

__all__ = ["ex_dry", "ex_drystar", "ex_strib", "ex_incomp", "ex_comp", "body_dry", "default_crawler", "DEFAULT_PERIOD"]

DEFAULT_PERIOD = 0.5
"""Actuation period of the default crawler, s."""


def _triangle_positions(a: float, period: float) -> list:
    # w_1 = -a on (0, T/2), +a on (T/2, T); w_2 = -w_1 (equal masses: barycentre fixed)
    z1 = triangle_wave(period, -a * period / 2, 0.0, rise=0.5, phase=0.5)
    z2 = triangle_wave(period, 1.0, 1.0 + a * period / 2, rise=0.5, phase=0.0)
    return [z1, z2]


def ex_dry(a: float = 1.0, period: float = 1.0) -> DiscreteCrawler:
    """``ex:dry``: two unit-friction masses, M = 1, triangle-wave shape with ``|w| = a``.

    Exact: the cycles are the constants ``v in [-a, a]``: ``alpha = -a``, ``beta = a``.
    """
    return DiscreteCrawler(masses=(0.5, 0.5), friction=dry(1.0), period=period, positions=_triangle_positions(a, period))


def ex_drystar(a: float = 1.0, period: float = 1.0) -> DiscreteCrawler:
    """``ex:drystar``: ``ex:dry`` with doubled friction on mass 1 and ``T < 4a``.

    Exact: attractor ``[-a, a - T/2]``, average velocities ``[-a + T/4, a - T/4]``.
    """
    if not period < 4 * a:
        raise ValueError("ex:drystar needs T < 4a")
    return DiscreteCrawler(
        masses=(0.5, 0.5), friction=[dry(2.0), dry(1.0)], period=period, positions=_triangle_positions(a, period)
    )


def ex_strib(a: float = 1.0, period: float = 1.0) -> DiscreteCrawler:
    """``ex:strib``: ``ex:dry`` plus ``psi(u) = sin(pi u / a) / 2`` on ``(-a, a)``.

    Exact: three cycles ``-a, 0, a`` with basins ``(-inf, -a]``, ``(-a, a)``, ``[a, inf)``;
    ``-a`` and ``a`` are reached in finite time.
    """
    psi = StribeckTable.from_function(lambda u: np.where(np.abs(u) < a, 0.5 * np.sin(np.pi * u / a), 0.0), -a, a, 4001)
    law = FrictionLaw(mu_plus=1.0, mu_minus=1.0, psi=psi)
    return DiscreteCrawler(masses=(0.5, 0.5), friction=law, period=period, positions=_triangle_positions(a, period))


def ex_incomp(masses=(0.2, 0.5, 0.3), coefficients=(1.0, 3.0, 0.5), period: float = 1.0) -> DiscreteCrawler:
    """``ex:incomp``: isotropic constant viscous friction. Exact: average velocity 0 for any shape."""
    links = [Fourier(period, 1.0, cos=(0.3, 0.1), sin=(0.2,)), Fourier(period, 0.8, cos=(0.0, -0.2), sin=(-0.3, 0.1))]
    return DiscreteCrawler(masses=masses, friction=[viscous(c) for c in coefficients], period=period, links=links)


def ex_comp() -> DiscreteCrawler:
    """``ex:comp``: ``v' = -2 v + sin^2 t``, T = 2 pi.

    Exact: unique cycle ``v* = sin^2 t / 2 + (cos 2t - sin 2t) / 8``, average 1/4,
    ``Phi'(v) = exp(-2 T)``.
    """
    T = 2 * np.pi
    f1 = viscous(FunctionSchedule(lambda t: 2 + np.sin(t), T))
    f2 = viscous(FunctionSchedule(lambda t: 2 - np.sin(t), T))
    z1 = FunctionSchedule(lambda t: 2 + np.cos(t), T)
    z2 = FunctionSchedule(lambda t: -(2 + np.cos(t)), T)
    return DiscreteCrawler(masses=(1.0, 1.0), friction=[f1, f2], period=T, positions=[z1, z2])


def body_dry(a: float = 1.0, period: float = 1.0, middle_mu: float = 0.0, cells: int = 48) -> ContinuousCrawler:
    """The body example after ``th:Cdry``: ``ex:dry`` rebuilt on ``[0, 3]``, ``rho = 1/3``.

    The middle third stretches as a triangle wave (``phi' = 2 w_2``) with friction
    ``middle_mu`` per unit length; the outer thirds have friction 1. Exact: with
    ``middle_mu = 0`` the attractor is ``[-a, a]`` (non-unique); with ``middle_mu > 0``
    (``th:Cdry``) the cycle is unique, ``v* = 0``, with ``Phi'(0) = exp(-middle_mu T / a)``.
    """
    if cells % 3:
        raise ValueError("cells must be a multiple of 3 so that cell edges fall on xi = 1, 2")
    tri = triangle_wave(period, 1.0, 1.0 + a * period, rise=0.5)

    def stretch(t, xi):
        mid = (xi > 1) & (xi < 2)
        return np.where(mid, tri(t), 1.0)

    def mu(t, xi):
        return np.where((xi > 1) & (xi < 2), middle_mu, 1.0) + 0 * t

    return ContinuousCrawler(
        body=(0.0, 3.0), density=1.0 / 3.0, stretch=stretch, period=period, mu_plus=mu, mu_minus=mu, cells=cells
    )


def default_crawler(period: float = DEFAULT_PERIOD) -> DiscreteCrawler:
    """The default 3-mass crawler with anisotropic dry friction and a smooth grip schedule.

    Masses 0.1 kg; links 30 mm with 8 mm sinusoidal strokes a third of a period apart;
    dry friction 0.2 m g forward and 0.5 m g backward, scaled by grips
    ``0.6 + 0.4 cos(2 pi t / T + phase)`` (smooth, positive: ``th:Dmonot_reg`` gives a
    unique gait).
    """
    m = 0.1
    links = [
        Fourier(period, 0.03, sin=(0.008,)),
        Fourier(period, 0.03, cos=(0.008 * np.sin(2 * np.pi / 3),), sin=(0.008 * np.cos(2 * np.pi / 3),)),
    ]
    laws = []
    for phase in (0.0, 2.1, 4.2):
        grip = Fourier(period, 0.6, cos=(0.4 * np.cos(phase),), sin=(-0.4 * np.sin(phase),))
        laws.append(anisotropic_dry(_times(grip, 0.2 * m * GRAVITY), _times(grip, 0.5 * m * GRAVITY)))
    return DiscreteCrawler(masses=(m, m, m), friction=laws, period=period, links=links)


def _times(s: Fourier, k: float) -> Fourier:
    return Fourier(s.period, s.mean * k, cos=tuple(k * c for c in s.cos), sin=tuple(k * c for c in s.sin))
