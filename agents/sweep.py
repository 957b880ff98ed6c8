"""Sweeps of ``train.py`` runs on Ray Tune: seeds, algorithms, env keywords, hyperparameters.

    python train.py sweep --grid '{"seed": [0, 1, 2, 3]}' --out runs/sweep --timesteps 4096
    python train.py sweep --grid '{"algo": ["ppo", "sac"], "env_kwargs.slope_range": [[0, 0], [0, 0.1]]}'
    python train.py sweep --search '{"env_kwargs.actuation_cost_weight": {"uniform": [0, 0.1]}}' --samples 8
    python train.py sweep --grid '{"hyperparams.ent_coef": [0, 0.01], "seed": [0, 1]}'
    python train.py sweep ... --resume                 # continue an interrupted sweep in --out
    python train.py sweep ... --address ray://head:10001   # on a cluster instead of local Ray

Each trial is the ordinary training run (``agents.training.train``) writing its ordinary folder
under ``<out>/trials/<name>``, so a trial's result is that of the same options run alone (the
solver is bit-identical for any thread count; torch runs on one thread). Keys of the space are
``TrainOptions`` fields, ``env_kwargs.<keyword>`` or ``hyperparams.<name>`` (an override of the
algorithm's defaults, as ``train.py --hyperparams``); a list is a grid, ``{"uniform": [a, b]}``,
``{"loguniform": [a, b]}``, ``{"randint": [a, b]}`` or ``{"choice": [...]}`` a search space
sampled ``--samples`` times. The sweep writes ``results.csv``, ``results.json``, a table on
stdout and ``sweep.png`` comparing the trials. Local Ray uses every core, ``--cpus-per-trial``
each (also the trial's numba thread count).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crawler_env.envs.warmup import warm_up

from .outputs import write_json, write_text
from .training import JSON_OPTIONS, TrainOptions, parse_options, train

log = logging.getLogger(__name__)
SAMPLERS = ("uniform", "loguniform", "randint", "choice")
COLUMNS = ("guaranteed_velocity", "fraction_of_cma", "converges_regardless", "train_seconds")


def _tune_space(grid: dict[str, Any], search: dict[str, Any]) -> dict[str, Any]:
    """Ray Tune's param space from the JSON grid (lists) and search space ({sampler: args})."""
    from ray import tune

    fields = {f.name for f in dataclasses.fields(TrainOptions)} - {"out", "resume", "force"}
    space: dict[str, Any] = {}
    for key, values in {**grid, **search}.items():
        name = key.split(".", 1)[0]
        if name not in fields or (name in JSON_OPTIONS) != ("." in key):
            raise ValueError(
                f"sweep key {key!r}: use a TrainOptions field {sorted(fields - set(JSON_OPTIONS))}, env_kwargs.<keyword> "
                "or hyperparams.<name>"
            )
        if key in grid:
            if not isinstance(values, list) or not values:
                raise ValueError(f"--grid {key!r} must be a non-empty list of values")
            space[key] = tune.grid_search(values)
        else:
            if not isinstance(values, dict) or len(values) != 1 or next(iter(values)) not in SAMPLERS:
                raise ValueError(f"--search {key!r} must be one of {{sampler: args}} with sampler in {SAMPLERS}")
            ((sampler, args),) = values.items()
            space[key] = getattr(tune, sampler)(args) if sampler == "choice" else getattr(tune, sampler)(*args)
    if not space:
        raise ValueError("give --grid or --search: nothing to sweep")
    return space


def trial_options(base: dict[str, Any], config: dict[str, Any], root: Path) -> TrainOptions:
    """The ``TrainOptions`` of one trial: ``base`` with the trial's values, its own folder under ``root``."""
    values = dict(base, **{n: dict(base.get(n, {})) for n in JSON_OPTIONS})
    for key, v in config.items():
        field_name, _, entry = key.partition(".")
        if entry:
            values[field_name][entry] = v
        else:
            values[key] = v
    name = ",".join(f"{_label(k)}={_short(v)}" for k, v in sorted(config.items())) or "base"
    out = root / "trials" / re.sub(r"[^A-Za-z0-9=,._+-]", "_", name)
    return TrainOptions(**{**values, "out": str(out), "progress_bar": False})


def _label(key: str) -> str:
    """A sweep key as trial names and plots show it: ``env_kwargs.slope_range`` as ``slope_range``."""
    return key.partition(".")[2] or key


def _short(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else json.dumps(v).replace(" ", "") if isinstance(v, (list, dict)) else str(v)


def _run_trial(config: dict[str, Any], base: dict[str, Any], root: str, threads: int) -> None:
    """One trial in a Ray worker: the ordinary training run, its summary reported to Tune."""
    import numba
    from ray import tune

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    opts = trial_options(base, config, Path(root))
    out = Path(opts.out)
    manifest = out / "checkpoints" / "manifest.json"
    if out.exists() and any(out.iterdir()):  # a trial interrupted and restarted: continue or redo its own folder
        opts = dataclasses.replace(
            opts, resume=manifest.exists() and opts.algo in ("ppo", "sac", "td3"), force=not manifest.exists()
        )
    metrics = train(opts)
    tune.report(
        {
            "guaranteed_velocity": metrics["learned"]["guaranteed_velocity"],
            "fraction_of_cma": metrics["fraction_of_cma"],
            "converges_regardless": bool(metrics["converges_regardless"]),
            "train_seconds": metrics["timings"]["train_seconds"],
            "out": opts.out,
        }
    )


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep.

    Attributes:
        rows: per trial, its swept values, ``guaranteed_velocity`` (m/s), ``fraction_of_cma``,
            ``converges_regardless``, ``train_seconds``, ``out`` (its folder) and ``error`` (None if it ran).
        keys: the swept keys.
        folder: the sweep folder (results.csv, results.json, results.md, sweep.png, trials/, tune/).
    """

    rows: list[dict[str, Any]]
    keys: list[str]
    folder: Path

    def table(self) -> str:
        """The trials as a Markdown table."""
        return results_table(self.rows, self.keys)


def sweep(
    base: TrainOptions,
    out: str | Path,
    grid: dict[str, Any] | None = None,
    search: dict[str, Any] | None = None,
    samples: int = 1,
    address: str | None = None,
    resume: bool = False,
    cpus_per_trial: int = 1,
    max_concurrent: int = 0,
) -> SweepResult:
    """Run the sweep on Ray Tune (a ``SweepResult``: one row per trial, its values, results and folder).

    Raises:
        ValueError: for a bad space, ``samples < 1``, or ``--resume`` without a sweep in ``out``.
        FileExistsError: ``out`` holds a sweep already and ``resume`` is False.
    """
    import ray
    from ray import tune

    if samples < 1 or cpus_per_trial < 1 or max_concurrent < 0:
        raise ValueError("samples and cpus_per_trial must be >= 1, max_concurrent >= 0")
    root = Path(out).resolve()
    space = _tune_space(grid or {}, search or {}) if not resume or grid or search else {}
    base_values = dataclasses.asdict(base)
    envs = {}
    for v in _grid_points(grid or {}):  # every grid point is a valid run before any trial starts
        opts = trial_options(base_values, v, root)
        opts.validate()
        envs[json.dumps([opts.env, opts.env_kwargs], sort_keys=True, default=repr)] = (opts.env, opts.env_kwargs)
    storage = root / "tune"
    if (storage / "sweep").exists() and not resume:
        raise FileExistsError(f"{root} holds a sweep already: pass --resume to continue it or choose another --out")
    if resume and not (storage / "sweep").exists():
        raise ValueError(f"--resume: no sweep in {root}")
    root.mkdir(parents=True, exist_ok=True)
    if address is None:  # local trials share this machine's numba cache: a cold one is filled here once, not in each trial
        for env_id, env_kwargs in envs.values():
            warm_up(env_id, env_kwargs)
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, configure_logging=False, log_to_driver=False)
    trainable = tune.with_resources(
        tune.with_parameters(_run_trial, base=base_values, root=str(root), threads=cpus_per_trial), {"cpu": cpus_per_trial}
    )
    if resume:
        tuner = tune.Tuner.restore(str(storage / "sweep"), trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space=space,
            # one worker process per concurrent slot: imports and numba's loaded kernels serve every later trial
            tune_config=tune.TuneConfig(num_samples=samples, max_concurrent_trials=max_concurrent or None, reuse_actors=True),
            run_config=tune.RunConfig(name="sweep", storage_path=str(storage), verbose=0),
        )
    rows, keys = _result_rows(tuner.fit())
    _write_results(root, rows, keys)
    return SweepResult(rows, keys, root)


def _result_rows(grid_result) -> tuple[list[dict[str, Any]], list[str]]:
    """One row per trial of a Tune ``ResultGrid`` (its values, results, folder and error), in the order
    of its values; and the names of the values swept."""
    rows = []
    for r in grid_result:
        if r.error:
            log.error("trial %s failed: %s", r.path, r.error)
        row = {k: v for k, v in (r.config or {}).items()}
        row.update({k: (r.metrics or {}).get(k) for k in (*COLUMNS, "out")})
        row["error"] = str(r.error) if r.error else None
        rows.append(row)
    keys = sorted({k for r in grid_result for k in (r.config or {})})
    rows.sort(key=lambda row: json.dumps({k: row.get(k) for k in keys}, default=str))
    return rows, keys


def _grid_points(grid: dict[str, list]) -> list[dict[str, Any]]:
    import itertools

    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def results_table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """The trials as a Markdown table: swept values, guaranteed velocity (mm/s), fraction of CMA-ES, verdict."""
    head = [*keys, "velocity (mm/s)", "fraction of CMA-ES", "converges regardless", "train s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        v, f = row["guaranteed_velocity"], row["fraction_of_cma"]
        cells = [_short(row.get(k)) for k in keys]
        cells += ["failed" if row["error"] else f"{1e3 * v:.3f}", "-" if f is None else f"{f:.3f}"]
        cells += [str(row["converges_regardless"]), "-" if row["train_seconds"] is None else f"{row['train_seconds']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _write_results(root: Path, rows: list[dict[str, Any]], keys: list[str]) -> None:
    write_json(root / "results.json", rows)
    names = [*keys, *COLUMNS, "out", "error"]
    with open(root / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names, extrasaction="ignore")
        w.writeheader()
        w.writerows({k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in row.items()} for row in rows)
    write_text(root / "results.md", results_table(rows, keys) + "\n")
    _plot(root / "sweep.png", rows, keys)


def _plot(path: Path, rows: list[dict[str, Any]], keys: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = ["\n".join(f"{_label(k)}={_short(row.get(k))}" for k in keys) for row in rows]
    v = [1e3 * (row["guaranteed_velocity"] or 0.0) for row in rows]
    colours = ["C0" if row["converges_regardless"] else "C3" for row in rows]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(rows) + 2), 4.5), dpi=90)
    ax.bar(range(len(rows)), v, color=colours)
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set(ylabel="guaranteed velocity (mm/s)", title=f"sweep: {len(rows)} trials (red: depends on the initial state or failed)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """``train.py sweep``: the sweep options here, every other option is the base run's (``train.py -h``)."""
    import sys

    parser = argparse.ArgumentParser(
        prog="train.py sweep", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--grid", type=json.loads, default={}, help="JSON object: key -> list of values (every combination)")
    parser.add_argument("--search", type=json.loads, default={}, help='JSON object: key -> {"uniform": [a, b]}, ...')
    parser.add_argument("--samples", type=int, default=1, help="samples of the search space (per grid point)")
    parser.add_argument("--out", default="runs/sweep", help="sweep folder: trials/, tune/, results.csv, sweep.png")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray on this machine)")
    parser.add_argument("--resume", action="store_true", help="continue the interrupted sweep in --out")
    parser.add_argument("--cpus-per-trial", type=int, default=1, help="CPUs (and numba threads) per trial")
    parser.add_argument("--max-concurrent", type=int, default=0, help="at most this many trials at once (0: as CPUs allow)")
    args, rest = parser.parse_known_args(argv)
    try:
        base = parse_options(rest, prog="train.py sweep (base run options)")
        if not isinstance(args.grid, dict) or not isinstance(args.search, dict):
            raise ValueError("--grid and --search must be JSON objects")
        result = sweep(
            base,
            args.out,
            args.grid,
            args.search,
            args.samples,
            args.address,
            args.resume,
            args.cpus_per_trial,
            args.max_concurrent,
        )
    except (ValueError, TypeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(result.table())
    files = "results.csv, results.json, results.md, sweep.png"
    print(f"\nsweep results in {result.folder}: {files}; trials in {result.folder / 'trials'}")
    return 1 if any(row["error"] for row in result.rows) else 0
