"""Shared by the benchmarks: best-of-N process time, rounds of several calls, a batch without what it cached, and
the check that a task's gaits took the compiled chain block."""

from __future__ import annotations

import copy
import statistics
import time
from functools import cached_property

import crawler_env.gaits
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


def interleaved(fs: dict, repeats: int, clock=time.process_time) -> dict:
    """Times (s, of ``clock``: process time by default) of each of the functions ``fs`` (name -> function) in
    ``repeats`` rounds, each round calling every function once in turn, every other round in reverse order: a
    slow phase of the VM then falls on all of them, not on one, and no function always runs first. Returns
    name -> list of its times, one per round."""
    times = {name: [] for name in fs}
    names = list(fs)
    for r in range(repeats):
        for name in names if r % 2 == 0 else names[::-1]:
            t = clock()
            fs[name]()
            times[name].append(clock() - t)
    return times


def round_ratios(times: dict, num: str, den: str) -> str:
    """``num``'s time over ``den``'s in each round of ``interleaved`` (the two calls of a round run next to each
    other or a few calls apart, in the same phase of the VM), as "median [lowest-highest] over N rounds"."""
    r = sorted(a / b for a, b in zip(times[num], times[den]))
    return f"{statistics.median(r):.2f}x [{r[0]:.2f}-{r[-1]:.2f}] over {len(r)} rounds"


def require_chain_block() -> None:
    """Stop the benchmark unless a task's chain gaits have taken the compiled chain block
    (``gaits.solve_certified``): else its figures would be the ordinary path's."""
    if not crawler_env.gaits._solve_chain_block.overloads:
        raise SystemExit("the task's gaits did not take the compiled chain block (gaits.solve_certified)")
