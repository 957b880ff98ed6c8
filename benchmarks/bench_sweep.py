"""Ray Tune sweep of seeds of the default run against the same runs one after another.

    python benchmarks/bench_sweep.py                    # 8 seeds of the default run (about 8 minutes on 2 cores)
    python benchmarks/bench_sweep.py --seeds 4 --timesteps 4096

Prints both wall times, their ratio (target <= 0.6 on 2 cores) and whether every seed's result is
the same in both (it must be: a trial is the ordinary run).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from agents.hyperparams import default_timesteps
from agents.sweep import sweep, trial_options
from agents.training import TrainOptions, train


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--timesteps", type=int, default=default_timesteps("crawler_env/DiscreteGait-v0"))
    args = ap.parse_args()
    base = TrainOptions(timesteps=args.timesteps, progress_bar=False)
    grid = {"seed": list(range(args.seeds))}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        train(TrainOptions(timesteps=64, out=str(root / "warm"), progress_bar=False))  # compile outside the timings
        t0 = time.perf_counter()
        alone = {}
        for s in grid["seed"]:
            opts = trial_options(json.loads(json.dumps(base.__dict__)), {"seed": s}, root / "alone")
            alone[s] = train(opts)["learned"]["guaranteed_velocity"]
        sequential = time.perf_counter() - t0
        t0 = time.perf_counter()
        result = sweep(base, root / "sweep", grid=grid)
        swept = time.perf_counter() - t0
    same = all(row["guaranteed_velocity"] == alone[row["seed"]] for row in result.rows)
    print(f"{args.seeds} seeds x {args.timesteps} timesteps of the default run")
    print(f"one after another: {sequential:.1f} s wall; Ray Tune sweep: {swept:.1f} s wall (Ray start-up included)")
    print(f"ratio sweep / sequential: {swept / sequential:.3f} (target <= 0.6); same per-seed results: {same}")
    print(result.table())


if __name__ == "__main__":
    main()
