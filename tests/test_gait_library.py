"""The gait library (agents.gait_library): its design, its CMA-ES gaits, the discrete env over it, and train.py with it."""

import json

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import train
from agents.baselines import CMAESBaseline
from agents.gait_library import GaitLibrary, LibraryPolicy, LibraryVecEnv, build_library, library_contexts
from agents.training import LIBRARY_FILE, TrainOptions
from agents.vec_env import make_sb3_env
from crawler_env.tasks import ContextRanges

ID = "crawler_env/DiscreteGait-v0"
TERRAIN = {"slope_range": [0.0, 0.2], "friction_scale_range": [0.7, 1.3]}


@given(
    slope=st.tuples(st.floats(-0.3, 0.3), st.floats(0.0, 0.3)),
    friction=st.tuples(st.floats(0.2, 2.0), st.floats(0.0, 1.0)),
    mass=st.tuples(st.floats(0.5, 2.0), st.floats(0.0, 1.0)),
    size=st.integers(1, 40),
    seed=st.integers(0, 2**31 - 1),
)
def test_library_contexts_start_at_the_nominal_context_and_fill_the_ranges(slope, friction, mass, size, seed):
    ranges = ContextRanges(*[(lo, lo + w) for lo, w in (slope, friction, mass)])
    c = library_contexts(ranges, size, seed)
    r = ranges.array
    assert c.shape == (size, 3)
    np.testing.assert_array_equal(c[0], ranges.nominal)
    assert np.all(c >= r[:, 0]) and np.all(c <= r[:, 1])
    fixed = r[:, 1] == r[:, 0]
    np.testing.assert_array_equal(c[:, fixed], np.broadcast_to(r[fixed, 0], (size, int(fixed.sum()))))
    np.testing.assert_array_equal(c, library_contexts(ranges, size, seed))  # seeded: the same design
    wide = ~fixed & (r[:, 1] - r[:, 0] > 1e-6)
    if size > 2 and wide.any():  # a space-filling design: distinct points
        assert len(np.unique(c[1:, wide], axis=0)) == size - 1


def test_library_contexts_reject_an_empty_library():
    with pytest.raises(ValueError, match="at least one context"):
        library_contexts(ContextRanges(slope=(0.0, 0.1)), 0)


@pytest.fixture(scope="module")
def small_library():
    return build_library(ID, TERRAIN, size=3, budget=32, seed=5)


def test_build_library_runs_cma_es_at_each_context_and_its_first_gait_is_the_blind_gait(small_library):
    lib = small_library
    task = gym.make(ID, **TERRAIN).unwrapped.task
    assert lib.size == 3 and lib.evaluations == 96 and lib.gaits.dtype == np.float32
    np.testing.assert_array_equal(lib.contexts, library_contexts(task.ranges, 3, 5))
    # each entry is CMA-ES's best at its own context; its reward is the env's for that (float32) action
    for k in range(3):
        b = CMAESBaseline(ID, TERRAIN, 5, context=lib.contexts[k]).learn(32)
        np.testing.assert_array_equal(lib.gaits[k], b.best_action)
        assert lib.rewards[k] == pytest.approx(b.best_reward, rel=1e-6, abs=1e-9)
        assert lib.rewards[k] == gym.make(ID, **TERRAIN).unwrapped.task.evaluate(lib.gaits[k], lib.contexts[k]).reward[0]
    blind = CMAESBaseline(ID, TERRAIN, 5).learn(32).best_action  # the contextual evaluation's blind gait
    np.testing.assert_array_equal(lib.gaits[0], blind)


def test_build_library_needs_context_ranges_and_a_budget():
    with pytest.raises(ValueError, match="context ranges"):
        build_library(ID, {}, size=2, budget=8)
    with pytest.raises(ValueError, match="budget"):
        build_library(ID, TERRAIN, size=2, budget=0)


def test_library_round_trips_through_its_file_and_rejects_bad_content(small_library, tmp_path):
    path = tmp_path / "lib.json"
    small_library.save(path)
    back = GaitLibrary.load(path)
    for name in ("contexts", "gaits", "rewards"):
        np.testing.assert_array_equal(getattr(back, name), getattr(small_library, name))
    assert (back.budget, back.seed, back.seconds) == (32, 5, small_library.seconds)
    data = json.loads(path.read_text())
    path.write_text(json.dumps({**data, "format": "something/else"}))
    with pytest.raises(ValueError, match="not a gait library"):
        GaitLibrary.load(path)
    with pytest.raises(ValueError, match=r"in \[-1, 1\]"):
        GaitLibrary(small_library.contexts, 2 * small_library.gaits + 1.5, small_library.rewards, 32, 5)
    with pytest.raises(ValueError, match="K >= 1"):
        GaitLibrary(np.zeros((0, 3)), np.zeros((0, 17), np.float32), np.zeros(0), 32, 5)


def test_library_env_plays_the_chosen_gait_and_the_policy_returns_it(small_library):
    lib = small_library
    plain = make_sb3_env(ID, 4, 3, TERRAIN)
    wrapped = LibraryVecEnv(make_sb3_env(ID, 4, 3, TERRAIN), lib)
    assert wrapped.action_space == gym.spaces.Discrete(3)
    np.testing.assert_array_equal(plain.reset(), wrapped.reset())
    choice = np.array([2, 0, 1, 2])
    _, r_plain, _, info_plain = plain.step(lib.gaits[choice])
    _, r_lib, _, info_lib = wrapped.step(choice)
    np.testing.assert_array_equal(r_lib, r_plain)
    assert [i["velocity"] for i in info_lib] == [i["velocity"] for i in info_plain]

    class Fixed:  # a "model" over Discrete(3) that picks entry 1 for every observation
        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            obs = np.asarray(obs)
            return (np.ones(len(obs), np.int64) if obs.ndim > 1 else np.int64(1)), state

    policy = LibraryPolicy(Fixed(), lib)
    one, _ = policy.predict(np.zeros(3, np.float32))
    many, _ = policy.predict(np.zeros((5, 3), np.float32))
    np.testing.assert_array_equal(one, lib.gaits[1])
    assert many.shape == (5, lib.gaits.shape[1]) and np.all(many == lib.gaits[1])
    with pytest.raises(ValueError, match="differ in shape"):
        LibraryVecEnv(make_sb3_env("crawler_env/ContinuousGait-v0", 2, 0, {"slope_range": [0.0, 0.1]}), lib)


def test_train_with_a_gait_library_writes_it_and_learns_one_of_its_gaits(tmp_path, capsys):
    out = tmp_path / "lib"
    opts = TrainOptions(
        timesteps=256,
        out=str(out),
        progress_bar=False,
        baselines=True,
        animation=False,
        tensorboard=False,
        env_kwargs=TERRAIN,
        gait_library=3,
        library_budget=16,
        context_budget=16,
        eval_freq=128,
        checkpoint_freq=128,
    )
    metrics = train.train(opts)
    lib = GaitLibrary.load(out / LIBRARY_FILE)
    assert lib.size == 3 and lib.budget == 16 and lib.seed == 0
    assert LIBRARY_FILE in metrics["files"] and metrics["gait_library"]["evaluations"] == 48
    learned = np.asarray(metrics["learned"]["action"], dtype=np.float32)
    assert np.any(np.all(lib.gaits == learned, axis=1)), "the learned gait is one of the library's"
    ctx = metrics["contextual"]
    chosen = np.asarray(ctx["policy"])
    task = gym.make(ID, **TERRAIN).unwrapped.task
    # every held-out context's reward is that of one of the library's gaits there
    per_gait = np.array([task.evaluate(lib.gaits.astype(float), np.tile(c, (3, 1))).reward for c in ctx["contexts"]])
    assert np.all(np.min(np.abs(per_gait - chosen[:, None]), axis=1) <= 1e-9 * np.maximum(1.0, np.abs(chosen)))
    assert metrics["timings"]["train_seconds"] >= lib.seconds
    assert "gait library: 3 gaits" in train.summary(metrics) and "--gait-library 32 has" not in train.summary(metrics)
    assert "--gait-library 32 has PPO choose" in train.summary({**metrics, "gait_library": None})  # the hint without one
    # the baselines get the same evaluations: PPO's steps and the library's CMA-ES runs
    for name in ("cma", "random"):
        assert metrics["baselines"][name]["evaluations"] == 256 + 48 == metrics["baselines"][name]["curve"][-1][0]
    # --resume with other library options is refused, naming the file; with the same ones it reuses the file
    with pytest.raises(ValueError, match="gait_library.json holds 3 gaits"):
        train.train(TrainOptions(**{**opts.__dict__, "resume": True, "gait_library": 4, "timesteps": 512}))
    written = (out / LIBRARY_FILE).read_text()
    again = train.train(TrainOptions(**{**opts.__dict__, "resume": True, "timesteps": 512}))
    assert (out / LIBRARY_FILE).read_text() == written and again["learning_curve"][-1][0] >= 384


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"algo": "sac"}, "--algo sac cannot"),
        ({"env_kwargs": {}}, "needs context ranges"),
        ({"library_budget": 0}, "library-budget"),
        ({"gait_library": -1}, "gait-library must be >= 0"),
    ],
)
def test_gait_library_options_fail_clearly_before_anything_is_written(tmp_path, changes, match):
    opts = TrainOptions(out=str(tmp_path / "r"), **{"timesteps": 64, "env_kwargs": TERRAIN, "gait_library": 3, **changes})
    with pytest.raises(ValueError, match=match):
        train.train(opts)
    assert not (tmp_path / "r").exists()


def test_ppo_over_a_library_learns_to_switch_gaits_with_the_terrain():
    """Two gaits, each CMA-ES's at one end of the slope range; where their rewards cross, the learned choice does."""
    from stable_baselines3 import PPO

    from agents.policies import RangeScaler

    kw = {"slope_range": [0.0, 0.2]}
    task = gym.make(ID, **kw).unwrapped.task
    ends = np.array([[0.0, 1.0, 1.0], [0.2, 1.0, 1.0]])
    gaits = np.array([CMAESBaseline(ID, kw, 0, context=c).learn(256).best_action for c in ends], dtype=np.float32)
    lib = GaitLibrary(ends, gaits, task.evaluate(gaits.astype(float), ends).reward, 256, 0)
    probe = np.array([[s, 1.0, 1.0] for s in (0.0, 0.02, 0.18, 0.2)])
    rewards = np.array([task.evaluate(gaits.astype(float), np.tile(c, (2, 1))).reward for c in probe])
    best = rewards.argmax(axis=1)
    assert best.tolist() == [0, 0, 1, 1], "each end's own gait wins there (the premise of the test)"
    venv = LibraryVecEnv(make_sb3_env(ID, 16, 0, kw), lib)
    extractor = {"features_extractor_class": RangeScaler, "features_extractor_kwargs": {"low": [0, 1, 1], "high": [0.2, 1, 1]}}
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=128, gamma=0.0, learning_rate=3e-3, seed=0, policy_kwargs=extractor)
    model.learn(4096)
    chosen = LibraryPolicy(model, lib).choose(probe.astype(np.float32))
    assert chosen.tolist() == best.tolist()
