"""Every example of the paper, against its exact answer."""

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex


@pytest.mark.parametrize("a,period", [(1.0, 1.0), (0.5, 2.0)])
def test_ex_dry_attractor_is_minus_a_to_a(a, period):
    lc = ce.limit_cycle(ex.ex_dry(a, period))
    assert not lc.unique
    assert lc.alpha == pytest.approx(-a, abs=1e-9)
    assert lc.beta == pytest.approx(a, abs=1e-9)
    assert lc.velocity_range == pytest.approx((-a, a), abs=1e-9)


def test_ex_dry_constants_stay_and_outside_reaches_edge_in_finite_time():
    crawler = ex.ex_dry(1.0, 1.0)
    lc = ce.limit_cycle(crawler)
    rep = ce.converge(crawler, [-3.0, -0.4, 0.0, 0.7, 2.5], lc)
    np.testing.assert_allclose(rep.limit, [-1.0, -0.4, 0.0, 0.7, 1.0], atol=1e-12)
    assert rep.finite_time[0] and rep.finite_time[-1]
    np.testing.assert_array_equal(rep.periods[1:4], 0)
    traj = ce.simulate(crawler, 0.3, 2)
    np.testing.assert_allclose(traj.velocity, 0.3, atol=1e-13)


def test_ex_drystar_family_and_average_velocities():
    a, T = 1.0, 1.0
    lc = ce.limit_cycle(ex.ex_drystar(a, T))
    assert not lc.unique
    assert (lc.alpha, lc.beta) == pytest.approx((-a, a - T / 2), abs=1e-9)
    assert lc.velocity_range == pytest.approx((-a + T / 4, a - T / 4), abs=1e-9)
    # every u0 of the family is a cycle: it does not drift to an end of the attractor
    rep = ce.converge(ex.ex_drystar(a, T), [-0.2], lc)
    assert rep.limit[0] == pytest.approx(-0.2, abs=1e-12)
    assert rep.average_velocity[0] == pytest.approx(-0.2 + T / 4, abs=1e-12)


def test_ex_strib_three_cycles_and_basins():
    crawler = ex.ex_strib(1.0, 1.0)
    lc = ce.limit_cycle(crawler)
    assert not lc.monotone and not lc.unique
    np.testing.assert_allclose([c.v0 for c in lc.cycles], [-1.0, 0.0, 1.0], atol=1e-8)
    assert [c.stability for c in lc.cycles] == ["semistable", "stable", "semistable"]
    rep = ce.converge(crawler, [-4.0, -1.0, -0.999, 0.6, 0.999, 1.0, 3.0], lc)
    np.testing.assert_array_equal(rep.cycle, [0, 0, 1, 1, 1, 2, 2])
    np.testing.assert_array_equal(rep.finite_time, [True, True, False, False, False, True, True])


def test_ex_incomp_isotropic_viscous_is_incompetent():
    lc = ce.limit_cycle(ex.ex_incomp())
    assert lc.unique
    assert abs(lc.average_velocity) < 1e-14


def test_ex_comp_average_quarter_and_contraction():
    crawler = ex.ex_comp()
    lc = ce.limit_cycle(crawler, n_steps=1024)
    assert lc.unique
    assert lc.average_velocity == pytest.approx(0.25, abs=1e-6)
    assert lc.derivative == pytest.approx(np.exp(-2 * 2 * np.pi), rel=1e-9)
    t = lc.profile.t
    exact = np.sin(t) ** 2 / 2 + (np.cos(2 * t) - np.sin(2 * t)) / 8
    np.testing.assert_allclose(lc.profile.velocity, exact, atol=5e-6)


def test_body_example_after_th_cdry_is_not_unique():
    lc = ce.limit_cycle(ex.body_dry(1.0, 1.0, middle_mu=0.0))
    assert not lc.unique
    assert (lc.alpha, lc.beta) == pytest.approx((-1.0, 1.0), abs=1e-9)


def test_body_with_positive_friction_is_unique_th_cdry():
    mu = 0.2
    lc = ce.limit_cycle(ex.body_dry(1.0, 1.0, middle_mu=mu))
    assert lc.unique
    assert lc.alpha == pytest.approx(0.0, abs=1e-12)
    assert lc.derivative == pytest.approx(np.exp(-mu * 1.0 / 1.0), rel=1e-9)


@pytest.mark.parametrize("cells", [6, 12])
def test_body_exact_cells_beat_point_lumping(cells):
    """Lumping the body into point masses loses th:Cdry: a spurious family of width 6/N."""
    body = ex.body_dry(1.0, 1.0, middle_mu=0.2, cells=cells)
    nodes = body.node_positions(np.linspace(0.0, 1.0, 4097))
    mids = 0.5 * (nodes[:, 1:] + nodes[:, :-1])
    positions = [ce.PiecewiseLinear(1.0, tuple(np.linspace(0, 1, 4097)[:-1]), tuple(mids[:-1, j])) for j in range(cells)]
    xi = (np.arange(cells) + 0.5) * 3 / cells
    mu = np.where((xi > 1) & (xi < 2), 0.2, 1.0) * 3 / cells
    lumped = ce.DiscreteCrawler(masses=[1 / cells] * cells, friction=[ce.dry(m) for m in mu], period=1.0, positions=positions)
    assert ce.limit_cycle(lumped).width == pytest.approx(6 / cells, rel=1e-3)
    assert ce.limit_cycle(body).unique
