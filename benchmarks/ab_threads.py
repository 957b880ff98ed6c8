"""The thread pool of another revision (``crawler_env/_threads.py``) against this one's, in one process.

Loads ``git show REV:crawler_env/_threads.py`` as a second module, points the layers that hand work to
threads (``gaits``, ``_kernels``, ``models``, ``tasks``) at one pool or the other, and alternates, in rounds
(``timing.interleaved``), the small batches where waking a worker costs as much as the work: a CMA-ES run
(one generation of 16 gaits per solve) and a 16-env native vector env, plus one large batch
(``GaitTask.solve`` of 2048 gaits) where both should tie; this tree's pool on one thread too ("one").
Wall time (the threads run in parallel): median and range of the per-round ratios; every call's results
must match bit for bit.

    python benchmarks/ab_threads.py [--old HEAD] [--rounds 7] [--evals 4096] [--steps 100]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import gymnasium as gym
import numba
import numpy as np
import timing  # benchmarks/timing.py (on sys.path)

from crawler_env import _kernels, _threads, gaits, models, tasks

SITES = {gaits: ("run_blocks",), _kernels: ("run_blocks",), models: ("run_blocks",), tasks: ("run_tasks", "task_rows")}


def use(pool) -> None:
    for layer, names in SITES.items():
        for name in names:
            setattr(layer, name, getattr(pool, name))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default="HEAD", help="the revision to compare against")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--evals", type=int, default=4096, help="CMA-ES gait evaluations per call")
    parser.add_argument("--steps", type=int, default=100, help="vector-env steps per call (16 envs)")
    args = parser.parse_args()
    from agents.baselines import CMAESBaseline

    old = timing.module_at(args.old, "_threads")
    task = gym.make("crawler_env/DiscreteGait-v0").unwrapped.task
    big = np.random.default_rng(1).uniform(-1, 1, (2048, task.space.dim))
    envs = gym.make_vec("crawler_env/DiscreteGait-v0", num_envs=16, vectorization_mode="vector_entry_point")
    actions = np.random.default_rng(2).uniform(-1, 1, (args.steps, 16, task.space.dim))
    outputs: dict[str, list] = {}

    def cma() -> np.ndarray:
        return np.array([r for _, r, _ in CMAESBaseline("crawler_env/DiscreteGait-v0", seed=0).learn(args.evals).curve])

    def vec() -> np.ndarray:
        envs.reset(seed=0)
        return np.concatenate([envs.step(a)[1] for a in actions])

    def solve() -> np.ndarray:
        return task.solve(big).average_velocity

    threads = numba.get_num_threads()

    def call(pool, f, one_thread=False):
        def run():
            use(pool)
            numba.set_num_threads(1 if one_thread else threads)
            try:
                outputs.setdefault(f.__name__, []).append(np.asarray(f()))
            finally:
                numba.set_num_threads(threads)

        return run

    print(f"{threads} threads; old = {args.old}; {args.rounds} rounds (first call of each warms up)")
    for f in (cma, vec, solve):
        fs = {"new": call(_threads, f), "old": call(old, f), "one": call(_threads, f, one_thread=True)}
        for run in fs.values():
            run()
        times = timing.interleaved(fs, args.rounds, time.perf_counter)
        if not all(np.array_equal(a, outputs[f.__name__][0]) for a in outputs[f.__name__]):
            raise SystemExit(f"{f.__name__}: the pools (or thread counts) gave different results")
        best = ", ".join(f"{name} {min(t):.3f} s" for name, t in times.items())
        print(
            f"{f.__name__:6s} wall best: {best}; new / old {timing.round_ratios(times, 'new', 'old')}; "
            f"new / one thread {timing.round_ratios(times, 'new', 'one')}; identical results"
        )
    use(_threads)


if __name__ == "__main__":
    main()
