"""Structure the solver must keep: monotone Poincare map, mirror symmetry, uniqueness theorems, batching."""

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import crawler_env as ce
from crawler_env import _kernels as K
from crawler_env import examples as ex
from crawler_env.limit_cycle import contraction_bound
from crawler_env.sampled import stack_sampled


@pytest.mark.parametrize("make", [ex.default_crawler, ex.ex_drystar, ex.ex_comp, ex.ex_strib])
def test_poincare_map_is_non_decreasing(make):
    v0 = np.linspace(-2.0, 2.0, 201)
    res = ce.poincare(make(), v0)
    assert np.all(np.diff(res.v_end) >= -1e-12)


def test_mirrored_crawler_moves_backwards_at_the_same_speed():
    crawler = ex.default_crawler()
    fwd = ce.limit_cycle(crawler)
    back = ce.limit_cycle(crawler.mirrored())
    assert fwd.average_velocity > 0.01
    assert back.average_velocity == pytest.approx(-fwd.average_velocity, rel=1e-9)
    assert back.alpha == pytest.approx(-fwd.beta, abs=1e-9)


def test_th_dmonot_reg_smooth_anisotropic_dry_gait_is_unique():
    lc = ce.limit_cycle(ex.default_crawler())
    assert lc.unique and lc.converged
    assert lc.message.startswith("certified")
    rep = ce.converge(ex.default_crawler(), np.linspace(lc.bounds[0], lc.bounds[1], 9), lc)
    assert rep.all_converged
    np.testing.assert_allclose(rep.limit, lc.alpha, atol=1e-8)
    np.testing.assert_array_equal(rep.cycle, 0)


def test_bingham_th_dstrict_unique_on_a_triangle_wave():
    base = ex.ex_dry(1.0, 1.0)
    crawler = ce.DiscreteCrawler(masses=base.masses, friction=ce.bingham(1.0, 0.05), period=1.0, positions=base.positions)
    assert ce.limit_cycle(crawler).unique


@settings(max_examples=12)
@given(
    log_c=st.floats(-10.0, -1.0),
    a=st.floats(0.3, 3.0),
    period=st.floats(0.2, 3.0),
    anisotropy=st.floats(1.0, 4.0),
)
def test_any_viscous_part_however_weak_makes_the_gait_unique_th_dstrict(log_c, a, period, anisotropy):
    """ex:dry's family [-a, a] with any viscous part added: one cycle (th:Dstrict), v* = 0 by symmetry.
    Below c ~ 1e-4 the probes' round-off window could not close and the verdict was 'not unique' with the
    whole family as the attractor; the one-sided Lipschitz bound of the viscous part certifies it."""
    c = 10.0**log_c
    base = ex.ex_dry(a, period)
    law = ce.FrictionLaw(mu_plus=1.0, mu_minus=1.0, c_plus=c * anisotropy, c_minus=c)
    lc = ce.limit_cycle(ce.DiscreteCrawler(masses=base.masses, friction=law, period=period, positions=base.positions))
    assert lc.unique and lc.converged
    assert lc.alpha == lc.beta
    # the mirror symmetry of ex:dry puts the cycle at 0 for isotropic viscosity; anisotropy moves it inside [-a, a]
    assert -a <= lc.alpha <= a
    if anisotropy == 1.0:
        assert lc.alpha == pytest.approx(0.0, abs=1e-12 * a)
    assert contraction_bound(base.sample(256))[0] == 1.0  # the dry ex:dry alone has no contraction bound (its family is real)


@settings(max_examples=12)
@given(log_c=st.floats(-10.0, 0.0), seed=st.integers(0, 2**16))
@example(log_c=-4.0, seed=102)  # the explore profile's: rest accepted 9.9e-7 m/s beside the cycle
def test_ex_incomp_is_incompetent_and_unique_at_any_viscosity(log_c, seed):
    """ex:incomp (isotropic viscous: average velocity exactly 0 for any shape and coefficients) at any scale of
    its coefficients: the map contracts by exp(-sum c T / M) however weakly, so the cycle is unique; the
    average velocity is 0 to the distance Newton's stop leaves (``Tolerances.residual``: the noise over
    1 - kappa, or twice the residual)."""
    rng = np.random.default_rng(seed)
    masses = tuple(rng.uniform(0.2, 1.0, 3))
    coefficients = tuple(10.0**log_c * rng.uniform(0.5, 2.0, 3))
    crawler = ex.ex_incomp(masses=masses, coefficients=coefficients)
    lc = ce.limit_cycle(crawler)
    assert lc.unique and lc.converged and lc.alpha == lc.beta
    one_minus_kappa = -np.expm1(-sum(coefficients) / sum(masses))
    # Newton stops within a distance of the fixed point, |g| / (1 - Phi') <= residual, unless |g| is round-off
    # (below the noise tolerance: then noise / (1 - kappa) away); so is the average over the period from it.
    # With a stop on |g| <= residual alone, log_c -4, seed 102 accepted rest at |g(0)| = 8 noise, 9.9e-7 m/s
    # beside the cycle, which this bound (1.2e-7 m/s there) refuses
    tol = ce.Tolerances()
    scale = float(crawler.sample().velocity_scale[0])
    assert abs(lc.average_velocity) <= 1e-13 + tol.noise * scale / one_minus_kappa + 2 * tol.residual * scale


def test_a_sticking_gait_from_rest_costs_three_maps_and_a_family_both_probes():
    """From rest, a gait whose contacts stick lands on its cycle in one period (Phi' = 0): the search evaluates
    Phi there, at the cycle (a share of a period, joined to the recorded motion where the contacts stick), and
    at one probe, the start itself bounding the other side. ex:dry's family [-a, a] holds the start, so
    neither side is bounded and both probes run before both edges are searched."""
    lc = ce.limit_cycle(ex.default_crawler())
    assert lc.unique and lc.derivative == 0.0 and lc.alpha != 0.0 and lc.periods == 3
    family = ce.limit_cycle(ex.ex_dry(1.0, 1.0))
    assert not family.unique and family.message.startswith("edges searched")
    assert (family.alpha, family.beta) == pytest.approx((-1.0, 1.0), abs=1e-6)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**16), n_steps=st.sampled_from([128, 256, 512]))
def test_a_probe_from_where_the_cycle_is_held_meets_it_within_a_step_and_agrees_with_a_period_probe(seed, n_steps):
    """A sticking cycle's uniqueness probes start from its state where it is held (``_held_step``), ``width / 2``
    to either side, and meet it at the next step's end. Each certificate agrees with the probe a whole period
    from t = 0 would give: g = Phi - id beyond the tolerance at ``alpha -+ width / 2``, on the side that bounds
    the attractor."""
    from crawler_env.gaits import DiscreteGaitSpace

    space = DiscreteGaitSpace()
    sampled = space.sample(np.random.default_rng(seed).uniform(-1.0, 1.0, (6, space.dim)), n_steps=n_steps)
    found = ce.limit_cycles(sampled)
    tables = K.build_tables(sampled.raw())
    tol = ce.Tolerances()
    checked = 0
    for g in range(sampled.n_gaits):
        if not (found.unique[g] and found.derivative[g] == 0.0):
            continue
        gait = K.gait_of(tables, g)
        rec = np.empty((3, n_steps))
        K._run(found.alpha[g], 1, gait, rec, K.MODE_RECORD)
        assert rec[0, -1] == found.alpha[g]  # the cycle, exactly: its contacts stick
        held = K._held_step(gait, rec)  # -1 where no step's end and the next's both hold it: the period probes run
        assert -1 <= held < n_steps - 1
        scale = float(sampled.velocity_scale[g])
        eps = 0.5 * tol.width * scale
        for side in (-1.0, 1.0):
            if held >= 0:
                assert K._meets(rec[0, held] + side * eps, held + 1, gait, rec)
                one = np.empty((3, n_steps))
                K._periods(rec[0, held] + side * eps, 1, gait, one, K.MODE_RECORD, None, gait.general, held + 1)
                assert one[0, held + 1] == rec[0, held + 1]  # held again at the next step's end
            start = found.alpha[g] + side * eps
            image = ce.poincare(sampled.select(np.array([g])), np.array([start])).v_end[0]
            assert side * (image - start) < -tol.noise * scale
        checked += held >= 0
    assert checked >= 2  # most default gaits are held at two step ends in a row


@settings(max_examples=12, deadline=None)
@given(a=st.floats(0.3, 3.0), period=st.floats(0.05, 1.0), start=st.floats(1.5, 15.0), below=st.booleans())
def test_a_family_is_found_whole_from_any_start_beside_it(a, period, start, below):
    """ex:dry's family [-a, a] searched from a start far beside it, in wide bounds: the Newton steps slide
    (Phi' = 1) and bisect into the family's inside, where a probe must be run, as no evaluated point bounds
    the map there (it bounds a side only where its image lies beyond the probe); a probe skipped on the
    evaluated points alone made the root inside the family its whole attractor."""
    s = ex.ex_dry(a, period).sample(256)
    tol = ce.Tolerances()
    scale = s.velocity_scale
    search = K.Searches(
        v_start=np.array([-start * a if below else start * a]),
        v_lo=np.array([-20.0 * a]),
        v_hi=np.array([20.0 * a]),
        v_tol=tol.residual * scale,
        g_tol=tol.noise * scale,
        width_tol=tol.width * scale,
        max_periods=int(tol.max_periods),
    )
    out = K.monotone_attractor_batch(search, s.raw())
    assert out.status[0] == K.STATUS_OK
    assert (out.alpha[0], out.beta[0]) == pytest.approx((-a, a), abs=float(tol.width * scale[0]))


def test_a_map_that_barely_contracts_says_its_window_is_round_off():
    """Dry friction at a tiny period (shape rates 1e3 times the friction's reach per period): the map contracts by
    ~1e-7 per period, below what double precision resolves to the width tolerance. The verdict stays 'not
    certified', says why, and its window holds the cycle, whose scaled velocity the averaging limit fixes
    (the same gait at period 1e-3, resolved, gives it)."""
    from crawler_env.gaits import DiscreteGaitSpace

    action = np.ones((1, 17))
    scaled = []
    for period in (1e-3, 1e-4):
        space = DiscreteGaitSpace(period=period)
        lc = ce.limit_cycle(space.sample(action, n_steps=256))
        unit = space.stroke / period
        scaled.append((lc, lc.velocity_range[0] / unit, lc.velocity_range[1] / unit))
    (fine, lo_f, hi_f), (weak, lo_w, hi_w) = scaled
    assert fine.unique and hi_f - lo_f < 1e-5
    assert not weak.unique and weak.message.startswith("not resolved")
    assert lo_w <= lo_f <= hi_w and hi_w - lo_w < 2e-3


def test_batch_equals_single():
    crawlers = [ex.default_crawler(p) for p in (0.3, 0.5, 0.8)]
    batch = ce.limit_cycles(crawlers)
    for c, item in zip(crawlers, batch.items):
        single = ce.limit_cycle(c)
        assert item.average_velocity == single.average_velocity
        assert item.unique == single.unique
    sampled = stack_sampled([c.sample(256) for c in crawlers])
    np.testing.assert_array_equal(ce.limit_cycles(sampled).velocity_low, batch.velocity_low)


def test_simulate_positions_and_sticking():
    crawler = ex.default_crawler()
    traj = ce.simulate(crawler, 0.0, 3)
    assert traj.points.shape == (3 * 256 + 1, 3)
    assert traj.stuck.any() and not traj.stuck.all()
    m = np.asarray(crawler.masses)
    np.testing.assert_allclose(traj.points @ m / m.sum(), traj.position, atol=1e-12)
    lc = ce.limit_cycle(crawler)
    assert traj.average_velocities[-1] == pytest.approx(lc.average_velocity, rel=1e-9)


def test_slope_slows_the_crawler_and_a_load_is_felt():
    flat = ce.limit_cycle(ex.default_crawler()).average_velocity
    c = ex.default_crawler()
    uphill = ce.DiscreteCrawler(masses=c.masses, friction=c.friction, period=c.period, links=c.links, slope=0.05)
    assert ce.limit_cycle(uphill).average_velocity < flat


def test_stribeck_law_runs_and_reports_cycles():
    base = ex.default_crawler()
    law = ce.stribeck(0.5, 0.3, 0.02, c=0.01)
    crawler = ce.DiscreteCrawler(masses=base.masses, friction=law, period=base.period, links=base.links)
    lc = ce.limit_cycle(crawler)
    assert lc.converged and not lc.monotone and len(lc.cycles) >= 1


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-3, 3), min_size=1, max_size=12))
def test_tied_contacts_are_merged_in_the_stable_order_of_their_offsets(offsets):
    # ties join the first contact of their group in offset order, equal offsets in index order
    # (what numpy's stable argsort gives), however many contacts and ties
    P = len(offsets)
    table = np.zeros((2, K._CW * P))
    w0 = np.asarray(offsets, dtype=float) * 0.25
    table[1, K._CW * np.arange(P) + K._W0] = w0
    np.testing.assert_array_equal(K._stable_order(table, 1, P), np.argsort(w0, kind="stable"))


def _linearised_growth(law: ce.FrictionLaw, mass: float, amplitude: float, period: float) -> tuple[float, float]:
    """``int_0^{T/4} exp(int_0^t lambda) dt`` and ``max exp(int_0^t lambda)`` for the symmetric chain of
    ``test_sliding_of_a_symmetric_stribeck_chain_follows_its_linearisation``, in closed form: each contact's slip
    offset is ``+-|w(t)|``, ``|w| = (A w / 2) cos(w t)`` falling to 0 at ``T / 4``, and near ``v = 0`` (the slips
    opposite, the dry parts cancelling) ``M v' = lambda M v`` with ``lambda = 2 (psi'(|w|) - c) / M``: constant
    between the times ``|w|`` crosses the table's knots, where ``psi`` is linear."""
    omega = 2 * np.pi / period
    u, psi = np.asarray(law.psi.u), np.asarray(law.psi.values)
    peak = 0.5 * amplitude * omega
    knots = np.concatenate([[peak], u[(u > 0) & (u < peak)][::-1], [0.0]])  # |w| falls through them
    times = np.arccos(np.clip(knots / peak, -1.0, 1.0)) / omega
    total, grown, log_growth = 0.0, 1.0, 0.0
    c = float(law.c_plus(0.0))
    for j in range(knots.size - 1):
        mid = 0.5 * (knots[j] + knots[j + 1])
        k = np.searchsorted(u, mid) - 1
        slope = (psi[k + 1] - psi[k]) / (u[k + 1] - u[k]) if 0 <= k < u.size - 1 else 0.0
        rate = 2.0 * (slope - c) / (2.0 * mass)
        dt = times[j + 1] - times[j]
        total += np.exp(log_growth) * (np.expm1(rate * dt) / rate if rate != 0.0 else dt)
        log_growth += rate * dt
        grown = max(grown, np.exp(log_growth))
    return total, grown


@given(
    mass=st.floats(0.1, 1.0),
    amplitude=st.floats(0.005, 0.03),
    period=st.floats(0.5, 2.0),
    log_vs=st.floats(-2.5, -1.0),
    drop=st.floats(0.1, 0.9),
    log_c=st.floats(-2.0, 0.5),
)
def test_sliding_of_a_symmetric_stribeck_chain_follows_its_linearisation(mass, amplitude, period, log_vs, drop, log_c):
    """Two equal masses with one Stribeck law, stroking symmetrically: at rest the cycle, and between the
    reversals, where the slips are opposite and the dry parts cancel, a motion beside it grows or decays as
    ``exp(int 2 (psi'(|w|) - c) / M dt)`` (unstable where the friction falls faster than the viscous part rises:
    the first-order reference cannot follow it, ``test_reference._start_spread``). From the period's start at the
    fastest stroke to the first reversal the displacement's odd part over ``v0`` is the integral of that growth,
    which the solver must give (after the reversal a contact's stick rests every nearby motion again, up to the
    sampling's error: 1.5 % of the velocity at 4096 steps, 2e-4 at 16384)."""
    weight = mass * ce.GRAVITY
    law = ce.stribeck(weight, (1.0 - drop) * weight, 10.0**log_vs, c=weight * 10.0**log_c)
    total, grown = _linearised_growth(law, mass, amplitude, period)
    assume(grown < 1e5)  # beyond, a motion this far inside the linear regime is lost in the slips' round-off
    crawler = ce.DiscreteCrawler(
        masses=(mass, mass),
        friction=law,
        period=period,
        positions=[0.0, ce.Fourier(period, 0.05, cos=(0.0,), sin=(-amplitude,))],
    )
    # linear: the motion stays within 1e-5 of the Stribeck speed (the sticks just before the reversal, where the
    # motion outruns the slowing stroke, take a share of that order: 1.06e-3 of the growth at 1e-3)
    v0 = 1e-5 * 10.0**log_vs / grown
    up, down = (ce.simulate(crawler, v, 1, n_steps=4096) for v in (v0, -v0))
    quarter = np.searchsorted(up.t, 0.25 * period)
    assert up.t[quarter] == pytest.approx(0.25 * period, rel=1e-12)
    assert (up.position[quarter] - down.position[quarter]) / (2 * v0) == pytest.approx(total, rel=1e-3)
