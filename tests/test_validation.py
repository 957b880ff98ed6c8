"""Bad input: a clear ValueError at construction, never a hang or a NaN."""

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex

T = 1.0
LINKS = [ce.Fourier(T, 1.0, sin=(0.2,))]


def make(**kw):
    args = dict(masses=(1.0, 1.0), friction=ce.dry(1.0), period=T, links=LINKS)
    args.update(kw)
    return ce.DiscreteCrawler(**args)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(masses=(1.0, -1.0)), "masses must be non-negative"),
        (dict(masses=(0.0, 0.0)), "total mass must be positive"),
        (dict(masses=(np.nan, 1.0)), "masses must be finite"),
        (dict(period=-1.0), "period must be positive"),
        (dict(period=np.inf), "period must be finite"),
        (dict(links=[ce.Fourier(T, 0.1, sin=(0.2,))]), r"links\[0\] must stay positive"),
        (dict(links=[lambda t: 1.0 + t]), "not 1.0-periodic"),
        (dict(links=[1.0, 1.0]), "n - 1 = 1"),
        (dict(friction=ce.FrictionLaw()), "cond:Dcoer"),
        (dict(slope=0.5), "cond:Dcoer"),
        (dict(load=np.nan), "load"),
        (dict(slope=np.inf), "slope must be finite"),
    ],
)
def test_discrete_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        make(**kw)


def test_negative_friction_coefficients():
    with pytest.raises(ValueError, match="mu_plus must be non-negative"):
        ce.anisotropic_dry(-1.0, 1.0)
    with pytest.raises(ValueError, match="c_plus must be non-negative"):
        ce.viscous(ce.Fourier(T, 0.1, sin=(0.5,)))
    with pytest.raises(ValueError, match="finite"):
        ce.dry(np.nan)


def test_slope_within_friction_is_accepted_and_steeper_is_refused():
    # total dry friction 2 N on M = 2 kg: tan(theta) up to ~ 1/9.81
    make(slope=0.09)
    with pytest.raises(ValueError, match="cond:Dcoer"):
        make(slope=0.11)


def test_continuous_bad_input():
    good = dict(
        body=(0.0, 1.0),
        density=1.0,
        stretch=lambda t, xi: 1.0 + 0.5 * np.sin(2 * np.pi * t) + 0 * xi,
        period=1.0,
        mu_plus=1.0,
        mu_minus=1.0,
    )
    ce.ContinuousCrawler(**good)
    with pytest.raises(ValueError, match="bounded away from 0"):
        ce.ContinuousCrawler(**{**good, "stretch": lambda t, xi: np.sin(2 * np.pi * t) + 0 * xi})
    with pytest.raises(ValueError, match="non-negative"):
        ce.ContinuousCrawler(**{**good, "mu_plus": -1.0})
    with pytest.raises(ValueError, match="total mass"):
        ce.ContinuousCrawler(**{**good, "density": 0.0})
    with pytest.raises(ValueError, match="periodic"):
        ce.ContinuousCrawler(**{**good, "stretch": lambda t, xi: 1.0 + 0.1 * t + 0 * xi})
    with pytest.raises(ValueError, match="cond:Dcoer"):
        ce.ContinuousCrawler(**{**good, "mu_plus": 0.0, "mu_minus": 0.0})


def test_schedule_and_solver_inputs():
    with pytest.raises(ValueError, match="periodic"):
        ce.FunctionSchedule(lambda t: t, 1.0)
    with pytest.raises(ValueError, match="finite"):
        ce.simulate(ex.ex_dry(), np.nan, 1)
    with pytest.raises(ValueError, match="periods"):
        ce.simulate(ex.ex_dry(), 0.0, 0)
    with pytest.raises(ValueError, match="n_steps"):
        ce.limit_cycle(ex.ex_dry(), n_steps=2)
    with pytest.raises(ValueError, match="tolerances"):
        ce.Tolerances(width=1e-12)


def test_bounded_search_reports_failure_instead_of_looping():
    slow = make(friction=ce.viscous(1e-3))  # contraction exp(-1e-3 T / M) per period
    rep = ce.converge(slow, [1.0], tol=ce.Tolerances(max_periods=8))
    assert not rep.converged[0] and rep.periods[0] == 8
    assert ce.limit_cycle(slow).converged  # Newton on g still finds the cycle
