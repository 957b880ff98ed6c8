"""``f()`` run on one thread, two and all of numba's (what a bit-identity across thread counts is checked on)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numba

T = TypeVar("T")


def on_every_thread_count(f: Callable[[], T]) -> list[T]:
    """``f()`` with numba's thread count at 1, 2 and all it has (each once, in that order), then restored."""
    before = numba.get_num_threads()
    runs = []
    try:
        for n in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS), numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(n)
            runs.append(f())
    finally:
        numba.set_num_threads(before)
    return runs
