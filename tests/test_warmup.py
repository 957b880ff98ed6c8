"""Kernels compiled in a second process on a cold cache (``crawler_env.envs.warmup``): a rehearsal in
Python records what a run calls, and the machine code compiled from it is what the run then loads."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import crawler_env as ce
import train
from agents import training
from agents.training import TrainOptions
from crawler_env import examples as ex
from crawler_env import tiers
from crawler_env.envs import ENV_IDS, warmup


def _names(calls: dict) -> list[str]:
    return [kernel.py_func.__name__ for kernel in calls]


def test_a_rehearsal_runs_the_kernels_in_python_bit_for_bit_and_records_their_first_calls_in_order():
    compiled = ce.limit_cycle(ex.default_crawler())  # the suite compiles (budget 0)
    before = tiers.counts["interpreted"]
    with tiers.rehearsal() as calls:
        rehearsed = ce.limit_cycle(ex.default_crawler())
    assert tiers.counts["interpreted"] > before
    names = _names(calls)
    assert names.index("_summary_block") < names.index("_attractor_block") < names.index("trajectory")
    assert len(set(names)) == len(names)
    for field in ("alpha", "beta", "average_velocity", "derivative", "residual", "periods", "unique", "message"):
        assert getattr(rehearsed, field) == getattr(compiled, field), field
    np.testing.assert_array_equal(rehearsed.profile.velocity, compiled.profile.velocity)
    after = tiers.counts["interpreted"]
    ce.limit_cycle(ex.default_crawler())  # compiled again once the rehearsal is over
    assert tiers.counts["interpreted"] == after


def test_rehearsals_do_not_nest():
    with tiers.rehearsal():
        with pytest.raises(RuntimeError, match="already running"):
            with tiers.rehearsal():
                pass
    with tiers.rehearsal() as calls:  # and the refused one left the first one's state intact
        ce.limit_cycle(ex.default_crawler())
    assert "_attractor_block" in _names(calls)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_rehearses_in_python_the_kernels_its_training_run_compiles(env_id):
    with tiers.rehearsal() as calls:
        warmup.rehearse(env_id, {"n_steps": 64})
    names = _names(calls)
    # the sampler, the bounds, the search, the checks' profile and orbits; the control env's periods
    sampler = "_body_block" if env_id.endswith("ContinuousGait-v0") else "_sample_block"
    chains = env_id.endswith("DiscreteGait-v0")  # its steps solve chain gaits: recorded first, run only compiled
    assert names[: 2 + chains] == ["_solve_chain_block"] * chains + [sampler, "_summary_block"]
    assert {"_attractor_block", "trajectory", "iterate_orbits"} <= set(names)
    assert ("period_map_batch" in names) == env_id.endswith("DiscreteControl-v0")
    assert all(args[0] == 0 for kernel, args in calls.items() if kernel.py_func.__name__.endswith("_block"))


FRESH = """
import json, sys
import numpy as np
from numba.core import event
import crawler_env as ce
from crawler_env.envs import warmup, discrete_gait_task
ce.set_interpret_seconds(0.0)
cold = warmup.cold()
here = warmup.warm_up(sys.argv[1], {"n_steps": 64})
compiled = []
class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Compiles())
warmup.rehearse(sys.argv[1], {"n_steps": 64})  # every kernel compiled: the run's own calls now
task = discrete_gait_task(n_steps=64)
res = task.evaluate(np.linspace(-1, 1, task.dim))
fused = len(sys.modules["crawler_env.gaits"]._solve_chain_block.overloads)  # the gait solved in compiled code
print(json.dumps({"cold": cold, "here": here, "compiled": compiled, "cold_after": warmup.cold(), "reward": res.reward.tolist(),
                  "fused": fused}))
"""


def test_after_the_warm_up_a_run_on_a_cold_cache_loads_every_kernel_and_compiles_none(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    done = subprocess.run([sys.executable, "-c", FRESH, ENV_IDS[0]], capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.splitlines()[-1])
    assert got["cold"] is True and got["cold_after"] is False
    here = ["_sample_block", "_summary_block", "build_tables", "_decode_chains", "_attractor_block", "_solve_chain_block"]
    assert got["here"] == here
    assert got["compiled"] == []  # the integrating kernels came from the second process, through the cache
    assert got["fused"] == 1  # a chain gait in compiled code throughout, from the first evaluation on
    task = ce.envs.discrete_gait_task(n_steps=64)
    assert got["reward"] == task.evaluate(np.linspace(-1, 1, task.dim)).reward.tolist()


def test_the_warm_up_does_nothing_on_a_warm_cache(monkeypatch):
    ce.limit_cycle(ex.default_crawler())  # this process has the integration step compiled and cached
    assert not warmup.cold()
    monkeypatch.setattr(warmup.subprocess, "Popen", lambda *a, **k: pytest.fail("a second process on a warm cache"))
    assert warmup.warm_up(ENV_IDS[0]) == []


def test_the_plan_gives_the_second_process_the_checks_integration_and_this_one_the_rest_then_the_search():
    calls = ["_sample_block", "_summary_block", "_attractor_block", "build_tables", "trajectory", "iterate_orbits"]
    calls.append("_decode_chains")  # the default run's kernels, as they are first called
    before, second, after = warmup.plan(calls)
    assert before == ["_sample_block", "_summary_block", "build_tables", "_decode_chains"]
    assert second == ["iterate_orbits", "trajectory"]  # the last called first
    assert after == ["_attractor_block"]
    control = ["_sample_block", "_summary_block", "build_tables", "period_map_batch", "_attractor_block", "trajectory"]
    assert warmup.plan(control)[1] == ["trajectory", "period_map_batch"]
    assert sorted(sum(warmup.plan(calls), [])) == sorted(calls)  # each kernel once
    chains = ["_solve_chain_block", *calls]  # a chain space's env steps: its gaits in compiled code, recorded first
    assert warmup.plan(chains)[1:] == (["iterate_orbits", "trajectory"], ["_attractor_block", "_solve_chain_block"])


def test_the_warm_up_stops_a_second_process_that_outlives_its_timeout(monkeypatch):
    started, real = [], subprocess.Popen

    def popen(command, **kwargs):  # a second process that never finishes
        started.append(real([sys.executable, "-c", "import time; time.sleep(120)"], **kwargs))
        return started[-1]

    monkeypatch.setattr(warmup, "cold", lambda: True)
    monkeypatch.setattr(warmup.subprocess, "Popen", popen)
    monkeypatch.setattr(warmup, "rehearsed", lambda env_id, env_kwargs: {})
    assert warmup.warm_up(ENV_IDS[0], timeout=0.5) == []
    assert len(started) == 1 and started[0].poll() is not None  # stopped, not left running


def test_keywords_a_second_process_cannot_be_given_leave_the_compiling_to_the_run(monkeypatch):
    monkeypatch.setattr(warmup, "cold", lambda: True)
    monkeypatch.setattr(warmup.subprocess, "Popen", lambda *a, **k: pytest.fail("started with keywords it cannot read"))
    assert warmup.warm_up(ENV_IDS[0], {"slope_range": np.array([0.0, 0.1])}) == []


def test_train_warms_up_its_env_before_it_trains(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(training, "warm_up", lambda env, kwargs: asked.append((env, kwargs)) or [])
    opts = TrainOptions(algo="random", timesteps=16, out=str(tmp_path / "run"), baselines=False, progress_bar=False)
    metrics = train.train(opts)
    assert np.isfinite(metrics["learned"]["guaranteed_velocity"])
    assert asked == [(opts.env, opts.env_kwargs)]
    assert 0.0 <= metrics["timings"]["warm_up_seconds"] < 1.0  # a warm cache: nothing to compile
    assert "compiling the solver" not in train.summary(metrics)
    metrics["timings"]["warm_up_seconds"] = 31.4  # as on a cold cache
    assert "(a cold cache, once per install; two processes): 31.4 s before training" in train.summary(metrics)
