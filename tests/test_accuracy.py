"""Accuracy at the default resolution and the measured order of convergence."""

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.gaits import DiscreteGaitSpace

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
    ref = space.limit_cycles(actions, n_steps=2**14, from_rest=False).velocity_low
    err = {
        n: np.abs(space.limit_cycles(actions, n_steps=n, from_rest=False).velocity_low - ref) / np.abs(ref) for n in (128, 512)
    }
    assert np.median(np.log2(err[128] / err[512])) / 2 > 1.6
    assert err[512].max() < 1e-4


def test_order_two_on_ex_comp():
    err = [abs(ce.limit_cycle(ex.ex_comp(), n_steps=n).average_velocity - 0.25) for n in (128, 256, 512)]
    assert np.log2(err[0] / err[1]) == pytest.approx(2.0, abs=0.1)
    assert np.log2(err[1] / err[2]) == pytest.approx(2.0, abs=0.1)
