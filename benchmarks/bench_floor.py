"""The batched certified limit cycles against the compute floor of the same arithmetic, in one run.

The floor is a minimal numba kernel: on the same sampled gaits (default gait space, ``--steps``
steps), a closed-form free-flight step per table row with every contact's dry force picked by the
sign of its slip, ``v += h (B - sum_i mu_i^{+/-} sign(v + w_i)) / M``, and nothing else: no events,
no sticking, no verdict. It integrates ``--periods`` periods per gait (2.15, the full periods per
gait issue 9 measured the certified search to integrate; the search itself counts Poincare-map
evaluations, most of them joined to the previous motion after a few steps). One thread; best of
``--repeats`` wall times. The certified path runs twice: the kernel alone on one prebuilt
``SampledCrawler`` (``ce.limit_cycles``), and what an env pays (``GaitTask.solve``: decode, sample,
solve), each on one thread and on every thread numba has.

    python benchmarks/bench_floor.py [--gaits 2000] [--steps 512] [--periods 2.15] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from numba import njit

import crawler_env as ce
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask


@njit(cache=True, error_model="numpy")
def free_flight_floor(w, mu_plus, mu_minus, load, mass, h, steps_per_gait):
    """Closed-form free-flight steps over each gait's rows, ``steps_per_gait`` of them: (v, x) per gait."""
    G, N, P = w.shape
    v_out = np.empty(G)
    x_out = np.empty(G)
    for g in range(G):
        inv = 1.0 / mass[g]
        v = 0.0
        x = 0.0
        for j in range(steps_per_gait):
            k = j % N
            f = load[g, k]
            for i in range(P):
                f -= mu_plus[g, k, i] if v + w[g, k, i] > 0.0 else -mu_minus[g, k, i]
            dt = h[g, k]
            v_new = v + dt * f * inv
            x += 0.5 * (v + v_new) * dt
            v = v_new
        v_out[g] = v
        x_out[g] = x
    return v_out, x_out


def best_wall(f, repeats: int) -> float:
    walls = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        walls.append(time.perf_counter() - t)
    return min(walls)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gaits", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=512)
    ap.add_argument("--periods", type=float, default=2.15, help="full periods per gait the floor integrates")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    space = DiscreteGaitSpace()
    actions = np.random.default_rng(args.seed).uniform(-1, 1, (args.gaits, space.dim))
    sampled = space.sample(actions, n_steps=args.steps)
    task = GaitTask(space, n_steps=args.steps)
    steps = int(round(args.periods * sampled.n_steps))
    s = sampled
    floor_args = (s.w, s.mu_plus, s.mu_minus, s.load, s.mass, s.h, steps)
    free_flight_floor(*floor_args)
    ce.limit_cycles(sampled.select(np.arange(4)), args.steps)
    task.solve(actions[:4])
    all_threads = numba.get_num_threads()
    G = args.gaits
    floor = best_wall(lambda: free_flight_floor(*floor_args), args.repeats) / G
    rows = []
    for threads in sorted({1, all_threads}):
        numba.set_num_threads(threads)
        kernel = best_wall(lambda: ce.limit_cycles(sampled, args.steps, from_rest=False), args.repeats) / G
        env = best_wall(lambda: task.solve(actions), args.repeats) / G
        rows.append((threads, kernel, env))
    numba.set_num_threads(all_threads)
    P = sampled.w.shape[2]
    print(
        f"floor (one thread, {P} contacts, {args.periods} periods of {sampled.n_steps} steps per gait): "
        f"{floor * 1e6:.1f} us per gait = {floor / steps * 1e9:.1f} ns per step"
    )
    for threads, kernel, env in rows:
        print(
            f"certified, {threads} thread(s): ce.limit_cycles {kernel * 1e6:.1f} us per gait = {kernel / floor:.2f}x the floor; "
            f"GaitTask.solve {env * 1e6:.1f} us per gait = {env / floor:.2f}x the floor"
        )
    if len(rows) > 1:
        (_, k1, e1), (_, kn, en) = rows[0], rows[-1]
        print(f"speed-up on {all_threads} threads: ce.limit_cycles {k1 / kn:.2f}x, GaitTask.solve {e1 / en:.2f}x")


if __name__ == "__main__":
    main()
