"""Shared by the benchmarks: best-of-N process time."""

from __future__ import annotations

import time


def best_of(f, repeats: int) -> tuple[float, float]:
    """(best, worst) process time of ``repeats`` calls of ``f``, s."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        f()
        times.append(time.process_time() - t)
    return min(times), max(times)
