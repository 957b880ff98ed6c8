"""Accuracy at the default resolution and the measured order of convergence."""

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask

REFERENCE_STEPS = 2**15


def test_default_crawler_within_1e_4_of_reference():
    crawler = ex.default_crawler()
    ref = ce.limit_cycle(crawler, n_steps=REFERENCE_STEPS).average_velocity
    v = ce.limit_cycle(crawler).average_velocity
    assert abs(v - ref) <= 1e-4 * abs(ref)


def test_order_of_convergence_on_stick_slip_crawler():
    crawler = ex.default_crawler()
    ref = ce.limit_cycle(crawler, n_steps=REFERENCE_STEPS).average_velocity
    steps = np.array([64, 128, 256, 512])
    err = np.array([abs(ce.limit_cycle(crawler, n_steps=int(n)).average_velocity - ref) for n in steps])
    order = -np.polyfit(np.log(steps), np.log(err), 1)[0]
    assert order > 1.7


def test_random_gaits_second_order_and_within_1e_4_at_512_steps():
    # stick-slip on fast two-harmonic gaits: zero-slip velocities that move with the shape inside a step
    # keep the scheme second order (piecewise-constant slip offsets made it first order with an error
    # that depended on where in a step each slip reversal fell)
    space = DiscreteGaitSpace()
    actions = np.random.default_rng(3).uniform(-1, 1, (6, space.dim))
    ref = GaitTask(space, n_steps=2**14).solve(actions, strict=True).velocity_low
    err = {n: np.abs(GaitTask(space, n_steps=n).solve(actions, strict=True).velocity_low - ref) / np.abs(ref) for n in (128, 512)}
    assert np.median(np.log2(err[128] / err[512])) / 2 > 1.6
    assert err[512].max() < 1e-4


def test_order_two_on_ex_comp():
    err = [abs(ce.limit_cycle(ex.ex_comp(), n_steps=n).average_velocity - 0.25) for n in (128, 256, 512)]
    assert np.log2(err[0] / err[1]) == pytest.approx(2.0, abs=0.1)
    assert np.log2(err[1] / err[2]) == pytest.approx(2.0, abs=0.1)


def test_viscous_and_bingham_contacts_second_order():
    # viscous parts curve the free flight (events found by the bracketed Newton iteration)
    base = ex.default_crawler()
    laws = [ce.bingham(0.05, 0.8), ce.anisotropic_viscous(0.5, 2.0), ce.bingham(0.1, 0.3)]
    crawler = ce.DiscreteCrawler(masses=base.masses, friction=laws, period=base.period, links=base.links)
    ref = ce.limit_cycle(crawler, n_steps=2**13).average_velocity
    err = [abs(ce.limit_cycle(crawler, n_steps=n).average_velocity - ref) / abs(ref) for n in (64, 256)]
    assert np.log2(err[0] / err[1]) / 2 > 1.5
    assert err[1] < 1e-5


def test_piecewise_linear_body_is_exact_and_sticks_in_its_holds():
    # a trapezoid stretch: piecewise-linear data, so every resolution gives the same cycle, and the
    # rigid hold phases (every cell's zero-slip velocity equal) end up stuck exactly
    tw = ce.trapezoid_wave(1.0, 1.0, 1.6, 0.25, 0.25, 0.25)
    body = ce.ContinuousCrawler(
        body=(0.0, 3.0),
        density=1 / 3,
        stretch=lambda t, xi: np.where((xi > 1) & (xi < 2), tw(t), 1.0),
        period=1.0,
        mu_plus=lambda t, xi: np.where(xi < 1.5, 1.0, 0.3) + 0 * t,
        mu_minus=lambda t, xi: np.where(xi < 1.5, 0.4, 1.2) + 0 * t,
        cells=48,
    )
    v = [ce.limit_cycle(body, n_steps=n).average_velocity for n in (64, 512)]
    assert v[0] > 0.01 and v[0] == pytest.approx(v[1], rel=1e-12)
    traj = ce.simulate(body, 0.0, 2, n_steps=256)
    phase = traj.t % 1.0
    holds = ((phase > 0.3) & (phase < 0.5)) | (phase > 0.8)  # the holds, once friction has stopped the body
    assert np.all(traj.velocity[holds & (traj.t > 1.0)] == 0.0)
