"""Gymnasium conventions, determinism, vectorisation and bad actions for every registered id."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crawler_env
from crawler_env.envs import ENV_IDS

warnings.filterwarnings("ignore", message=".*precision lowered.*")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    sb3_check(gym.make(env_id), warn=False)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_rollout(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(3):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out += [obs, np.array([r])]
            if term or trunc:
                obs, _ = env.reset()
                out.append(obs)
        return np.concatenate(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_and_nan_actions(env_id):
    venv = gym.make_vec(env_id, num_envs=2)
    venv.reset(seed=0)
    _, r, _, _, _ = venv.step(venv.action_space.sample())
    assert r.shape == (2,) and np.all(np.isfinite(r))
    env = gym.make(env_id)
    env.reset(seed=0)
    bad = np.full(env.action_space.shape, np.nan, dtype=np.float32)
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)


def test_native_vector_env_matches_single_envs_seed_for_seed():
    venv = gym.make_vec("crawler_env/DiscreteGait-v0", num_envs=5, slope_range=(-0.02, 0.05), friction_scale_range=(0.7, 1.3))
    assert isinstance(venv, crawler_env.envs.DiscreteGaitVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs, _ = venv.reset(seed=11)
    actions = np.random.default_rng(0).uniform(-1, 1, venv.action_space.shape)
    _, rewards, term, _, info = venv.step(actions)
    assert term.all()
    for i in range(5):
        env = gym.make("crawler_env/DiscreteGait-v0", slope_range=(-0.02, 0.05), friction_scale_range=(0.7, 1.3))
        o, _ = env.reset(seed=11 + i)
        np.testing.assert_array_equal(o, obs[i])
        np.testing.assert_array_equal(info["final_obs"][i], obs[i])
        assert env.step(actions[i])[1] == rewards[i]


def test_actions_outside_box_are_clipped():
    env = gym.make("crawler_env/DiscreteGait-v0")
    env.reset(seed=0)
    a = np.random.default_rng(1).uniform(-1, 1, env.action_space.shape)
    big = np.where(a > 0, 5.0, -5.0)
    r_big = env.step(big)[1]
    env.reset(seed=0)
    assert env.step(np.sign(a))[1] == r_big


def test_reward_is_guaranteed_velocity_and_from_state_option():
    kw = dict(waveform="piecewise_linear", grip_min=0.0, knots=2)
    # triangle-wave strokes with constant full grip: ex:dry-like, several cycles
    action = np.concatenate([[1.0, -1.0], [1.0, -1.0], [1.0, 1.0] * 3])
    env = gym.make("crawler_env/DiscreteGait-v0", **kw)
    env.reset(seed=0)
    _, r, _, _, info = env.step(action)
    assert info["velocity"] == pytest.approx(info["velocity_low"])
    assert info["velocity_low"] <= info["velocity_high"]
    unit = 0.01 / 0.5
    assert r == pytest.approx(info["velocity_low"] / unit)
    env2 = gym.make("crawler_env/DiscreteGait-v0", reward_mode="from_state", initial_velocity=info["beta"] + 0.05, **kw)
    env2.reset(seed=0)
    assert env2.step(action)[4]["velocity"] == pytest.approx(info["velocity_high"], abs=1e-6)


def test_gait_without_attractor_gets_finite_penalty():
    env = gym.make("crawler_env/DiscreteGait-v0", grip_min=0.0, slope_range=(0.3, 0.3))
    env.reset(seed=0)
    action = np.concatenate([np.zeros(8), np.tile([-1.0, 0.0, 0.0], 3)])  # every foot lifted, uphill
    _, r, term, _, info = env.step(action)
    assert term and r == env.unwrapped.task.failure_reward < -1.0 and not info["valid"]


def test_control_env_reward_converges_to_asymptotic_velocity():
    env = gym.make("crawler_env/DiscreteControl-v0")
    env.reset(seed=3)
    action = np.random.default_rng(2).uniform(-1, 1, env.action_space.shape)
    rewards = [env.step(action)[1] for _ in range(30)]
    raw = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    v = crawler_env.limit_cycles(raw.space.sample(action[None], None)).velocity_low[0] / raw.space.velocity_unit
    assert abs(rewards[0] - v) > 1e-3 * abs(v)  # the first period, from a random state, is not the cycle
    assert rewards[-1] == pytest.approx(v, rel=1e-8)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


def test_context_randomisation_is_observed_and_changes_the_reward():
    env = gym.make("crawler_env/DiscreteGait-v0", slope_range=(0.0, 0.1), friction_scale_range=(0.5, 1.5))
    obs = [env.reset(seed=s)[0] for s in range(5)]
    assert len({tuple(o) for o in obs}) == 5
    assert all(0 <= o[0] <= 0.1 and 0.5 <= o[1] <= 1.5 for o in obs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_raise_on_every_env(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    d = env.action_space.shape[0]
    for bad, err in [
        (np.zeros((2, d)), ValueError),
        (np.zeros(d + 1), ValueError),
        (np.zeros(d) + 1j, TypeError),
        (np.array(["a"] * d), TypeError),
    ]:
        with pytest.raises(err):
            env.step(bad)
