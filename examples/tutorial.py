"""From a paper example to a trained, checked gait, in four steps.

    python examples/tutorial.py             # about a minute on 2 cores (after numba's first compile)
    python examples/tutorial.py --budget 64 # a quick look

1. ``ex:drystar`` (Gidoni, Margheri & Rebelo 2022): dry friction, a non-unique gait. The attractor
   is ``[-a, a - T/2]`` and the average velocities fill ``[-a + T/4, a - T/4]``: the motion depends
   on the initial state, and the convergence check says so.
2. The paper's regular case (``th:Dmonot_reg``): a 3-mass crawler with anisotropic dry friction
   and positive smooth grips has a unique gait, reached from every initial state.
3. The same crawler as a learning problem: ``DiscreteGait-v0`` parameterises its link strokes
   and grips; CMA-ES (each generation one batched solve) learns a faster gait.
4. The learned gait's convergence check (every initial state, over and beyond ``[alpha, beta]``)
   and its file, which rebuilds the crawler and reproduces its velocity.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np

import crawler_env as ce
from agents import CMAESBaseline, convergence_check
from agents.gait_file import gait_record, load_gait
from crawler_env import examples as ex


def main(budget: int = 1024) -> dict:
    results: dict = {}

    # 1. ex:drystar, a = 1, T = 1: attractor [-1, 0.5], average velocities [-0.75, 0.75]
    lc = ce.limit_cycle(ex.ex_drystar(1.0, 1.0))
    chk = convergence_check(ex.ex_drystar(1.0, 1.0).sample(256))
    print(f"1. ex:drystar: [alpha, beta] = [{lc.alpha:.6f}, {lc.beta:.6f}] (paper: [-1, 0.5]),")
    print(f"   average velocities {tuple(round(v, 6) for v in lc.velocity_range)} (paper: (-0.75, 0.75));")
    print(f"   unique: {lc.unique}; converges regardless of the initial state: {chk.converges_regardless}")
    results["drystar"] = {"alpha": lc.alpha, "beta": lc.beta, "velocity_range": lc.velocity_range, "unique": lc.unique}

    # 2. the regular case: a unique gait
    crawler = ex.default_crawler()
    lc = ce.limit_cycle(crawler)
    print(f"2. th:Dmonot_reg crawler: unique {lc.unique}, average velocity {1e3 * lc.average_velocity:.3f} mm/s")
    results["default"] = {"unique": lc.unique, "average_velocity": lc.average_velocity}

    # 3. learn a gait of the same kind of crawler
    env_id = "crawler_env/DiscreteGait-v0"
    cma = CMAESBaseline(env_id, {}, seed=0).learn(budget)
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    res = env.task.evaluate(cma.best_action, env.context)
    v = float(res.velocity[0])
    print(f"3. CMA-ES, {budget} gait evaluations: guaranteed velocity {1e3 * v:.3f} mm/s")
    results["learned"] = {"guaranteed_velocity": v, "unique": bool(res.unique[0])}

    # 4. the learned gait's convergence check, and its file
    chk = convergence_check(env.task.sample(cma.best_action, env.context))
    print(f"4. learned gait: converges regardless of the initial state: {chk.converges_regardless}")
    print(
        f"   ({chk.v0.size} initial states from {chk.v0.min():+.3f} to {chk.v0.max():+.3f} m/s; [alpha, beta] = "
        f"[{chk.alpha:.5f}, {chk.beta:.5f}])"
    )
    rng = (float(res.velocity_low[0]), float(res.velocity_high[0]))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gait.json"
        path.write_text(json.dumps(gait_record(env_id, {}, env.task, cma.best_action, env.context, rng)))
        again = load_gait(path).limit_cycle().velocity_range[0]
    print(f"   gait.json rebuilds the crawler: velocity {1e3 * again:.3f} mm/s again")
    results["learned"].update(converges_regardless=chk.converges_regardless, reloaded_velocity=again)
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--budget", type=int, default=1024, help="CMA-ES gait evaluations (default: %(default)s)")
    out = main(parser.parse_args().budget)
    assert np.isfinite(out["learned"]["guaranteed_velocity"])
