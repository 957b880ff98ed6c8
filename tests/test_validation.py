"""Bad input: a clear ValueError at construction, never a hang or a NaN."""

import dataclasses

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.body_gaits import BodyGaitSpace
from crawler_env.gaits import DiscreteGaitSpace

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


def _sampled():
    return ex.default_crawler().sample(64)


@pytest.mark.parametrize(
    "build,error,match",
    [
        (lambda: ce.limit_cycle(ex.ex_dry(), n_steps=10**400), ValueError, "n_steps"),
        (lambda: ce.limit_cycle(ex.ex_dry(), n_steps=np.inf), ValueError, "n_steps"),
        (lambda: ce.simulate(ex.ex_dry(), 0.0, np.inf), ValueError, "periods"),
        (lambda: ce.simulate(ex.ex_dry(), 0.0, 10**400), ValueError, "periods"),
        (lambda: ce.Tolerances(max_periods=np.inf), ValueError, "max_periods"),
        (lambda: ce.Tolerances(max_periods=10**400), ValueError, "max_periods"),
        (lambda: ex.body_dry(cells=3 * 10**400), ValueError, "cells"),
        (lambda: make(links=[ce.Constant(1.0, period=0)]), ValueError, "period"),
        (lambda: make(period=1e300), ValueError, "period"),
        (lambda: make(masses=(1j, 1.0)), TypeError, "real"),
        (lambda: ce.FrictionLaw(psi=lambda u: u), TypeError, "StribeckTable"),
        (lambda: ce.Affine(None), TypeError, "Schedule"),
        (lambda: ce.StribeckTable([[0.0, 1.0], [2.0, 3.0]], [[0.0, 1.0], [2.0, 3.0]]), ValueError, "1-dimensional"),
        (lambda: ce.FunctionSchedule(np.sin, 2 * np.pi, rtol=np.nan), ValueError, "rtol"),
        # a link that dips to zero between any two of a uniform set of check times
        (lambda: make(links=[ce.Fourier(T, 0.01, cos=(0.0100000001,))]), ValueError, "stay positive"),
        (lambda: make(links=[ce.PiecewiseLinear(T, (0.0, 0.123457), (1.0, -1e-9))]), ValueError, "stay positive"),
        (lambda: ce.dry(ce.Fourier(T, 0.5, cos=(0.5000001,))), ValueError, "non-negative"),
        # knots so close that the slope overflows: evaluated between them the schedule was inf
        (lambda: ce.PiecewiseLinear(1.0, (0.0, 1e-320, 0.5), (0.03, 0.04, 0.03)), ValueError, "overflows"),
        (lambda: ce.PiecewiseLinear(1.0, (0.0, 0.5, 1.0 - 1e-16), (0.03, 1e300, -1e300)), ValueError, "overflows"),
    ],
)
def test_bad_input_is_refused_at_construction(build, error, match):
    with pytest.raises(error, match=match):
        build()


@pytest.mark.parametrize(
    "field,change,match",
    [
        ("psi_n", lambda a: a + 10**6, "psi_n"),
        ("w", lambda a: a[:, :-1], "shape"),
        ("h", lambda a: 2 * a, "add up"),
        ("mass", lambda a: -a, "positive"),
        ("mu_plus", lambda a: -a - 1.0, "non-negative"),
        ("load", lambda a: a + np.nan, "finite"),
        ("psi_u", lambda a: a[..., ::-1].copy(), "increase"),
        ("kink", lambda a: a.astype(float), "bool"),
    ],
)
def test_inconsistent_sampled_arrays_are_refused(field, change, match):
    s = _sampled()
    if field == "psi_u":  # a Stribeck table whose knots do not increase
        s = ex.ex_strib().sample(64)
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(s, **{field: change(getattr(s, field))})


def test_batched_gait_path_validates_contexts_and_handles_empty_batches():
    from crawler_env.gaits import DiscreteGaitSpace
    from crawler_env.tasks import GaitTask

    space = DiscreteGaitSpace()
    a = np.zeros(space.dim)
    for ctx, match in (
        ([np.pi, 1, 1], "slopes"),
        ([0, 1, -1], "mass scales"),
        ([0, -0.5, 1], "friction scales"),
        ([0, 1], "shape"),
    ):
        with pytest.raises(ValueError, match=match):
            GaitTask(space).solve(a, ctx)
    assert len(GaitTask(space).solve(np.zeros((0, space.dim)))) == 0


def test_an_orbit_far_outside_the_bounds_does_not_settle_in_round_off():
    rep = ce.converge(ex.default_crawler(), [1e100], tol=ce.Tolerances(max_periods=10))
    assert not rep.converged[0]


@pytest.mark.parametrize(
    ("space_kwargs", "context", "n_steps", "match"),
    [
        ({"mass": 1e305}, [0.0, 1.0, 1e10], 64, "overflow float64"),
        ({"mu_forward": 1e307}, [0.0, 1e10, 1.0], 64, "overflow float64"),
        ({}, None, 3, "n_steps must be an integer"),
        ({}, [0.0, 1.0, 0.0], 64, "mass scales must be positive"),
    ],
)
def test_gait_space_sampling_refuses_what_would_reach_the_kernels_non_finite(space_kwargs, context, n_steps, match):
    # the compiled sampler's arrays skip SampledCrawler's checks: its inputs and outputs are checked instead
    space = DiscreteGaitSpace(**space_kwargs)
    with pytest.raises(ValueError, match=match):
        space.sample(np.zeros((2, space.dim)), context, n_steps)


@pytest.mark.parametrize(
    ("space_kwargs", "context"),
    [({"density": 1e305}, [0.0, 1.0, 1e10]), ({"mu_forward": 1e307}, [0.0, 1e10, 1.0])],
)
def test_body_space_sampling_refuses_forces_or_slip_offsets_that_overflow(space_kwargs, context):
    # the compiled body sampler's arrays skip SampledCrawler's checks too: it flags every overflow itself
    space = BodyGaitSpace(cells=6, **space_kwargs)
    good = space.sample(np.zeros((2, space.dim)), None, 16)
    assert np.isfinite(good.ramp_wa).all() and np.isfinite(good.ramp_mu_plus).all()
    with pytest.raises(ValueError, match="overflow float64"):
        space.sample(np.zeros((2, space.dim)), context, 16)
