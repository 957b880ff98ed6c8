"""A library of gaits optimised at training contexts, and a policy that learns which to use where.

On an env with context ranges, the best gait jumps between families as the terrain changes (on
``slope_range [0, 0.2]`` x ``friction_scale_range [0.7, 1.3]``, one family on flat ground, another
on slopes), and PPO's Gaussian over the gait's coefficients settles on one family per region of
contexts early, seed by seed (benchmarks/RESULTS.md). Here the two jobs are split, as in a library of
motion primitives with a learned selector:

1. ``build_library``: CMA-ES at K training contexts (the nominal one first, then a scrambled Halton
   design over the ranges; never the held-out grid of ``agents.contexts``), each with ``budget``
   evaluations. The nominal context's entry is the context-blind gait of the contextual evaluation
   (the same CMA-ES run when the seed and budget agree).
2. ``LibraryVecEnv``: the env with ``Discrete(K)`` actions, entry k playing gait k, on which PPO
   learns a categorical policy over the library from the context it observes.
3. ``LibraryPolicy``: that model with the library behind it: ``predict`` returns gaits, so every
   evaluation path (the convergence check, the contextual evaluation, the report) treats it as any
   gait policy.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from .baselines import CMAESBaseline, _task
from .outputs import write_json

LIBRARY_FORMAT = "crawler_env.gait_library/1"
"""The ``format`` field of gait_library.json."""


@dataclass(frozen=True)
class GaitLibrary:
    """K gaits, each optimised at one training context.

    Attributes:
        contexts: the training contexts ``[slope, friction_scale, mass_scale]``, shape (K, 3).
        gaits: the best action CMA-ES found at each, shape (K, d), float32 (an env action).
        rewards: each gait's reward at its own context (as the env plays it), shape (K,).
        budget: CMA-ES evaluations per context.
        seed: the seed of the design and of every CMA-ES run.
        seconds: wall time of the build, s.
    """

    contexts: np.ndarray
    gaits: np.ndarray
    rewards: np.ndarray
    budget: int
    seed: int
    seconds: float = 0.0

    def __post_init__(self) -> None:
        k = len(self.gaits)
        if k < 1 or self.gaits.ndim != 2 or self.contexts.shape != (k, 3) or self.rewards.shape != (k,):
            raise ValueError(
                f"a gait library needs K >= 1 gaits (K, d), contexts (K, 3) and rewards (K,), got "
                f"{self.gaits.shape}, {self.contexts.shape}, {self.rewards.shape}"
            )
        if not (np.all(np.isfinite(self.gaits)) and np.all(np.abs(self.gaits) <= 1.0)):
            raise ValueError("a gait library's gaits must be finite actions in [-1, 1]")

    @property
    def size(self) -> int:
        """K, the number of gaits."""
        return len(self.gaits)

    @property
    def evaluations(self) -> int:
        """Gait evaluations spent building the library (K x budget)."""
        return self.size * self.budget

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, as in gait_library.json."""
        return {
            "format": LIBRARY_FORMAT,
            "budget": self.budget,
            "seed": self.seed,
            "seconds": self.seconds,
            "contexts": self.contexts.tolist(),
            "gaits": self.gaits.tolist(),
            "rewards": self.rewards.tolist(),
        }

    def save(self, path: str | Path) -> None:
        """Write the library as JSON, atomically."""
        write_json(Path(path), self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> GaitLibrary:
        """A library written by ``save``."""
        data = json.loads(Path(path).read_text())
        if data.get("format") != LIBRARY_FORMAT:
            raise ValueError(f"{path} is not a gait library ({LIBRARY_FORMAT}), format {data.get('format')!r}")
        return cls(
            np.asarray(data["contexts"], dtype=float),
            np.asarray(data["gaits"], dtype=np.float32),
            np.asarray(data["rewards"], dtype=float),
            int(data["budget"]),
            int(data["seed"]),
            float(data["seconds"]),
        )


def library_contexts(ranges, size: int, seed: int = 0) -> np.ndarray:
    """``size`` training contexts within ``ranges`` (``ContextRanges``): the nominal context first, then a
    scrambled Halton design (seeded) over the axes with a width; shape (size, 3)."""
    if size < 1:
        raise ValueError(f"a gait library needs at least one context, got {size}")
    from scipy.stats import qmc

    r = ranges.array
    wide = np.flatnonzero(r[:, 1] > r[:, 0])
    out = np.tile(ranges.nominal, (size, 1))
    if size > 1 and wide.size:
        u = qmc.Halton(wide.size, seed=seed).random(size - 1)
        out[1:, wide] = r[wide, 0] + u * (r[wide, 1] - r[wide, 0])
    return out


def build_library(env_id: str, env_kwargs: dict | None, size: int, budget: int, seed: int = 0, scorer=None) -> GaitLibrary:
    """CMA-ES (``budget`` evaluations, the env's CMA-ES data) at each of ``library_contexts``.

    Args:
        env_id, env_kwargs: the env (its task's context ranges span the design).
        size: K, gaits in the library.
        budget: evaluations per context.
        seed: of the design and of every CMA-ES run.
        scorer: a population scorer (``agents.distributed.RayPopulationScorer``), or None (this process).
    """
    import time

    from .hyperparams import hyperparams_for

    if budget < 1:
        raise ValueError(f"a gait library needs a CMA-ES budget >= 1 per context, got {budget}")
    task = _task(env_id, env_kwargs)
    if not task.ranges.randomised:
        raise ValueError(f"a gait library needs context ranges with a width; {env_id} with {env_kwargs or {}} has none")
    t0 = time.perf_counter()
    contexts = library_contexts(task.ranges, size, seed)
    kw = hyperparams_for(env_id, "cma")
    runs = [CMAESBaseline(env_id, env_kwargs, seed, context=c, scorer=scorer, **kw).learn(budget) for c in contexts]
    gaits = np.array([b.best_action for b in runs], dtype=np.float32)
    # rescored as the env plays them (float32 actions; CMA-ES scored the float64 ones)
    rewards = task.evaluate(gaits.astype(np.float64), contexts).reward
    return GaitLibrary(contexts, gaits, rewards, int(budget), int(seed), time.perf_counter() - t0)


class LibraryVecEnv(VecEnvWrapper):
    """An SB3 ``VecEnv`` of a gait env with ``Discrete(K)`` actions: action k plays ``library.gaits[k]``."""

    def __init__(self, venv: VecEnv, library: GaitLibrary):
        if venv.action_space.shape != library.gaits.shape[1:]:
            shapes = f"{library.gaits.shape[1:]} and {venv.action_space.shape}"
            raise ValueError(f"the library's gaits and the env's actions differ in shape: {shapes}")
        super().__init__(venv, action_space=gym.spaces.Discrete(library.size))
        self.library = library

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.library.gaits[np.asarray(actions, dtype=np.int64).reshape(-1)])

    def step_wait(self):
        return self.venv.step_wait()

    def reset(self) -> np.ndarray:
        return self.venv.reset()


class LibraryPolicy:
    """A model over ``Discrete(K)`` (trained on ``LibraryVecEnv``) with its library: SB3's ``predict``
    returns the chosen gaits (shape (d,) or (B, d)); ``choose`` the indices."""

    def __init__(self, model, library: GaitLibrary):
        self.model = model
        self.library = library

    def choose(self, observation: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The library index the model picks for each observation."""
        idx, _ = self.model.predict(observation, deterministic=deterministic)
        return np.asarray(idx, dtype=np.int64)

    def predict(self, observation: np.ndarray, state=None, episode_start=None, deterministic: bool = False):
        """SB3's signature: the gait of the chosen entry, for one observation or a batch."""
        idx, state = self.model.predict(observation, state, episode_start, deterministic)
        return self.library.gaits[np.asarray(idx, dtype=np.int64)].copy(), state

    def save(self, path) -> None:
        """The model's zip alone (train.py writes the library beside it, as gait_library.json, before training)."""
        self.model.save(path)
