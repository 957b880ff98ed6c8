"""Limit cycles per second (with the uniqueness verdict) for random gaits of the default crawler.

At ``--steps`` steps per period (512: every gait of the accuracy sample within 1e-4 of a
2^14-step reference; the run measures and prints it). Baseline, measured in the same run:
what a user would write instead, scipy's LSODA on tanh-smoothed friction, simulated period
after period from rest until the period-average velocity changes by less than 1e-6 (relative).

    python benchmarks/bench_limit_cycles.py [--gaits 2000] [--steps 512] [--accuracy-gaits 20] [--baseline-gaits 3] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one thread unless asked: the per-core figure

import numba
import numpy as np
from scipy.integrate import solve_ivp

import crawler_env as ce
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import CHUNK, GaitTask


def baseline_average_velocity(sampled, g: int, eps: float = 1e-4, max_periods: int = 200) -> tuple[float, int]:
    """LSODA on tanh(u / eps)-smoothed dry friction from rest, period after period."""
    T, M = float(sampled.period[g]), float(sampled.mass[g])
    N = sampled.n_steps
    t_nodes = np.linspace(0, T, N + 1)
    z = sampled.z[g]
    tm = 0.5 * (t_nodes[1:] + t_nodes[:-1])
    mup, mum, load = sampled.mu_plus[g], sampled.mu_minus[g], sampled.load[g]

    def wdot(t):  # shape velocity by interpolating the sampled difference quotients
        return np.array([np.interp(t % T, tm, sampled.w[g][:, i], period=T) for i in range(z.shape[1])])

    def coef(a, t):
        return np.array([np.interp(t % T, tm, a[:, i], period=T) for i in range(a.shape[1])])

    def rhs(t, y):
        u = y[0] + wdot(t)
        s = np.tanh(u / eps)
        f = -np.where(s > 0, coef(mup, t), coef(mum, t)) * s
        return [(np.interp(t % T, tm, load, period=T) + f.sum()) / M, y[0]]

    y = np.array([0.0, 0.0])
    prev = np.inf
    for p in range(1, max_periods + 1):
        sol = solve_ivp(rhs, (0, T), y, method="LSODA", rtol=1e-8, atol=1e-10)
        vbar = (sol.y[1, -1] - y[1]) / T
        y = sol.y[:, -1]
        if abs(vbar - prev) < 1e-6 * max(abs(vbar), 1e-9):
            return vbar, p
        prev = vbar
    return vbar, max_periods


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaits", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=512)
    ap.add_argument("--accuracy-gaits", type=int, default=20)
    ap.add_argument("--baseline-gaits", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5, help="timed runs; the best CPU time counts")
    return ap.parse_args()


def time_batched(args: argparse.Namespace, space: DiscreteGaitSpace, actions: np.ndarray):
    """Best-of-``repeats`` CPU and wall time of ``GaitTask.solve``; returns (its result, limit cycles per CPU second)."""
    n = args.steps
    task = GaitTask(space, n_steps=n)
    task.solve(actions[:4])  # compile (cached on disk after the first run)
    times, walls = [], []
    for _ in range(args.repeats):
        t0, w0 = time.process_time(), time.perf_counter()
        res = task.solve(actions, strict=True)
        times.append(time.process_time() - t0)
        walls.append(time.perf_counter() - w0)
    best = min(times)
    ours = args.gaits / best
    print(
        f"crawler_env at {n} steps (GaitTask.solve: decode, sample, solve {CHUNK} gaits at a time): {args.gaits} "
        f"gaits in {best:.3f} s CPU (best of {args.repeats}, worst {max(times):.3f} s): {ours:.0f} limit cycles/s with "
        f"verdict; unique {res.unique.mean():.3f}, converged {res.converged.mean():.3f}, mean Poincare-map evaluations "
        f"{res.periods.mean():.1f}"
    )
    print(
        f"  wall time on {numba.get_num_threads()} thread(s) (NUMBA_NUM_THREADS): best {min(walls):.3f} s, worst "
        f"{max(walls):.3f} s: {args.gaits / min(walls):.0f} limit cycles/s"
    )
    return res, ours


def main() -> None:
    args = parse_args()
    space = DiscreteGaitSpace()
    rng = np.random.default_rng(args.seed)
    actions = rng.uniform(-1, 1, (args.gaits, space.dim))
    n = args.steps
    res, ours = time_batched(args, space, actions)
    m = args.accuracy_gaits
    if m:
        ref = GaitTask(space, n_steps=2**14).solve(actions[:m], strict=True).velocity_low
        err = np.abs(res.velocity_low[:m] - ref) / np.abs(ref)
        print(f"  accuracy vs 2^14 steps on the first {m} gaits: median {np.median(err):.1e}, max {err.max():.1e} (relative)")
    t2 = time.perf_counter()
    sampled = space.sample(actions, n_steps=n)
    t3 = time.perf_counter()
    whole = ce.limit_cycles(sampled, n, from_rest=False)
    t4 = time.perf_counter()
    assert np.array_equal(whole.velocity_low, res.velocity_low, equal_nan=True)
    print(
        f"  the same as one SampledCrawler: sample {t3 - t2:.3f} s, limit_cycles {t4 - t3:.3f} s: "
        f"{args.gaits / (t4 - t2):.0f} limit cycles/s (identical results)"
    )
    times, errs = [], []
    for g in range(args.baseline_gaits):
        tb = time.perf_counter()
        vb, periods = baseline_average_velocity(sampled, g)
        times.append(time.perf_counter() - tb)
        errs.append(abs(vb - res.velocity_low[g]) / abs(res.velocity_low[g]))
        print(f"  baseline gait {g}: {times[-1]:.2f} s, {periods} periods, v = {vb:.6f} vs ours {res.velocity_low[g]:.6f}")
    if not times:
        return
    per = float(np.mean(times))
    print(
        f"baseline (LSODA, tanh eps=1e-4): {per:.3f} s per gait = {1 / per:.2f} limit cycles/s; "
        f"relative difference to ours {np.mean(errs):.2e}"
    )
    print(f"ratio: {ours * per:.0f}x the baseline (target 500x); {ours:.0f}/s (target 5000/s per core)")


if __name__ == "__main__":
    main()
