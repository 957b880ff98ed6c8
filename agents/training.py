"""Training runs: SB3 algorithms or baselines, with checkpoints, resume, evaluation and outputs."""

from __future__ import annotations

import contextlib
import importlib.util
import inspect
import json
import logging
import platform
import shutil
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import crawler_env
from crawler_env.envs.warmup import warm_up

from .baselines import CMAESBaseline, RandomSearchBaseline, _Baseline
from .contexts import closed_loop_from_rest
from .evaluation import GaitReport, evaluate_gait
from .gait_file import gait_record
from .gait_library import GaitLibrary, LibraryPolicy, LibraryVecEnv, build_library
from .hyperparams import ALGORITHMS, RUN_DEFAULTS, SB3_ALGORITHMS, default_timesteps, hyperparams_for, sb3_kwargs
from .outputs import CheckpointManifest, atomic_path, json_text, write_json
from .vec_env import make_sb3_env

log = logging.getLogger(__name__)
SB3_ALGOS = SB3_ALGORITHMS
JSON_OPTIONS = ("env_kwargs", "hyperparams")
"""``TrainOptions`` fields that are JSON objects on the command line (and swept entry by entry)."""


@dataclass
class TrainOptions:
    """Options of one training run. ``train.py`` parses them from the command line, each field's
    ``metadata["help"]`` is its ``-h`` text (written once, here)."""

    env: str = field(default="crawler_env/DiscreteGait-v0", metadata={"help": "registered env id"})
    algo: str = field(default="ppo", metadata={"help": "algorithm: ppo, sac, td3 (stable-baselines3), cma or random"})
    timesteps: int = field(
        default=0,
        metadata={"help": "gait evaluations (env steps) to spend; 0: the env's default (16384; 65536 on DiscreteControl-v0)"},
    )
    seed: int = field(default=0, metadata={"help": "seed of the env, the algorithm and torch"})
    n_envs: int = field(
        default=RUN_DEFAULTS["n_envs"], metadata={"help": "parallel envs (one batched solve per step with a native vector env)"}
    )
    out: str = field(default="runs/default", metadata={"help": "output folder"})
    resume: bool = field(default=False, metadata={"help": "continue from the last checkpoint in --out"})
    force: bool = field(default=False, metadata={"help": "replace an existing --out (only a previous run of train.py)"})
    eval_freq: int = field(default=2_048, metadata={"help": "evaluate the deterministic gait every this many timesteps"})
    checkpoint_freq: int = field(default=4_096, metadata={"help": "save a checkpoint every this many timesteps"})
    baselines: bool = field(default=True, metadata={"help": "also run CMA-ES and random search with the same budget"})
    progress_bar: bool = field(default=True, metadata={"help": "show a progress bar during training"})
    tensorboard: bool = field(
        default=True,
        metadata={"help": "write TensorBoard logs into --out/tensorboard (when the tensorboard package is installed)"},
    )
    animation: bool = field(default=True, metadata={"help": "write gait.gif, an animation of the learned gait (needs pillow)"})
    gait_library: int = field(
        default=0,
        metadata={
            "help": "PPO picks, per observed context, one of this many gaits CMA-ES optimised at training contexts "
            "(agents/gait_library.py; envs with context ranges); 0: PPO outputs the gait itself"
        },
    )
    library_budget: int = field(default=4_096, metadata={"help": "CMA-ES evaluations per context of --gait-library"})
    context_budget: int = field(
        default=512,
        metadata={"help": "CMA-ES evaluations per held-out context (envs with context ranges; 0: no contextual evaluation)"},
    )
    env_kwargs: dict[str, Any] = field(
        default_factory=dict, metadata={"help": "keyword arguments of the env (physics, context ranges, reward mode)"}
    )
    hyperparams: dict[str, Any] = field(
        default_factory=dict,
        metadata={
            "help": "overrides of --algo's defaults on --env (agents/hyperparams.py), e.g. '{\"ent_coef\": 0.01}'; "
            'policy_kwargs entries update the default\'s (an activation_fn by name, e.g. "nn.ReLU")'
        },
    )

    def validate(self) -> None:
        """Check every option, the env keywords included (by building the env), before anything is written."""
        if self.env not in gym.registry:
            ids = sorted(i for i in gym.registry if i.startswith("crawler_env/"))
            raise ValueError(f"unknown env {self.env!r}; choose one of {ids}")
        hyperparams_for(self.env, self.algo)
        accepted = accepted_hyperparams(self.algo)
        unknown = sorted(set(self.hyperparams) - set(accepted))
        if unknown:
            raise ValueError(f"unknown {self.algo} hyperparameters {unknown}; choose among {sorted(accepted)}")
        if self.algo in SB3_ALGORITHMS:  # schedules, noise and activation names resolve (or raise) before training
            sb3_kwargs(hyperparams_for(self.env, self.algo, self.hyperparams), 1)
        if self.timesteps < 0 or self.n_envs < 1 or self.eval_freq < 1 or self.checkpoint_freq < 1:
            raise ValueError("n_envs, eval_freq and checkpoint_freq must be positive, timesteps >= 0 (0: the env's default)")
        if self.timesteps == 0:  # resolved here, so metrics.json and every baseline see the budget actually spent
            self.timesteps = default_timesteps(self.env)
        if not 0 <= self.seed < 2**31:
            raise ValueError(f"--seed must be in [0, 2**31), got {self.seed}")
        if self.context_budget < 0:
            raise ValueError(f"--context-budget must be >= 0, got {self.context_budget}")
        if self.gait_library < 0 or self.library_budget < 1:
            got = f"{self.gait_library}, {self.library_budget}"
            raise ValueError(f"--gait-library must be >= 0 and --library-budget >= 1, got {got}")
        env = gym.make(self.env, **self.env_kwargs)  # bad env keywords raise here, naming the valid ones
        env.close()
        if self.gait_library:
            if self.algo != "ppo":
                raise ValueError(f"--gait-library trains PPO over a discrete choice of gaits; --algo {self.algo} cannot")
            if not env.unwrapped.task.ranges.randomised:
                raise ValueError(
                    "--gait-library needs context ranges with a width (e.g. --env-kwargs "
                    "'{\"slope_range\": [0, 0.2]}'): with one context there is nothing to choose between"
                )


def parse_options(argv: list[str] | None = None, description: str | None = None, prog: str | None = None) -> TrainOptions:
    """``TrainOptions`` from command-line arguments: one flag per field, its help the field's metadata."""
    import argparse

    parser = argparse.ArgumentParser(prog=prog, description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(TrainOptions):
        flag = "--" + f.name.replace("_", "-")
        doc = f.metadata["help"]
        if f.type in ("bool", bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default, help=doc)
        elif f.name in JSON_OPTIONS:
            parser.add_argument(flag, type=json.loads, default={}, help=doc + " (JSON object)")
        elif f.name == "algo":
            parser.add_argument(flag, choices=ALGORITHMS, default=f.default, help=doc)
        else:
            parser.add_argument(flag, type=type(f.default), default=f.default, help=doc + " (default: %(default)s)")
    ns = parser.parse_args(argv)
    for name in JSON_OPTIONS:
        if not isinstance(getattr(ns, name), dict):
            parser.error(f"--{name.replace('_', '-')} must be a JSON object")
    return TrainOptions(**vars(ns))


METRICS_FORMAT = "crawler_env.metrics/1"
"""The ``format`` field of metrics.json; its schema is docs/outputs.md."""

LIBRARY_FILE = "gait_library.json"
"""A ``--gait-library`` run's library (``agents.gait_library.GaitLibrary``), written before training."""

RUN_FILES = frozenset(
    {
        "model.zip",
        "model.npy",
        "metrics.json",
        "gait.json",
        "report.png",
        "gait.gif",
        "curve.json",
        "checkpoints",
        "tensorboard",
        LIBRARY_FILE,
    }
)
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
    if opts.resume:
        if not (out / "checkpoints").is_dir() and opts.algo in SB3_ALGOS:
            raise FileNotFoundError(f"--resume: no checkpoints in {out}")
        return out
    if out.exists() and any(out.iterdir()):
        if not opts.force:
            raise FileExistsError(f"{out} exists and is not empty: pass --resume to continue or --force to overwrite")
        _check_replaceable(out)
        shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise OSError(f"cannot write into --out {out}: {err.strerror or err}") from None
    return out


def _discard_if_untrained(out: Path, existed: bool) -> None:
    """After a failure before the first checkpoint, remove what this run created, so the rerun is not refused."""
    if (out / "checkpoints").is_dir() and any((out / "checkpoints").glob("*.zip")):
        return  # something to resume from
    for name in RUN_FILES:
        target = out / name
        if target.is_dir():
            shutil.rmtree(target, ignore_errors=True)
        elif target.exists():
            target.unlink()
    if not existed and out.is_dir() and not any(out.iterdir()):
        out.rmdir()


class _Curve:
    """SB3 callback recording the deterministic gait's reward against timesteps and wall time."""

    def __init__(self, opts: TrainOptions, start: list | None = None, library=None):
        from stable_baselines3.common.callbacks import BaseCallback

        self.base = BaseCallback
        outer = self
        self.points: list[tuple[int, float, float]] = list(start or [])
        self.t0 = time.perf_counter() - (self.points[-1][2] if self.points else 0.0)
        env = gym.make(opts.env, **opts.env_kwargs)
        closed_loop = env.observation_space.shape[0] != 3  # DiscreteControl-v0 also observes the velocity

        class Cb(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps - (outer.points[-1][0] if outer.points else 0) >= opts.eval_freq:
                    obs, _ = env.reset(seed=opts.seed)
                    policy = self.model if library is None else LibraryPolicy(self.model, library)
                    if closed_loop:  # the policy's regime from rest, scored as a fixed gait is (per period)
                        reward, velocity = closed_loop_from_rest(policy, env.unwrapped.task, env.unwrapped.context)
                    else:
                        action, _ = policy.predict(obs, deterministic=True)
                        _, r, _, _, info = env.step(action)
                        reward, velocity = float(r), float(info["velocity"])
                    outer.points.append((int(self.num_timesteps), reward, time.perf_counter() - outer.t0))
                    # SB3's own logger: TensorBoard shows these beside the algorithm's losses
                    self.logger.record("gait/reward", reward)
                    self.logger.record("gait/best_reward", max(p[1] for p in outer.points))
                    self.logger.record("gait/velocity_mm_s", 1e3 * velocity)
                return True

        self.callback = Cb()


def algorithm_class(algo: str) -> type:
    """The class that runs ``algo``: stable-baselines3's, or the baseline's."""
    if algo not in SB3_ALGOS:
        return CMAESBaseline if algo == "cma" else RandomSearchBaseline
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def accepted_hyperparams(algo: str) -> tuple[str, ...]:
    """The names ``algo``'s hyperparameters may have: its class's keywords (SB3's constructor's, or the
    baseline's own fields) but those ``train.py`` sets itself, and for SAC and TD3 the zoo's
    ``noise_type``/``noise_std``."""
    cls = algorithm_class(algo)
    if algo not in SB3_ALGOS:
        shared = {f.name for f in fields(_Baseline)}
        return tuple(f.name for f in fields(cls) if f.name not in shared)
    own = {"self", "policy", "env", "seed", "verbose", "tensorboard_log", "device", "_init_setup_model"}
    names = tuple(n for n in inspect.signature(cls.__init__).parameters if n not in own)
    return names if algo == "ppo" else (*names, "noise_type", "noise_std")


def _load_checkpoint(cls, manifest: CheckpointManifest, venv, seed: int):
    """The newest listed checkpoint that loads (a truncated one is skipped with a warning), or None."""
    for path in manifest.newest_first():
        try:
            model = cls.load(path, env=venv, seed=seed)
        except Exception as err:  # noqa: BLE001  a damaged zip fails in many ways (zipfile, pickle, torch)
            log.warning("cannot load checkpoint %s (%s); trying an older one", path, err)
            continue
        log.info("resumed from %s at %d timesteps", path, model.num_timesteps)
        return model
    return None


def _tensorboard_dir(opts: TrainOptions, out: Path) -> Path | None:
    if not opts.tensorboard:
        return None
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        log.warning("tensorboard is not installed: no TensorBoard logs (pip install tensorboard)")
        return None
    return out / "tensorboard"


def _with_observation_scaling(opts: TrainOptions, kwargs: dict[str, Any]) -> dict[str, Any]:
    """Where the observations vary (context ranges, the closed loop's velocity), the policy reads them
    scaled by their ranges (``agents.policies.RangeScaler``), unless the hyperparameters name an extractor."""
    from .policies import RangeScaler, observation_ranges

    env = gym.make(opts.env, **opts.env_kwargs)
    pk = dict(kwargs.get("policy_kwargs", {}))
    varies = env.unwrapped.task.ranges.randomised or env.observation_space.shape[0] > 3
    if varies and "features_extractor_class" not in pk:
        low, high = observation_ranges(env)
        pk.update(features_extractor_class=RangeScaler, features_extractor_kwargs={"low": low, "high": high})
        kwargs = {**kwargs, "policy_kwargs": pk}
    return kwargs


def train_sb3(opts: TrainOptions, out: Path):
    """Train (or resume) an SB3 model; returns (model, learning curve)."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    # the policy nets are tiny: torch on one thread leaves the cores to the batched gait solves
    # (numba's threads), instead of the two pools fighting over them
    torch.set_num_threads(1)
    cls = algorithm_class(opts.algo)
    venv = make_sb3_env(opts.env, opts.n_envs, opts.seed, opts.env_kwargs)
    library = _library(opts, out) if opts.gait_library else None
    if library is not None:
        venv = LibraryVecEnv(venv, library)
    manifest = CheckpointManifest(out / "checkpoints")
    state = json.loads((out / "curve.json").read_text()) if opts.resume and (out / "curve.json").exists() else []
    model = _load_checkpoint(cls, manifest, venv, opts.seed) if opts.resume else None
    if opts.resume and model is None:
        raise FileNotFoundError(f"--resume: no loadable checkpoint listed in {manifest.path}")
    tb = _tensorboard_dir(opts, out)
    if model is None:
        n_actions = venv.action_space.shape[0] if venv.action_space.shape else 1  # Discrete (a library): no action noise
        kwargs = _with_observation_scaling(opts, sb3_kwargs(_hyperparams(opts, opts.algo), n_actions))
        model = cls("MlpPolicy", venv, seed=opts.seed, verbose=0, tensorboard_log=str(tb) if tb else None, **kwargs)
        state = []
    elif tb:
        model.tensorboard_log = str(tb)
    curve = _Curve(opts, state, library)
    save_every = max(1, opts.checkpoint_freq // opts.n_envs)

    class Checkpoint(curve.base):
        """Every ``save_every`` vector steps: a checkpoint (atomic, listed in the manifest) and the curve so far."""

        def _on_step(self) -> bool:
            if self.n_calls % save_every == 0:
                manifest.save(self.model.save, self.num_timesteps, opts.algo)
                write_json(out / "curve.json", curve.points, indent=None)
            return True

    remaining = opts.timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            callback=CallbackList([Checkpoint(), curve.callback]),
            reset_num_timesteps=not opts.resume,
            progress_bar=opts.progress_bar,
            tb_log_name=opts.algo,
        )
    write_json(out / "curve.json", curve.points, indent=None)
    return (model if library is None else LibraryPolicy(model, library)), curve.points


def _library(opts: TrainOptions, out: Path):
    """The run's gait library: built and written to ``out`` (before any training step), or on ``--resume``
    the one written there, which must be of these options."""
    path = out / LIBRARY_FILE
    if opts.resume and path.exists():
        library = GaitLibrary.load(path)
        if (library.size, library.budget, library.seed) != (opts.gait_library, opts.library_budget, opts.seed):
            raise ValueError(
                f"--resume: {path} holds {library.size} gaits of {library.budget} evaluations at seed {library.seed}, "
                f"not --gait-library {opts.gait_library} --library-budget {opts.library_budget} --seed {opts.seed}"
            )
        return library
    library = build_library(opts.env, opts.env_kwargs, opts.gait_library, opts.library_budget, opts.seed)
    library.save(path)
    log.info("gait library: %d gaits of %d CMA-ES evaluations each in %.1f s", library.size, library.budget, library.seconds)
    return library


def _hyperparams(opts: TrainOptions, algo: str) -> dict[str, Any]:
    """``algo``'s hyperparameters in this run: the env's defaults, with ``--hyperparams`` when ``algo`` is ``--algo``."""
    return hyperparams_for(opts.env, algo, opts.hyperparams if algo == opts.algo else None)


def run_baseline(algo: str, opts: TrainOptions, evaluations: int | None = None):
    """Baseline ``algo`` on the run's env with ``evaluations`` gait evaluations (default ``opts.timesteps``)."""
    kwargs = _hyperparams(opts, algo)
    cls = algorithm_class(algo)
    return cls(opts.env, opts.env_kwargs, opts.seed, **kwargs).learn(opts.timesteps if evaluations is None else evaluations)


def train(opts: TrainOptions) -> dict[str, Any]:
    """Run ``opts`` end to end and write model, metrics.json, gait.json, report.png (and gait.gif,
    TensorBoard logs) into ``out``. Options are checked before anything is written; a run that fails
    before its first checkpoint leaves nothing behind; every file is written atomically."""
    opts.validate()
    # a training run's thousands of gait evaluations dwarf the compilation: the Python tier's budget
    # would only delay it (measured: +8 s on the default run from an empty cache)
    crawler_env.set_interpret_seconds(0.0)
    existed = Path(opts.out).exists()
    out = prepare_output(opts)
    try:
        t0 = time.perf_counter()
        warm_up(opts.env, opts.env_kwargs)  # a cold cache: the kernels compile in two processes at once
        warm_up_seconds = time.perf_counter() - t0
        t0 = time.perf_counter()
        if opts.algo in SB3_ALGOS:
            policy, curve = train_sb3(opts, out)
        else:
            policy = run_baseline(opts.algo, opts)
            curve = policy.curve
        train_seconds = time.perf_counter() - t0
    except BaseException:
        if not opts.resume:
            _discard_if_untrained(out, existed)
        raise
    learned = evaluate_gait(policy, opts.env, opts.env_kwargs, opts.seed)
    library = policy.library if isinstance(policy, LibraryPolicy) else None
    baselines: dict[str, Any] = {}
    if opts.baselines and opts.algo in SB3_ALGOS:
        # equal evaluations: a library's CMA-ES runs count with PPO's steps
        evaluations = opts.timesteps + (library.evaluations if library is not None else 0)
        for name in ("cma", "random"):
            tb = time.perf_counter()
            b = run_baseline(name, opts, evaluations)
            rep = evaluate_gait(b, opts.env, opts.env_kwargs, opts.seed)
            baselines[name] = {
                "guaranteed_velocity": rep.guaranteed_velocity,
                "reward": rep.reward,
                "evaluations": evaluations,
                "seconds": time.perf_counter() - tb,
                "curve": b.curve,
            }
    env = gym.make(opts.env, **opts.env_kwargs).unwrapped
    env.reset(seed=opts.seed)  # the context the learned gait is reported and drawn in
    contextual = None
    if env.task.ranges.randomised and opts.context_budget > 0:
        from .contexts import contextual_evaluation

        contextual = contextual_evaluation(policy, opts.env, opts.env_kwargs, opts.context_budget, seed=opts.seed)
    metrics = _metrics(opts, learned, baselines, curve, train_seconds, env.task.space.velocity_unit, warm_up_seconds)
    metrics["contextual"] = contextual.to_dict() if contextual else None
    metrics["gait_library"] = None if library is None else {**library.to_dict(), "evaluations": library.evaluations}
    _write_outputs(out, opts, env, policy, learned, curve, baselines, contextual, metrics)
    return metrics


def _write_outputs(out: Path, opts, env, policy, learned: GaitReport, curve, baselines, contextual, metrics) -> None:
    """All of a run's files, each to a temporary file first: none is renamed into place unless all were
    written (a full disk leaves the previous state, not a metrics.json without its report)."""
    from .animation import write_gait_gif
    from .report import write_report

    files = ["metrics.json", "gait.json", "report.png", "model.zip" if opts.algo in SB3_ALGOS else "model.npy"]
    files += ["gait.gif"] if opts.animation and importlib.util.find_spec("PIL") else []
    logs = ["tensorboard"] if _tensorboard_dir(opts, out) is not None else []  # written last, by _log_summary
    kept = [f for f in ("curve.json", "checkpoints", "tensorboard", LIBRARY_FILE) if (out / f).exists()]
    metrics["files"] = sorted(set(files + logs + kept))
    with contextlib.ExitStack() as stack:
        tmp = {name: stack.enter_context(atomic_path(out / name)) for name in files}
        if opts.algo in SB3_ALGOS:
            policy.save(tmp["model.zip"])
        else:
            np.save(tmp["model.npy"], policy.best_action)
        tmp["gait.json"].write_text(json.dumps(_gait_json(opts, learned, env), indent=1))
        write_report(tmp["report.png"], opts, learned, curve, baselines, contextual)
        if "gait.gif" in tmp:
            sampled = env.task.sample(learned.action, env.context)
            write_gait_gif(tmp["gait.gif"], sampled, learned.check.alpha, opts.env.split("/")[-1])
        tmp["metrics.json"].write_text(json_text(metrics))
    _log_summary(opts, out, metrics)


def _log_summary(opts: TrainOptions, out: Path, metrics: dict[str, Any]) -> None:
    """The run's result as TensorBoard scalars (SB3's logger): the learned gait against the baselines, the verdict."""
    tb = _tensorboard_dir(opts, out)
    if tb is None:
        return
    from stable_baselines3.common.logger import configure

    logger = configure(str(tb / "summary"), ["tensorboard"])
    logger.record("result/learned_velocity_mm_s", 1e3 * metrics["learned"]["guaranteed_velocity"])
    for name, b in metrics["baselines"].items():
        logger.record(f"result/{name}_velocity_mm_s", 1e3 * b["guaranteed_velocity"])
        for evals, best, _ in b["curve"]:  # the baselines' curves beside the algorithm's gait/best_reward
            logger.record(f"baseline/{name}_best_reward", best)
            logger.dump(int(evals))
    if metrics["fraction_of_cma"] is not None:
        logger.record("result/fraction_of_cma", metrics["fraction_of_cma"])
    logger.record("result/converges_regardless", int(bool(metrics["converges_regardless"])))
    logger.dump(int(opts.timesteps))
    logger.close()


def _metrics(
    opts: TrainOptions, learned: GaitReport, baselines: dict, curve, seconds: float, unit: float, warm_up_seconds: float = 0.0
) -> dict[str, Any]:
    import stable_baselines3
    import torch

    cma = baselines.get("cma", {}).get("guaranteed_velocity")
    if cma is not None and not cma > 0.0:  # a fraction of a gait that does not advance says nothing (and flips sign)
        cma = None
    return {
        "format": METRICS_FORMAT,
        "units": {
            "velocities": "m/s (guaranteed_velocity, velocity_range, alpha, beta, v0, limit, average_velocity, velocities)",
            "rewards": "dimensionless: velocity / velocity_unit minus the weighted actuation cost",
            "velocity_unit": unit,
            "times": "s (seconds, timings, the learning curves' third column)",
            "evaluations": "gait evaluations = env steps (the learning curves' first column)",
        },
        "options": _jsonable(asdict(opts)),  # a Python-API value (an activation class) by its repr
        "learned": {
            "guaranteed_velocity": learned.guaranteed_velocity,
            "velocity_range": learned.velocity_range,
            "reward": learned.reward,
            "action": learned.action.tolist(),
        },
        "fraction_of_cma": None if not cma else learned.guaranteed_velocity / cma,
        # the closed loop's slowest regime against CMA-ES's best fixed gait (the closed-loop target)
        "closed_loop_fraction_of_cma": (
            None if not cma or learned.closed_loop is None else float(np.nanmin(learned.closed_loop.average_velocity)) / cma
        ),
        "hyperparameters": {
            name: _jsonable(_hyperparams(opts, name)) for name in [opts.algo, *(b for b in baselines if b != opts.algo)]
        },
        "baselines": baselines,
        "convergence_check": learned.check.to_dict(),
        "closed_loop_check": learned.closed_loop.to_dict() if learned.closed_loop else None,
        "converges_regardless": learned.converges_regardless,
        "learning_curve": [list(p) for p in curve],
        "timings": {"train_seconds": seconds, "warm_up_seconds": warm_up_seconds},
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


def _gait_json(opts: TrainOptions, learned: GaitReport, env) -> dict[str, Any]:
    return gait_record(opts.env, opts.env_kwargs, env.task, learned.action, env.context, learned.velocity_range)


__all__ = ["TrainOptions", "train", "parse_options", "ALGORITHMS"]
