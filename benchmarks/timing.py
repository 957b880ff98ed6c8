"""Shared by the benchmarks: best-of-N process time, rounds of several calls, a batch without what it cached,
the check that a task's gaits took the compiled chain block, and a module of another revision (for A/B runs)."""

from __future__ import annotations

import copy
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from functools import cached_property
from pathlib import Path
from types import ModuleType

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


def module_at(rev: str, name: str) -> ModuleType:
    """``crawler_env/<name>.py`` of git revision ``rev`` (of the benchmarks' own tree), loaded beside this tree's
    as the module ``crawler_env.<name>_old``. Its source goes to a temporary folder, rewritten only where it
    changed: numba's cache of the file then stays valid from one run to the next."""
    show = ["git", "show", f"{rev}:crawler_env/{name}.py"]
    source = subprocess.run(show, cwd=Path(__file__).resolve().parent.parent, capture_output=True, text=True, check=True)
    folder = Path(tempfile.gettempdir()) / "crawler_env_ab"
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}_old.py"
    if not path.exists() or path.read_text() != source.stdout:
        path.write_text(source.stdout)
    spec = importlib.util.spec_from_file_location(f"crawler_env.{name}_old", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
