"""ContinuousGait-v0's gait evaluations per second: the batched body sampler against building and
checking one ``ContinuousCrawler`` per gait (what the env did before), measured in one run.

Best of ``--repeats`` process-time runs of sampling ``--gaits`` random body gaits at the nominal
context, and of the whole ``task.evaluate`` (sampling and the batched limit-cycle solve).

    python benchmarks/bench_body_env.py [--gaits 256] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
from timing import best_of  # benchmarks/timing.py

import crawler_env  # noqa: F401  registers the ids
from crawler_env.sampled import stack_sampled


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaits", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    task = gym.make("crawler_env/ContinuousGait-v0").unwrapped.task
    space, n, ctx = task.space, task.n_steps, task.ranges.nominal
    actions = np.random.default_rng(0).uniform(-1, 1, (args.gaits, space.dim))

    def per_gait():
        return stack_sampled([space.crawler(a, ctx).sample(n) for a in actions])

    task.evaluate(actions[:4])  # compile outside the timing
    old, old_w = best_of(per_gait, args.repeats)
    new, new_w = best_of(lambda: space.sample(actions, ctx, n), args.repeats)
    ev, ev_w = best_of(lambda: task.evaluate(actions, ctx), args.repeats)
    g = args.gaits
    print(f"{g} body gaits, {n} steps, {space.cells} cells, best of {args.repeats} (process time; worst in brackets)")
    print(f"  sample, one checked crawler per gait: {old:.3f} s [{old_w:.3f}] = {g / old:.0f} gaits/s")
    print(f"  sample, batched (sample_bodies):      {new:.3f} s [{new_w:.3f}] = {g / new:.0f} gaits/s ({old / new:.1f}x)")
    print(f"  task.evaluate (batched sample + solve): {ev:.3f} s [{ev_w:.3f}] = {g / ev:.0f} evaluations/s")


if __name__ == "__main__":
    main()
