"""Agents: tiny-budget smoke tests per algorithm, train.py end to end, resume, the convergence check."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import train
from agents import convergence_check
from agents.training import TrainOptions
from crawler_env import examples as ex

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "cma", "random"])
def test_training_smoke_per_algorithm(algo, tmp_path):
    opts = TrainOptions(
        algo=algo,
        timesteps=256,
        n_envs=4,
        out=str(tmp_path / algo),
        eval_freq=128,
        checkpoint_freq=128,
        baselines=False,
        progress_bar=False,
    )
    metrics = train.train(opts)
    assert np.isfinite(metrics["learned"]["guaranteed_velocity"])
    assert metrics["convergence_check"]["agrees"]
    for name in ("metrics.json", "gait.json", "report.png"):
        assert (tmp_path / algo / name).stat().st_size > 0


@pytest.mark.parametrize("env_id", ["crawler_env/ContinuousGait-v0", "crawler_env/DiscreteControl-v0"])
def test_training_on_every_other_env_writes_every_output_with_baselines_and_checks(env_id, tmp_path):
    out = tmp_path / "run"
    opts = TrainOptions(
        env=env_id,
        timesteps=128,
        n_envs=4,
        out=str(out),
        eval_freq=64,
        checkpoint_freq=64,
        progress_bar=False,
        env_kwargs={"n_steps": 64},
    )
    metrics = train.train(opts)
    for name in ("model.zip", "metrics.json", "gait.json", "report.png"):
        assert (out / name).stat().st_size > 0
    assert set(metrics["baselines"]) == {"cma", "random"} and metrics["fraction_of_cma"] is not None
    assert set(metrics["hyperparameters"]) == {"ppo", "cma", "random"}
    assert metrics["convergence_check"]["agrees"]
    closed = metrics["closed_loop_check"]
    if env_id.endswith("DiscreteControl-v0"):
        assert closed["verdict"] and len(closed["v0"]) == 21 and metrics["converges_regardless"] == closed["converges_regardless"]
    else:
        assert closed is None


def test_train_py_end_to_end_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "train.py"),
        "--timesteps",
        "256",
        "--n-envs",
        "4",
        "--out",
        str(out),
        "--eval-freq",
        "128",
        "--checkpoint-freq",
        "128",
        "--no-progress-bar",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "fraction of CMA-ES" in done.stdout
    for name in ("model.zip", "metrics.json", "gait.json", "report.png"):
        assert (out / name).exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["baselines"]) == {"cma", "random"}
    again = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert again.returncode == 2 and "--resume" in again.stderr


def test_clear_errors_for_unknown_choices(capsys):
    assert train.main(["--env", "crawler_env/Nope-v0"]) == 2
    assert "choose one of" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.parse_args(["--algo", "dqn"])


def test_hyperparams_override_reaches_the_model_and_metrics_and_bad_keys_fail_first(tmp_path, capsys):
    out = tmp_path / "h"
    opts = train.parse_args(
        ["--timesteps", "128", "--n-envs", "4", "--no-baselines", "--no-progress-bar", "--no-animation", "--out", str(out)]
        + ["--context-budget", "0", "--hyperparams", '{"ent_coef": 0.02, "policy_kwargs": {"net_arch": [16]}}']
    )
    metrics = train.train(opts)
    ppo = metrics["hyperparameters"]["ppo"]
    assert ppo["ent_coef"] == 0.02 and ppo["policy_kwargs"] == {"net_arch": [16], "log_std_init": -0.5}
    assert metrics["options"]["hyperparams"]["ent_coef"] == 0.02
    from stable_baselines3 import PPO

    model = PPO.load(out / "model.zip")
    assert model.ent_coef == 0.02 and model.policy.mlp_extractor.policy_net[0].out_features == 16
    bad = tmp_path / "bad"
    assert train.main(["--hyperparams", '{"ent_coeff": 0.1}', "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "unknown ppo hyperparameters ['ent_coeff']" in err and "ent_coef" in err
    assert not bad.exists()
    with pytest.raises(SystemExit):
        train.parse_args(["--hyperparams", "[1]"])


@pytest.mark.parametrize("activation", ["nn.ReLU", "torch-class"])
def test_an_activation_by_name_or_by_class_reaches_the_policy_and_metrics_json(tmp_path, capsys, activation):
    # the zoo's "nn.ReLU" from the command line, a torch class through the Python API: both train and write
    import torch

    out = tmp_path / "act"
    value = torch.nn.ReLU if activation == "torch-class" else activation
    opts = TrainOptions(
        timesteps=64, n_envs=2, baselines=False, progress_bar=False, animation=False, out=str(out), context_budget=0,
        hyperparams={"batch_size": 64, "policy_kwargs": {"activation_fn": value}},
    )  # fmt: skip
    metrics = train.train(opts)
    from stable_baselines3 import PPO

    assert PPO.load(out / "model.zip").policy.activation_fn is torch.nn.ReLU
    recorded = json.loads((out / "metrics.json").read_text())["hyperparameters"]["ppo"]["policy_kwargs"]["activation_fn"]
    assert "ReLU" in recorded and metrics["options"]["hyperparams"]["policy_kwargs"]["activation_fn"] == recorded
    bad = tmp_path / "bad"
    assert train.main(["--hyperparams", '{"policy_kwargs": {"activation_fn": "relu6"}}', "--out", str(bad)]) == 2
    assert "activation_fn 'relu6': choose one of" in capsys.readouterr().err and not bad.exists()


def test_hyperparams_overrides_only_reach_the_algorithm_run():
    from agents.training import _hyperparams

    opts = TrainOptions(hyperparams={"ent_coef": 0.5})
    assert _hyperparams(opts, "ppo")["ent_coef"] == 0.5 and _hyperparams(TrainOptions(), "ppo")["ent_coef"] == 0.0
    assert _hyperparams(opts, "cma") == {"sigma0": 0.5, "popsize": 16}


def test_sweep_keys_reach_env_kwargs_and_hyperparams(tmp_path):
    from agents.sweep import trial_options

    base = {"hyperparams": {"n_epochs": 5}, "env_kwargs": {"slope_range": [0, 0.1]}}
    opts = trial_options(base, {"hyperparams.ent_coef": 0.01, "env_kwargs.mass_scale_range": [1, 1.2], "seed": 3}, tmp_path)
    assert opts.hyperparams == {"n_epochs": 5, "ent_coef": 0.01} and base["hyperparams"] == {"n_epochs": 5}
    assert opts.env_kwargs == {"slope_range": [0, 0.1], "mass_scale_range": [1, 1.2]} and opts.seed == 3
    assert Path(opts.out).name == "mass_scale_range=_1,1.2_,ent_coef=0.01,seed=3"


def test_resume_continues_from_checkpoint(tmp_path):
    out = tmp_path / "r"
    base = dict(algo="ppo", n_envs=4, out=str(out), eval_freq=128, checkpoint_freq=128, baselines=False, progress_bar=False)
    train.train(TrainOptions(timesteps=256, **base))
    first = json.loads((out / "metrics.json").read_text())["learning_curve"]
    metrics = train.train(TrainOptions(timesteps=512, resume=True, **base))
    curve = metrics["learning_curve"]
    assert curve[: len(first)] == first and curve[-1][0] >= 512 - 128
    from stable_baselines3 import PPO

    assert PPO.load(out / "model").num_timesteps >= 512


def test_convergence_check_on_ex_dry_says_not_unique():
    chk = convergence_check(ex.ex_dry().sample(256))
    assert not chk.unique and chk.agrees and not chk.converges_regardless
    assert (chk.alpha, chk.beta) == pytest.approx((-1.0, 1.0), abs=1e-9)
    inside = (chk.v0 > -1) & (chk.v0 < 1)
    np.testing.assert_allclose(chk.limit[inside], chk.v0[inside], atol=1e-12)
    assert chk.verdict.startswith("depends on the initial state")


def test_convergence_check_is_undecided_where_orbits_do_not_settle():
    """A map contracting by ~1e-7 per period (dry friction, period 1e-4): orbits from beyond the attractor need
    millions of periods, so the check must not claim the gait depends on the initial state."""
    from crawler_env.gaits import DiscreteGaitSpace

    chk = convergence_check(DiscreteGaitSpace(period=1e-4).sample(np.ones((1, 17)), n_steps=256))
    assert not chk.converges_regardless
    assert chk.verdict.startswith("undecided")


def test_convergence_check_on_th_dmonot_reg_gait_is_unique():
    chk = convergence_check(ex.default_crawler().sample(256))
    assert chk.unique and chk.agrees and chk.converges_regardless
    assert chk.verdict == "one cycle from every state"
    assert chk.finite_time.any()


def test_force_replaces_only_a_previous_run(tmp_path, monkeypatch):
    from agents.training import prepare_output

    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("mine")
    for out in ("", ".", str(tmp_path), str(tmp_path.parent)):
        with pytest.raises((ValueError, FileExistsError)):
            prepare_output(TrainOptions(out=out, force=True))
    assert (tmp_path / "keep.txt").read_text() == "mine"
    foreign = tmp_path / "notes"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("x")
    with pytest.raises(FileExistsError, match="did not write"):
        prepare_output(TrainOptions(out=str(foreign), force=True))
    assert (foreign / "thesis.tex").exists()
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "metrics.json").write_text("{}")
    assert prepare_output(TrainOptions(out=str(run), force=True)) == run
    assert not (run / "metrics.json").exists() and run.is_dir() and not any(run.iterdir())
    with pytest.raises(FileExistsError, match="is a file"):
        prepare_output(TrainOptions(out=str(tmp_path / "keep.txt"), force=True))


def test_zoo_style_linear_schedules_become_sb3_schedules():
    # "lin_<value>" is rl-zoo3's spelling; train.py must read the same data the same way
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.hyperparams import hyperparams_for, sb3_kwargs

    kw = sb3_kwargs({"learning_rate": "lin_3e-3", "clip_range": 0.2}, 4)
    assert [kw["learning_rate"](p) for p in (1.0, 0.5, 0.0)] == pytest.approx([3e-3, 1.5e-3, 0.0])
    assert kw["clip_range"] == 0.2
    for bad in ("cos_1e-3", "lin_x", "lin"):
        with pytest.raises(ValueError, match="lin_<number>"):
            sb3_kwargs({"learning_rate": bad}, 4)
    env = gym.make("crawler_env/DiscreteControl-v0")
    hp = hyperparams_for("crawler_env/DiscreteControl-v0", "ppo")
    model = PPO("MlpPolicy", env, **sb3_kwargs(hp, env.action_space.shape[0]))
    assert model.lr_schedule(1.0) == pytest.approx(3e-3) and model.lr_schedule(0.0) == 0.0


@pytest.mark.parametrize(("cma", "fraction"), [(0.02, 0.5), (0.0, None), (-0.007, None), (None, None)])
def test_fraction_of_cma_is_given_only_against_a_gait_that_advances(cma, fraction):
    """On a drawn steep context CMA-ES's gait of the nominal one may slide back: a fraction of it is no figure."""
    from types import SimpleNamespace

    from agents.training import _metrics

    check = SimpleNamespace(to_dict=dict, converges_regardless=True)
    learned = SimpleNamespace(
        guaranteed_velocity=0.01, velocity_range=(0.01, 0.01), reward=1.0, action=np.zeros(3), check=check, closed_loop=None
    )
    learned.converges_regardless = True
    metrics = _metrics(TrainOptions(), learned, {} if cma is None else {"cma": {"guaranteed_velocity": cma}}, [], 1.0, 0.02)
    assert metrics["fraction_of_cma"] == (None if fraction is None else pytest.approx(fraction))
