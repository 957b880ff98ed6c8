"""Cost of a continuous body against its number of cells, measured in one run.

The body is ``ContinuousGait-v0``'s (``BodyGaitSpace``: dry, grip wave, the nominal context) at one action. For each
cell count: best-of-``--repeats`` process time of one Poincare period (``poincare`` at v = 0, the
integration alone) and of the certified limit cycle, then each per cell, as a ratio to the
smallest body's figure in the same run: 1.0 everywhere is cost linear in cells. Events per
period (a ramp breakpoint the velocity crosses is one) grow with the cells; each costs a binary
search, so the ratio may creep up by a log factor.

    python benchmarks/bench_bodies.py [--cells 24 48 96 192 384 768 1536] [--steps 512] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np
from timing import best_of  # benchmarks/timing.py (the script's folder is on sys.path)

import crawler_env as ce
from crawler_env.body_gaits import BodyGaitSpace

ACTION = np.array([0.5, 0.6, 0.4, 0.2])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, nargs="+", default=[24, 48, 96, 192, 384, 768, 1536])
    ap.add_argument("--steps", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rows = []
    for cells in args.cells:
        s = BodyGaitSpace(cells=cells).crawler(ACTION).sample(args.steps)
        ce.limit_cycles(s)  # compile outside the timing
        ce.poincare(s, 0.0)
        per = best_of(lambda s=s: ce.poincare(s, 0.0), args.repeats)
        lc = best_of(lambda s=s: ce.limit_cycles(s), args.repeats)
        r = ce.limit_cycles(s)
        rows.append((cells, per, lc, float(r.average_velocity[0]), int(r.periods[0])))
    c0, per0, lc0 = rows[0][0], rows[0][1][0], rows[0][2][0]
    print(f"continuous body, {args.steps} steps, best of {args.repeats} (process time; spread = worst/best)")
    head = ("cells", "period ms", "spread", "per cell", "cycle ms", "spread", "per cell", "periods", "velocity m/s")
    print(" ".join(f"{h:>{w}}" for h, w in zip(head, (6, 10, 7, 9, 9, 7, 9, 8, 13))))
    for cells, (p, pw), (c, cw), v, n in rows:
        print(
            f"{cells:6d} {p * 1e3:10.3f} {pw / p:7.2f} {p / per0 * c0 / cells:9.2f} "
            f"{c * 1e3:9.2f} {cw / c:7.2f} {c / lc0 * c0 / cells:9.2f} {n:8d} {v:13.6f}"
        )


if __name__ == "__main__":
    main()
