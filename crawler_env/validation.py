"""Input checks shared by every layer: one place for each rule and its message.

Each check returns the cleaned value or raises ``ValueError`` (``TypeError`` for a value
of the wrong kind) naming the parameter, never a later ``OverflowError`` or NaN.
"""

from __future__ import annotations

import math
import operator

import numpy as np

__all__ = ["finite", "finite_array", "positive", "period", "count", "slope", "contexts", "MAX_PERIOD"]

MAX_PERIOD = 1e6
"""Largest accepted period, s: beyond it a period's steps cannot be resolved in double precision."""


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def finite(name: str, value: object) -> float:
    """A finite real number."""
    if isinstance(value, (complex, np.complexfloating)):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def finite_array(name: str, value: object) -> np.ndarray:
    """An array of finite real numbers (any shape)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be an array of finite numbers, got {value!r}") from None
    if np.iscomplexobj(arr):
        raise TypeError(f"{name} must be real, got complex values")
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be an array of finite numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def all_finite(*arrays: np.ndarray) -> bool:
    """Whether every entry of these float arrays is finite: one sum each, added up (finite only if every
    entry is), the exact test only where a sum overflowed. For large arrays on hot paths."""
    total = sum(float(a.sum()) for a in arrays)
    return bool(np.isfinite(total) or all(np.isfinite(a).all() for a in arrays))


def positive(name: str, value: object) -> float:
    """A finite float > 0."""
    out = finite(name, value)
    if out <= 0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return out


def period(value: object, name: str = "period") -> float:
    """A period in seconds: positive, finite and at most ``MAX_PERIOD``."""
    out = positive(name, value)
    if out > MAX_PERIOD:
        raise ValueError(f"{name} must be at most {MAX_PERIOD:g} s, got {value!r}")
    return out


def non_negative(name: str, value: object) -> float:
    """A finite number >= 0."""
    out = finite(name, value)
    if out < 0:
        raise ValueError(f"{name} must be non-negative, got {_short(value)}")
    return out


def unit_interval(name: str, value: object) -> float:
    """A finite number in [0, 1]."""
    out = finite(name, value)
    if not 0 <= out <= 1:
        raise ValueError(f"{name} must lie in [0, 1], got {_short(value)}")
    return out


def choice(name: str, value: object, options: tuple[str, ...]) -> str:
    """One of ``options``."""
    if value not in options:
        raise ValueError(f"{name} must be one of {options}, got {_short(value)}")
    return str(value)


def count(name: str, value: object, low: int = 1, high: int = 10**7) -> int:
    """An integer in ``[low, high]`` (floats that are whole numbers are accepted)."""
    if isinstance(value, bool):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    try:
        out = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        x = finite(name, value)
        if x != int(x):
            raise ValueError(f"{name} must be an integer, got {value!r}") from None
        out = int(x)
    if not low <= out <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {_short(value)}")
    return out


def slope(value: object, name: str = "slope") -> float:
    """A ground inclination in rad, inside ``(-pi/2, pi/2)``."""
    out = finite(name, value)
    if not -np.pi / 2 < out < np.pi / 2:
        raise ValueError(f"{name} must lie in (-pi/2, pi/2) rad, got {value!r}")
    return out


def contexts(value: object, n: int) -> np.ndarray:
    """Contexts ``[slope, friction_scale, mass_scale]`` for n gaits, shape (n, 3): one row is broadcast.

    Slopes in ``(-pi/2, pi/2)`` rad, friction scales ``>= 0``, mass scales ``> 0``, all finite.
    """
    arr = finite_array("context", value)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 3 or (arr.ndim == 2 and arr.shape[0] not in (1, n)):
        raise ValueError(f"context must have shape (3,) or ({n}, 3) as [slope, friction_scale, mass_scale], got {arr.shape}")
    arr = np.broadcast_to(arr, (n, 3))
    if np.any(np.abs(arr[:, 0]) >= np.pi / 2):
        raise ValueError(f"context slopes must lie in (-pi/2, pi/2) rad, got {arr[np.abs(arr[:, 0]) >= np.pi / 2, 0][:3]}")
    if np.any(arr[:, 1] < 0):
        raise ValueError("context friction scales must be non-negative")
    if np.any(arr[:, 2] <= 0):
        raise ValueError("context mass scales must be positive")
    return arr


def actions(value: object, dim: int) -> np.ndarray:
    """A batch of actions, shape (B, dim) (one action (dim,) becomes a batch of one), finite, clipped
    to the box ``[-1, 1]^dim``; complex or non-numeric actions raise (``TypeError``, ``ValueError``)."""
    raw = np.asarray(value)
    if np.iscomplexobj(raw):
        raise TypeError("actions must be real, got complex values")
    if raw.dtype.kind not in "biuf":
        raise TypeError(f"actions must be real numbers, got dtype {raw.dtype}")
    a = raw.astype(float)
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != dim:
        raise ValueError(f"actions must have shape (d,) or (B, d) with d = {dim}, got {np.shape(value)}")
    if np.count_nonzero(np.isfinite(a)) < a.size:
        raise ValueError("actions must be finite (got NaN or infinity)")
    # clipped in place (``a`` is astype's copy) by masks: numpy's SIMD minimum / maximum (and clip) measured 10 us
    # slower on a single env's step, most of it in the compiled kernels run just after them
    a[a > 1.0] = 1.0
    a[a < -1.0] = -1.0
    return a
