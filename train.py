"""Train an agent to learn a crawler gait and check that it converges from every initial state.

    python train.py                      # default: PPO on crawler_env/DiscreteGait-v0, about a minute on 2 cores
    python train.py --algo cma --timesteps 4096 --out runs/cma
    python train.py --env-kwargs '{"slope_range": [0, 0.05]}' --out runs/slope
    python train.py --env-kwargs '{"slope_range": [0, 0.2]}' --gait-library 32 --out runs/library
    python train.py sweep --grid '{"seed": [0, 1, 2, 3]}' --out runs/sweep   # on Ray Tune (train.py sweep -h)

Writes into --out: model.zip (model.npy for cma/random), metrics.json, gait.json, report.png, gait.gif,
curve.json, checkpoints/ (with manifest.json), tensorboard/ and, with --gait-library, gait_library.json;
prints a summary table.
"""

from __future__ import annotations

import sys
from pathlib import Path

from agents.training import TrainOptions, parse_options, train
from crawler_env.envs.warmup import cold


def parse_args(argv: list[str] | None = None) -> TrainOptions:
    return parse_options(argv, description=__doc__)


def summary(metrics: dict) -> str:
    rows = [("learned (" + metrics["options"]["algo"] + ")", metrics["learned"]["guaranteed_velocity"])]
    rows += [(name, b["guaranteed_velocity"]) for name, b in metrics["baselines"].items()]
    chk = metrics["convergence_check"]
    lines = ["", f"{'gait':<16}{'guaranteed velocity (mm/s)':>28}", "-" * 44]
    lines += [f"{name:<16}{1e3 * v:>28.3f}" for name, v in rows]
    frac = metrics["fraction_of_cma"]
    lines += [
        "-" * 44,
        f"fraction of CMA-ES: {frac:.3f}" if frac else "fraction of CMA-ES: n/a",
        f"unique gait: {chk['unique']}; converges regardless of initial state: {chk['converges_regardless']} "
        f"({len(chk['v0'])} initial states: {chk['verdict']})",
        *([f"closed loop: {metrics['closed_loop_check']['verdict']}"] if metrics.get("closed_loop_check") else []),
        *(
            [f"closed loop's slowest regime: {frac_cl:.3f} of CMA-ES's best fixed gait"]
            if (frac_cl := metrics.get("closed_loop_fraction_of_cma")) is not None
            else []
        ),
        *(
            [
                f"held-out contexts: normalised score mean {ctx['mean_score']:.3f}, worst {ctx['worst_score']:.3f}; "
                f"at least the blind gait's reward everywhere: {ctx['beats_blind']}, "
                f"where the blind gait is not the optimum: {ctx['beats_blind_elsewhere']}"
            ]
            if (ctx := metrics.get("contextual"))
            else []
        ),
        *(
            [
                f"gait library: {lib['evaluations'] // lib['budget']} gaits, CMA-ES {lib['budget']} evaluations each at "
                f"training contexts ({lib['seconds']:.1f} s of the training time)"
            ]
            if (lib := metrics.get("gait_library"))
            else []
        ),
        *(
            ["(on terrains, --gait-library 32 has PPO choose among gaits CMA-ES optimised at training contexts: README)"]
            if metrics.get("contextual") and not metrics.get("gait_library") and metrics["options"]["algo"] == "ppo"
            else []
        ),
        f"training time: {metrics['timings']['train_seconds']:.1f} s",
        *(
            [f"compiling the solver (a cold cache, once per install; two processes): {warm:.1f} s before training"]
            if (warm := metrics["timings"].get("warm_up_seconds", 0.0)) >= 1.0
            else []
        ),
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["sweep"]:  # train.py sweep ...: many runs on Ray Tune (agents.sweep)
        from agents.sweep import main as sweep_main

        return sweep_main(argv[1:])
    try:
        opts = parse_args(argv)
        if cold():  # a fresh install's first run: why nothing shows for half a minute
            print("compiling the solver's kernels (once per install, cached afterwards) ...", file=sys.stderr, flush=True)
        metrics = train(opts)
    except (ValueError, TypeError, OSError) as err:  # bad options or an unwritable --out: a message, no traceback
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(summary(metrics))
    print(f"outputs in {opts.out}: {', '.join(metrics['files'])}")
    if "tensorboard" in metrics["files"]:
        print(f"watch with: tensorboard --logdir {Path(opts.out) / 'tensorboard'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
