"""The gait task: the one door from envs and agents to the physics (every registered env has one)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gait_keywords import draw_task
from hypothesis import given, settings
from hypothesis import strategies as st

import crawler_env
import crawler_env.gaits
from crawler_env.body_gaits import BodyGaitSpace
from crawler_env.envs import ENV_IDS
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import ContextRanges, GaitSpace, GaitTask

RANGES = dict(slope_range=(-0.03, 0.08), friction_scale_range=(0.8, 1.2), mass_scale_range=(0.9, 1.1))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_is_a_shell_over_its_public_task(env_id):
    env = gym.make(env_id, **RANGES)
    base = env.unwrapped
    assert isinstance(base.task, GaitTask) and isinstance(base.task.space, GaitSpace)
    rng = np.random.default_rng(5)
    for seed in (3, 4):
        env.reset(seed=seed)
        ctx = base.context
        assert ctx.shape == (3,) and np.all(ctx[:, None] >= base.task.ranges.array[:, :1] - 1e-12)
        action = rng.uniform(-1, 1, base.task.dim)
        if env_id.endswith("DiscreteControl-v0"):
            v = base.velocity
            expected = base.task.period(action, ctx, v)
            _, reward, *_ = env.step(action)
            assert reward == expected.reward and base.velocity == expected.v_end
        else:
            expected = base.task.evaluate(action, ctx)
            _, reward, _, _, info = env.step(action)
            assert reward == expected.reward[0] and info["velocity"] == expected.velocity[0]


@pytest.mark.parametrize("env_id", ["crawler_env/DiscreteGait-v0", "crawler_env/ContinuousGait-v0"])
def test_native_vector_envs_equal_single_envs_seed_for_seed(env_id):
    venv = gym.make_vec(env_id, num_envs=3, **RANGES)
    assert isinstance(venv, crawler_env.envs.GaitVectorEnv)
    obs, _ = venv.reset(seed=21)
    actions = np.random.default_rng(1).uniform(-1, 1, venv.action_space.shape)
    _, rewards, term, _, info = venv.step(actions)
    assert term.all() and info["final_info"]["valid"].all()
    for i in range(3):
        env = gym.make(env_id, **RANGES)
        o, _ = env.reset(seed=21 + i)
        np.testing.assert_array_equal(o, obs[i])
        assert env.step(actions[i])[1] == rewards[i]


def test_a_body_without_attractor_fails_alone_in_its_batch():
    # friction a tenth of nominal on a 0.4 rad slope cannot hold the body: that gait is invalid, the
    # others of the batch are solved (no construction-time check raises for the whole batch)
    task = GaitTask(BodyGaitSpace(cells=12), failure_reward=-3.0)
    actions = np.random.default_rng(2).uniform(-1, 1, (3, 4))
    contexts = np.array([[0.0, 1.0, 1.0], [0.4, 0.1, 1.0], [0.02, 1.1, 0.9]])
    res = task.evaluate(actions, contexts)
    assert res.valid.tolist() == [True, False, True]
    assert res.reward[1] == -3.0 and np.all(res.reward[[0, 2]] > -3.0)
    with pytest.raises(ValueError, match="attractor|hold"):
        task.space.crawler(actions[1], contexts[1])  # the checked crawler says why


def test_task_rejects_bad_settings_with_clear_errors():
    space = DiscreteGaitSpace()
    with pytest.raises(TypeError, match="GaitSpace"):
        GaitTask(object())
    with pytest.raises(ValueError, match="reward_mode"):
        GaitTask(space, reward_mode="best")
    with pytest.raises(ValueError, match="actuation_cost_weight"):
        GaitTask(space, actuation_cost_weight=-1.0)
    with pytest.raises(ValueError, match="failure_reward"):
        GaitTask(space, failure_reward=float("nan"))
    with pytest.raises(ValueError, match="slope"):
        ContextRanges(slope=(0.0, 2.0))
    with pytest.raises(ValueError, match="low <= high"):
        ContextRanges(friction_scale=(1.2, 0.8))
    with pytest.raises(ValueError, match="finite"):
        GaitTask(space).evaluate(np.full(space.dim, np.nan))
    with pytest.raises(ValueError, match="context"):
        GaitTask(space).evaluate(np.zeros(space.dim), [0.0, 1.0])


def test_gait_parameterisation_does_not_solve():
    # the layers: gaits build crawlers, tasks solve them
    assert not hasattr(crawler_env.gaits, "limit_cycles") and not hasattr(DiscreteGaitSpace, "limit_cycles")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_cma_baseline_runs_on_every_env_through_the_task(env_id):
    from agents.baselines import CMAESBaseline

    b = CMAESBaseline(env_id, {"n_steps": 64}, seed=1, popsize=8).learn(32)
    task = gym.make(env_id, n_steps=64).unwrapped.task
    best = task.evaluate(b.best_action, task.ranges.nominal).reward[0]
    assert best == pytest.approx(b.best_reward, rel=1e-6, abs=1e-9)  # float32 action, same gait
    assert b.curve[-1][1] >= b.curve[0][1]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_an_unknown_env_keyword_is_named_in_the_error(env_id):
    with pytest.raises(TypeError, match="mu_fwd"):
        gym.make(env_id, mu_fwd=0.3)


def test_each_gait_of_a_batch_has_a_status_beside_its_message():
    from crawler_env.limit_cycle import STATUS_NO_ATTRACTOR, STATUS_OK

    task = GaitTask(DiscreteGaitSpace(), n_steps=64)
    res = task.solve(np.zeros((3, task.dim)), np.array([[0.0, 1.0, 1.0], [1.2, 0.05, 1.0], [0.05, 1.0, 1.0]]))
    assert res.status.tolist() == [STATUS_OK, STATUS_NO_ATTRACTOR, STATUS_OK]
    assert "no attractor" in res.message[1] and res.converged.tolist() == [True, False, True]


@pytest.mark.parametrize(
    "env_id,contexts",
    [
        ("crawler_env/DiscreteGait-v0", ([0.3, 1.0, 1.0], [0.25, 0.7, 1.3], [-0.3, 1.2, 0.8])),
        ("crawler_env/ContinuousGait-v0", ([0.2, 1.3, 1.0], [0.15, 1.0, 1.2], [-0.2, 1.3, 0.8])),
    ],
)
def test_the_default_failure_reward_ranks_below_every_valid_gait_even_on_steep_slopes(env_id, contexts):
    # on steep slopes valid gaits slide backwards (rewards far below -1); the default failure reward
    # sits below the shape-speed bound |v| <= max|w| that every valid cycle obeys
    task = gym.make(env_id, n_steps=64).unwrapped.task
    actions = np.random.default_rng(4).uniform(-1, 1, (48, task.dim))
    rewards = []
    for ctx in contexts:
        res = task.evaluate(actions, ctx)
        assert np.all(np.abs(res.velocity[res.valid]) <= task.space.max_shape_speed)
        rewards.append(res.reward[res.valid])
    valid = np.concatenate(rewards)
    assert valid.size
    if env_id.endswith("DiscreteGait-v0"):
        assert valid.min() < -1.0  # the old fixed -1 ranked above these
    assert task.failure_reward < valid.min()


def test_body_space_samples_a_batch_as_each_gaits_checked_crawler_samples():
    # one sampling path: the space's batch goes through models.sample_bodies, as ContinuousCrawler.sample
    space = BodyGaitSpace(cells=14, length=0.2, density=2.0, grip_min=0.3)
    rng = np.random.default_rng(8)
    actions = rng.uniform(-1, 1, (4, 4))
    ctx = np.column_stack([rng.uniform(-0.1, 0.1, 4), rng.uniform(0.7, 1.3, 4), rng.uniform(0.8, 1.2, 4)])
    batch = space.sample(actions, ctx, 96)
    for g in range(4):
        one = space.crawler(actions[g], ctx[g]).sample(96)
        for name in ("ramp_wa", "ramp_wb", "ramp_mu_plus", "ramp_mu_minus", "load", "mass", "z", "h", "w"):
            np.testing.assert_allclose(getattr(batch, name)[g], getattr(one, name)[0], rtol=1e-11, atol=1e-13, err_msg=name)
        expected = crawler_env.limit_cycle(one).average_velocity
        assert crawler_env.limit_cycles(batch.select([g]))[0].average_velocity == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_module_prefixed_id_form_makes_the_env(env_id):
    # "crawler_env:<id>" imports the package first: how remote workers (RLlib's) find the ids
    env = gym.make(f"crawler_env:{env_id}")
    assert isinstance(env.unwrapped.task, GaitTask)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"harmonics": 0}, "harmonics"),
        ({"grip_min": 1.5}, "grip_min"),
        ({"waveform": "square"}, "waveform"),
        ({"mu_forward": float("nan")}, "mu_forward"),
        ({"n_masses": 2.5}, "n_masses"),
        ({"stroke": 0.05}, "stroke"),
    ],
)
def test_gait_space_parameters_go_through_the_validation_module(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DiscreteGaitSpace(**kwargs)
    with pytest.raises((ValueError, TypeError), match=match):
        gym.make("crawler_env/DiscreteGait-v0", **kwargs)


@pytest.mark.parametrize("kwargs", [{}, {"harmonics": 3, "grip_harmonics": 2, "period": 0.7}])
def test_decoding_reuses_its_fourier_bases_without_sharing_them(kwargs):
    # the bases are built once per (period, harmonics, grid): equal to the direct formula, read-only,
    # and what a caller gets back (DecodedGait.t) is its own copy
    space = DiscreteGaitSpace(**kwargs)
    n = 96
    t = np.linspace(0.0, space.period, n + 1)
    ph = 2 * np.pi * np.outer(t, np.arange(1, space.harmonics + 1)) / space.period
    basis = crawler_env.gaits._fourier_basis(space.period, space.harmonics, False, "nodes", n)
    np.testing.assert_array_equal(basis, np.concatenate([np.cos(ph), np.sin(ph)], axis=1))
    assert not basis.flags.writeable
    actions = np.random.default_rng(5).uniform(-1, 1, (3, space.dim))
    first = space.decode(actions, n)
    first.t[:] = -1.0
    again = space.decode(actions, n)
    np.testing.assert_array_equal(again.t, t)
    np.testing.assert_array_equal(again.links, first.links)


SPACES = [DiscreteGaitSpace(), DiscreteGaitSpace(n_masses=4, waveform="piecewise_linear"), BodyGaitSpace(cells=8)]


@pytest.mark.parametrize("space", SPACES)
def test_checked_inputs_skip_the_checks_and_change_nothing(space):
    # validate=False is for what check_actions and contexts return: the same arrays, the same results
    task = GaitTask.with_ranges(space, **RANGES)
    rng = np.random.default_rng(11)
    raw_actions = rng.uniform(-1.5, 1.5, (5, task.dim))  # some beyond the box: the check clips them
    ctx = np.stack([task.ranges.draw(rng) for _ in range(5)])
    a, c = space.check_actions(raw_actions), task.contexts(ctx, 5)
    fast, checked = task.evaluate(a, c, validate=False), task.evaluate(raw_actions, ctx)
    for name, value in fast.info().items():
        np.testing.assert_array_equal(value, getattr(checked, name), err_msg=name)
    np.testing.assert_array_equal(fast.reward, checked.reward)
    s_fast, s_checked = space.sample(a, c, 64, validate=False), space.sample(raw_actions, ctx, 64)
    for name in ("w", "mu_plus", "mu_minus", "load", "z"):
        np.testing.assert_array_equal(getattr(s_fast, name), getattr(s_checked, name), err_msg=name)
    with pytest.raises(ValueError, match="finite"):  # the default still checks
        task.evaluate(np.full(task.dim, np.nan))


@pytest.mark.parametrize("space", SPACES[:2])
def test_a_sampled_batch_is_one_allocation_of_disjoint_arrays(space):
    # one buffer per batch (no page faults per step), but no array may overlap another: each array
    # filled with its own value keeps it (c_plus and c_minus are the same zeros by construction)
    sampled = space.sample(np.random.default_rng(2).uniform(-1, 1, (6, space.dim)), None, 32)
    names = ["z", "w", "mu_plus", "mu_minus", "c_plus", "psi_scale", "load", "h", "psi_u", "psi_v"]
    arrays = [getattr(sampled, n) for n in names]
    assert len({a.base.ctypes.data for a in arrays}) == 1
    assert all(a.flags.c_contiguous for a in arrays)
    assert np.all(sampled.psi_scale == 1.0) and not sampled.c_plus.any() and sampled.c_minus is sampled.c_plus
    np.testing.assert_array_equal(sampled.h, np.full((6, 32), space.period / 32))
    for j, a in enumerate(arrays):
        a[...] = j
    for j, a in enumerate(arrays):
        assert np.all(a == j), names[j]


@pytest.mark.parametrize("env_id", ENV_IDS)
@settings(max_examples=8)
@given(data=st.data())
def test_every_env_scores_a_gait_as_its_checked_crawler_solves(env_id, data):
    # the batch path (compiled sampler, one solve for the batch) against each gait's checked crawler through
    # ``limit_cycle``, on keywords and contexts away from the defaults: a piecewise-linear space whose knots
    # missed the grid's nodes was 1-5 % off here
    task, rng = draw_task(data, env_id, (0.0, 0.05))
    actions = rng.uniform(-1.0, 1.0, (3, task.dim))
    contexts = task.ranges.array[:, 0] + (task.ranges.array[:, 1] - task.ranges.array[:, 0]) * rng.random((3, 3))
    result = task.evaluate(actions, contexts)
    for a, c, got, valid in zip(actions, contexts, result.velocity_low, result.valid):
        try:
            cycle = crawler_env.limit_cycle(task.space.crawler(a, c), task.n_steps)
        except ValueError:  # no attribute: the friction cannot hold the load
            assert not valid
            continue
        assert bool(valid) == cycle.converged
        assert got == pytest.approx(cycle.velocity_range[0], rel=1e-9, abs=1e-12)
