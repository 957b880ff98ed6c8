"""The batched certified limit cycles against the compute floor of the same arithmetic, in one run.

Two floors, minimal numba kernels on the same sampled gaits (default gait space, ``--steps`` steps),
each integrating ``--periods`` periods per gait (2.15, the full periods per gait issue 9 measured the
certified search to integrate; the search itself counts Poincare-map evaluations, most of them joined
to the previous motion after a few steps), one thread, best of ``--repeats`` wall times (every figure
timed in the same rounds, in turn; each ratio also per round, its median and range):

- the sign floor: per step one closed-form free-flight step with every contact's dry force picked by
  the sign of its slip at the step's start, ``v += h (B - sum_i mu_i^{+/-} sign(v + w_i)) / M``, and
  nothing else: no events, no sticking, no verdict (a lower bound: it is not exact);
- the exact free-flight floor: what an exact solver of dry friction cannot skip on a step, the same
  step with each contact's slip linear in time (``w_i`` through the step's mean with the central
  slope, as the kernels take it), each slip's sign tested at the step's end, the first crossing
  solved in closed form, the contact's force flipped there and the rest of the step integrated on
  (at most P + 1 segments a step); still no sticking, no table, no bounds, no verdict.

The kernel's own parts are timed beside them (one thread): the per-gait table filling
(``fill_tables`` into one scratch table) and the dissipation bounds (``summarize``). The certified
path runs twice: the kernel alone on prebuilt arrays (``ce.limit_cycles`` of a ``SampledCrawler``;
its bounds and tables are cached on the batch, so each repeat solves a copy without them, as a new
batch is solved: bounds, tables, search and verdict), and what an env pays (``GaitTask.solve``:
decode, sample, solve, each gait in turn in compiled code: ``DiscreteGaitSpace.solve_certified``), each on one
thread and on every thread numba has.

    python benchmarks/bench_floor.py [--gaits 2000] [--steps 512] [--periods 2.15] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from numba import njit
from timing import interleaved, require_chain_block, round_ratios, uncached  # benchmarks/timing.py (on sys.path)

import crawler_env as ce
import crawler_env.gaits
from crawler_env import _kernels
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask

RESULTS = ("_summary", "tables")  # what a solve leaves cached on a batch; the sampler's path markers stay known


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


@njit(cache=True, error_model="numpy")
def exact_free_flight_floor(w, mu_plus, mu_minus, load, mass, h, steps_per_gait):
    """Exact free flight (dry friction switched at each slip's zero crossing, no sticking) over each
    gait's rows, ``steps_per_gait`` of them: (v, x) per gait."""
    G, N, P = w.shape
    v_out = np.empty(G)
    x_out = np.empty(G)
    side = np.empty(P)
    for g in range(G):
        inv = 1.0 / mass[g]
        v = 0.0
        x = 0.0
        for i in range(P):
            side[i] = 1.0 if w[g, 0, i] > 0.0 else -1.0
        for j in range(steps_per_gait):
            k = j % N
            kn = k + 1 if k + 1 < N else 0
            kp = k - 1 if k > 0 else N - 1
            hk = h[g, k]
            rem = hk
            s = 0.0
            for _ in range(P + 1):
                f = load[g, k]
                for i in range(P):
                    f -= mu_plus[g, k, i] if side[i] > 0.0 else -mu_minus[g, k, i]
                a = f * inv
                t_ev = rem
                ev = -1
                for i in range(P):
                    sig = (w[g, kn, i] - w[g, kp, i]) / (2.0 * hk)
                    u0 = v + w[g, k, i] + sig * (s - 0.5 * hk)
                    rate = a + sig
                    if (u0 + rate * t_ev) * side[i] < 0.0:
                        t = -u0 / rate
                        if 0.0 < t < t_ev:
                            t_ev, ev = t, i
                x += v * t_ev + 0.5 * a * t_ev * t_ev
                v += a * t_ev
                s += t_ev
                rem -= t_ev
                if ev < 0:
                    break
                side[ev] = -side[ev]
        v_out[g] = v
        x_out[g] = x
    return v_out, x_out


@njit(cache=True, error_model="numpy")
def fill_only(raw, G):
    """The certified kernel's per-gait table filling alone, into one scratch table as it runs."""
    N, P = raw.w.shape[1], raw.w.shape[2]
    table = np.empty((N, _kernels.table_width(P, raw.ramp_wa.shape[2])))
    scale = np.empty((N, P))
    acc = 0.0
    for g in range(G):
        _kernels.fill_tables(g, raw, table, scale)
        acc += table[0, 0]
    return acc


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
    exact_free_flight_floor(*floor_args)
    raw = sampled.raw()
    fill_only(raw, 4)
    _kernels.summarize(raw)
    ce.limit_cycles(sampled.select(np.arange(4)), args.steps)
    crawler_env.gaits.COMPILE_AFTER = 0  # the task's gaits in compiled code throughout from the first call
    task.solve(actions[:4])
    require_chain_block()
    all_threads = numba.get_num_threads()
    G = args.gaits

    def on(threads, f):
        def run():
            numba.set_num_threads(threads)
            f()

        return run

    timed = {"floor": on(1, lambda: free_flight_floor(*floor_args)), "exact": on(1, lambda: exact_free_flight_floor(*floor_args))}
    for threads in sorted({1, all_threads}):
        timed[f"kernel{threads}"] = on(threads, lambda: ce.limit_cycles(uncached(sampled, RESULTS), args.steps, from_rest=False))
        timed[f"env{threads}"] = on(threads, lambda: task.solve(actions))
    timed["tables"] = on(1, lambda: fill_only(raw, G))
    timed["bounds"] = on(1, lambda: _kernels.summarize(raw))
    times = interleaved(timed, args.repeats, time.perf_counter)  # a slow phase of the VM falls on every figure
    best = {name: min(ts) for name, ts in times.items()}
    numba.set_num_threads(all_threads)
    floor, exact = best["floor"] / G, best["exact"] / G
    rows = [(threads, best[f"kernel{threads}"] / G, best[f"env{threads}"] / G) for threads in sorted({1, all_threads})]
    parts = (best["tables"] / G, best["bounds"] / G)
    P = sampled.w.shape[2]
    print(
        f"floor (one thread, {P} contacts, {args.periods} periods of {sampled.n_steps} steps per gait): "
        f"{floor * 1e6:.1f} us per gait = {floor / steps * 1e9:.1f} ns per step"
    )
    print(f"exact free-flight floor (one thread): {exact * 1e6:.1f} us per gait = {exact / steps * 1e9:.1f} ns per step")
    for threads, kernel, env in rows:
        print(
            f"certified, {threads} thread(s): ce.limit_cycles {kernel * 1e6:.1f} us per gait = "
            f"{kernel / floor:.2f}x the sign floor, {kernel / exact:.2f}x the exact floor; "
            f"GaitTask.solve {env * 1e6:.1f} us per gait = {env / floor:.2f}x / {env / exact:.2f}x"
        )
    tables, bounds = parts
    kernel1 = rows[0][1]
    rest = kernel1 - tables - bounds
    print(
        f"one thread, ce.limit_cycles in parts: tables {tables * 1e6:.1f} us, bounds {bounds * 1e6:.1f} us, "
        f"the rest (search, verdict, Python) {rest * 1e6:.1f} us per gait = {rest / exact:.2f}x the exact floor"
    )
    if len(rows) > 1:
        (_, k1, e1), (_, kn, en) = rows[0], rows[-1]
        print(f"speed-up on {all_threads} threads: ce.limit_cycles {k1 / kn:.2f}x, GaitTask.solve {e1 / en:.2f}x")
    # the VM's phases swing within seconds: each ratio of two calls made in the same round, and their spread
    top = all_threads
    print("per round (the same phase on both sides):")
    print(f"  GaitTask.solve, {top} thread(s) / the exact floor: {round_ratios(times, f'env{top}', 'exact')}")
    print(f"  ce.limit_cycles, {top} thread(s) / the exact floor: {round_ratios(times, f'kernel{top}', 'exact')}")
    if top > 1:
        print(f"  speed-up of GaitTask.solve on {top} threads: {round_ratios(times, 'env1', f'env{top}')}")
        print(f"  speed-up of ce.limit_cycles on {top} threads: {round_ratios(times, 'kernel1', f'kernel{top}')}")


if __name__ == "__main__":
    main()
