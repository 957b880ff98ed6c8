"""Shared by the benchmarks: best-of-N process time, and a batch without what it cached."""

from __future__ import annotations

import copy
import time
from functools import cached_property

from crawler_env.sampled import SampledCrawler

CACHED = tuple(name for name, attr in vars(SampledCrawler).items() if isinstance(attr, cached_property))
"""Everything a ``SampledCrawler`` computes once and keeps (its bounds, tables, kernel view, path markers)."""


def uncached(sampled: SampledCrawler, names: tuple[str, ...] = CACHED) -> SampledCrawler:
    """A copy of ``sampled`` (the same arrays) without the cached values ``names``: solved as a new batch
    is, not from what an earlier solve of it left behind."""
    fresh = copy.copy(sampled)
    for name in names:
        fresh.__dict__.pop(name, None)
    return fresh


def best_of(f, repeats: int) -> tuple[float, float]:
    """(best, worst) process time of ``repeats`` calls of ``f``, s."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        f()
        times.append(time.process_time() - t)
    return min(times), max(times)


def best_interleaved(fs: dict, repeats: int, clock=time.process_time) -> dict:
    """Best time (s, of ``clock``: process time by default) of each of the functions ``fs`` (name -> function)
    over ``repeats`` rounds, each round calling every function once in turn: a slow phase of the VM then falls
    on all of them, not on one (what a ratio between them needs)."""
    best = dict.fromkeys(fs, float("inf"))
    for _ in range(repeats):
        for name, f in fs.items():
            t = clock()
            f()
            best[name] = min(best[name], clock() - t)
    return best
