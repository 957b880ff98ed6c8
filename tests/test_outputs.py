"""Nothing lost: atomic outputs, a failed run leaves nothing, resume only from this run's intact
checkpoints; and outputs a researcher can use: gait.json rebuilds the gait, TensorBoard scalars,
the animation, the zoo's hyperparameter files."""

import errno
import json
import logging
import subprocess
import sys
from pathlib import Path

import pytest

import train
from agents import report
from agents.gait_file import load_gait
from agents.outputs import CheckpointManifest, atomic_path, write_json
from agents.training import TrainOptions

ROOT = Path(__file__).resolve().parents[1]
TINY = dict(timesteps=128, n_envs=4, eval_freq=64, checkpoint_freq=64, progress_bar=False, context_budget=16)


def test_atomic_path_leaves_nothing_when_the_block_fails(tmp_path):
    target = tmp_path / "metrics.json"
    write_json(target, {"old": 1})
    with pytest.raises(OSError):
        with atomic_path(target) as tmp:
            tmp.write_text('{"half": ')
            raise OSError(errno.ENOSPC, "No space left on device")
    assert json.loads(target.read_text()) == {"old": 1} and sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    write_json(target, {"v": float("nan")})
    assert json.loads(target.read_text()) == {"v": None}  # strict JSON


@pytest.mark.parametrize(
    "bad", [{"env_kwargs": {"stroke_lenght": 0.01}}, {"seed": -1}, {"env_kwargs": {"n_steps": 2}}, {"context_budget": -1}]
)
def test_a_run_that_fails_before_training_leaves_nothing(tmp_path, bad, capsys):
    out = tmp_path / "run"
    args = ["--out", str(out), "--algo", "cma", "--timesteps", "32", "--no-progress-bar"]
    for key, value in bad.items():
        args += [f"--{key.replace('_', '-')}", json.dumps(value) if isinstance(value, dict) else str(value)]
    assert train.main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert not out.exists()
    if "stroke_lenght" in str(bad):
        assert "unexpected keyword argument 'stroke_lenght'" in err and "'rest_length'" in err  # the valid ones listed
    assert train.main(["--out", str(out), "--algo", "cma", "--timesteps", "32", "--no-progress-bar"]) == 0


def test_failure_after_training_starts_cleans_up_without_checkpoints(tmp_path, monkeypatch):
    import agents.training as tr

    def boom(*a, **k):
        raise RuntimeError("killed")

    monkeypatch.setattr(tr, "make_sb3_env", boom)
    out = tmp_path / "run"
    with pytest.raises(RuntimeError):
        tr.train(TrainOptions(out=str(out), baselines=False, **TINY))
    assert not out.exists()


def test_full_disk_while_writing_outputs_leaves_no_partial_files(tmp_path, monkeypatch, capsys):
    def full(path, *a, **k):
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(report, "write_report", full)
    out = tmp_path / "run"
    code = train.main(["--out", str(out), "--algo", "cma", "--timesteps", "32", "--no-progress-bar"])
    assert code == 2 and "No space left on device" in capsys.readouterr().err
    names = {p.name for p in out.iterdir()}
    assert not names & {"metrics.json", "report.png", "gait.json", "model.npy"} and not any(n.startswith(".") for n in names)


def test_out_that_is_a_file_gives_a_message(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert train.main(["--out", str(f), "--algo", "cma", "--timesteps", "16"]) == 2
    assert "is a file" in capsys.readouterr().err and f.read_text() == "x"


def test_resume_skips_a_truncated_checkpoint_and_ignores_foreign_zips(tmp_path, caplog):
    out = tmp_path / "r"
    base = dict(TINY, out=str(out), baselines=False, tensorboard=False, animation=False)
    train.train(TrainOptions(**dict(base, timesteps=256)))
    manifest = CheckpointManifest(out / "checkpoints")
    entries = sorted(manifest.entries, key=lambda e: e["timesteps"])
    assert [e["timesteps"] for e in entries] == [64, 128, 192, 256]
    newest = out / "checkpoints" / entries[-1]["file"]
    newest.write_bytes(newest.read_bytes()[:1000])  # killed mid-write
    (out / "checkpoints" / "ppo_999_steps.zip").write_bytes(b"not ours")
    with caplog.at_level(logging.WARNING):
        metrics = train.train(TrainOptions(**dict(base, timesteps=384, resume=True)))
    text = caplog.text
    assert "does not match its hash" in text and "ppo_999_steps.zip" in text
    from stable_baselines3 import PPO

    assert PPO.load(out / "model.zip").num_timesteps >= 384 and metrics["learning_curve"][-1][0] >= 320
    for e in CheckpointManifest(out / "checkpoints").entries:  # every listed checkpoint is intact again
        assert (out / "checkpoints" / e["file"]).stat().st_size > 1000


@pytest.mark.parametrize("env_id", ["crawler_env/DiscreteGait-v0", "crawler_env/ContinuousGait-v0"])
def test_gait_json_rebuilds_the_gait_and_its_velocity(tmp_path, env_id):
    out = tmp_path / "run"
    metrics = train.train(
        TrainOptions(env=env_id, algo="random", out=str(out), env_kwargs={"slope_range": [0.0, 0.05], "n_steps": 64}, **TINY)
    )
    saved = load_gait(out / "gait.json")
    v = metrics["learned"]["guaranteed_velocity"]
    assert saved.guaranteed_velocity == v and saved.limit_cycle().velocity_range[0] == v  # from the arrays alone
    assert saved.task().evaluate(saved.action, saved.context).velocity[0] == pytest.approx(v, abs=1e-12)
    rec = saved.record
    assert 0 <= rec["context"]["slope"] <= 0.05 and rec["gait_space"]["period"] == 0.5
    assert len(rec["schedules"]["t"]) == rec["n_steps"] + 1 == len(rec["sampled"]["z"][0])
    assert len(rec["schedules"]["grips"]) == rec["n_steps"]


def test_tensorboard_scalars_and_animation(tmp_path):
    from PIL import Image
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = tmp_path / "run"
    metrics = train.train(TrainOptions(out=str(out), **dict(TINY, timesteps=256, context_budget=0)))
    assert {"tensorboard", "gait.gif", "checkpoints", "curve.json"} <= set(metrics["files"])
    run = EventAccumulator(str(next((out / "tensorboard").glob("ppo_*")))).Reload()
    assert {"gait/reward", "gait/best_reward", "gait/velocity_mm_s"} <= set(run.Tags()["scalars"])
    summary = EventAccumulator(str(out / "tensorboard" / "summary")).Reload()
    learned = summary.Scalars("result/learned_velocity_mm_s")[-1].value
    assert learned == pytest.approx(1e3 * metrics["learned"]["guaranteed_velocity"], rel=1e-6)
    assert "result/cma_velocity_mm_s" in summary.Tags()["scalars"]
    gif = Image.open(out / "gait.gif")
    assert gif.n_frames == 48 and gif.size == (480, 160)


def test_zoo_files_are_generated_from_the_hyperparameters():
    import yaml

    from agents import zoo
    from agents.hyperparams import HYPERPARAMS

    for algo in ("ppo", "sac", "td3"):
        assert zoo.path(algo).read_text() == zoo.zoo_yaml(algo), "run python -m agents.zoo --write"
        data = yaml.safe_load(zoo.path(algo).read_text())
        assert set(data) == set(HYPERPARAMS)
    assert yaml.safe_load(zoo.path("td3").read_text())["crawler_env/DiscreteGait-v0"]["noise_std"] == 0.2


@pytest.mark.parametrize("algo,env_id", [("ppo", "crawler_env/DiscreteGait-v0"), ("td3", "crawler_env/DiscreteControl-v0")])
def test_rl_zoo3_trains_with_the_shipped_hyperparameters(tmp_path, algo, env_id):
    import importlib.util

    if importlib.util.find_spec("rl_zoo3") is None:  # not importorskip: importing rl_zoo3 patches gymnasium's TimeLimit
        pytest.skip("rl_zoo3 is not installed (pip install -e '.[zoo]')")
    from agents import zoo

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "crawler_env"]
    cmd += ["-conf", str(zoo.path(algo)), "-n", "320", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    run = next((tmp_path / algo).iterdir())
    assert (run / f"{env_id.split('/')[-1]}.zip").exists() or any(run.glob("*.zip"))
    config = (run / env_id.replace("/", "-") / "config.yml").read_text()
    assert "gamma" in config and ("noise_std" in config or "n_epochs" in config)
