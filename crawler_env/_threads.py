"""Compiled kernels that release the GIL, run over a batch's gaits on the threads numba may use.

A kernel compiled with ``nogil=True`` that fills rows ``[start, stop)`` of its outputs runs here in
contiguous blocks on a ``concurrent.futures`` pool of ``numba.get_num_threads()`` threads (bounded
by ``NUMBA_NUM_THREADS`` and ``numba.set_num_threads``). Against numba's ``prange`` this measured the
same scaling on the batch kernels without a parallel compile of each (seconds of a first run); every
batch kernel goes through here, because ``prange`` kernels and pool threads taking turns measured
slower on two threads than on one (``benchmarks/RESULTS.md``). A row's values never depend on its
block, so results are bit-identical for any thread count.

A batch of many chunks (``GaitTask.solve``) runs each chunk's whole pipeline (sample, bounds, search)
as one task on one thread instead (``run_tasks``): a chunk's arrays stay in the cache of the core that
wrote them, and no thread waits at a barrier between its stages (measured: the pipeline scaled 1.5-1.7x
on 2 cores with its kernels split, about 2x with its chunks split).

The caller is one of the threads: it takes jobs (blocks, tasks) from the same list as the pool's workers,
and a worker that has not started by the time the list is done is cancelled, not waited for. Waking a
sleeping worker costs a VM tens to hundreds of microseconds, as much as a small batch's work (16 gaits,
a vector env's step, a CMA-ES generation: measured 2 threads no faster than one with every block on the
pool, ``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Any

import numba

from . import tiers

__all__ = ["run_blocks", "run_tasks", "task_rows"]

_lock = threading.Lock()
_pools: dict[int, ThreadPoolExecutor] = {}
_task = threading.local()  # ``inline``: this thread runs a task of ``run_tasks``, whose kernels stay on it


def _forget_pools() -> None:
    """In a forked child: the parent's pool threads (and a lock one of them may hold) did not come along."""
    global _lock
    _lock = threading.Lock()
    _pools.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pools)


def _executor(workers: int) -> ThreadPoolExecutor:
    """The process's pool of ``workers`` threads, made on first use."""
    with _lock:
        if workers not in _pools:
            _pools[workers] = ThreadPoolExecutor(workers, "crawler_env")
        return _pools[workers]


def _share(threads: int, jobs: int, job: Callable[[int], Any]) -> list:
    """``[job(0), ..., job(jobs - 1)]`` on ``threads`` threads, the caller one of them: each takes the next
    job not yet taken until none is left. Every job runs to its end (a failing one too) before the first
    error in job order is raised; a worker that had not started when the caller found the list done is
    cancelled (it would find nothing to do)."""
    results: list = [None] * jobs
    errors: dict[int, Exception] = {}
    taken = [0]
    claim = threading.Lock()

    def work() -> None:
        while True:
            with claim:
                j = taken[0]
                if j >= jobs:
                    return
                taken[0] = j + 1
            try:
                results[j] = job(j)
            except Exception as e:  # (the caller's KeyboardInterrupt goes up at once: below)
                errors[j] = e

    futures = [_executor(threads - 1).submit(work) for _ in range(threads - 1)]
    try:
        work()
    finally:
        with claim:
            taken[0] = jobs  # after an interrupt of the caller, no worker starts another job
        wait([f for f in futures if not f.cancel()])  # those running end their job; the others never start
    if errors:
        raise errors[min(errors)]
    return results


def run_blocks(kernel: Callable[..., None], n_rows: int, args: tuple, per_thread: int = 1, min_rows: int = 1) -> None:
    """``kernel(start, stop, *args)`` over rows ``0 ... n_rows - 1`` in contiguous blocks on every thread.

    Args:
        kernel: a ``nogil`` compiled function that fills rows ``[start, stop)`` of arrays in ``args``.
        n_rows: the batch size.
        args: the kernel's arguments after ``start, stop``.
        per_thread: blocks per thread (more balance the load when rows differ in cost).
        min_rows: fewest rows of a block (below, a task's overhead of tens of microseconds shows).

    Raises:
        Whatever a block raised (the first one, after every block has finished).
    """
    whole = (0, n_rows, *args)
    if tiers.prefers_python(kernel, whole) and tiers.interpreted(kernel, whole) is not tiers.FAILED:
        return  # one block: Python's threads would only take turns
    if getattr(_task, "inline", False):
        kernel(0, n_rows, *args)
        return
    most = n_rows // max(1, min_rows)
    threads = numba.get_num_threads() if most > 1 else 1  # one block needs no thread query (a single env's gait)
    blocks = min(threads * per_thread, most)
    if threads == 1 or blocks <= 1:
        kernel(0, n_rows, *args)
        return
    _share(threads, blocks, lambda j: kernel(j * n_rows // blocks, (j + 1) * n_rows // blocks, *args))


def task_rows(n_rows: int, chunk: int) -> list[tuple[int, int]]:
    """The row ranges ``[start, stop)`` of ``run_tasks`` over a batch: chunks of at most ``chunk`` rows,
    as many as the threads where the batch is less than that many chunks (one chunk: one range, whose
    kernels then split it among the threads).

    Args:
        n_rows: the batch size.
        chunk: most rows in a task (its memory, B x steps x contacts arrays, stays bounded).
    """
    threads = numba.get_num_threads() if n_rows > chunk else 1
    size = chunk if threads == 1 else min(chunk, -(-n_rows // threads))
    return [(i, min(i + size, n_rows)) for i in range(0, n_rows, size)]


def _inline(task: Callable, item: object) -> object:
    _task.inline = True
    try:
        return task(item)
    finally:
        _task.inline = False


def run_tasks(task: Callable, items: Sequence) -> list:
    """``[task(item) for item in items]``, the tasks spread over every thread, each task's kernels
    (``run_blocks``) in one block on the thread that runs it.

    Args:
        task: a function of one item whose compiled work goes through ``run_blocks``.
        items: its arguments, in order.

    Returns:
        The results, in the items' order.

    Raises:
        Whatever a task raised (the first one in order, after every task has finished).
    """
    threads = numba.get_num_threads() if len(items) > 1 else 1
    if threads == 1 or getattr(_task, "inline", False):
        return [task(item) for item in items]
    return _share(threads, len(items), lambda j: _inline(task, items[j]))
