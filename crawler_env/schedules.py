"""T-periodic schedules: every time-dependent input of a crawler is one of these.

A schedule is a frozen dataclass with a ``period`` (seconds) and a vectorised
``__call__(t) -> ndarray``. Constructors validate their input; ``FunctionSchedule``
checks that a user function really is T-periodic before it is accepted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Union

import numpy as np
from scipy.optimize import minimize_scalar

from . import validation as check

__all__ = [
    "Schedule",
    "Constant",
    "Fourier",
    "PiecewiseLinear",
    "Clipped",
    "FunctionSchedule",
    "Affine",
    "Sum",
    "triangle_wave",
    "trapezoid_wave",
    "as_schedule",
    "breakpoints_over",
    "minimum_over",
    "ScheduleLike",
]


def _positive_period(period: float | None) -> float | None:
    return None if period is None else check.period(period)


class Schedule:
    """Base class of T-periodic scalar schedules ``s(t)``.

    ``period`` is ``None`` for a constant (periodic with any period). ``breakpoints`` are
    the times in ``[0, period)`` where the schedule has a kink (its slope jumps): the
    solver puts them on its grid, so a piecewise-linear gait is integrated exactly.
    """

    period: float | None

    def __call__(self, t: np.ndarray | float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def is_constant(self) -> bool:
        """Whether the schedule is the same at every time (no shape change, no events)."""
        return False

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Kinks in ``[0, period)``, s (none for a smooth schedule)."""
        return ()

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Mean rate of change ``(s(t1) - s(t0)) / (t1 - t0)`` over each interval (units of s per second)."""
        t0 = np.asarray(t0, dtype=float)
        t1 = np.asarray(t1, dtype=float)
        return (self(t1) - self(t0)) / (t1 - t0)


@dataclass(frozen=True)
class Constant(Schedule):
    """A constant schedule ``s(t) = value``."""

    value: float
    period: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", check.finite("value", self.value))
        object.__setattr__(self, "period", _positive_period(self.period))

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        return np.full(np.shape(t), self.value)

    @property
    def is_constant(self) -> bool:
        """Always True."""
        return True

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Difference quotients over ``[t0, t1]``: zero, shape of ``t0``."""
        return np.zeros(np.broadcast(np.asarray(t0), np.asarray(t1)).shape)


@dataclass(frozen=True)
class Fourier(Schedule):
    """``s(t) = mean + sum_k a_k cos(2 pi k t / T) + b_k sin(2 pi k t / T)``, k = 1..K.

    Args:
        period: T in seconds.
        mean: constant term.
        cos: cosine coefficients ``a_1..a_K``, shape (K,).
        sin: sine coefficients ``b_1..b_K``, shape (K,) (padded with zeros to match ``cos``).
    """

    period: float
    mean: float = 0.0
    cos: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", _positive_period(self.period))
        object.__setattr__(self, "mean", check.finite("mean", self.mean))
        a = tuple(float(x) for x in check.finite_array("cos", np.atleast_1d(self.cos)).ravel()) if len(self.cos) else ()
        b = tuple(float(x) for x in check.finite_array("sin", np.atleast_1d(self.sin)).ravel()) if len(self.sin) else ()
        k = max(len(a), len(b))
        object.__setattr__(self, "cos", a + (0.0,) * (k - len(a)))
        object.__setattr__(self, "sin", b + (0.0,) * (k - len(b)))

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.mean)
        omega = 2.0 * np.pi / self.period
        for k, (a, b) in enumerate(zip(self.cos, self.sin), start=1):
            out = out + a * np.cos(k * omega * t) + b * np.sin(k * omega * t)
        return out

    def derivative(self, t: np.ndarray | float) -> np.ndarray:
        """Time derivative ``s'(t)`` (units of s per second)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape)
        omega = 2.0 * np.pi / self.period
        for k, (a, b) in enumerate(zip(self.cos, self.sin), start=1):
            out = out + k * omega * (-a * np.sin(k * omega * t) + b * np.cos(k * omega * t))
        return out


@dataclass(frozen=True)
class PiecewiseLinear(Schedule):
    """Periodic linear interpolation through ``(times[j], values[j])``.

    ``times`` must increase strictly inside ``[0, period)``; the last knot joins the
    first one across the period boundary, so the schedule is continuous and periodic.
    """

    period: float
    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", _positive_period(self.period))
        times = check.finite_array("times", self.times).ravel()
        values = check.finite_array("values", self.values).ravel()
        if times.size == 0 or times.size != values.size:
            raise ValueError("times and values must be non-empty and of equal length")
        if np.any(np.diff(times) <= 0) or times[0] < 0 or times[-1] >= self.period:
            raise ValueError("times must increase strictly inside [0, period)")
        with np.errstate(over="ignore"):
            slopes = np.diff(np.append(values, values[0])) / np.diff(np.append(times, times[0] + self.period))
        if not np.all(np.isfinite(slopes)):
            j = int(np.argmin(np.isfinite(slopes)))
            raise ValueError(f"times[{j}] and the next knot are too close for their values: the slope between them overflows")
        object.__setattr__(self, "times", tuple(times.tolist()))
        object.__setattr__(self, "values", tuple(values.tolist()))

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        tt = np.mod(np.asarray(t, dtype=float), self.period)
        knots, vals = self._knots()
        return np.interp(tt, knots, vals)

    def _knots(self) -> tuple[np.ndarray, np.ndarray]:
        knots = np.concatenate([[self.times[-1] - self.period], self.times, [self.times[0] + self.period]])
        vals = np.concatenate([[self.values[-1]], self.values, [self.values[0]]])
        return knots, vals

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The kink times in ``[0, period)``, s (put on the solver's grid)."""
        return self.times if len(self.times) > 1 else ()

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Exact mean slope: an interval inside one linear piece gets that piece's slope bit for bit."""
        t0 = np.asarray(t0, dtype=float)
        t1 = np.asarray(t1, dtype=float)
        knots, vals = self._knots()
        slopes = np.diff(vals) / np.diff(knots)
        base = np.floor(t0 / self.period) * self.period
        a, b = t0 - base, t1 - base
        piece = np.clip(np.searchsorted(knots, a, side="right") - 1, 0, slopes.size - 1)
        inside = b <= knots[np.minimum(piece + 1, knots.size - 1)]
        out = np.where(inside, slopes[piece], 0.0)
        if not np.all(inside):
            spread = ~inside
            out[spread] = (self(t1[spread]) - self(t0[spread])) / (t1[spread] - t0[spread])
        return out


@dataclass(frozen=True)
class Affine(Schedule):
    """``s(t) = scale * base(t) + offset``: a schedule scaled and shifted (same period as ``base``)."""

    base: Schedule
    scale: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.base, Schedule):
            raise TypeError(f"Affine needs a Schedule as base, got {self.base!r}")
        object.__setattr__(self, "scale", check.finite("scale", self.scale))
        object.__setattr__(self, "offset", check.finite("offset", self.offset))

    @property
    def period(self) -> float | None:  # type: ignore[override]
        """The base schedule's period, s."""
        return self.base.period

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        return self.scale * self.base(t) + self.offset

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The base schedule's kink times, s."""
        return self.base.breakpoints if self.scale != 0.0 else ()

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """``scale`` times the base schedule's difference quotients over ``[t0, t1]``."""
        return self.scale * self.base.rate(t0, t1)


@dataclass(frozen=True)
class Clipped(Schedule):
    """``s(t) = min(high, max(low, base(t)))``: a schedule kept inside ``[low, high]`` (either end may be infinite).

    A smooth gait space's grips are ``Clipped(..., 0, inf)``: never negative. The clip's own kinks are not
    put on the solver's grid (they are not known in advance).
    """

    base: Schedule
    low: float = -np.inf
    high: float = np.inf

    def __post_init__(self) -> None:
        if not isinstance(self.base, Schedule):
            raise TypeError(f"Clipped needs a Schedule as base, got {self.base!r}")
        low, high = float(self.low), float(self.high)
        if np.isnan(low) or np.isnan(high) or not low <= high:
            raise ValueError(f"Clipped needs low <= high (not NaN), got {self.low!r}, {self.high!r}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @property
    def period(self) -> float | None:  # type: ignore[override]
        """The base schedule's period, s."""
        return self.base.period

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        return np.clip(np.asarray(self.base(t), dtype=float), self.low, self.high)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The base schedule's kink times, s (not the clip's own)."""
        return self.base.breakpoints


@dataclass(frozen=True)
class Sum(Schedule):
    """``s(t) = sum of terms(t)``; the period is the longest of the terms' (each must divide it)."""

    terms: tuple[Schedule, ...]

    def __post_init__(self) -> None:
        terms = tuple(self.terms)
        if not terms or not all(isinstance(s, Schedule) for s in terms):
            raise TypeError("Sum needs one or more Schedules")
        periods = [s.period for s in terms if s.period is not None]
        if periods and not all(_commensurate(max(periods), p) for p in periods):
            raise ValueError(f"the periods of a Sum must divide the longest one, got {periods}")
        object.__setattr__(self, "terms", terms)

    @property
    def period(self) -> float | None:  # type: ignore[override]
        """The longest of the terms' periods, s (they must be commensurate)."""
        periods = [s.period for s in self.terms if s.period is not None]
        return max(periods) if periods else None

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        return sum((s(t) for s in self.terms), np.zeros(np.shape(t)))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Every term's kink times, merged, s."""
        if self.period is None:
            return ()
        return tuple(np.unique(np.concatenate([np.zeros(0), *(breakpoints_over(s, self.period) for s in self.terms)])))

    def rate(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """The sum of the terms' difference quotients over ``[t0, t1]``."""
        return sum((s.rate(t0, t1) for s in self.terms), np.zeros(np.broadcast(np.asarray(t0), np.asarray(t1)).shape))


def breakpoints_over(schedule: Schedule, period: float) -> np.ndarray:
    """The kinks of ``schedule`` over ``[0, period)`` (its own breakpoints repeated when its period divides ``period``)."""
    own = np.asarray(schedule.breakpoints, dtype=float)
    if own.size == 0 or schedule.period is None:
        return np.zeros(0)
    reps = int(round(period / schedule.period))
    out = (own[None, :] + schedule.period * np.arange(reps)[:, None]).ravel()
    return np.sort(out[out < period])


def minimum_over(s: Schedule, period: float, points: int = 2049) -> float:
    """The minimum of a schedule over a period: sampled on ``points`` times and its kinks, then refined
    around the lowest samples (a smooth dip between two sample times is found)."""
    t = np.unique(np.concatenate([np.linspace(0.0, period, points), breakpoints_over(s, period)]))
    vals = s(t)
    low = float(np.min(vals))
    for j in np.argsort(vals)[:4]:
        a, b = t[max(j - 1, 0)], t[min(j + 1, t.size - 1)]
        if b > a:
            res = minimize_scalar(
                lambda x: float(s(np.array([x]))[0]), bounds=(a, b), method="bounded", options={"xatol": 1e-12 * period}
            )
            low = min(low, float(res.fun))
    return low


def triangle_wave(period: float, low: float, high: float, rise: float = 0.5, phase: float = 0.0) -> PiecewiseLinear:
    """A triangle wave from ``low`` (at ``phase * period``) up to ``high`` and back.

    Args:
        period: T in seconds.
        low, high: extreme values.
        rise: fraction of the period spent rising, in (0, 1).
        phase: fraction of the period at which the wave sits at ``low``.
    """
    if not 0.0 < rise < 1.0:
        raise ValueError(f"rise must lie in (0, 1), got {rise!r}")
    return _periodic_knots(period, [0.0, rise], [low, high], phase)


def trapezoid_wave(
    period: float, low: float, high: float, rise: float = 0.25, hold_high: float = 0.25, fall: float = 0.25, phase: float = 0.0
) -> PiecewiseLinear:
    """A trapezoid wave: rise, hold at ``high``, fall, hold at ``low`` (fractions of T)."""
    fractions = (rise, hold_high, fall)
    if min(fractions) <= 0 or sum(fractions) >= 1:
        raise ValueError("rise, hold_high and fall must be positive fractions summing below 1")
    knots = np.cumsum([0.0, rise, hold_high, fall])
    return _periodic_knots(period, knots.tolist(), [low, high, high, low], phase)


def _periodic_knots(period: float, fractions: list[float], values: list[float], phase: float) -> PiecewiseLinear:
    _positive_period(period)
    t = np.mod((np.asarray(fractions) + phase) * period, period)
    order = np.argsort(t)
    return PiecewiseLinear(period, tuple(t[order]), tuple(np.asarray(values, dtype=float)[order]))


@dataclass(frozen=True)
class FunctionSchedule(Schedule):
    """Any user function ``f(t)`` (vectorised over numpy arrays), checked to be T-periodic.

    ``kinks``: the times in ``[0, period)`` where ``f`` has a kink, if any (put on the
    solver grid, as for ``PiecewiseLinear``).

    Raises:
        ValueError: if ``f`` is not finite, not vectorised, or ``f(t + T) != f(t)``
            (checked on 257 points of two periods, relative tolerance ``rtol``).
    """

    func: Callable[[np.ndarray], np.ndarray]
    period: float
    rtol: float = field(default=1e-9, repr=False)
    kinks: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not callable(self.func):
            raise TypeError(f"FunctionSchedule needs a callable, got {self.func!r}")
        object.__setattr__(self, "period", _positive_period(self.period))
        rtol = check.finite("rtol", self.rtol)
        if not 0 <= rtol < 1:
            raise ValueError(f"rtol must lie in [0, 1), got {self.rtol!r}")
        object.__setattr__(self, "rtol", rtol)
        kinks = check.finite_array("kinks", self.kinks).ravel()
        if np.any(np.diff(kinks) <= 0) or (kinks.size and (kinks[0] < 0 or kinks[-1] >= self.period)):
            raise ValueError("kinks must increase strictly inside [0, period)")
        object.__setattr__(self, "kinks", tuple(kinks.tolist()))
        t = np.linspace(0.0, self.period, 257)
        f0 = self._eval(t)
        f1 = self._eval(t + self.period)
        scale = max(1.0, float(np.max(np.abs(f0))))
        if np.max(np.abs(f1 - f0)) > self.rtol * scale or abs(f0[-1] - f0[0]) > self.rtol * scale:
            raise ValueError(f"schedule function {self.func!r} is not {self.period}-periodic")

    def _eval(self, t: np.ndarray) -> np.ndarray:
        try:
            out = np.asarray(self.func(t), dtype=float)
            if out.shape != t.shape:
                out = np.broadcast_to(out, t.shape).astype(float)
        except (TypeError, ValueError) as err:
            raise ValueError(f"schedule function {self.func!r} must map an array of times to numbers: {err}") from None
        if not np.all(np.isfinite(out)):
            raise ValueError(f"schedule function {self.func!r} returned non-finite values")
        return out

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        return self._eval(np.asarray(t, dtype=float))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The kink times given as ``kinks``, s."""
        return self.kinks


ScheduleLike = Union[float, int, Schedule, Callable[[np.ndarray], np.ndarray]]


def as_schedule(value: ScheduleLike, period: float, name: str) -> Schedule:
    """Turn a number, a schedule or a T-periodic callable into a ``Schedule``.

    Raises:
        ValueError: naming ``name`` if the value is not finite or its period is not a
            divisor-compatible multiple of ``period`` (the schedule must be T-periodic).
    """
    if isinstance(value, Schedule):
        if value.period is not None and not _commensurate(period, value.period):
            raise ValueError(f"{name} has period {value.period}, which does not divide the crawler period {period}")
        return value
    if callable(value):
        try:
            return FunctionSchedule(value, period)
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
    try:
        return Constant(float(value))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, a Schedule or a periodic function, got {value!r}") from None


def _commensurate(period: float, sub: float) -> bool:
    ratio = period / sub
    return abs(ratio - round(ratio)) < 1e-9 * max(1.0, ratio) and round(ratio) >= 1
