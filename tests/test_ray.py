"""Ray (the optional extra): a Tune sweep whose trials equal the same runs alone, resumable; and
CMA-ES / random search scored on Ray actors, identical to the local run. Local Ray, tiny budgets."""

import json

import numpy as np
import pytest

ray = pytest.importorskip("ray")

import train  # noqa: E402
from agents import CMAESBaseline, RandomSearchBaseline  # noqa: E402
from agents.training import TrainOptions  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_population_scored_on_actors_equals_the_local_run(local_ray):
    from agents.distributed import RayPopulationScorer

    env = "crawler_env/DiscreteGait-v0"
    kw = {"slope_range": [0.0, 0.05], "n_steps": 64}
    with RayPopulationScorer(env, kw, actors=2, min_batch=4) as scorer:
        for cls, extra in ((CMAESBaseline, {"popsize": 24}), (RandomSearchBaseline, {"batch": 40})):
            local = cls(env, kw, seed=5, **extra).learn(96)
            remote = cls(env, kw, seed=5, scorer=scorer, **extra).learn(96)
            assert [c[:2] for c in local.curve] == [c[:2] for c in remote.curve]
            np.testing.assert_array_equal(local.best_action, remote.best_action)


def test_sweep_trials_equal_runs_alone_and_resume(local_ray, tmp_path, capsys, monkeypatch):
    from agents import sweep as sweep_module
    from agents.sweep import sweep, trial_options

    warmed = []
    warm_up = sweep_module.warm_up
    monkeypatch.setattr(sweep_module, "warm_up", lambda env, kwargs: warmed.append((env, kwargs)) or warm_up(env, kwargs))
    base = TrainOptions(algo="cma", timesteps=48, context_budget=0, progress_bar=False, animation=False)
    grid = {"seed": [0, 1], "env_kwargs.slope_range": [[0.0, 0.0], [0.05, 0.05]]}
    result = sweep(base, tmp_path / "sw", grid=grid)
    assert len(result.rows) == 4 and not any(r["error"] for r in result.rows)
    # the driver fills a cold cache once per env of the grid before the trials start (a warm one: nothing to do)
    assert warmed == [(base.env, {"slope_range": [0.0, 0.0]}), (base.env, {"slope_range": [0.05, 0.05]})]
    for row in result.rows:  # each trial wrote the ordinary run folder, and equals the same options run alone
        opts = trial_options(json.loads(json.dumps(base.__dict__)), {k: row[k] for k in grid}, tmp_path / "alone")
        alone = train.train(opts)
        trial = json.loads((tmp_path / "sw" / "trials" / opts.out.split("/")[-1] / "metrics.json").read_text())
        assert (
            trial["learned"] == json.loads(json.dumps(alone["learned"]))
            and row["guaranteed_velocity"] == alone["learned"]["guaranteed_velocity"]
        )
    for name in ("results.csv", "results.json", "results.md", "sweep.png"):
        assert (tmp_path / "sw" / name).stat().st_size > 0
    with pytest.raises(FileExistsError, match="--resume"):
        sweep(base, tmp_path / "sw", grid=grid)
    again = sweep(base, tmp_path / "sw", resume=True)  # finished trials are not rerun
    assert [r["guaranteed_velocity"] for r in again.rows] == [r["guaranteed_velocity"] for r in result.rows]
    assert train.main(["sweep", "--grid", '{"sede": [1]}', "--out", str(tmp_path / "bad")]) == 2
    assert "sweep key 'sede'" in capsys.readouterr().err
