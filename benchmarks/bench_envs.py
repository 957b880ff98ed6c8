"""Env steps of DiscreteGait-v0 against the raw batched solve of the same gaits, in the same run.

Three figures, each the best of ``--repeats`` CPU times (the two sides of a ratio timed in the same rounds, in turn):

* a single env: ``step`` + ``reset`` (what one gait evaluation costs through Gymnasium), in ms, with its gait
  solved in one compiled call (``DiscreteGaitSpace.solve_one``, compiled beforehand) and, in an env beside it,
  the ordinary way (``sample``, ``limit_cycles``);
* the native vector env (``--envs`` envs): its cost per gait against the raw batched solve of the
  same gaits at the same steps (``ce.limit_cycles`` of the sampled batch, sampled beforehand: the
  issue's 1.3x target), and against 64 single envs stepped one after another;
* ``GaitTask.evaluate`` of the same gaits (the vector env without Gymnasium).

    python benchmarks/bench_envs.py [--steps 20] [--envs 64] [--repeats 5]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from timing import best_of, interleaved, require_chain_block, round_ratios, uncached  # benchmarks/timing.py (on sys.path)

import crawler_env as ce  # registers the ids
import crawler_env.gaits


def best_cpu(f, repeats: int) -> float:
    return best_of(f, repeats)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20, help="env steps per timing")
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    n = args.envs
    rng = np.random.default_rng(0)
    venv = gym.make_vec("crawler_env/DiscreteGait-v0", num_envs=n)
    venv.reset(seed=0)
    dim = venv.single_action_space.shape[0]
    acts = [rng.uniform(-1, 1, (n, dim)).astype(np.float32) for _ in range(args.steps)]
    venv.step(acts[0])  # compile
    task = venv.unwrapped.task
    sampled = [task.sample(a) for a in acts]
    env = gym.make("crawler_env/DiscreteGait-v0")
    env.reset(seed=0)
    ordinary = gym.make("crawler_env/DiscreteGait-v0")
    ordinary.reset(seed=0)
    object.__setattr__(ordinary.unwrapped.task.space, "solve_certified", lambda *args: None)  # its gaits the ordinary way
    crawler_env.gaits.COMPILE_AFTER = 0
    env.step(acts[0][0])  # the one call compiled (or loaded from the cache)
    require_chain_block()
    env.reset()
    envs = [gym.make("crawler_env/DiscreteGait-v0") for _ in range(n)]
    for i, e in enumerate(envs):
        e.reset(seed=i)

    def single():
        for a in acts:
            env.step(a[0])
            env.reset()

    def single_ordinary():
        for a in acts:
            ordinary.step(a[0])
            ordinary.reset()

    def sequential():
        for a in acts:
            for e, ai in zip(envs, a):
                e.step(ai)
                e.reset()

    def vector():
        for a in acts:
            venv.step(a)

    def evaluate():
        for a in acts:
            task.evaluate(a)

    def raw():
        for s in sampled:
            # a batch keeps its bounds once computed: solved without what it cached, as the env's batches are
            ce.limit_cycles(uncached(s), task.n_steps, task.tol, from_rest=False, strict=False)

    gaits = args.steps * n
    # each ratio's two sides timed in the same rounds, in turn
    single_times = interleaved({"single": single, "ordinary": single_ordinary}, args.repeats)
    t_single, t_ordinary = min(single_times["single"]) / args.steps, min(single_times["ordinary"]) / args.steps
    t_seq = best_cpu(sequential, max(1, args.repeats // 2)) / gaits
    vector_times = interleaved({"vector": vector, "evaluate": evaluate, "raw": raw}, args.repeats)
    t_vec, t_eval, t_raw = (min(vector_times[name]) / gaits for name in ("vector", "evaluate", "raw"))
    print(f"single env step + reset: {t_single * 1e3:.3f} ms (target 0.2 ms)")
    print(f"  the same, each gait solved the ordinary way: {t_ordinary * 1e3:.3f} ms ({t_single / t_ordinary:.2f}x)")
    print(f"{n} single envs in sequence: {t_seq * 1e6:.1f} us per gait")
    print(f"native vector env, {n} envs: {t_vec * 1e6:.1f} us per gait = {1 / t_vec:.0f} evaluations/s")
    print(f"GaitTask.evaluate of the same gaits: {t_eval * 1e6:.1f} us per gait")
    print(f"raw batched solve of the same sampled gaits (ce.limit_cycles): {t_raw * 1e6:.1f} us per gait")
    print(f"ratio vector env / raw solve: {t_vec / t_raw:.2f}x (target 1.3x); vector / sequential: {t_seq / t_vec:.1f}x faster")
    print(f"  per round (the same phase on both sides): {round_ratios(vector_times, 'vector', 'raw')}")
    print(f"single step / the ordinary way, per round: {round_ratios(single_times, 'single', 'ordinary')}")


if __name__ == "__main__":
    main()
