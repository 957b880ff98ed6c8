"""The native vector envs follow Gymnasium's vector API exactly: the same results and info layout as
``SyncVectorEnv`` over single envs in every autoreset mode, Gymnasium's vector wrappers accept them,
info holds fixed-shape values only, and the ``crawler_env:<id>`` form works in a fresh process."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import crawler_env  # noqa: F401
from crawler_env.envs import ENV_IDS

VECTOR_IDS = [i for i in ENV_IDS if gym.spec(i).vector_entry_point is not None]
KW = {"slope_range": (-0.02, 0.05), "friction_scale_range": (0.7, 1.3), "n_steps": 64}


def assert_same_tree(a, b, path="info"):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            assert_same_tree(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert b.dtype == object and a.shape == b.shape, path
        for x, y in zip(a, b):
            assert_same_tree(x, y, path + "[i]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype, (path, a.shape, b.shape, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=path)


@pytest.mark.parametrize("env_id", VECTOR_IDS)
@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_native_vector_env_equals_sync_vector_env(env_id, mode):
    native = gym.make_vec(env_id, 3, autoreset_mode=mode, **KW)
    sync = gym.make_vec(env_id, 3, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **KW)
    assert native.autoreset_mode == native.metadata["autoreset_mode"] == mode
    out_n, out_s = native.reset(seed=5), sync.reset(seed=5)
    assert_same_tree(out_n[0], out_s[0], "obs")
    rng = np.random.default_rng(1)
    for _ in range(4):
        a = rng.uniform(-1, 1, native.action_space.shape)
        step_n, step_s = native.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), step_n, step_s):
            assert_same_tree(x, y, name)
        if mode == AutoresetMode.DISABLED:
            mask = np.array([True, False, True])
            assert_same_tree(native.reset(options={"reset_mask": mask})[0], sync.reset(options={"reset_mask": mask})[0])
            with pytest.raises(RuntimeError, match="reset_mask"):
                native.step(a)  # env 1 finished and was not reset
            assert_same_tree(native.reset(options={"reset_mask": ~mask})[0], sync.reset(options={"reset_mask": ~mask})[0])


def test_same_step_layout_and_sb3_adapter():
    venv = gym.make_vec("crawler_env/DiscreteGait-v0", 4, n_steps=64)
    obs, _ = venv.reset(seed=0)
    _, _, term, _, info = venv.step(np.zeros((4, venv.single_action_space.shape[0])))
    assert term.all() and info["final_obs"].shape == (4,) and info["final_obs"].dtype == object
    np.testing.assert_array_equal(np.stack(info["final_obs"]), obs)
    assert info["final_info"]["velocity"].shape == (4,) and info["final_info"]["_velocity"].all()
    from agents.vec_env import make_sb3_env

    sb3 = make_sb3_env("crawler_env/DiscreteGait-v0", 4, 0, {"n_steps": 64})
    sb3.reset()
    _, _, done, infos = sb3.step(np.zeros((4, venv.single_action_space.shape[0])))
    assert done.all() and infos[0]["velocity"] == info["final_info"]["velocity"][0]
    assert infos[0]["terminal_observation"].shape == (3,)


@pytest.mark.parametrize("env_id", VECTOR_IDS)
def test_gymnasium_vector_wrappers_accept_the_native_env(env_id):
    # NormalizeObservation refuses SAME_STEP; with NEXT_STEP chosen at make_vec it runs
    env = gym.wrappers.vector.NormalizeObservation(gym.make_vec(env_id, 2, autoreset_mode="next_step", **KW))
    env.reset(seed=0)
    obs = env.step(env.action_space.sample())[0]
    assert obs.shape == (2, 3) and np.isfinite(obs).all()
    stats = gym.wrappers.vector.RecordEpisodeStatistics(gym.make_vec(env_id, 2, **KW))
    stats.reset(seed=0)
    info = stats.step(stats.action_space.sample())[4]
    assert info["_episode"].all() and info["episode"]["l"].tolist() == [1, 1]


@pytest.mark.parametrize("env_id", VECTOR_IDS)
def test_vector_render_gives_one_frame_per_env(env_id):
    venv = gym.make_vec(env_id, 2, render_mode="rgb_array", n_steps=64)
    venv.reset(seed=0)
    venv.step(venv.action_space.sample())
    frames = venv.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 and f.ndim == 3 for f in frames)
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec(env_id, 2, render_mode="human")
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec(env_id, 2, autoreset_mode="sometimes")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_holds_fixed_shape_values_only(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    info = env.step(env.action_space.sample())[4]
    assert all(np.ndim(v) == 0 for v in info.values()), {k: type(v) for k, v in info.items()}


def test_decoded_gait_is_a_task_method():
    env = gym.make("crawler_env/DiscreteGait-v0")
    task = env.unwrapped.task
    gait = task.decode(np.zeros(task.dim)).to_dict()
    assert len(gait["t"]) == task.n_steps + 1


FRESH = """
import sys, gymnasium
env = gymnasium.make(sys.argv[1])
assert "crawler_env" in sys.modules
env.reset(seed=0)
print(float(env.step(env.action_space.sample())[1]))
"""


def test_crawler_env_prefix_in_a_fresh_process():
    # a fresh interpreter that never imported crawler_env, as RLlib's remote runners or spawned workers
    run = lambda name: subprocess.run([sys.executable, "-c", FRESH, name], capture_output=True, text=True, timeout=300)  # noqa: E731
    bare = run("crawler_env/DiscreteControl-v0")
    assert bare.returncode != 0 and "NamespaceNotFound" in bare.stderr
    ok = run("crawler_env:crawler_env/DiscreteControl-v0")
    assert ok.returncode == 0, ok.stderr
    assert np.isfinite(float(ok.stdout.split()[-1]))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video_writes_episodes(env_id, tmp_path):
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make(env_id, render_mode="rgb_array", n_steps=64), str(tmp_path), episode_trigger=lambda e: True
    )
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.reset(seed=1)
    env.close()
    assert (tmp_path / "rl-video-episode-0.mp4").stat().st_size > 1000


@pytest.mark.parametrize("mode", ["same_step", "disabled"])
def test_torchrl_wraps_the_native_vector_env(mode):
    pytest.importorskip("torchrl")
    from torchrl.envs import GymWrapper

    env = GymWrapper(gym.make_vec("crawler_env/DiscreteGait-v0", 4, autoreset_mode=mode, n_steps=64))
    td = env.rollout(3, break_when_any_done=False)
    assert tuple(td.batch_size) == (4, 3) and td["next", "done"].all()
    assert tuple(td["next", "reward"].shape) == (4, 3, 1) and bool(td["next", "reward"].isfinite().all())


def test_torchrl_gym_env_with_sub_processes():
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv

    # spawned workers never imported crawler_env: the module:id form (bare ids raise NamespaceNotFound there)
    env = GymEnv("crawler_env:crawler_env/DiscreteControl-v0", num_envs=2)
    td = env.rollout(3)
    assert tuple(td.batch_size) == (2, 3) and bool(td["next", "reward"].isfinite().all())
    env.close()
