"""Chain gaits sampled, bounded and searched in compiled code throughout (``DiscreteGaitSpace.solve_certified``,
``solve_one``): what ``sample`` and ``limit_cycles`` give each gait, field for field, wherever its search certifies
one cycle, and the ordinary path everywhere else, alone or in a batch."""

from __future__ import annotations

import os
import shutil
import sys
from dataclasses import fields

import gymnasium as gym
import numpy as np
import pytest
from gait_keywords import CHAIN_KEYWORDS
from hypothesis import given, settings
from hypothesis import strategies as st
from thread_counts import on_every_thread_count

import crawler_env  # noqa: F401  (registers the envs)
from crawler_env import _kernels as K
from crawler_env import tiers
from crawler_env._numba_cache import prune_outdated
from crawler_env.limit_cycle import LimitCycleBatch, limit_cycles

gaits = sys.modules["crawler_env.gaits"]
CHAIN_IDS = ["crawler_env/DiscreteGait-v0", "crawler_env/DiscreteControl-v0"]


@pytest.fixture(scope="module")
def compiled_single():
    """``solve_certified`` runs its kernel from the first call (compiled once; the suite's search is compiled)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(gaits, "COMPILE_AFTER", 0)
        patch.setattr(gaits, "_fused", {"solved": 0})
        yield


def same_batch(one: LimitCycleBatch, ref: LimitCycleBatch) -> None:
    for f in fields(LimitCycleBatch):
        x, y = getattr(one, f.name), getattr(ref, f.name)
        if f.name == "special":
            assert x == y == {}
        elif x.dtype == object:
            assert x.shape == y.shape and list(x) == list(y), f.name
        else:
            assert x.dtype == y.dtype, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name, strict=True)


def certified(ref: LimitCycleBatch, g: int = 0) -> bool:
    return bool(ref.converged[g] and ref.monotone[g] and ref.alpha[g] == ref.beta[g])


def chain_task(env_id: str, keywords: dict, lifted: bool, isotropic: bool):
    """The env's task, with feet lifted (grip 0) and/or isotropic friction if asked."""
    if lifted:
        keywords = {**keywords, "grip_min": 0.0}
    if isotropic:
        keywords = {**keywords, "mu_backward": keywords["mu_forward"]}
    return gym.make(env_id, **keywords).unwrapped.task


def draw_action(space, rng, signs: bool, full_grip: bool) -> np.ndarray:
    action = rng.uniform(-1, 1, space.dim)
    if signs:  # about half the entries at a bound: knots at full stroke, grips lifted or full
        action = np.where(rng.random(space.dim) < 0.5, np.sign(action), action)
    links, grips = action[: space.n_links * space.link_dim], action[space.n_links * space.link_dim :]
    if full_grip:  # every grip 1 all period: its knots 1, or its series' mean 1 and nothing else
        grips = np.zeros((space.n_masses, space.grip_dim))
        grips[:, 0 if space.waveform == "smooth" else slice(None)] = 1.0
    return np.concatenate([links, np.ravel(grips)])


@settings(max_examples=80, deadline=None)
@given(
    env_id=st.sampled_from(CHAIN_IDS),
    keywords=CHAIN_KEYWORDS,
    lifted=st.booleans(),
    isotropic=st.booleans(),
    signs=st.booleans(),
    full_grip=st.booleans(),
    seed=st.integers(0, 2**16),
    slope=st.sampled_from([0.0, 0.0, 0.02, -0.1, 0.6, 1.2]),
    friction_scale=st.sampled_from([1e-3, 0.5, 1.0, 1.0, 3.0, 1e300]),
    mass_scale=st.sampled_from([1e-300, 0.5, 1.0, 2.0, 1e300]),
)
def test_one_call_gives_the_batch_limit_cycles_gives_wherever_it_certifies(
    compiled_single, env_id, keywords, lifted, isotropic, signs, full_grip, seed, slope, friction_scale, mass_scale
):
    # slopes the friction cannot hold, contexts that overflow, feet lifted (grip 0) with isotropic friction
    # and full strokes (families of cycles, as ex:dry's), grips full all period: the one call answers exactly
    # when the ordinary path certifies one cycle, and then with its very arrays
    task, rng = chain_task(env_id, keywords, lifted, isotropic), np.random.default_rng(seed)
    space, n = task.space, task.n_steps
    action = space.check_actions(draw_action(space, rng, signs, full_grip))
    context = np.array([[slope, friction_scale, mass_scale]])
    one = space.solve_one(action, context, n, task.tol)
    try:
        ref = limit_cycles(space.sample(action, context, n, validate=False), n, task.tol, False, False, None, False)
    except ValueError:  # the sampled arrays overflow: only the ordinary path answers, and raises
        assert one is None
        return
    if one is None:
        assert not certified(ref)
    else:
        assert certified(ref)
        same_batch(one, ref)


CONTEXTS = [[0.0, 1.0, 1.0], [0.02, 0.5, 2.0], [-0.1, 3.0, 0.5], [0.6, 1e-3, 1.0], [1.2, 1.0, 1.0], [0.0, 1e300, 1e300]]


@settings(max_examples=40, deadline=None)
@given(
    env_id=st.sampled_from(CHAIN_IDS),
    keywords=CHAIN_KEYWORDS,
    lifted=st.booleans(),
    isotropic=st.booleans(),
    seed=st.integers(0, 2**16),
    picks=st.lists(st.tuples(st.integers(0, len(CONTEXTS) - 1), st.booleans(), st.booleans()), min_size=2, max_size=7),
)
def test_a_batch_in_compiled_code_gives_each_gait_what_the_ordinary_path_gives(
    compiled_single, env_id, keywords, lifted, isotropic, seed, picks
):
    # a batch mixing certified gaits with families, slopes the friction cannot hold and contexts that overflow:
    # each gait the mask certifies has the ordinary path's very row, every other is not certified, and the
    # task's batch (certified rows, the rest the ordinary way) equals the ordinary path's, or raises as it does
    task, rng = chain_task(env_id, keywords, lifted, isotropic), np.random.default_rng(seed)
    space, n = task.space, task.n_steps
    actions = space.check_actions(np.array([draw_action(space, rng, signs, full) for _, signs, full in picks]))
    contexts = np.array([CONTEXTS[c] for c, _, _ in picks])
    batch, mask = space.solve_certified(actions, contexts, n, task.tol)
    assert mask.dtype == bool and mask.shape == (len(picks),)
    overflow = False
    for g in range(len(picks)):
        try:
            sampled = space.sample(actions[g : g + 1], contexts[g : g + 1], n, validate=False)
            ref = limit_cycles(sampled, n, task.tol, False, False, None, False)
        except ValueError:
            assert not mask[g]
            overflow = True
            continue
        assert mask[g] == certified(ref), g
        if mask[g]:
            same_batch(batch.take([g]), ref)
    if overflow:
        with pytest.raises(ValueError, match="overflow"):
            task.solve(actions, contexts)
        return
    same_batch(task.solve(actions, contexts), task._solve_sampled(actions, contexts, False, False, task.tol))


@settings(max_examples=25, deadline=None)
@given(
    keywords=CHAIN_KEYWORDS,
    seed=st.integers(0, 2**16),
    reward_mode=st.sampled_from(["guaranteed", "from_state"]),
    cost=st.sampled_from([0.0, 0.3]),
)
def test_a_task_scores_a_gait_alone_as_in_a_batch(compiled_single, keywords, seed, reward_mode, cost):
    task = gym.make(
        "crawler_env/DiscreteGait-v0", reward_mode=reward_mode, actuation_cost_weight=cost, initial_velocity=0.01, **keywords
    ).unwrapped.task
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (2, task.dim))
    contexts = np.array([[0.02, 1.1, 0.9], [0.0, 1.0, 1.0]])
    pair = task.evaluate(actions, contexts)  # two gaits: the ordinary path
    alone = task.evaluate(actions[:1], contexts[:1])
    for f in fields(alone):
        np.testing.assert_array_equal(getattr(alone, f.name), getattr(pair, f.name)[:1], err_msg=f.name, strict=True)
    bounded = task.solve(actions, contexts)
    bounded = bool(np.all(np.isfinite(bounded.v_minus) & np.isfinite(bounded.v_plus)))  # else strict raises
    for strict, from_rest in [(False, False), (False, True)] + [(True, True)] * bounded:
        one = task.solve(actions[:1], contexts[:1], from_rest=from_rest, strict=strict)  # neither changes a certified gait
        same_batch(one, task.solve(actions, contexts, from_rest=from_rest, strict=strict).take([0]))


@pytest.mark.parametrize("n_envs", [1, 5])
def test_the_env_step_takes_the_compiled_path(compiled_single, n_envs):
    env = gym.make("crawler_env/DiscreteGait-v0")
    if n_envs > 1:
        env = gym.make_vec("crawler_env/DiscreteGait-v0", num_envs=n_envs)
    env.reset(seed=3)
    task = env.unwrapped.task
    calls = []
    real = gaits._solve_chain_block

    class Counted:  # the kernel, counted (``_compiled_fused`` reads its overloads)
        overloads = real.overloads

        def __call__(self, *args):
            calls.append(args[:2])
            return real(*args)

    shape = (task.dim,) if n_envs == 1 else (n_envs, task.dim)
    action = np.full(shape, 0.4, dtype=np.float32)
    gaits._solve_chain_block = Counted()
    try:
        _, reward, *_ = env.step(action)
    finally:
        gaits._solve_chain_block = real
    assert sum(stop - start for start, stop in calls) == n_envs  # every gait once, in blocks on the threads
    contexts = np.tile(task.ranges.nominal, (n_envs + 1, 1))
    actions = task.space.check_actions(np.tile(np.float32(0.4), (n_envs + 1, task.dim)))  # the env's float32 action
    expected = task._solve_sampled(actions, contexts, False, False, task.tol)
    np.testing.assert_array_equal(np.ravel(reward), expected.velocity_low[:n_envs] / task.space.velocity_unit)


def test_the_kernel_compiles_only_after_many_gaits(monkeypatch):
    # a process that solves few gaits (a training run's checks) never compiles the kernel; one that solves
    # many compiles it once; in the Python tier (or a rehearsal) the ordinary path runs in Python
    class Uncompiled:
        overloads: dict = {}

    monkeypatch.setattr(gaits, "_solve_chain_block", Uncompiled())
    monkeypatch.setattr(gaits, "COMPILE_AFTER", 3)
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    monkeypatch.setattr(tiers, "in_cache", lambda kernel, args: False)
    monkeypatch.setattr(tiers, "prefers_python", lambda kernel, args: False)
    assert [gaits._compiled_fused((), 1) for _ in range(5)] == [False, False, False, True, True]
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    assert [gaits._compiled_fused((), 2) for _ in range(3)] == [False, True, True]  # gaits counted, not calls
    monkeypatch.setattr(tiers, "prefers_python", lambda kernel, args: kernel is K._attractor_block)
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    assert [gaits._compiled_fused((), 2) for _ in range(3)] == [False] * 3  # the search in Python: so is the solve
    # within the budget, but the ordinary search compiled (its cache current, this kernel's stale after a change to
    # the kernels): the gaits solved that way count, or the process would never compile this kernel
    monkeypatch.setattr(tiers, "prefers_python", lambda kernel, args: kernel is gaits._solve_chain_block)
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    assert [gaits._compiled_fused((), 2) for _ in range(3)] == [False, True, True]
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    monkeypatch.setattr(tiers, "in_cache", lambda kernel, args: True)
    assert gaits._compiled_fused((), 1)  # cached machine code (the search's with it) loads at once
    monkeypatch.setattr(gaits, "_fused", {"solved": 0})
    monkeypatch.setattr(tiers, "in_cache", lambda kernel, args: False)
    monkeypatch.setattr(gaits, "_solve_chain_block", type("Compiled", (), {"overloads": {"sig": None}})())
    assert gaits._compiled_fused((), 1)  # in memory
    monkeypatch.setattr(tiers, "prefers_python", lambda kernel, args: True)
    assert not gaits._compiled_fused((), 1)  # every kernel in Python (as ``tests/test_tiers.py`` runs them)
    with tiers.rehearsal() as calls:  # a rehearsal records the kernel and takes the ordinary path
        task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
        assert task.space.solve_certified(np.zeros((2, task.dim)), np.tile(task.ranges.nominal, (2, 1)), 64, task.tol) is None
    assert [args[:2] for args in calls.values()] == [(0, 2)]


def test_cached_code_older_than_the_kernels_it_holds_is_dropped(compiled_single, tmp_path):
    env = gym.make("crawler_env/DiscreteGait-v0")
    env.reset(seed=0)
    env.step(env.action_space.sample())  # the kernel compiled or loaded: its index is in the cache
    index = gaits._solve_chain_block._cache._cache_file._index_path
    originals = [index, *_data_files(index)]
    kept = [shutil.copy2(p, tmp_path) for p in originals]
    try:
        assert prune_outdated(gaits._solve_chain_block, [K.__file__]) == []  # written after the kernels' source
        newest = os.stat(K.__file__).st_mtime
        os.utime(index, (newest - 60, newest - 60))  # as if _kernels.py had been edited since
        removed = prune_outdated(gaits._solve_chain_block, [K.__file__])
        assert len(removed) == len(kept) >= 2 and not os.path.exists(index)
    finally:
        for copy, original in zip(kept, originals):
            shutil.copy2(copy, original)
        os.utime(index)  # newer than the sources again


def test_the_sampler_is_recompiled_after_an_edit_of_the_chain_it_inlines(tmp_path):
    space = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task.space
    space.sample(np.zeros(space.dim))  # the sampler compiled or loaded: its index is in the cache
    index = gaits._sample_block._cache._cache_file._index_path
    originals = [index, *_data_files(index)]
    kept = [shutil.copy2(p, tmp_path) for p in originals]
    try:
        gaits._prune_outdated_kernels()
        assert os.path.exists(index)  # written after models.py
        newest = os.stat(sys.modules["crawler_env.models"].__file__).st_mtime
        os.utime(index, (newest - 60, newest - 60))  # as if models.py (chain_row) had been edited since
        gaits._prune_outdated_kernels()
        assert not any(os.path.exists(p) for p in originals)
    finally:
        for copy, original in zip(kept, originals):
            shutil.copy2(copy, original)
        os.utime(index)  # newer than the sources again


def _data_files(index: str) -> list[str]:
    folder, name = os.path.split(index)
    stem = name[: -len(".nbi")]
    return [os.path.join(folder, f) for f in os.listdir(folder) if f.startswith(stem + ".") and f.endswith(".nbc")]


def test_a_family_of_cycles_goes_the_ordinary_way(compiled_single):
    # isotropic dry friction, feet lifted in turn, full strokes: a neutral family [alpha, beta] of cycles, as
    # ex:dry's, which only the ordinary path reports (its edges, and the cycle reached from a given state)
    keywords = dict(waveform="piecewise_linear", grip_min=0.0, knots=3, n_masses=2, mu_forward=0.3, mu_backward=0.3)
    action = np.array([[-1.0, 0.685, -0.322, 1.0, -1.0, -1.0, 1.0, -0.018, -1.0]])
    for mode in ("guaranteed", "from_state"):
        task = gym.make("crawler_env/DiscreteGait-v0", reward_mode=mode, initial_velocity=0.05, **keywords).unwrapped.task
        context = task.ranges.nominal[None]
        assert task.space.solve_one(task.space.check_actions(action), context, task.n_steps, task.tol) is None
        lc = task.solve(action)
        assert lc.converged[0] and not lc.unique[0] and lc.beta[0] - lc.alpha[0] > 1e-3 and lc.message[0] == "edges searched"
        alone, pair = task.evaluate(action), task.evaluate(np.vstack([action, action]))
        for f in fields(alone):
            np.testing.assert_array_equal(getattr(alone, f.name), getattr(pair, f.name)[:1], err_msg=f.name, strict=True)


def test_the_compiled_path_refuses_other_shapes():
    task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    action, context = np.zeros((1, task.dim)), task.ranges.nominal[None]
    for a, c in ((action[0], context), (np.zeros((2, task.dim)), np.tile(context, (2, 1))), (action, context[0])):
        with pytest.raises(ValueError, match="solve_one takes one checked action"):
            task.space.solve_one(a, c, task.n_steps, task.tol)
    wide = np.zeros((2, task.dim + 1))
    for a, c in ((action[0], context), (np.zeros((2, task.dim)), context), (wide, np.tile(context, (2, 1)))):
        with pytest.raises(ValueError, match="solve_certified takes checked actions"):
            task.space.solve_certified(a, c, task.n_steps, task.tol)


def test_an_empty_batch_goes_the_ordinary_way():
    task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    assert task.space.solve_certified(np.zeros((0, task.dim)), np.zeros((0, 3)), task.n_steps, task.tol) is None
    assert len(task.solve(np.zeros((0, task.dim)))) == 0


def test_put_writes_rows_and_their_special_items():
    task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    lc = task.solve(np.zeros((3, task.dim)))
    other = task.solve(np.full((2, task.dim), 0.3))
    lc.special[2] = lc[2]
    other.special[1] = other[1]
    lc.put(np.array([2, 0]), other)
    assert lc.alpha[2] == other.alpha[0] and lc.alpha[0] == other.alpha[1]
    assert set(lc.special) == {0} and lc.special[0] is other.special[1]
    with pytest.raises(ValueError, match="one row per gait"):
        lc.put(np.array([0]), other)


@pytest.mark.parametrize("kwargs", [{}, {"waveform": "piecewise_linear", "knots": 5, "n_masses": 4}])
def test_a_batch_in_compiled_code_is_bit_identical_for_any_thread_count(compiled_single, kwargs):
    task = gym.make("crawler_env/DiscreteGait-v0", n_steps=96, **kwargs).unwrapped.task
    rng = np.random.default_rng(13)
    actions = task.space.check_actions(rng.uniform(-1.2, 1.2, (53, task.dim)))
    contexts = np.column_stack([rng.uniform(-0.1, 0.1, 53), rng.uniform(0.7, 1.3, 53), rng.uniform(0.8, 1.2, 53)])
    runs = on_every_thread_count(lambda: task.space.solve_certified(actions, contexts, task.n_steps, task.tol))
    assert runs[0][1].mean() > 0.9  # most of these gaits certified in the block
    for batch, mask in runs[1:]:
        np.testing.assert_array_equal(mask, runs[0][1])
        same_batch(batch.take(np.flatnonzero(mask)), runs[0][0].take(np.flatnonzero(mask)))


def test_a_space_that_samples_otherwise_is_solved_through_its_own_sample(compiled_single):
    class Steeper(gaits.DiscreteGaitSpace):  # a user's physics: every gait on a slope
        def sample(self, actions, context=None, n_steps=gaits.DEFAULT_STEPS, validate=True):
            ctx = np.array(context, dtype=float)
            ctx[..., 0] += 0.05
            return super().sample(actions, ctx, n_steps, validate)

    task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    steep = type(task)(Steeper(), n_steps=task.n_steps)
    actions, contexts = np.full((3, task.dim), 0.3), np.tile(task.ranges.nominal, (3, 1))
    assert steep.space.solve_certified(actions, contexts, task.n_steps, task.tol) is None
    sloped = contexts + [0.05, 0.0, 0.0]
    same_batch(steep.solve(actions, contexts), task._solve_sampled(actions, sloped, False, False, task.tol))
