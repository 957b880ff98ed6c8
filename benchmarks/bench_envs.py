"""Env steps per second of DiscreteGait-v0: single env, native vector env (64), and 64 single
envs stepped one after another (the baseline), in the same run.

    python benchmarks/bench_envs.py [--steps 20]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import crawler_env  # noqa: F401  registers the ids


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args()
    n = 64
    rng = np.random.default_rng(0)
    venv = gym.make_vec("crawler_env/DiscreteGait-v0", num_envs=n)
    venv.reset(seed=0)
    venv.step(rng.uniform(-1, 1, (n, venv.single_action_space.shape[0])))  # compile
    envs = [gym.make("crawler_env/DiscreteGait-v0") for _ in range(n)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    acts = [rng.uniform(-1, 1, (n, venv.single_action_space.shape[0])) for _ in range(args.steps)]

    t0 = time.perf_counter()
    for a in acts:
        for e, ai in zip(envs, a):
            e.step(ai)
            e.reset()
    seq = args.steps * n / (time.perf_counter() - t0)

    t0 = time.perf_counter()
    for a in acts:
        envs[0].step(a[0])
        envs[0].reset()
    single = args.steps / (time.perf_counter() - t0)

    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    vec = args.steps * n / (time.perf_counter() - t0)
    print(f"single env: {single:.0f} steps/s")
    print(f"64 single envs in sequence (baseline): {seq:.0f} steps/s")
    print(f"native vector env, 64 envs: {vec:.0f} steps/s = gait evaluations/s")
    print(f"ratio vector / sequential: {vec / seq:.1f}x (target 20x); {vec:.0f} evaluations/s (target 2000/s per core)")


if __name__ == "__main__":
    main()
