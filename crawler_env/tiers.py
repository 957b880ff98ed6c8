"""The kernels in two tiers: numba's machine code, and the very same functions run by Python.

Compiling the kernels costs a fresh process with an empty cache 25-30 s (2-core VM) before its first
kernel call returns, where Python runs the kernels' own source through one default limit cycle in
0.05 s and one env step in 45 ms, bit for bit the compiled result: the kernels are scalar IEEE
arithmetic with no fastmath and no reductions, so both tiers evaluate the same operations in the same
order (``tests/test_tiers.py`` checks the identity on random crawlers of every friction family).

So a call from Python into a kernel runs compiled when that kernel has machine code in memory (for any
argument types: a new type compiles then, as it always did) or in numba's cache for these arguments' types,
and otherwise in Python while this process has interpreted for less than its budget
(default 5 s; ``CRAWLER_ENV_INTERPRET_SECONDS`` or ``set_interpret_seconds``; ``interpret_seconds`` is what is left):
a process that needs little work never compiles, and one that needs much pays at most that budget on
top of the compilation (a ski-rental rule). A call that runs out of the budget stops at its next
integration step and runs compiled, as does one that fails in Python: where numba's numpy error model
gives inf or nan (``ZeroDivisionError`` on Python floats, ``math`` domain errors), and where its python
error model raises (a twin of such a function runs with numpy's division errors raised, which numpy scalars
would turn into inf or nan). Every kernel called from Python writes its outputs from its inputs alone, so
the rerun gives what a compiled call would have given, its exceptions included.
"""

from __future__ import annotations

import dis
import os
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FunctionType

import numpy as np
from numba.core.dispatcher import Dispatcher

__all__ = ["interpret_seconds", "set_interpret_seconds", "rehearsal", "record", "in_cache", "has_cached_code", "reread_cache"]

ENV_VAR = "CRAWLER_ENV_INTERPRET_SECONDS"
_DEFAULT_SECONDS = 5.0
# the integration step: every long computation goes through it, so a call past its budget stops there
_CHECKPOINTS = frozenset({"_step"})

FAILED = object()
"""What ``interpreted`` returns for a call that must run compiled instead."""


class _OutOfTime(Exception):
    """An interpreted call reached the end of the process's budget."""


def _seconds(value: object, source: str) -> float:
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{source} must be a number of seconds >= 0, got {value!r}") from None
    if not seconds >= 0.0:  # NaN too
        raise ValueError(f"{source} must be a number of seconds >= 0, got {value!r}")
    return seconds


_budget = _seconds(os.environ.get(ENV_VAR, _DEFAULT_SECONDS), ENV_VAR)
_spent = 0.0
_deadline = 0.0
_lock = threading.Lock()
_module_twins: dict[int, dict] = {}
_cached_signatures: dict[Dispatcher, frozenset] = {}
counts: Counter[str] = Counter()
"""Calls this process ran ``"interpreted"``, and those it began in Python and ran compiled (``"rerun"``)."""
_recorded: dict[Dispatcher, tuple] | None = None  # a rehearsal's first calls (``rehearsal``), else None


def interpret_seconds() -> float:
    """Seconds of interpreted kernel calls this process may still spend before it compiles."""
    return max(0.0, _budget - _spent)


def set_interpret_seconds(seconds: float) -> float:
    """Let this process interpret kernels for ``seconds`` more (0: compile at the next call that needs it).

    Args:
        seconds: the new budget, s, counted from now.

    Returns:
        The budget that was left.

    Raises:
        ValueError: for a negative or non-numeric budget.
    """
    global _budget, _spent
    left = interpret_seconds()
    _budget, _spent = _seconds(seconds, "seconds"), 0.0
    return left


def _checkpoint(f: FunctionType) -> Callable:
    def checked(*args):
        if time.perf_counter() > _deadline:
            raise _OutOfTime
        return f(*args)

    return checked


_DIVISIONS = ("TRUE_DIVIDE", "FLOOR_DIVIDE", "MODULO")  # Python 3.10's opcodes: BINARY_TRUE_DIVIDE, INPLACE_MODULO, ...


def _divides(code) -> bool:
    return any(
        (i.opname == "BINARY_OP" and i.argrepr.rstrip("=") in ("/", "//", "%")) or i.opname.endswith(_DIVISIONS)
        for i in dis.get_instructions(code)
    )


def _raising(f: FunctionType) -> Callable:
    """``f`` with numba's "python" error model: a division by zero raises (on numpy scalars too, which
    would give inf or nan), so the call reruns compiled and raises there as it always did."""

    def raising(*args):
        with np.errstate(divide="raise", invalid="raise"):
            return f(*args)

    return raising


def _twin_globals(g: dict) -> dict:
    """A copy of a kernel module's globals with each compiled function replaced by its Python twin."""
    twins = _module_twins.get(id(g))
    if twins is None:
        twins = _module_twins[id(g)] = dict(g)
        for name, value in g.items():
            if isinstance(value, Dispatcher):
                py = value.py_func
                f = FunctionType(py.__code__, _twin_globals(py.__globals__), py.__name__, py.__defaults__, py.__closure__)
                if value.targetoptions.get("error_model", "python") != "numpy" and _divides(py.__code__):
                    f = _raising(f)
                twins[name] = _checkpoint(f) if py.__name__ in _CHECKPOINTS else f
    return twins


def twin(kernel: Dispatcher) -> Callable:
    """``kernel``'s Python twin: its own function, calling the twins of the compiled functions it calls."""
    py = kernel.py_func
    with _lock:
        g = _twin_globals(py.__globals__)
    return g[py.__name__]


def _cached_types(kernel: Dispatcher) -> frozenset:
    """The argument types numba's cache holds ``kernel``'s machine code for, read from its index now
    ({(argument types, codegen, source hashes): data file}; empty for an edited source). Raises
    wherever numba's cache internals moved (the callers then decide as before the Python tier)."""
    return frozenset(key[0] for key in kernel._cache._cache_file._load_index())


def in_cache(kernel: Dispatcher, args: tuple) -> bool:
    """Whether numba's cache holds ``kernel``'s machine code for these arguments' types (read once per kernel)."""
    try:
        known = _cached_signatures.get(kernel)
        if known is None:
            known = _cached_signatures[kernel] = _cached_types(kernel)
        return tuple(kernel.typeof_pyval(a) for a in args) in known
    except Exception:  # noqa: BLE001  numba's cache internals moved: compile, as before the Python tier
        return True


def has_cached_code(kernel: Dispatcher) -> bool:
    """Whether numba's cache holds machine code of ``kernel`` for any argument types (a process that has
    run it before left some; a fresh install, or an edit of its source, none)."""
    try:
        return bool(_cached_types(kernel))
    except Exception:  # noqa: BLE001  numba's cache internals moved: say cached, which asks nothing more of anyone
        return True


def reread_cache() -> None:
    """Forget numba's cache indexes read so far: another process has written to the cache since."""
    with _lock:
        _cached_signatures.clear()


def prefers_python(kernel: Dispatcher, args: tuple) -> bool:
    """Whether ``kernel(*args)`` now runs in Python: no machine code in memory, none cached for these
    arguments' types, and budget left; or a ``rehearsal`` is running."""
    if not isinstance(kernel, Dispatcher):
        return False  # a plain function is its own only tier
    if _recorded is not None:
        return True
    if kernel.overloads or interpret_seconds() <= 0.0:
        return False
    return not in_cache(kernel, args)


@contextmanager
def rehearsal() -> Iterator[dict[Dispatcher, tuple]]:
    """Run every kernel call from Python in this process (any thread) while the block runs in Python,
    whatever the budget, and record the arguments of each kernel's first call: ``{kernel: args}``, in
    the order of the calls.

    Calling each recorded kernel on its arguments afterwards compiles it for exactly the types that
    the rehearsed code passes: ``crawler_env.envs.warmup`` compiles an env's kernels this way, in two
    processes at once, into numba's cache. Not reentrant.
    """
    global _recorded
    if _recorded is not None:
        raise RuntimeError("a rehearsal is already running")
    _recorded = calls = {}
    try:
        yield calls
    finally:
        _recorded = None


def record(kernel: Dispatcher, args: tuple) -> bool:
    """In a ``rehearsal``, record ``kernel``'s arguments (if it is its first call) without running it: a kernel
    the rehearsed code would run only compiled, and which a warm-up should compile all the same. True in a
    rehearsal (the caller then takes the path it takes without that kernel), else False."""
    recording = _recorded
    if recording is None:
        return False
    with _lock:
        recording.setdefault(kernel, args)
    return True


def interpreted(kernel: Dispatcher, args: tuple) -> object:
    """``kernel(*args)`` run by Python within the budget left, or ``FAILED`` where it must run compiled."""
    global _deadline, _spent
    start = time.perf_counter()
    recording = record(kernel, args)
    _deadline = start + (np.inf if recording else interpret_seconds())
    try:
        with np.errstate(all="ignore"):  # numba's numpy error model: inf and nan, no warnings
            out = twin(kernel)(*args)
    except Exception:  # noqa: BLE001  out of time, or Python raising where numba gives inf or nan
        counts["rerun"] += 1
        return FAILED
    finally:
        _spent += time.perf_counter() - start
    counts["interpreted"] += 1
    return out


def call(kernel: Dispatcher, *args: object) -> object:
    """``kernel(*args)`` in the tier ``prefers_python`` picks (the same result in either)."""
    if prefers_python(kernel, args):
        out = interpreted(kernel, args)
        if out is not FAILED:
            return out
    return kernel(*args)
