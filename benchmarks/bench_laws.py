"""Cost per gait of each friction law's limit cycle, on the same random shapes, measured in one run.

Dry friction takes the monotone path (Newton on g, certified by probes); Stribeck laws iterate the
Poincare map from both dissipation bounds and from probes, in compiled code with a guarded Newton
jump. Best of ``--repeats`` process-time runs and their spread.

    python benchmarks/bench_laws.py [--gaits 200] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np
from timing import best_of  # benchmarks/timing.py (the script's folder is on sys.path)

import crawler_env as ce


def shapes(rng: np.random.Generator, n: int, period: float = 0.5) -> list[list[ce.Fourier]]:
    return [
        [ce.Fourier(period, 0.03, sin=(rng.uniform(0.004, 0.01),), cos=(rng.uniform(-0.005, 0.005),)) for _ in range(2)]
        for _ in range(n)
    ]


LAWS = {
    "dry (anisotropic)": lambda: [ce.anisotropic_dry(0.2, 0.5)] * 3,
    "bingham": lambda: [ce.bingham(0.3, 0.05)] * 3,
    "stribeck (v_s = 0.02 m/s)": lambda: [ce.stribeck(0.5, 0.3, 0.02, c=0.01)] * 3,
    "stribeck steep (v_s = 2e-4 m/s)": lambda: [ce.stribeck(0.5, 0.1, 2e-4), ce.anisotropic_dry(0.2, 0.5), ce.dry(0.3)],
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaits", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    links = shapes(np.random.default_rng(0), args.gaits)
    rows = []
    for name, laws in LAWS.items():
        crawlers = []
        for ls in links:
            crawlers.append(ce.DiscreteCrawler(masses=(0.1, 0.1, 0.1), friction=laws(), period=0.5, links=ls))
        sampled = ce.solver.as_sampled(crawlers)
        ce.limit_cycles(crawlers[:2])  # compile outside the timing
        lo, hi = best_of(lambda s=sampled: ce.limit_cycles(s, from_rest=True), args.repeats)
        batch = ce.limit_cycles(sampled)
        rows.append((name, lo / args.gaits, hi / args.gaits, float(np.mean(batch.converged)), float(np.mean(batch.unique))))
    base = rows[0][1]
    print(f"{args.gaits} gaits of 3 masses, {ce.DEFAULT_STEPS} steps, best of {args.repeats} (spread to the worst run)")
    print("law                               ms/gait (best..worst)  x dry  converged  unique")
    for name, lo, hi, conv, uniq in rows:
        print(f"{name:33s} {lo * 1e3:7.3f} ..{hi * 1e3:7.3f}       {lo / base:5.1f}  {conv:9.3f}  {uniq:6.3f}")


if __name__ == "__main__":
    main()
