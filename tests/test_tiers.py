"""The kernels' two tiers (``crawler_env.tiers``): Python runs the kernels' own source bit for bit as
numba's machine code does, so a fresh process computes its first limit cycles without compiling."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from test_properties import crawlers

import crawler_env as ce
from crawler_env import _kernels as K
from crawler_env import examples as ex
from crawler_env import tiers
from crawler_env.body_gaits import BodyGaitSpace
from crawler_env.gaits import DiscreteGaitSpace
from crawler_env.tasks import GaitTask


@contextlib.contextmanager
def tier(which: str, budget: float = float("inf")):
    """Every kernel call in ``which`` tier (``"python"``: begun there, within ``budget`` s); after it, the
    suite's compiled tier again (budget 0)."""
    prefers = tiers.prefers_python
    tiers.prefers_python = lambda kernel, args: which == "python"
    tiers.set_interpret_seconds(budget)
    try:
        yield
    finally:
        tiers.prefers_python = prefers
        tiers.set_interpret_seconds(0.0)


def in_tier(which: str, f, *args):
    """``f(*args)`` with every kernel call in one tier (``"python"`` or ``"compiled"``), checked to have run there."""
    before = dict(tiers.counts)
    with tier(which):
        out = f(*args)
    assert tiers.counts["rerun"] == before.get("rerun", 0), "a Python call fell back to the compiled tier"
    assert (tiers.counts["interpreted"] > before.get("interpreted", 0)) == (which == "python")
    return out


def _arrays(obj) -> dict:
    """Every number a result holds, by field: what both tiers must give bit for bit."""
    if hasattr(obj, "_asdict"):
        obj = obj._asdict()
    elif hasattr(obj, "__dataclass_fields__"):
        obj = {k: getattr(obj, k) for k in obj.__dataclass_fields__}
    out = {}
    for k, v in obj.items():
        if isinstance(v, (tuple, list)) and v and hasattr(v[0], "__dataclass_fields__"):
            for j, item in enumerate(v):
                out |= {f"{k}{j}.{kk}": vv for kk, vv in _arrays(item).items()}
        elif hasattr(v, "__dataclass_fields__"):
            out |= {f"{k}.{kk}": vv for kk, vv in _arrays(v).items()}
        elif isinstance(v, (int, float, bool, np.ndarray, tuple)) and not isinstance(v, str):
            out[k] = np.asarray(v, dtype=float)
    return out


def _assert_identical(a, b):
    fa, fb = _arrays(a), _arrays(b)
    assert fa.keys() == fb.keys() and fa
    for k in fa:
        np.testing.assert_array_equal(fa[k], fb[k], err_msg=k)


def _solve(crawler):
    lc = ce.limit_cycle(crawler, n_steps=64)
    pm = ce.poincare(crawler, np.linspace(-0.5, 0.5, 5) * float(crawler.sample(64).velocity_scale[0]), n_steps=64)
    tr = ce.simulate(crawler, 0.0, 2, n_steps=64)
    return lc, pm, tr


@settings(max_examples=12)
@given(crawlers())
def test_both_tiers_give_the_same_limit_cycles_poincare_maps_and_motions_bit_for_bit(crawler):
    # every friction family (Stribeck, Bingham, viscous, lifted feet), slopes, massless nodes
    for a, b in zip(in_tier("python", _solve, crawler), in_tier("compiled", _solve, crawler)):
        _assert_identical(a, b)


def test_both_tiers_agree_on_gait_batches_bodies_and_chain_geometry():
    rng = np.random.default_rng(5)
    space, bodies = DiscreteGaitSpace(), BodyGaitSpace(cells=12)
    acts, body_acts = rng.uniform(-1, 1, (6, space.dim)), rng.uniform(-1, 1, (3, bodies.dim))
    ctx = np.column_stack([rng.uniform(0, 0.2, 6), rng.uniform(0.7, 1.3, 6), rng.uniform(0.8, 1.2, 6)])

    def run():
        task = GaitTask(space).evaluate(acts, ctx)
        body = ce.limit_cycles(bodies.sample(body_acts), strict=False)
        chain = ce.models.chain_positions(rng_links, np.arange(1.0, 10.0))
        rel = ce.models.relative_to_barycentre(rng_links, np.arange(1.0, 9.0))
        return task.reward, task.alpha, task.beta, task.residual, body.velocity_low, body.velocity_high, chain, rel

    rng_links = rng.uniform(0.01, 0.1, (4, 8))
    for a, b in zip(in_tier("python", run), in_tier("compiled", run)):
        np.testing.assert_array_equal(a, b)
    body = ex.body_dry(cells=12, middle_mu=0.5)
    for a, b in zip(in_tier("python", _solve, body), in_tier("compiled", _solve, body)):
        _assert_identical(a, b)


def _episode(env_id: str) -> list:
    env = gym.make(env_id)
    env.action_space.seed(3)
    out = list(env.reset(seed=4))
    for _ in range(2):
        out += list(env.step(env.action_space.sample()))
    env.close()
    return out


@pytest.mark.parametrize("env_id", sorted(i for i in gym.registry if i.startswith("crawler_env/")))
def test_every_registered_env_steps_the_same_in_both_tiers(env_id):
    python, compiled = in_tier("python", _episode, env_id), in_tier("compiled", _episode, env_id)
    for a, b in zip(python, compiled):
        if isinstance(a, dict):
            assert a.keys() == b.keys()
            for k in a:
                np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)
        else:
            np.testing.assert_array_equal(a, b)


def test_a_call_past_the_budget_stops_at_a_step_and_runs_compiled():
    crawler = ex.ex_strib()
    expected = ce.limit_cycle(crawler)
    reruns = tiers.counts["rerun"]
    with tier("python", 1e-4):  # far less than the Stribeck example needs in Python
        got = ce.limit_cycle(crawler)
        assert tiers.interpret_seconds() == 0.0
    assert tiers.counts["rerun"] > reruns
    _assert_identical(got, expected)


def test_a_call_that_fails_in_python_reruns_compiled(monkeypatch):
    def fails(*args):
        raise ZeroDivisionError("float division by zero")  # where numba's error model gives inf

    expected = ce.limit_cycle(ex.default_crawler())
    monkeypatch.setattr(tiers, "twin", lambda kernel: fails)
    with tier("python", 10.0):
        got = ce.limit_cycle(ex.default_crawler())
    _assert_identical(got, expected)


def test_a_division_by_zero_raises_in_both_tiers_where_numba_raises():
    # numba's "python" error model raises on x / 0 where numpy scalars in Python would give nan
    lengths, massless = np.ones((2, 2)), np.zeros(3)
    with pytest.raises(ZeroDivisionError):
        ce.models.chain_positions(lengths, massless)
    reruns = tiers.counts["rerun"]
    with tier("python", 10.0), pytest.raises(ZeroDivisionError):
        ce.models.chain_positions(lengths, massless)
    assert tiers.counts["rerun"] == reruns + 1


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "soon"])
def test_the_budget_refuses_what_is_not_a_number_of_seconds(bad):
    with pytest.raises(ValueError, match="number of seconds >= 0"):
        ce.set_interpret_seconds(bad)


FRESH = """
import json, sys, crawler_env as ce
from numba.core.dispatcher import Dispatcher
from crawler_env import examples, _kernels, tiers, gaits, models
lc = ce.limit_cycle(examples.default_crawler())
compiled = [n for m in (_kernels, gaits, models) for n, d in vars(m).items() if isinstance(d, Dispatcher) and d.overloads]
print(json.dumps({"v": lc.average_velocity, "alpha": lc.alpha, "unique": lc.unique, "compiled": compiled,
                  "interpreted": tiers.counts["interpreted"], "left": ce.interpret_seconds()}))
"""


def test_a_fresh_process_with_an_empty_cache_computes_its_first_limit_cycle_without_compiling(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != tiers.ENV_VAR}  # the default budget
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    done = subprocess.run([sys.executable, "-c", FRESH], capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.splitlines()[-1])
    assert got["compiled"] == [] and got["interpreted"] > 0
    assert 0.0 < got["left"] < 5.0
    assert not any((tmp_path / "cache").rglob("*.nbi"))  # nothing compiled, nothing cached
    lc = ce.limit_cycle(ex.default_crawler())  # this process: compiled
    assert (got["v"], got["alpha"], got["unique"]) == (lc.average_velocity, lc.alpha, lc.unique)


def test_a_budget_that_is_not_a_number_of_seconds_stops_the_import_with_the_reason():
    env = dict(os.environ, **{tiers.ENV_VAR: "a while"})
    done = subprocess.run([sys.executable, "-c", "import crawler_env"], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode != 0
    assert f"{tiers.ENV_VAR} must be a number of seconds >= 0, got 'a while'" in done.stderr


def test_a_kernel_with_machine_code_in_memory_runs_compiled():
    ce.limit_cycle(ex.default_crawler())  # compiled in this process (the suite's budget is 0)
    tiers.set_interpret_seconds(10.0)
    try:
        assert K._attractor_block.overloads and not tiers.prefers_python(K._attractor_block, ())
    finally:
        tiers.set_interpret_seconds(0.0)


TOY = """
from numba import njit


@njit(cache=True)
def twice(x):
    return 2 * x
"""
TOY_CALLS = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from crawler_env import tiers
from toy_kernel import twice
out = [tiers.call(twice, np.arange(3.0)).tolist(), tiers.counts["interpreted"]]
out += [float(tiers.call(twice, 1.5)), tiers.counts["interpreted"]]
print(json.dumps(out))
"""


def test_machine_code_cached_for_other_argument_types_leaves_a_call_in_python(tmp_path):
    (tmp_path / "toy_kernel.py").write_text(TOY)
    env = {k: v for k, v in os.environ.items() if k != tiers.ENV_VAR} | {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run(code: str) -> list:
        done = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=300, env=env)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.splitlines()[-1])

    assert run(TOY_CALLS) == [[0.0, 2.0, 4.0], 1, 3.0, 2]  # an empty cache: both calls in Python
    assert not any((tmp_path / "cache").rglob("*.nbi"))
    run("import sys; sys.path.insert(0, sys.argv[1]); from toy_kernel import twice; print(twice(1.5))")  # compiles the scalar one
    assert run(TOY_CALLS) == [[0.0, 2.0, 4.0], 1, 3.0, 1]  # the array call runs in Python, the scalar one loads it
