"""Cold start: ``import crawler_env`` and the first ``limit_cycle`` in a fresh process with an empty numba cache
(``gait_task``: the first ``GaitTask.evaluate`` of 64 default gaits instead, what an env meets first).

Each run is a new Python process with its own empty ``NUMBA_CACHE_DIR``, so it pays every compile the
call needs. With ``--compare PATH`` (another checkout, e.g. ``git worktree add /tmp/old <rev>``) the two
trees run alternately, which is the only fair comparison on a noisy machine.

    python benchmarks/bench_cold_start.py [--crawlers default_crawler,gait_task,body_dry,ex_strib] [--runs 2] [--compare PATH]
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
print(time.perf_counter() - t, time.process_time())
"""


def cold_run(root: Path, name: str) -> tuple[float, float]:
    """(wall, CPU) seconds of one fresh process solving ``examples.<name>()`` from an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
        code = CODE.format(root=str(root), name=name)
        # run from the cache folder: the current directory must not put another checkout first on sys.path
        out = subprocess.run([sys.executable, "-c", code], env=env, cwd=cache, capture_output=True, text=True, check=True)
    wall, cpu = map(float, out.stdout.split())
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--crawlers", default="default_crawler,gait_task,body_dry,ex_strib")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--compare", type=Path, default=None, help="another checkout, run alternately")
    args = parser.parse_args()
    trees = {"this tree": HERE} | ({"compare": args.compare.resolve()} if args.compare else {})
    for name in args.crawlers.split(","):
        walls: dict[str, list[float]] = {label: [] for label in trees}
        for _ in range(args.runs):
            for label, root in trees.items():
                wall, cpu = cold_run(root, name)
                walls[label].append(wall)
                print(f"{name:16s} {label:10s} import + first solve: {wall:6.1f} s wall, {cpu:6.1f} s CPU", flush=True)
        for label, w in walls.items():
            print(f"{name:16s} {label:10s} best {min(w):.1f} s, worst {max(w):.1f} s over {len(w)} runs")


if __name__ == "__main__":
    main()
