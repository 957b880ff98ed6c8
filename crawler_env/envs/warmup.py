"""An env's kernels compiled in two processes at once, on a cold cache.

A fresh install compiles each kernel on its first call, one after another: 45-55 s of one core for
the default env (2-core VM), nearly all of it numba's type inference, which nothing parallelises
within a process. But numba caches every compiled function on its own, callees included, and the
kernels that integrate share their step (``_kernels._step`` and what calls it). So ``warm_up``
splits the work between this process and ``python -m crawler_env.envs.warmup ENV_ID [KWARGS_JSON]``:

1. each rehearses the env's paths with every kernel run in Python (``tiers.rehearsal``: a reset and
   steps of the env and of its native vector env if it has one, the limit cycle, profile and
   convergence of its nominal gait, its decoding: about a second), recording each kernel's first
   arguments;
2. the second process compiles, on them, the kernels that integrate for the checks (``SECOND``:
   orbits, trajectories, periods; the shared step comes first, with the first of them), while this one
   compiles the others (sampling, bounds, tables, decoding), each into numba's cache;
3. this one waits until the second has cached the step, then compiles the attractor search, which finds
   the step, and the tables it compiled itself, in the cache, then a chain space's gaits in compiled code
   throughout (``gaits._solve_chain_block``, which the rehearsal records without running: it runs only
   compiled), which finds the search there, and waits for the second; the run then loads every kernel
   from the cache.

Results do not change: the cache holds the machine code this process would have compiled for the
same argument types (numba checks the source and the types before it loads any).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np

from .. import _kernels, tiers
from ..limit_cycle import converge, limit_cycle

FUSED = "_solve_chain_block"
"""A chain space's gaits in compiled code throughout (``gaits._solve_chain_block``): the rehearsal records it
without running it (it runs only compiled); it holds the search, and this process compiles it right after."""
STEPPING = frozenset({"_attractor_block", "iterate_orbits", "period_map_batch", "trajectory", FUSED})
"""The kernels that call the integration step (``_kernels._step``)."""
SECOND = STEPPING - {"_attractor_block", FUSED}
"""What the second process compiles: the stepping kernels of the checks (this one compiles the search)."""


def cold() -> bool:
    """Whether numba's cache holds no machine code of the integration step at all (a fresh install, or
    an edit of the kernels): the case where ``warm_up`` pays."""
    return not tiers.has_cached_code(_kernels._step)


def warm_up(env_id: str, env_kwargs: dict[str, Any] | None = None, timeout: float = 600.0) -> list[str]:
    """On a cold cache, compile ``env_id``'s kernels in two processes at once; nothing on a warm one.

    Args:
        env_id: a registered id (``crawler_env.envs.ENV_IDS``).
        env_kwargs: its keywords, as ``gym.make`` takes them (JSON values).
        timeout: the longest wait for the second process, s (past it, it is stopped: what it had
            compiled stays cached, the rest compiles here).

    Returns:
        The kernels compiled in this process, in that order ([] on a warm cache, for keywords that
        are not JSON values, and where the rehearsal failed: the run then compiles as it goes, and
        reports the failure itself).
    """
    if not cold():
        return []
    try:
        command = [sys.executable, "-m", __name__, env_id, json.dumps(env_kwargs or {})]
    except (TypeError, ValueError):  # keywords the second process cannot be given (not JSON): compiled as the run goes
        return []
    helper = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    names: list[str] = []
    try:
        calls = rehearsed(env_id, env_kwargs)
        deadline = time.monotonic() + timeout
        before, _, after = plan(list(calls))
        names = _compile(calls, before)
        _wait_for_step(helper, deadline)
        names += _compile(calls, after)  # while the second compiles its last kernels
        helper.wait(max(0.0, deadline - time.monotonic()))
    except Exception:  # noqa: BLE001  a speed-up only: whatever failed here fails again, with its reason, in the run
        pass
    finally:
        if helper.poll() is None:
            helper.terminate()
            helper.wait()
        tiers.reread_cache()  # the second process's kernels: in the cache now, for ``tiers.prefers_python`` too
    return names


def _wait_for_step(helper: subprocess.Popen, deadline: float) -> None:
    """Until the second process has cached the integration step (it compiles it first), has ended, or the
    ``time.monotonic`` deadline."""
    while helper.poll() is None and time.monotonic() < deadline and not tiers.has_cached_code(_kernels._step):
        time.sleep(0.1)


def rehearse(env_id: str, env_kwargs: dict[str, Any] | None = None) -> None:
    """What a training run of ``env_id`` asks of the kernels, once: a reset and steps of the env and of
    its native vector env, the limit cycle (with its profile), convergence and decoding of its nominal gait."""
    kwargs = env_kwargs or {}
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(2):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    if gym.spec(env_id).vector_entry_point is not None:  # a native vector env (else its copies step as the env does)
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
        vec.action_space.seed(0)
        vec.reset(seed=0)
        vec.step(vec.action_space.sample())
    task = env.unwrapped.task
    action = np.zeros(task.dim)
    sampled = task.sample(action)
    lc = limit_cycle(sampled, task.n_steps)
    converge(sampled, np.array([lc.alpha, lc.beta + sampled.velocity_scale[0]]), lc, task.n_steps)
    task.space.decode(action, task.n_steps)


def rehearsed(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[str, tuple]:
    """``rehearse`` in a ``tiers.rehearsal``: each kernel's name and (kernel, arguments of its first
    call), in the order of the calls."""
    with tiers.rehearsal() as calls:
        rehearse(env_id, env_kwargs)
    return {kernel.py_func.__name__: (kernel, args) for kernel, args in calls.items()}


def plan(names: list[str]) -> tuple[list[str], list[str], list[str]]:
    """Who compiles which of the kernels ``names`` (in the order of their first calls), in which order:
    this process first (the kernels that do not integrate, in call order), the second process (``SECOND``,
    the last called first: the shared step comes with the first), this process once the second has cached
    the step (the search, which then finds it in the cache, then ``FUSED``, which finds the search there)."""
    before = [n for n in names if n not in STEPPING]
    second = [n for n in names[::-1] if n in SECOND]
    after = [n for n in names if n in STEPPING and n not in SECOND]
    after.sort(key=lambda n: n == FUSED)
    return before, second, after


def _compile(calls: dict[str, tuple], names: list[str]) -> list[str]:
    for name in names:
        kernel, args = calls[name]
        kernel(*args)  # each writes its outputs from its inputs alone (``tiers``): rerunning one is harmless
    return names


def main(argv: list[str]) -> None:
    """The second process: ``ENV_ID [ENV_KWARGS_JSON]``."""
    calls = rehearsed(argv[0], json.loads(argv[1]) if len(argv) > 1 else {})
    _compile(calls, plan(list(calls))[1])


if __name__ == "__main__":
    main(sys.argv[1:])
