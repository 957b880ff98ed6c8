"""Accuracy of average velocities against a fine reference, per resolution (docs/solver.md table).

Default crawler against 2^15 steps; random actions of ``DiscreteGaitSpace()`` against 2^14.

    python benchmarks/accuracy.py [--gaits 40] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.gaits import DiscreteGaitSpace


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaits", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    crawler = ex.default_crawler()
    ref_default = ce.limit_cycle(crawler, n_steps=2**15).average_velocity
    space = DiscreteGaitSpace()
    actions = np.random.default_rng(args.seed).uniform(-1, 1, (args.gaits, space.dim))
    ref = space.limit_cycles(actions, n_steps=2**14, from_rest=False).velocity_low
    print("steps  default crawler  random median  random max")
    for n in (64, 128, 256, 512, 1024):
        e0 = abs(ce.limit_cycle(crawler, n_steps=n).average_velocity - ref_default) / abs(ref_default)
        e = np.abs(space.limit_cycles(actions, n_steps=n, from_rest=False).velocity_low - ref) / np.abs(ref)
        print(f"{n:5d}  {e0:15.1e}  {np.median(e):13.1e}  {e.max():10.1e}")


if __name__ == "__main__":
    main()
