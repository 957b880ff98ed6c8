"""Cold start: ``import crawler_env`` and the first ``limit_cycle`` in a fresh process with an empty numba cache
(``gait_task``: the first ``GaitTask.evaluate`` of 64 default gaits instead, what an env meets first).

Each run is a new Python process with its own empty ``NUMBA_CACHE_DIR``, so it pays every compile the
call needs, or runs it in Python (``crawler_env.tiers``) within its ``CRAWLER_ENV_INTERPRET_SECONDS``:
``--budgets default,0`` runs each case with the default budget and with 0 (compile at once, the baseline)
alternately. With ``--compare PATH`` (another checkout, e.g. ``git worktree add /tmp/old <rev>``) the two
trees run alternately too, which is the only fair comparison on a noisy machine.

    python benchmarks/bench_cold_start.py [--crawlers default_crawler,gait_task,body_dry,ex_strib] [--runs 2]
        [--budgets default,0] [--compare PATH]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

CODE = """
import time
t = time.perf_counter()
import numpy as np
import crawler_env as ce
from crawler_env import examples
assert ce.__file__.startswith({root!r}), ce.__file__
if {name!r} == "gait_task":  # what an env or train.py hits first: a batch of the default gait space
    from crawler_env.gaits import DiscreteGaitSpace
    from crawler_env.tasks import GaitTask
    space = DiscreteGaitSpace()
    GaitTask(space).evaluate(np.random.default_rng(0).uniform(-1, 1, (64, space.dim)))
else:
    ce.limit_cycle(examples.{name}(cells=24) if {name!r} == "body_dry" else examples.{name}())
try:
    from crawler_env.tiers import counts
except ImportError:  # a tree without the Python tier
    counts = dict(interpreted=0, rerun=0)
print(time.perf_counter() - t, time.process_time(), counts["interpreted"], counts["rerun"])
"""


def cold_run(root: Path, name: str, budget: str = "default") -> tuple[float, float, str]:
    """(wall, CPU) seconds of one fresh process solving ``examples.<name>()`` from an empty cache, and the
    tier it ran in (``budget``: ``CRAWLER_ENV_INTERPRET_SECONDS``, or ``"default"``)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {k: v for k, v in os.environ.items() if k != "CRAWLER_ENV_INTERPRET_SECONDS"}
        env |= dict(NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
        if budget != "default":
            env["CRAWLER_ENV_INTERPRET_SECONDS"] = budget
        code = CODE.format(root=str(root), name=name)
        # run from the cache folder: the current directory must not put another checkout first on sys.path
        out = subprocess.run([sys.executable, "-c", code], env=env, cwd=cache, capture_output=True, text=True, check=True)
    fields = out.stdout.split()
    wall, cpu = map(float, fields[:2])
    ran, rerun = (int(f) for f in fields[2:4])
    tier = "compiled" if not ran else "python" if not rerun else "python, then compiled"
    return wall, cpu, tier


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--crawlers", default="default_crawler,gait_task,body_dry,ex_strib")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--budgets", default="default", help="CRAWLER_ENV_INTERPRET_SECONDS values, run alternately")
    parser.add_argument("--compare", type=Path, default=None, help="another checkout, run alternately")
    args = parser.parse_args()
    trees = {"this tree": HERE} | ({"compare": args.compare.resolve()} if args.compare else {})
    cases = [(label, root, b) for label, root in trees.items() for b in args.budgets.split(",")]
    for name in args.crawlers.split(","):
        walls: dict[str, list[float]] = {}
        for _ in range(args.runs):
            for label, root, budget in cases:
                wall, cpu, tier = cold_run(root, name, budget)
                key = f"{label}, budget {budget}"
                walls.setdefault(key, []).append(wall)
                print(f"{name:16s} {key:26s} import + first solve: {wall:6.1f} s wall, {cpu:6.1f} s CPU ({tier})", flush=True)
        for key, w in walls.items():
            print(f"{name:16s} {key:26s} best {min(w):.1f} s, worst {max(w):.1f} s over {len(w)} runs")


if __name__ == "__main__":
    main()
