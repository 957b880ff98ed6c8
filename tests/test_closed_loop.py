"""The closed-loop convergence check on policies with a known answer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.closed_loop import closed_loop_check


class FixedGait:
    """A policy that ignores what it sees: the open loop."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        return np.tile(self.action, (np.atleast_2d(obs).shape[0], 1)), None


class SignSwitch:
    """Gait ``up`` while the velocity is >= 0, else ``down``."""

    def __init__(self, up, down):
        self.up, self.down = np.asarray(up, np.float32), np.asarray(down, np.float32)

    def predict(self, obs, deterministic=True):
        v = np.atleast_2d(obs)[:, 0]
        return np.where((v >= 0)[:, None], self.up, self.down), None


@pytest.fixture(scope="module")
def task():
    return gym.make("crawler_env/DiscreteControl-v0", n_steps=64, slope_range=(0.01, 0.01)).unwrapped.task


def test_a_fixed_gait_in_closed_loop_reaches_its_limit_cycle_from_every_state(task):
    action = np.random.default_rng(7).uniform(-1, 1, task.dim)
    ctx = task.ranges.nominal
    lc = task.solve(action, ctx)[0]
    chk = closed_loop_check(FixedGait(action), task, ctx, n_states=9, periods=80)
    assert chk.converges_regardless and "one regime from every initial state" in chk.verdict
    assert np.all(chk.regime_length == 1)
    np.testing.assert_allclose(chk.average_velocity, lc.average_velocity, rtol=1e-6)
    np.testing.assert_allclose(chk.velocities[:, -1], lc.alpha, atol=1e-6 * task.space.velocity_unit)


def test_a_policy_switching_gait_on_the_velocity_sign_depends_on_the_initial_state(task):
    # two gaits whose cycles start the period at velocities of opposite signs: Phi is increasing, so a
    # run started forward stays forward under the first and one started backward under the second
    actions = np.random.default_rng(3).uniform(-1, 1, (96, task.dim))
    ctx = task.ranges.nominal
    lc = task.solve(actions, ctx)
    up, down = int(np.nanargmax(lc.alpha)), int(np.nanargmin(lc.beta))
    assert lc.alpha[up] > 0 > lc.beta[down]
    chk = closed_loop_check(SignSwitch(actions[up], actions[down]), task, ctx, n_states=11, periods=80)
    assert not chk.converges_regardless and "depends on the initial state" in chk.verdict
    forward, backward = chk.v0 >= 0, chk.v0 < 0
    assert forward.any() and backward.any()
    np.testing.assert_allclose(chk.average_velocity[forward], lc.average_velocity[up], rtol=1e-6)
    np.testing.assert_allclose(chk.average_velocity[backward], lc.average_velocity[down], rtol=1e-6)
    assert set(chk.regimes[forward]) != set(chk.regimes[backward])
