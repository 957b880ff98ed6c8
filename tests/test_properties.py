"""Properties over random valid crawlers (hypothesis): what the solver must keep everywhere, not just on examples.

``HYPOTHESIS_PROFILE=explore python -m pytest tests/test_properties.py`` searches further than CI's fixed profile.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import crawler_env as ce
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.schedules import as_schedule

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def link_schedules(draw, period: float):
    kind = draw(st.sampled_from(["constant", "fourier", "triangle", "trapezoid"]))
    mean = draw(st.floats(0.02, 0.1, **finite))
    amp = draw(st.floats(0.05, 0.8, **finite)) * mean
    if kind == "constant":
        return mean
    if kind == "fourier":
        phase = draw(st.floats(0, 2 * np.pi, **finite))
        second = draw(st.floats(-0.3, 0.3, **finite)) * amp
        return ce.Fourier(period, mean, cos=(amp * np.cos(phase), second), sin=(amp * np.sin(phase),))
    if kind == "triangle":
        rise = draw(st.floats(0.1, 0.9, **finite))
        return ce.triangle_wave(period, mean - amp, mean + amp, rise=rise, phase=draw(st.floats(0, 1, **finite)))
    fr = draw(st.lists(st.floats(0.05, 0.3, **finite), min_size=3, max_size=3))
    return ce.trapezoid_wave(period, mean - amp, mean + amp, *fr, phase=draw(st.floats(0, 1, **finite)))


@st.composite
def friction_laws(draw, period: float, monotone_only: bool = False):
    kinds = ["dry", "anisotropic_dry", "viscous", "bingham", "anisotropic_viscous", "lifted"]
    kind = draw(st.sampled_from(kinds if monotone_only else kinds + ["stribeck"]))
    mu = draw(st.floats(0.05, 1.0, **finite))
    mu2 = draw(st.floats(0.05, 1.0, **finite))
    c = draw(st.floats(0.01, 0.5, **finite))
    if kind == "dry":
        return ce.dry(mu)
    if kind == "anisotropic_dry":
        return ce.anisotropic_dry(mu, mu2)
    if kind == "viscous":
        return ce.viscous(c)
    if kind == "bingham":
        return ce.bingham(mu, c)
    if kind == "anisotropic_viscous":
        return ce.anisotropic_viscous(c, 0.5 * c)
    if kind == "lifted":  # the foot's grip falls to zero for part of the period
        grip = ce.trapezoid_wave(period, 0.0, 1.0, 0.2, 0.3, 0.2, phase=draw(st.floats(0, 1, **finite)))
        return ce.anisotropic_dry(ce.Affine(grip, mu), ce.Affine(grip, mu2))
    vs = 10 ** draw(st.floats(-3.5, -0.5, **finite))
    return ce.stribeck(mu, mu * draw(st.floats(0.0, 0.9, **finite)), vs, c=0.1 * c)


@st.composite
def crawlers(draw, monotone_only: bool = False, slope: bool = True):
    n = draw(st.integers(2, 8))
    period = draw(st.floats(0.2, 2.0, **finite))
    masses = [draw(st.one_of(st.just(0.0), st.floats(0.05, 1.0, **finite))) for _ in range(n)]
    assume(sum(masses) > 0)
    links = [draw(link_schedules(period)) for _ in range(n - 1)]
    laws = [draw(friction_laws(period, monotone_only)) for _ in range(n)]
    theta = draw(st.floats(-0.05, 0.05, **finite)) if slope and draw(st.booleans()) else 0.0
    try:
        return ce.DiscreteCrawler(masses=tuple(masses), friction=laws, period=period, links=links, slope=theta)
    except ValueError:  # a slope the friction cannot hold, or no friction at all
        assume(False)


def _scale(c: ce.DiscreteCrawler) -> float:
    return float(c.sample().velocity_scale[0])


BIG_BUDGET = ce.Tolerances(max_periods=20_000)
"""A Stribeck cycle inside its band is reached by the true orbits only (no Newton jump is safe there): a slowly
contracting one may need more than the default 400 periods, and then says so; the properties hold once solved."""


def _solved(crawler: ce.DiscreteCrawler, **kwargs) -> ce.LimitCycle:
    """``limit_cycle``, again with ``BIG_BUDGET`` where a non-monotone search did not settle at the defaults (it
    must then say so); a monotone search must finish at the defaults."""
    lc = ce.limit_cycle(crawler, **kwargs)
    if lc.converged or lc.monotone:
        return lc
    assert "did not settle" in lc.message
    return ce.limit_cycle(crawler, tol=BIG_BUDGET, **kwargs)


@given(crawlers())
def test_mirror_antisymmetry(crawler):
    fwd, back = _solved(crawler), _solved(crawler.mirrored())
    assert fwd.converged and back.converged
    tol = 1e-7 * _scale(crawler)
    lo, hi = fwd.velocity_range
    assert back.velocity_range == pytest.approx((-hi, -lo), abs=tol)
    assert (back.alpha, back.beta) == pytest.approx((-fwd.beta, -fwd.alpha), abs=tol)


@given(crawlers(slope=False))
def test_every_cycle_is_slower_than_the_fastest_foot(crawler):
    # DESIGN.md section 7: on flat ground every motion ends between min(-w) and max(-w)
    lc = _solved(crawler)
    bound = float(np.abs(crawler.sample().w).max())
    assert lc.converged
    assert -bound - 1e-12 <= lc.velocity_range[0] <= lc.velocity_range[1] <= bound + 1e-12


@given(crawlers())
def test_verdicts_and_velocities_hold_when_the_steps_double(crawler):
    coarse, fine = _solved(crawler, n_steps=256), _solved(crawler, n_steps=512)
    scale = _scale(crawler)
    assert coarse.converged and fine.converged
    assert coarse.unique == fine.unique
    assert len(coarse.cycles) == len(fine.cycles)
    np.testing.assert_allclose(coarse.velocity_range, fine.velocity_range, atol=2e-3 * scale)


@given(crawlers(), st.floats(0.5, 2.0, **finite))
def test_batched_equals_single(crawler, v0_scale):
    batch = ce.limit_cycles([crawler, crawler.mirrored()])
    for item, c in zip(batch.items, (crawler, crawler.mirrored())):
        single = ce.limit_cycle(c)
        # the same bits, NaN included (an undecided gait has no average velocity in either)
        np.testing.assert_array_equal(
            [item.average_velocity, item.alpha, item.beta], [single.average_velocity, single.alpha, single.beta]
        )
        assert item.unique == single.unique and item.message == single.message
    v0 = v0_scale * np.array(crawler.sample().dissipation_bounds()).ravel()
    np.testing.assert_array_equal(ce.poincare([crawler, crawler], v0).v_end, np.tile(ce.poincare(crawler, v0).v_end, 2))


@given(crawlers(monotone_only=True))
def test_the_attractor_holds_at_its_probes_whether_or_not_the_search_ran_them(crawler):
    """g = Phi - id evaluated half a width beyond each edge says what the certified search decided: below alpha
    the map pushes up, above beta down (beyond the noise tolerance). The search runs a probe only where no
    Newton point it evaluated already bounds that side (Phi is non-decreasing); this evaluates both."""
    lc = ce.limit_cycle(crawler)
    sampled = crawler.sample()  # what the search solved (a kink may add a node: n_steps is then 257)
    assert lc.converged
    assume(lc.message.startswith(("certified by probes", "edges searched")) and lc.n_steps == sampled.n_steps)
    tol = ce.Tolerances()
    scale = float(sampled.velocity_scale[0])
    eps, noise = 0.5 * tol.width * scale, tol.noise * scale
    v = np.array([lc.alpha - eps, lc.beta + eps])
    g = ce.poincare(sampled, v).v_end - v
    assert g[0] > noise and g[1] < -noise


@pytest.mark.xfail(
    strict=True, raises=AssertionError, reason="known: the 256-step cycles of this Stribeck chain and its mirror differ by 5e-4"
)
def test_mirror_antisymmetry_of_a_stribeck_chain_at_256_steps():
    # found by the explore profile (tests/data/stribeck_mirror_case.py); kept until the scheme is mirror-exact
    # here (at 512 and 2048 steps it is, to round-off), strict so that a fix shows
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("case", Path(__file__).parent / "data" / "stribeck_mirror_case.py")
    case = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(case)
    crawler = case.crawler()
    fwd, back = ce.limit_cycle(crawler, 256), ce.limit_cycle(crawler.mirrored(), 256)
    assert fwd.converged and back.converged
    lo, hi = fwd.velocity_range
    assert back.velocity_range == pytest.approx((-hi, -lo), abs=1e-7 * _scale(crawler))


def _summed(laws: list[ce.FrictionLaw]) -> ce.FrictionLaw:
    names = ("mu_plus", "mu_minus", "c_plus", "c_minus")
    return ce.FrictionLaw(**{n: ce.Sum(tuple(getattr(f, n) for f in laws)) for n in names})


@given(crawlers(monotone_only=True, slope=False), st.data())
def test_rigid_sub_chain_equals_one_merged_mass(crawler, data):
    n = crawler.n_masses
    first = data.draw(st.integers(0, n - 2))
    last = data.draw(st.integers(first + 1, min(n - 1, first + 4)))
    gaps = [data.draw(st.floats(0.0, 0.05, allow_nan=False)) for _ in range(last - first)]
    links = list(crawler.links)
    links[first:last] = gaps  # masses first..last move as one rigid group
    masses = np.asarray(crawler.masses)
    try:
        rigid = ce.DiscreteCrawler(masses=tuple(masses), friction=crawler.friction, period=crawler.period, links=links)
    except ValueError:
        assume(False)
    group = masses[first : last + 1]
    x = np.concatenate([[0.0], np.cumsum(gaps)])  # positions in the group from its first mass
    centre = float(group @ x / group.sum()) if group.sum() > 0 else 0.0
    new_links = links[:first] + links[last:]
    if first > 0:
        new_links[first - 1] = ce.Affine(ce.Sum((as_schedule(new_links[first - 1], crawler.period, "l"),)), 1.0, centre)
    if last < n - 1:
        new_links[first] = ce.Affine(ce.Sum((as_schedule(new_links[first], crawler.period, "l"),)), 1.0, x[-1] - centre)
    merged = ce.DiscreteCrawler(
        masses=tuple(masses[:first]) + (float(group.sum()),) + tuple(masses[last + 1 :]),
        friction=list(crawler.friction[:first])
        + [_summed(list(crawler.friction[first : last + 1]))]
        + list(crawler.friction[last + 1 :]),
        period=crawler.period,
        links=new_links,
    )
    a, b = ce.limit_cycle(rigid), ce.limit_cycle(merged)
    tol = 1e-9 * _scale(rigid)
    assert a.unique == b.unique
    assert a.velocity_range == pytest.approx(b.velocity_range, abs=tol)
    assert (a.alpha, a.beta) == pytest.approx((b.alpha, b.beta), abs=tol)


@given(
    st.sampled_from(["smooth", "piecewise_linear"]),
    st.lists(st.floats(-1, 1, **finite), min_size=64, max_size=64),
    st.floats(-0.1, 0.1, **finite),
    st.floats(0.5, 1.5, **finite),
    st.floats(0.5, 2.0, **finite),
)
def test_gait_space_samples_as_its_crawler(waveform, values, slope, fscale, mscale):
    space = DiscreteGaitSpace(waveform=waveform, n_masses=3 + len(values) % 3)
    action = np.resize(np.asarray(values), space.dim)
    ctx = [slope, fscale, mscale]
    try:
        crawler = space.crawler(action, ctx)
    except ValueError:  # a slope these grips cannot hold
        assume(False)
    mine, theirs = space.sample(action, ctx, 256), crawler.sample(256)
    scale = float(np.abs(theirs.w).max())
    for name in ("w", "mu_plus", "mu_minus", "load", "mass", "h", "period"):
        np.testing.assert_allclose(getattr(mine, name), getattr(theirs, name), rtol=0, atol=1e-12 * max(scale, 1.0), err_msg=name)
    # the compiled sampler writes the rest itself (and states its kernel paths): exactly what the checked path builds
    rest = ("c_plus", "c_minus", "psi_scale", "psi_u", "psi_v", "psi_n", "ramp_wa", "ramp_wb", "ramp_mu_plus", "ramp_mu_minus")
    for name in (*rest, "kink"):
        a, b = getattr(mine, name), getattr(theirs, name)
        assert a.dtype == b.dtype and a.flags.c_contiguous, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert mine._paths == {"stribeck": None, "general": None} == dict(type(theirs)._paths.func(theirs))


@given(
    st.integers(2, 12),
    st.integers(4, 40),
    st.integers(3, 5),
    st.lists(st.floats(-1, 1, **finite), min_size=64, max_size=64),
    st.floats(0.3, 2.0, **finite),
)
def test_piecewise_linear_gaits_solve_as_their_crawlers_for_any_knots_and_steps(knots, n_steps, n_masses, values, period):
    # the space's grid puts its knots on nodes (or adds them) and marks them as kinks, as the crawler's does: the
    # integrator is exact for piecewise-linear shapes only so; with knots between nodes the batch path missed the
    # crawler's limit cycle by 1-2 % of the velocity at 512 steps (3, 5 or 7 knots)
    space = DiscreteGaitSpace(waveform="piecewise_linear", knots=knots, n_masses=n_masses, period=period)
    action = np.resize(np.asarray(values), space.dim)
    mine, theirs = space.sample(action, None, n_steps), space.crawler(action).sample(n_steps)
    assert mine.n_steps == theirs.n_steps >= n_steps
    np.testing.assert_array_equal(mine.kink, theirs.kink)
    np.testing.assert_allclose(mine.h, theirs.h, rtol=1e-15, atol=0)
    assert space.decode(action, n_steps).t.shape == (mine.n_steps + 1,)
    a, b = ce.limit_cycles(mine, n_steps, strict=False)[0], ce.limit_cycle(space.crawler(action), n_steps)
    scale = max(float(np.abs(theirs.w).max()), 1e-3)
    assert a.unique == b.unique and a.converged == b.converged
    assert a.velocity_range == pytest.approx(b.velocity_range, abs=1e-9 * scale)


@given(
    st.integers(1, 8),
    st.integers(0, 4),
    st.lists(st.floats(-1, 1, **finite), min_size=40, max_size=40),
    st.floats(0.0, 0.5, **finite),
)
def test_smooth_gaits_never_pull_and_stay_within_bernsteins_bound_off_peak_points(harmonics, grip_harmonics, values, grip_min):
    # a series divided by its largest value on 512 points may exceed 1 between them, by at most (pi H / 512)^2 / 2
    # of its peak: a grip then dipped below 0 at grip_min = 0 (-4e-7 of full grip, a friction law the checked
    # crawler refused while the env scored the gait); grips are clipped at 0, the rest stays within that bound
    space = DiscreteGaitSpace(harmonics=harmonics, grip_harmonics=grip_harmonics, grip_min=grip_min)
    action = np.resize(np.asarray(values), space.dim)
    crawler = space.crawler(action)  # refuses a negative friction coefficient
    t = np.random.default_rng(0).uniform(0.0, space.period, 20_000)
    excess = {h: 1.0 / (1.0 - 0.5 * (h * np.pi / 512) ** 2) - 1.0 for h in (harmonics, grip_harmonics)}
    for link in crawler.links:
        assert np.all(np.abs(link(t) - space.rest_length) <= space.stroke * (1 + excess[harmonics] + 1e-12))
    weight, span = space.mass * ce.GRAVITY, 1.0 - grip_min
    for law in crawler.friction:
        grip = law.mu_plus(t) / (space.mu_forward * weight)
        assert np.all(grip >= 0.0)
        slack = span * excess[grip_harmonics] + 1e-12
        assert np.all((grip >= grip_min - slack) & (grip <= 1 + slack))
    sampled = space.sample(action, None, 300)  # the batch path: the same grips at its times, never negative
    assert np.all(sampled.mu_plus >= 0.0) and np.all(sampled.mu_minus >= 0.0)


@given(st.lists(st.floats(-1e3, 1e3, **finite), max_size=13), st.floats(0.0, 2.0, **finite))
def test_a_series_peak_is_the_largest_magnitude_whatever_lane_it_falls_in(values, floor):
    # the sampler's peak runs four maxima side by side and a tail: every length, every position of the largest
    from crawler_env.gaits import _abs_max

    x = np.asarray(values, dtype=float)
    assert _abs_max(x, floor) == max([floor, *np.abs(x)])


@st.composite
def stribeck_crawlers(draw):
    """Two or three masses, at least one with a Stribeck law, over decades of friction, viscosity and period
    (the weakly dissipative corners where accelerated orbits are tempted to jump)."""
    n = draw(st.integers(2, 3))
    period = 10 ** draw(st.floats(-1.5, 0.0, **finite))
    mu_scale, c_scale = 10 ** draw(st.floats(-3.0, 0.0, **finite)), 10 ** draw(st.floats(-4.0, -1.0, **finite))
    laws = []
    for i in range(n):
        mu = mu_scale * draw(st.floats(0.2, 1.0, **finite))
        c = c_scale * draw(st.floats(0.2, 1.0, **finite))
        if i == 0 or draw(st.booleans()):
            laws.append(ce.stribeck(mu, mu * draw(st.floats(0.2, 0.9, **finite)), 10 ** draw(st.floats(-3, -1, **finite)), c=c))
        else:
            laws.append(ce.anisotropic_viscous(c, c * draw(st.floats(0.2, 1.0, **finite))))
    links = [draw(link_schedules(period)) for _ in range(n - 1)]
    masses = tuple(draw(st.floats(0.05, 1.0, **finite)) for _ in range(n))
    try:
        return ce.DiscreteCrawler(masses=masses, friction=laws, period=period, links=links)
    except ValueError:  # a link that reaches zero length
        assume(False)


@settings(max_examples=8)
@given(crawler=stribeck_crawlers())
def test_a_converged_stribeck_attractor_ends_where_the_true_orbits_from_the_bounds_end(crawler):
    """alpha and beta are the limits of the plain orbits from the dissipation bounds (Phi is non-decreasing, so
    those orbits are monotone and stop at the first cycle they meet): a search that reports convergence must not
    have passed over a cycle on the way (it did, by a Newton jump, before jumps stopped at the Stribeck band)."""
    lc = ce.limit_cycle(crawler)
    assume(lc.converged)
    scale = _scale(crawler)
    rep = ce.converge(crawler, list(lc.bounds), lc, tol=ce.Tolerances(max_periods=3000))
    ends = np.array([lc.alpha, lc.beta])
    for j in np.flatnonzero(rep.converged):
        assert rep.limit[j] == pytest.approx(ends[j], abs=1e-6 * scale)


@given(
    st.integers(2, 5),
    st.integers(1, 3),
    st.sampled_from([0.05, 0.37, 0.5, 2.3]),
    st.sampled_from([256, 511, 512, 1024]),
    st.integers(0, 2**32 - 1),
)
def test_a_link_series_peak_read_off_the_step_ends_is_the_peak_grids_bit_for_bit(n_masses, harmonics, period, n_steps, seed):
    # where the step ends' first 512 times are the peak grid's (512 equal steps), the sampler takes the peak from
    # the series' values there instead of a second pass: the same sums at the same times, so the same gaits
    import crawler_env.gaits as G

    space = G.DiscreteGaitSpace(n_masses=n_masses, harmonics=harmonics, period=period)
    wave = G._waveform(period, "smooth", space.link_dim, False, "nodes", n_steps)
    assert wave.peak_on_grid == (n_steps == 512)
    actions = np.random.default_rng(seed).uniform(-1, 1, (8, space.dim)) * 3.0  # many series above 1: divided by their peak
    lc, gc = space._split(space.check_actions(actions))
    unused = np.zeros(8)
    chains = space._chains(n_steps, unused, unused, unused, unused)
    links, grips = G._decode_chains(lc, gc, chains)
    two_pass = chains._replace(links=wave._replace(peak_on_grid=False))
    np.testing.assert_array_equal(links, G._decode_chains(lc, gc, two_pass)[0])
    # within the stroke at the peak times, and between them by Bernstein's (pi H / 512)^2 / 2 of it (gaits docstring)
    excess = 0.0 if n_steps == 512 else (np.pi * harmonics / 512) ** 2 / 2
    assert np.all(np.abs(links - space.rest_length) <= space.stroke * (1 + excess + 1e-12))
