"""The first ``python train.py`` on a cold cache: compiling in two processes (``crawler_env.envs.warmup``,
what ``train.py`` does) against one (the warm-up switched off, every kernel compiled as the run meets it).

Each run is a fresh process with its own empty ``NUMBA_CACHE_DIR``, the two variants alternated (the
only fair comparison on a noisy VM); the ratio is taken within each pair. Extra arguments go to
``train.py`` (default: the default run, without its animation).

    python benchmarks/bench_train_cold.py [--pairs 2] [-- --env crawler_env/DiscreteControl-v0 ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

RUN = """
import sys
import agents.training
if sys.argv[1] == "one":
    agents.training.warm_up = lambda env_id, env_kwargs: []  # every kernel compiled where the run first calls it
import train
sys.exit(train.main(sys.argv[2:]))
"""


def cold_train(variant: str, args: list[str]) -> float:
    """Wall seconds of one ``train.py`` run from an empty numba cache (``variant``: "two" or "one" process)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"), PYTHONPATH=str(ROOT))
        cmd = [sys.executable, "-c", RUN, variant, "--out", str(Path(tmp) / "run"), *args]
        t = time.perf_counter()
        subprocess.run(cmd, env=env, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("train_args", nargs="*", help="train.py's arguments (after --)")
    a = ap.parse_args()
    args = a.train_args or ["--no-animation"]
    two, one = [], []
    for i in range(a.pairs):
        two.append(cold_train("two", args))
        one.append(cold_train("one", args))
        print(f"pair {i + 1}: two processes {two[-1]:.1f} s, one {one[-1]:.1f} s, ratio {two[-1] / one[-1]:.2f}", flush=True)
    ratios = [t / o for t, o in zip(two, one)]
    print(
        f"two processes {min(two):.1f}-{max(two):.1f} s, one {min(one):.1f}-{max(one):.1f} s; "
        f"ratio median {statistics.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f})"
    )


if __name__ == "__main__":
    main()
