"""Accuracy of average velocities against a fine reference, per resolution (docs/solver.md table).

Default crawler against 2^15 steps; random actions of ``DiscreteGaitSpace()`` against 2^14; a
quick-slow piecewise-linear stroke whose kink falls between grid nodes (put on the grid: exact at
any resolution); a Stribeck crawler with a steep drop (integrated exactly, table knots as events).

    python benchmarks/accuracy.py [--gaits 40] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask

STEPS = (64, 128, 250, 256, 512, 1000, 1024)


def quick_slow(period: float = 0.5, kink: float = 0.25) -> ce.DiscreteCrawler:
    """Link lengthens for ``kink * T`` and shortens for the rest (a kink at T/4, inside a step unless 4 | N)."""
    stroke = ce.PiecewiseLinear(period, (0.0, kink * period), (0.03, 0.04))
    return ce.DiscreteCrawler(masses=(0.1, 0.1), friction=[ce.anisotropic_dry(0.2, 0.5)] * 2, period=period, links=[stroke])


def steep_stribeck() -> ce.DiscreteCrawler:
    base = ex.default_crawler()
    laws = [ce.stribeck(0.5, 0.1, 2e-3, c=0.01), ce.anisotropic_dry(0.2, 0.5), ce.stribeck(0.4, 0.2, 5e-3)]
    return ce.DiscreteCrawler(masses=base.masses, friction=laws, period=base.period, links=base.links)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaits", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    crawler = ex.default_crawler()
    kinked, stri = quick_slow(), steep_stribeck()
    ref_default = ce.limit_cycle(crawler, n_steps=2**15).average_velocity
    ref_kink = ce.limit_cycle(kinked, n_steps=2**14).average_velocity
    ref_stri = ce.limit_cycle(stri, n_steps=2**14).average_velocity
    space = DiscreteGaitSpace()
    actions = np.random.default_rng(args.seed).uniform(-1, 1, (args.gaits, space.dim))
    ref = GaitTask(space, n_steps=2**14).solve(actions, strict=True).velocity_low
    print("steps  default crawler  random median  random max  kinked stroke  steep Stribeck")
    for n in STEPS:
        e0 = abs(ce.limit_cycle(crawler, n_steps=n).average_velocity - ref_default) / abs(ref_default)
        e = np.abs(GaitTask(space, n_steps=n).solve(actions, strict=True).velocity_low - ref) / np.abs(ref)
        ek = abs(ce.limit_cycle(kinked, n_steps=n).average_velocity - ref_kink) / abs(ref_kink)
        es = abs(ce.limit_cycle(stri, n_steps=n).average_velocity - ref_stri) / abs(ref_stri)
        print(f"{n:5d}  {e0:15.1e}  {np.median(e):13.1e}  {e.max():10.1e}  {ek:13.1e}  {es:14.1e}")
    print(f"references: default {ref_default:.9f}, kinked {ref_kink:.9f}, Stribeck {ref_stri:.9f} m/s")


if __name__ == "__main__":
    main()
