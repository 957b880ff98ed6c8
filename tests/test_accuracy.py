"""Accuracy at the default resolution and the measured order of convergence."""

import numpy as np
import pytest

import crawler_env as ce
from crawler_env import examples as ex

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


def test_plain_scheme_is_first_order_and_richardson_helps():
    crawler = ex.default_crawler()
    ref = ce.limit_cycle(crawler, n_steps=REFERENCE_STEPS).average_velocity
    plain = [abs(ce.limit_cycle(crawler, n_steps=n, extrapolate=False).average_velocity - ref) for n in (256, 512, 1024)]
    assert np.log2(plain[0] / plain[1]) == pytest.approx(1.0, abs=0.15)
    assert np.log2(plain[1] / plain[2]) == pytest.approx(1.0, abs=0.15)
    assert abs(ce.limit_cycle(crawler).average_velocity - ref) < plain[0] / 5


def test_order_two_on_ex_comp():
    err = [abs(ce.limit_cycle(ex.ex_comp(), n_steps=n).average_velocity - 0.25) for n in (128, 256, 512)]
    assert np.log2(err[0] / err[1]) == pytest.approx(2.0, abs=0.1)
    assert np.log2(err[1] / err[2]) == pytest.approx(2.0, abs=0.1)
