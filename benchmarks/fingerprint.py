"""Fingerprints of the solver's outputs: a change meant to be bit-identical (a faster kernel, a refactor) is.

Each item is one result hashed to the bit (every float array by its bytes, every string, every count):
the limit cycles of the paper's examples and the default crawler at several parameters, of random crawlers
of every friction family (the fuzz script's generator), of batches of random gaits of each gait space
(``GaitTask.solve``), and the observations, rewards and info of every registered env, single and vector.
``save`` writes them to a file; ``check`` recomputes them and names every item that differs. Run it in
both tiers for a kernel change: compiled (the default) and Python
(``CRAWLER_ENV_INTERPRET_SECONDS=inf`` with an empty ``NUMBA_CACHE_DIR``, slower).

    python benchmarks/fingerprint.py save /tmp/ref.npz      # on the tree before the change
    python benchmarks/fingerprint.py check /tmp/ref.npz     # on the tree after it: "N of N match"
    python benchmarks/fingerprint.py check /tmp/ref.npz --only batch,evaluate,env,vec   # a subset
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
from collections.abc import Callable, Iterator

import gymnasium as gym
import numpy as np
from fuzz_limit_cycles import _law, _link  # benchmarks/ (the script's folder is on sys.path)

import crawler_env as ce
from crawler_env import examples as ex
from crawler_env.envs import ENV_IDS, body_gait_task, discrete_gait_task


def _digest(obj: object, h: hashlib._Hash) -> None:
    """Feed ``obj`` into ``h``: arrays by dtype, shape and bytes, containers item by item."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _digest(getattr(obj, f.name), h)
    elif isinstance(obj, dict):
        for key in sorted(obj, key=str):
            h.update(str(key).encode())
            _digest(obj[key], h)
    elif isinstance(obj, (list, tuple)):
        h.update(f"seq{len(obj)}".encode())
        for x in obj:
            _digest(x, h)
    elif isinstance(obj, (np.ndarray, np.generic, float, int, bool)):
        a = np.ascontiguousarray(np.asarray(obj))
        if a.dtype == object:
            _digest(a.tolist(), h)
        else:
            h.update(f"{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
    else:
        h.update(repr(obj).encode())


def fingerprint(obj: object) -> str:
    h = hashlib.sha256()
    _digest(obj, h)
    return h.hexdigest()[:16]


def _random_crawlers(seed: int, n: int) -> Iterator[tuple[str, ce.DiscreteCrawler]]:
    rng = np.random.default_rng(seed)
    made = 0
    while made < n:
        k = int(rng.integers(2, 5))
        period = 10 ** rng.uniform(-2.5, 1)
        smu, sc = 10 ** rng.uniform(-3, 1), 10 ** rng.uniform(-7, 0)
        laws = [_law(rng, smu, sc)[0] for _ in range(k)]
        masses = tuple(rng.uniform(0.05, 1.0, k))
        try:
            links = [_link(rng, period) for _ in range(k - 1)]
            crawler = ce.DiscreteCrawler(masses=masses, friction=laws, period=period, links=links)
        except ValueError:  # no attractor: not a limit-cycle item
            continue
        made += 1
        yield f"fuzz:{seed}:{made}", crawler


def _crawlers(fuzz: int) -> Iterator[tuple[str, object]]:
    for a, T in ((1.0, 1.0), (0.3, 0.7), (2.0, 0.2)):
        yield f"ex_dry:{a}:{T}", ex.ex_dry(a, T)
        yield f"ex_drystar:{a}:{T}", ex.ex_drystar(a, T)
    for name in ("ex_strib", "ex_incomp", "ex_comp", "body_dry", "default_crawler"):
        yield name, getattr(ex, name)()
    yield from _random_crawlers(7, fuzz)


def _rollout(env, steps: int, seed: int) -> list:
    """``reset`` and ``steps`` steps of seeded random actions (a single or a vector env), then closed."""
    env.action_space.seed(seed)
    out = [env.reset(seed=seed)]
    for _ in range(steps):
        out.append(env.step(env.action_space.sample()))
    env.close()
    return out


def _env_items(seed: int) -> Iterator[tuple[str, Callable[[], object]]]:
    for env_id in ENV_IDS:
        yield f"env:{env_id}", lambda env_id=env_id: _rollout(gym.make(env_id), 4, seed)
        if gym.spec(env_id).vector_entry_point is not None:
            make = lambda env_id=env_id: gym.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point")
            yield f"vec:{env_id}", lambda make=make: _rollout(make(), 3, seed)


def items(fuzz: int, batch: int) -> Iterator[tuple[str, Callable[[], object]]]:
    """(name, thunk) of every fingerprinted result."""
    for name, crawler in _crawlers(fuzz):
        yield f"cycle:{name}", lambda c=crawler: ce.limit_cycle(c)
    tasks = {
        "discrete": discrete_gait_task(),
        "terrain": discrete_gait_task(slope_range=(0.0, 0.2), friction_scale_range=(0.7, 1.3)),
        "linear": discrete_gait_task(waveform="piecewise_linear"),
        "body": body_gait_task(),
    }
    for name, task in tasks.items():
        rng = np.random.default_rng(3)
        acts = rng.uniform(-1.0, 1.0, (batch, task.dim))
        ctxs = np.stack([task.ranges.draw(rng) for _ in range(batch)]) if task.ranges.randomised else None
        yield f"batch:{name}", lambda t=task, a=acts, c=ctxs: t.solve(a, c)
        yield f"evaluate:{name}", lambda t=task, a=acts, c=ctxs: t.evaluate(a, c)
    yield from _env_items(seed=11)


def compute(fuzz: int, batch: int, prefixes: tuple[str, ...] = ()) -> dict[str, str]:
    """Fingerprints of ``items`` (those whose names start with one of ``prefixes``; all without)."""
    return {name: fingerprint(thunk()) for name, thunk in items(fuzz, batch) if not prefixes or name.startswith(prefixes)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=("save", "check"))
    ap.add_argument("path")
    ap.add_argument("--fuzz", type=int, default=60, help="random crawlers")
    ap.add_argument("--batch", type=int, default=256, help="gaits per gait-space batch")
    ap.add_argument("--only", default="", help="comma-separated name prefixes to compute and check (e.g. batch,env)")
    args = ap.parse_args()
    prefixes = tuple(p for p in args.only.split(",") if p)
    prints = compute(args.fuzz, args.batch, prefixes)
    if args.mode == "save":
        np.savez(args.path, names=np.array(list(prints)), digests=np.array(list(prints.values())))
        print(f"saved {len(prints)} fingerprints to {args.path}")
        return
    ref = np.load(args.path)
    saved = dict(zip(ref["names"].tolist(), ref["digests"].tolist()))
    saved = {n: d for n, d in saved.items() if not prefixes or n.startswith(prefixes)}
    differ = [n for n in saved if prints.get(n) != saved[n]]
    for n in differ:
        print(f"differs: {n}")
    print(f"{len(saved) - len(differ)} of {len(saved)} match")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
