"""Continuous bodies: the ramps' force from sorted breakpoints and prefix sums equals the direct sum
over cells, the sort is right on any input, the folded (isotropic viscous) contacts equal the event
path, and the scheme is second order in the step for smooth bodies."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import crawler_env as ce
from crawler_env import _kernels as K
from crawler_env.body_gaits import BodyGaitSpace
from crawler_env.sampled import build_sampled

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def ramp_crawlers(draw):
    """A sampled crawler with R ramp cells sharing nodes (a body), some rigid on a step (equal end
    rates), some without friction, and P point contacts (dry, isotropic and anisotropic viscous)."""
    N = draw(st.integers(4, 8))
    R = draw(st.integers(1, 12))
    P = draw(st.integers(0, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    # node positions at the N + 1 step ends; rounding makes equal rates (rigid cells, tied ends) common
    z = np.round(rng.normal(0.0, 0.02, (N + 1, R + 1)), draw(st.integers(2, 6)))
    z[-1] = z[0]
    mu = np.round(rng.uniform(0, 1, (2, N, R)), 1) * (rng.uniform(size=(1, N, R)) > 0.2)
    zc = rng.normal(0.0, 0.02, (N + 1, P))
    zc[-1] = zc[0]
    kinds = rng.integers(0, 3, P)
    mup = np.where(kinds == 0, 0.3, 0.0)[None, :] * np.ones((N, 1))
    cp = np.where(kinds == 0, 0.0, 0.2)[None, :] * np.ones((N, 1))
    cm = cp * np.where(kinds == 2, 2.0, 1.0)[None, :]
    return build_sampled(
        np.array([1.0]),
        np.array([draw(st.floats(0.5, 2.0, **finite))]),
        rng.normal(0.0, 0.3, (1, N)),
        zc[None],
        mup[None],
        mup[None],
        cp[None],
        cm[None],
        ramp_z=(z[None, :, :-1], z[None, :, 1:]),
        ramp_mu=(mu[0][None], mu[1][None]),
    )


def direct_G(s: ce.SampledCrawler, D: np.ndarray, k: int, v: float) -> float:
    """G at (v, step start) summed over every contact and cell, as the physics reads."""
    M = s.mass[0]
    P = s.w.shape[2]
    G = s.load[0, k]
    for i in range(P):
        u = v + D[k, K._CW * i + K._W0]  # the contact's slip at the step start
        mp, mm, cp, cm = (x[0, k, i] for x in (s.mu_plus, s.mu_minus, s.c_plus, s.c_minus))
        G += -(mp + cp * u) if u > 0 else mm - cm * u
    for r in range(s.ramp_wa.shape[2]):
        lo, hi = sorted((-s.ramp_wa[0, k, r], -s.ramp_wb[0, k, r]))
        mp, mm = s.ramp_mu_plus[0, k, r], s.ramp_mu_minus[0, k, r]
        if v > hi:
            G -= mp
        elif v < lo:
            G += mm
        else:  # inside the ramp: linear from mu^- at lo to -mu^+ at hi
            G += mm - (mm + mp) * (v - lo) / (hi - lo)
    return G / M


@given(ramp_crawlers(), st.lists(st.floats(-1.5, 1.5, **finite), min_size=1, max_size=8))
def test_ramp_and_folded_forces_equal_the_direct_sum(s, vs):
    D = K.build_tables(s.raw()).table[0]
    P, R = s.w.shape[2], s.ramp_wa.shape[2]
    ends = np.concatenate([-s.ramp_wa[0].ravel(), -s.ramp_wb[0].ravel(), -D[:, [K._CW * i + K._W0 for i in range(P)]].ravel()])
    scale = 1.0 + np.abs(s.ramp_mu_plus).sum() + np.abs(s.ramp_mu_minus).sum() + np.abs(s.load).max() + 1.0
    for k in range(s.n_steps):
        for v in vs + list(ends[:4] + 1e-7):
            if np.min(np.abs(ends - v)) < 1e-9:
                continue  # exactly on a breakpoint the side decides: not a direct sum
            A, beta, b = K._coeffs(v, 0.0, k, D, P, R, -1, 0, -1, 0, 1)
            assert A - b * v == pytest.approx(direct_G(s, D, k, v), abs=1e-12 * scale), (k, v, D[k].tolist())


@given(arrays(np.float64, st.integers(0, 80), elements=st.floats(-3, 3, **finite)), st.integers(0, 3))
def test_sort_runs_sorts_any_keys(keys, runs):
    if runs and keys.size:  # runs of a smooth function with duplicates, as a body's ends are
        keys = np.repeat(np.sin(np.linspace(0.0, 3.0 * runs, (keys.size + 1) // 2) + keys[0]), 2)[: keys.size]
    n = keys.size
    order, tmp, bounds = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n + 1, np.int64)
    K._sort_runs(keys, order, tmp, bounds)
    assert sorted(order.tolist()) == list(range(n))
    assert np.all(np.diff(keys[order]) >= 0)


def _body(cells: int, action=(0.2, -0.7, 0.8, -0.4)) -> ce.ContinuousCrawler:
    space = BodyGaitSpace(cells=cells, mu_forward=0.3, mu_backward=0.6, grip_min=0.3)
    return space.crawler(np.array(action), np.array([0.05, 1.1, 0.9]))


def test_folded_isotropic_viscous_contacts_equal_the_event_path():
    """Isotropic viscous contacts are folded into one affine term (no events); a law a hair away from
    isotropic goes through the events: the two must agree to that hair."""
    body = _body(30)
    iso = ce.limit_cycle(dataclasses.replace(body, c_plus=0.05, c_minus=0.05), n_steps=256)
    aniso = ce.limit_cycle(dataclasses.replace(body, c_plus=0.05, c_minus=0.05 * (1 + 1e-9)), n_steps=256)
    assert iso.converged and aniso.converged
    assert iso.average_velocity == pytest.approx(aniso.average_velocity, rel=1e-7)
    assert iso.alpha == pytest.approx(aniso.alpha, rel=1e-7, abs=1e-12)


def test_frictionless_body_contacts_are_left_out_without_changing_the_cycle():
    body = _body(30)
    dry = body.sample(256)
    assert dry.w.shape[2] == 0 and dry.ramp_wa.shape[2] == 30
    tiny = ce.limit_cycle(dataclasses.replace(body, c_plus=1e-12, c_minus=1e-12), n_steps=256)
    assert ce.limit_cycle(dry).average_velocity == pytest.approx(tiny.average_velocity, rel=1e-8)


@pytest.mark.parametrize("cells,action", [(18, (0.2, -0.7, 0.8, -0.4)), (60, (0.5, 0.6, 0.4, 0.2))])
def test_body_is_second_order_in_the_step(cells, action):
    """The error times n^2 stays bounded: a least-squares order of at least 1.8 from 64 to 2048 steps
    (event positions relative to the grid make single ratios irregular)."""
    body = _body(cells, action)
    ref = ce.limit_cycle(body, n_steps=16384).average_velocity
    n = np.array([64, 128, 256, 512, 1024, 2048])
    err = np.array([abs(ce.limit_cycle(body, n_steps=int(k)).average_velocity - ref) for k in n])
    order = -np.polyfit(np.log(n), np.log(err), 1)[0]
    assert order >= 1.8, (order, err)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 4), st.integers(4, 12), st.integers(1, 9), st.booleans(), st.integers(0, 2**32 - 1)
)  # fmt: skip
def test_the_compiled_body_sampler_writes_the_definitions(B, N, C, viscous, seed):
    # models.sample_bodies against the formulas written out with numpy: edges x = cumsum(phi dxi) made
    # relative to the barycentre of the cells' midpoints, ramp slip offsets = the ends' rates over a step,
    # forces per cell = per unit length times the width; midpoint contacts only where there is viscosity
    rng = np.random.default_rng(seed)
    period = rng.uniform(0.2, 2.0, B)
    t = np.linspace(0.0, 1.0, N + 1)  # only N is read from t: the steps are period / N
    dxi = rng.uniform(0.01, 0.1, C)
    cell_mass = rng.uniform(0.1, 2.0, (B, C))
    phi = rng.uniform(0.5, 1.5, (B, N + 1, C))
    mu_p, mu_m = rng.uniform(0, 1, (2, B, N, C))
    c_p, c_m = rng.uniform(0, 1, (2, B, N, C)) if viscous else (0.0, 0.0)
    load = rng.uniform(-1, 1, (B, N))
    s = ce.models.sample_bodies(period, t, dxi, cell_mass, phi, mu_p, mu_m, c_p, c_m, load)

    x = np.concatenate([np.zeros((B, N + 1, 1)), np.cumsum(phi * dxi, axis=2)], axis=2)
    xbar = (cell_mass[:, None, :] * 0.5 * (x[:, :, 1:] + x[:, :, :-1])).sum(axis=2) / cell_mass.sum(axis=1)[:, None]
    z = x - xbar[:, :, None]
    h = (period / N)[:, None]
    close = dict(rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s.z, z, **close)
    np.testing.assert_allclose(s.ramp_wa, np.diff(z[:, :, :-1], axis=1) / h[:, :, None], **close)
    np.testing.assert_allclose(s.ramp_wb, np.diff(z[:, :, 1:], axis=1) / h[:, :, None], **close)
    np.testing.assert_array_equal(s.ramp_mu_plus, mu_p * dxi)
    np.testing.assert_array_equal(s.ramp_mu_minus, mu_m * dxi)
    np.testing.assert_allclose(s.mass, cell_mass.sum(axis=1), rtol=1e-14)
    np.testing.assert_array_equal(s.h, np.repeat(h, N, axis=1))
    np.testing.assert_array_equal(s.load, load)
    assert s.w.shape == (B, N, C if viscous else 0)
    if viscous:
        zmid = 0.5 * (z[:, :, 1:] + z[:, :, :-1])
        np.testing.assert_allclose(s.w, np.diff(zmid, axis=1) / h[:, :, None], **close)
        np.testing.assert_array_equal(s.c_plus, c_p * dxi)
        np.testing.assert_array_equal(s.c_minus, c_m * dxi)
        assert not s.mu_plus.any() and np.all(s.psi_scale == 1.0)
    # the arrays skip SampledCrawler's checks (built with validate=False): they pass them
    ce.sampled.SampledCrawler(**{f.name: getattr(s, f.name) for f in dataclasses.fields(s)})


def test_the_body_sampler_refuses_arrays_of_the_wrong_shape():
    # its kernel indexes unchecked: a stretch on another grid than t's must not reach it
    t, dxi, cell_mass = np.linspace(0.0, 1.0, 9), np.full(3, 0.1), np.ones((1, 3))
    phi, mu, load = np.ones((1, 9, 3)), np.ones((1, 8, 3)), np.zeros((1, 8))
    ce.models.sample_bodies(np.ones(1), t, dxi, cell_mass, phi, mu, mu, 0.0, 0.0, load)  # the shapes that fit
    with pytest.raises(ValueError, match="phi must have shape"):
        ce.models.sample_bodies(np.ones(1), t, dxi, cell_mass, phi[:, :7], mu, mu, 0.0, 0.0, load)
    with pytest.raises(ValueError, match="load must have shape"):
        ce.models.sample_bodies(np.ones(1), t, dxi, cell_mass, phi, mu, mu, 0.0, 0.0, load[:, :4])
