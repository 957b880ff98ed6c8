"""Training runs: SB3 algorithms or baselines, with checkpoints, resume, evaluation and outputs."""

from __future__ import annotations

import json
import logging
import platform
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import crawler_env

from .baselines import CMAESBaseline, RandomSearchBaseline
from .evaluation import GaitReport, evaluate_gait
from .hyperparams import ALGORITHMS, hyperparams_for
from .vec_env import make_sb3_env

log = logging.getLogger(__name__)
SB3_ALGOS = ("ppo", "sac", "td3")


@dataclass
class TrainOptions:
    """Options of one training run. ``train.py`` parses them from the command line, each field's
    ``metadata["help"]`` is its ``-h`` text (written once, here)."""

    env: str = field(default="crawler_env/DiscreteGait-v0", metadata={"help": "registered env id"})
    algo: str = field(default="ppo", metadata={"help": "algorithm: ppo, sac, td3 (stable-baselines3), cma or random"})
    timesteps: int = field(default=16_384, metadata={"help": "gait evaluations (env steps) to spend"})
    seed: int = field(default=0, metadata={"help": "seed of the env, the algorithm and torch"})
    n_envs: int = field(default=16, metadata={"help": "parallel envs (one batched solve per step with a native vector env)"})
    out: str = field(default="runs/default", metadata={"help": "output folder"})
    resume: bool = field(default=False, metadata={"help": "continue from the last checkpoint in --out"})
    force: bool = field(default=False, metadata={"help": "replace an existing --out (only a previous run of train.py)"})
    eval_freq: int = field(default=2_048, metadata={"help": "evaluate the deterministic gait every this many timesteps"})
    checkpoint_freq: int = field(default=4_096, metadata={"help": "save a checkpoint every this many timesteps"})
    baselines: bool = field(default=True, metadata={"help": "also run CMA-ES and random search with the same budget"})
    progress_bar: bool = field(default=True, metadata={"help": "show a progress bar during training"})
    context_budget: int = field(
        default=512,
        metadata={"help": "CMA-ES evaluations per held-out context (envs with context ranges; 0: no contextual evaluation)"},
    )
    env_kwargs: dict[str, Any] = field(
        default_factory=dict, metadata={"help": "keyword arguments of the env (physics, context ranges, reward mode)"}
    )

    def validate(self) -> None:
        if self.env not in gym.registry:
            ids = sorted(i for i in gym.registry if i.startswith("crawler_env/"))
            raise ValueError(f"unknown env {self.env!r}; choose one of {ids}")
        hyperparams_for(self.env, self.algo)
        if self.timesteps < 1 or self.n_envs < 1 or self.eval_freq < 1 or self.checkpoint_freq < 1:
            raise ValueError("timesteps, n_envs, eval_freq and checkpoint_freq must be positive")


RUN_FILES = frozenset({"model.zip", "model.npy", "metrics.json", "gait.json", "report.png", "curve.json", "checkpoints"})
"""What a run of train.py writes into its folder: the only entries ``--force`` may delete."""


def _check_replaceable(out: Path) -> None:
    """``--force`` replaces only a previous run of train.py: never the working directory, a folder above
    it, the home directory, or a folder holding anything train.py did not write."""
    here, target = Path.cwd().resolve(), out.resolve()
    if target == here or target in here.parents or target == Path.home().resolve() or target == Path(target.anchor):
        raise FileExistsError(f"--force will not replace {target}: it is the working, home or root directory or above it")
    foreign = sorted(p.name for p in out.iterdir() if p.name not in RUN_FILES)
    if foreign:
        raise FileExistsError(f"--force will not replace {out}: it holds files train.py did not write ({', '.join(foreign[:5])})")


def prepare_output(opts: TrainOptions) -> Path:
    """Create ``out``; refuse to overwrite it without ``--resume`` or ``--force`` (nothing is lost)."""
    out = Path(opts.out)
    if not str(opts.out).strip():
        raise ValueError("--out must name a folder")
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file, not a folder")
    if out.exists() and any(out.iterdir()) and not opts.resume:
        if not opts.force:
            raise FileExistsError(f"{out} exists and is not empty: pass --resume to continue or --force to overwrite")
        _check_replaceable(out)
        shutil.rmtree(out)
    if opts.resume and not (out / "checkpoints").exists():
        raise FileNotFoundError(f"--resume: no checkpoints in {out}")
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    return out


class _Curve:
    """SB3 callback recording the deterministic gait's reward against timesteps and wall time."""

    def __init__(self, opts: TrainOptions, start: list | None = None):
        from stable_baselines3.common.callbacks import BaseCallback

        outer = self
        self.points: list[tuple[int, float, float]] = list(start or [])
        self.t0 = time.perf_counter() - (self.points[-1][2] if self.points else 0.0)
        env = gym.make(opts.env, **opts.env_kwargs)

        class Cb(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps - (outer.points[-1][0] if outer.points else 0) >= opts.eval_freq:
                    obs, _ = env.reset(seed=opts.seed)
                    action, _ = self.model.predict(obs, deterministic=True)
                    reward = float(env.step(action)[1])
                    outer.points.append((int(self.num_timesteps), reward, time.perf_counter() - outer.t0))
                return True

        self.callback = Cb()


def _sb3_class(algo: str):
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def train_sb3(opts: TrainOptions, out: Path):
    """Train (or resume) an SB3 model; returns (model, learning curve)."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    # the policy nets are tiny: torch on one thread leaves the cores to the batched gait solves
    # (numba's threads), instead of the two pools fighting over them
    torch.set_num_threads(1)
    cls = _sb3_class(opts.algo)
    venv = make_sb3_env(opts.env, opts.n_envs, opts.seed, opts.env_kwargs)
    ckpts = sorted((out / "checkpoints").glob("*.zip"), key=lambda p: p.stat().st_mtime)
    state = json.loads((out / "curve.json").read_text()) if (out / "curve.json").exists() else []
    if opts.resume and ckpts:
        model = cls.load(ckpts[-1], env=venv, seed=opts.seed)
        log.info("resumed from %s at %d timesteps", ckpts[-1], model.num_timesteps)
    else:
        kwargs = hyperparams_for(opts.env, opts.algo)
        if opts.algo == "td3":
            from stable_baselines3.common.noise import NormalActionNoise

            d = venv.action_space.shape[0]
            kwargs["action_noise"] = NormalActionNoise(np.zeros(d), 0.2 * np.ones(d))
        model = cls("MlpPolicy", venv, seed=opts.seed, verbose=0, **kwargs)
        state = []
    curve = _Curve(opts, state)
    save_every = max(1, opts.checkpoint_freq // opts.n_envs)
    checkpoint = CheckpointCallback(save_every, str(out / "checkpoints"), name_prefix=opts.algo)

    class Save(CheckpointCallback):
        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                (out / "curve.json").write_text(json.dumps(curve.points))
            return True

    remaining = opts.timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            callback=CallbackList([checkpoint, Save(save_every, str(out)), curve.callback]),
            reset_num_timesteps=not opts.resume,
            progress_bar=opts.progress_bar,
        )
    (out / "curve.json").write_text(json.dumps(curve.points))
    model.save(out / "model")
    return model, curve.points


def run_baseline(algo: str, opts: TrainOptions):
    kwargs = hyperparams_for(opts.env, algo)
    cls = CMAESBaseline if algo == "cma" else RandomSearchBaseline
    return cls(opts.env, opts.env_kwargs, opts.seed, **kwargs).learn(opts.timesteps)


def train(opts: TrainOptions) -> dict[str, Any]:
    """Run ``opts`` end to end and write model, metrics.json, gait.json, report.png into ``out``."""
    opts.validate()
    out = prepare_output(opts)
    t0 = time.perf_counter()
    if opts.algo in SB3_ALGOS:
        policy, curve = train_sb3(opts, out)
    else:
        policy = run_baseline(opts.algo, opts)
        curve = policy.curve
        np.save(out / "model.npy", policy.best_action)
    train_seconds = time.perf_counter() - t0
    learned = evaluate_gait(policy, opts.env, opts.env_kwargs, opts.seed)
    baselines: dict[str, Any] = {}
    if opts.baselines and opts.algo in SB3_ALGOS:
        for name in ("cma", "random"):
            tb = time.perf_counter()
            b = run_baseline(name, opts)
            rep = evaluate_gait(b, opts.env, opts.env_kwargs, opts.seed)
            baselines[name] = {
                "guaranteed_velocity": rep.guaranteed_velocity,
                "reward": rep.reward,
                "seconds": time.perf_counter() - tb,
                "curve": b.curve,
            }
    contextual = None
    if gym.make(opts.env, **opts.env_kwargs).unwrapped.task.ranges.randomised and opts.context_budget > 0:
        from .contexts import contextual_evaluation

        contextual = contextual_evaluation(policy, opts.env, opts.env_kwargs, opts.context_budget, seed=opts.seed)
    metrics = _metrics(opts, learned, baselines, curve, train_seconds)
    metrics["contextual"] = contextual.to_dict() if contextual else None
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    (out / "gait.json").write_text(json.dumps(_gait_json(opts, learned), indent=1))
    from .report import write_report

    write_report(out / "report.png", opts, learned, curve, baselines, contextual)
    return metrics


def _metrics(opts: TrainOptions, learned: GaitReport, baselines: dict, curve, seconds: float) -> dict[str, Any]:
    import stable_baselines3
    import torch

    cma = baselines.get("cma", {}).get("guaranteed_velocity")
    return {
        "options": asdict(opts),
        "learned": {
            "guaranteed_velocity": learned.guaranteed_velocity,
            "velocity_range": learned.velocity_range,
            "reward": learned.reward,
            "action": learned.action.tolist(),
        },
        "fraction_of_cma": None if not cma else learned.guaranteed_velocity / cma,
        "hyperparameters": {
            name: _jsonable(hyperparams_for(opts.env, name)) for name in [opts.algo, *(b for b in baselines if b != opts.algo)]
        },
        "baselines": baselines,
        "convergence_check": learned.check.to_dict(),
        "closed_loop_check": learned.closed_loop.to_dict() if learned.closed_loop else None,
        "converges_regardless": learned.converges_regardless,
        "learning_curve": [list(p) for p in curve],
        "timings": {"train_seconds": seconds},
        "versions": {
            "crawler_env": crawler_env.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
    }


def _jsonable(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Resolved keyword arguments as JSON (objects such as action noise by their repr)."""
    return json.loads(json.dumps(kwargs, default=repr))


def _gait_json(opts: TrainOptions, learned: GaitReport) -> dict[str, Any]:
    env = gym.make(opts.env, **opts.env_kwargs).unwrapped
    data: dict[str, Any] = {"env": opts.env, "action": learned.action.tolist()}
    data.update(env.task.space.decode(learned.action, 64).to_dict())
    data["units"] = {"t": "s", "links_m": "m", "xi_m": "m", "stretch": "dx/dxi", "grips": "fraction of full friction"}
    return data


__all__ = ["TrainOptions", "train", "ALGORITHMS"]
