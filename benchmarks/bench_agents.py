"""PPO, SAC and TD3 against CMA-ES and random search at equal gait-evaluation budgets.

    python benchmarks/bench_agents.py [--timesteps 16384] [--algos ppo sac td3] [--out runs/bench_agents]
    python benchmarks/bench_agents.py --env crawler_env/ContinuousGait-v0 --algos ppo
    python benchmarks/bench_agents.py --algos ppo --timesteps 262144 --no-baselines \
        --env-kwargs '{"slope_range": [0, 0.2], "friction_scale_range": [0.7, 1.3]}' --context-budget 4096
    python benchmarks/bench_agents.py --algos ppo --no-baselines --gait-library 32 \
        --env-kwargs '{"slope_range": [0, 0.2], "friction_scale_range": [0.7, 1.3]}' --context-budget 4096

Each RL run is ``train.py``'s pipeline (with its own CMA-ES and random-search runs at the same
budget); prints the final guaranteed velocities, the fraction of CMA-ES, the convergence
verdicts and wall times, and writes learning curves (velocity against evaluations and
against wall time) to ``<out>/curves.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.training import TrainOptions, train


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="crawler_env/DiscreteGait-v0")
    ap.add_argument("--env-kwargs", type=json.loads, default={})
    ap.add_argument("--context-budget", type=int, default=512, help="CMA-ES evaluations per held-out context")
    ap.add_argument("--baselines", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--timesteps", type=int, default=16_384)
    ap.add_argument("--algos", nargs="+", default=["ppo", "sac", "td3"])
    ap.add_argument("--n-envs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gait-library", type=int, default=0, help="PPO picks among this many CMA-ES gaits (train.py's)")
    ap.add_argument("--library-budget", type=int, default=4_096)
    ap.add_argument("--out", default="runs/bench_agents")
    return ap.parse_args(argv)


def run_algo(args: argparse.Namespace, algo: str, rows: list, curves: dict) -> None:
    """``train.py``'s pipeline for ``algo`` (with the baselines on the first algorithm): appends
    (name, velocity m/s, seconds, converges) rows and learning curves."""
    opts = TrainOptions(
        env=args.env,
        env_kwargs=args.env_kwargs,
        context_budget=args.context_budget,
        algo=algo,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        out=f"{args.out}/{algo}",
        force=True,
        progress_bar=False,
        eval_freq=max(256, args.timesteps // 16),
        baselines=args.baselines and algo == args.algos[0],
        gait_library=args.gait_library if algo == "ppo" else 0,
        library_budget=args.library_budget,
    )
    m = train(opts)
    if m["contextual"]:
        c = m["contextual"]
        print(
            f"{algo}: held-out contexts (CMA-ES {c['budget']} evaluations each): normalised score mean "
            f"{c['mean_score']:.3f}, worst {c['worst_score']:.3f}, beats the blind gait everywhere: {c['beats_blind']}, "
            f"where it is not the optimum: {c['beats_blind_elsewhere']}"
        )
    learned = m["learned"]["guaranteed_velocity"]
    rows.append((algo, learned, m["timings"]["train_seconds"], m["convergence_check"]["converges_regardless"]))
    curves[algo] = m["learning_curve"]
    for name, b in m["baselines"].items():
        rows.append((name, b["guaranteed_velocity"], b["seconds"], None))
        curves[name] = b["curve"]


def print_table(rows: list) -> None:
    cma = next((v for n, v, _, _ in rows if n == "cma"), None)
    print(f"{'algo':<8}{'velocity mm/s':>15}{'of CMA-ES':>11}{'seconds':>9}  converges regardless")
    for name, v, s, ok in rows:
        frac = f"{v / cma:>11.3f}" if cma else f"{'-':>11}"
        print(f"{name:<8}{1e3 * v:>15.3f}{frac}{s:>9.1f}  {'' if ok is None else ok}")


def plot_curves(curves: dict, out: Path) -> None:
    """Reward against gait evaluations and against wall time, into ``out/curves.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for name, c in curves.items():
        if c:
            ev, rew, sec = zip(*c)
            ax[0].plot(ev, rew, label=name)
            ax[1].plot(sec, rew, label=name)
    ax[0].set(xlabel="gait evaluations", ylabel="reward (velocity / (stroke/T))")
    ax[1].set(xlabel="wall time (s)")
    ax[0].legend()
    fig.tight_layout()
    fig.savefig(out / "curves.png")


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    rows: list = []
    curves: dict = {}
    for algo in args.algos:
        run_algo(args, algo, rows, curves)
    print_table(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "curves.json").write_text(json.dumps(curves))
    plot_curves(curves, out)


if __name__ == "__main__":
    main()
