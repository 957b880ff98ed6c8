"""An independent reference for the solver: implicit Euler on the differential inclusion.

Written apart from ``crawler_env._kernels`` and sharing none of its code or its sampled tables:
it reads a crawler only through its public description (schedules evaluated at any time,
``relative_positions`` or ``node_positions``, the friction laws' coefficient schedules and Stribeck
tables, ``total_load``) and steps ``M (v_{k+1} - v_k) / h_k - B(t_{k+1}) + sum_i g_i(t_{k+1}, v_{k+1} + w_i) ∋ 0`` with
``g_i = -F_i`` (set-valued at zero slip). For a step ``h`` with ``M / h`` above every Stribeck slope the
left side is strictly increasing in ``v_{k+1}``, and bisection on its lower and upper selections finds
the unique solution, sticking exactly where the friction can hold (the bisection closes onto the
zero-slip velocity). First order: an error O(h), no events, no tables, no search: slow and plain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

import crawler_env as ce


@njit(cache=False)
def _resistance(x, wa, wb, mu_p, mu_m, c_p, c_m, s, tu, tv, tn, upper):
    """``sum_i g_i(x)`` over contacts whose slip runs linearly from ``x + wa_i`` to ``x + wb_i`` along them
    (a point: ``wa = wb``; a body cell: its two edges): the dry force is each sign's share of the contact
    times its coefficient, set-valued only where the whole contact is at zero slip (then the upper or lower
    end); the viscous and Stribeck parts act at the contact's middle."""
    total = 0.0
    for i in range(wa.size):
        ua, ub = x + wa[i], x + wb[i]
        lo, hi = min(ua, ub), max(ua, ub)
        if lo > 0.0:
            g = mu_p[i]
        elif hi < 0.0:
            g = -mu_m[i]
        elif lo == hi:
            g = mu_p[i] if upper else -mu_m[i]
        else:
            forward = hi / (hi - lo)
            g = mu_p[i] * forward - mu_m[i] * (1.0 - forward)
        u = 0.5 * (ua + ub)
        g += c_p[i] * u if u > 0.0 else c_m[i] * u
        if tn[i] > 0:
            g -= s[i] * np.interp(u, tu[i, : tn[i]], tv[i, : tn[i]])
        total += g
    return total


@njit(cache=False)
def _periods(v0, periods, h, mass, load, wa, wb, mu_p, mu_m, c_p, c_m, s, tu, tv, tn):
    """``periods`` implicit-Euler periods from each ``v0``: velocities at each period's end and the
    barycentre's displacement over the last period (trapezoids of the step-end velocities), and the
    largest acceleration met, m/s^2."""
    out = np.empty((v0.size, periods))
    disp = np.empty(v0.size)
    accel = 0.0
    for r in range(v0.size):
        v = v0[r]
        for p in range(periods):
            dx = 0.0
            for k in range(h.size):
                a = mass / h[k]
                args = (wa[k], wb[k], mu_p[k], mu_m[k], c_p[k], c_m[k], s[k], tu, tv, tn)
                reach = abs(v) + max(np.max(np.abs(wa[k])), np.max(np.abs(wb[k])))
                force = abs(load[k]) + np.sum(mu_p[k] + mu_m[k]) + np.sum(c_p[k] + c_m[k]) * reach
                d = force / a + 1e-12 * (1.0 + reach)
                lo, hi = v - d, v + d
                for _ in range(400):  # widen until the root is bracketed (viscous terms are unbounded)
                    if a * (lo - v) - load[k] + _resistance(lo, *args, True) < 0.0:
                        break
                    d *= 2.0
                    lo = v - d
                for _ in range(400):
                    if a * (hi - v) - load[k] + _resistance(hi, *args, False) > 0.0:
                        break
                    d *= 2.0
                    hi = v + d
                x = 0.5 * (lo + hi)
                for _ in range(200):
                    x = 0.5 * (lo + hi)
                    if x <= lo or x >= hi:
                        break
                    if a * (x - v) - load[k] + _resistance(x, *args, False) > 0.0:
                        hi = x
                    elif a * (x - v) - load[k] + _resistance(x, *args, True) < 0.0:
                        lo = x
                    else:
                        break
                dx += 0.5 * h[k] * (v + x)
                accel = max(accel, abs(x - v) / h[k])
                v = x
            out[r, p] = v
            disp[r] = dx
    return out, disp, accel


def _tables(laws) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = len(laws)
    size = max([len(f.psi.u) for f in laws if f.psi is not None] or [1])
    tu, tv, tn = np.zeros((n, size)), np.zeros((n, size)), np.zeros(n, dtype=np.int64)
    for i, f in enumerate(laws):
        if f.psi is not None:
            tn[i] = len(f.psi.u)
            tu[i, : tn[i]], tv[i, : tn[i]] = f.psi.u, f.psi.values
    return tu, tv, tn


def _slope(tables) -> float:
    """The Stribeck parts' largest slopes summed over the contacts, N s/m (before their scales)."""
    tu, tv, tn = tables
    return float(sum(np.max(np.abs(np.diff(tv[i, : tn[i]]) / np.diff(tu[i, : tn[i]]))) for i in range(tn.size) if tn[i]))


class Reference:
    """The implicit-Euler integrator of one crawler on equal steps, built from its public description.

    Build it with ``Reference.chain`` (a ``DiscreteCrawler``) or ``Reference.body`` (a ``ContinuousCrawler``).

    Attributes:
        period: T, s.
        mass: M, kg.
        h: step lengths, s, shape (K,).
        wa, wb: mean rates of each contact's two ends relative to the barycentre over each step (equal for
            a point contact), m/s, shape (K, n) each.
        coef: ``mu_plus, mu_minus, c_plus, c_minus, psi_scale`` at each step's end, each shape (K, n).
        load: ``B(t)`` at each step's end, N, shape (K,).
        tables: Stribeck knots, values (n, L) and their counts (n,) (0: no table).
    """

    def __init__(self, period, mass, t, za, zb, coef, load, tables) -> None:
        if (t.size - 1) % 2:
            raise ValueError("the reference takes an even number of steps (its error estimate merges pairs)")
        self.period, self.mass = float(period), float(mass)
        self.h = np.diff(t)
        self.wa = np.ascontiguousarray(np.diff(za, axis=0) / self.h[:, None])
        self.wb = np.ascontiguousarray(np.diff(zb, axis=0) / self.h[:, None])
        self.coef = [np.ascontiguousarray(c, dtype=float) for c in coef]
        self.load = np.ascontiguousarray(load, dtype=float)
        self.tables = tables
        if _slope(tables) * float(np.max(np.abs(self.coef[4]))) * self.h.max() >= 0.5 * self.mass:
            raise ValueError("steps too coarse for the Stribeck slopes: the implicit step would not be monotone")

    @staticmethod
    def steps_for(crawler: ce.DiscreteCrawler, steps: int = 2000) -> int:
        """``steps``, or more (even) where the Stribeck slopes need shorter steps for a monotone implicit step."""
        scale = max(float(np.max(np.abs(f.psi_scale(np.linspace(0, crawler.period, 257))))) for f in crawler.friction)
        need = int(np.ceil(4.0 * _slope(_tables(crawler.friction)) * scale * crawler.period / crawler.total_mass))
        return max(steps, need + need % 2)

    @classmethod
    def of(cls, crawler: ce.DiscreteCrawler | ce.ContinuousCrawler, steps: int = 2000) -> Reference:
        """``chain`` or ``body``, as the crawler is."""
        return cls.body(crawler, steps) if isinstance(crawler, ce.ContinuousCrawler) else cls.chain(crawler, steps)

    @classmethod
    def chain(cls, crawler: ce.DiscreteCrawler, steps: int = 2000) -> Reference:
        """A chain of masses: positions from its schedules at the step ends, forces at the step ends."""
        t = np.linspace(0.0, crawler.period, steps + 1)
        end, laws = t[1:], crawler.friction
        coef = [np.stack([getattr(f, n)(end) * np.ones(steps) for f in laws], axis=1) for n in _COEFFICIENTS]
        z = crawler.relative_positions(t)
        return cls(crawler.period, crawler.total_mass, t, z, z, coef, crawler.total_load(end) * np.ones(steps), _tables(laws))

    @classmethod
    def body(cls, body: ce.ContinuousCrawler, steps: int = 2000) -> Reference:
        """A continuous body as its model defines it (``ContinuousCrawler.sample``): cells whose stretch,
        density and friction densities are their values at the cell midpoints, so that each cell's slip is
        linear along it; each cell's dry force is its forward share of ``mu_plus dxi`` less its backward share
        of ``mu_minus dxi`` (written here as that fraction, where the kernels track ramps and their ends), its
        viscous force acts at its midpoint. Only the total mass enters the inclusion."""
        C = body.cells
        edges = np.linspace(body.body[0], body.body[1], C + 1)
        dxi = np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        t = np.linspace(0.0, body.period, steps + 1)
        end = t[1:]
        nodes = body.node_positions(t)  # (K + 1, C + 1)

        def field(f):
            if not callable(f):
                return np.full((steps, C), float(f))
            return np.broadcast_to(np.asarray(f(end[:, None], mid[None, :]), float), (steps, C))

        coef = [field(getattr(body, n)) * dxi for n in _COEFFICIENTS[:4]]
        coef.append(np.ones((steps, C)))
        tables = (np.zeros((C, 1)), np.zeros((C, 1)), np.zeros(C, dtype=np.int64))
        load = body.total_load(end) * np.ones(steps)
        return cls(body.period, body.total_mass, t, nodes[:, :-1], nodes[:, 1:], coef, load, tables)

    def run(self, v0, periods: int = 1) -> Run:
        """``periods`` periods from each initial velocity of ``v0`` (m/s), and again on steps twice as long
        (each pair of steps merged) for the error estimate."""
        v0 = np.atleast_1d(np.asarray(v0, dtype=float))
        data = (self.h, self.mass, self.load, self.wa, self.wb, *self.coef, *self.tables)
        ends, disp, accel = _periods(v0, periods, *data)
        h2 = self.h[0::2] + self.h[1::2]

        def merged(w):
            return np.ascontiguousarray((w[0::2] * self.h[0::2, None] + w[1::2] * self.h[1::2, None]) / h2[:, None])

        coef2 = [np.ascontiguousarray(c[1::2]) for c in self.coef]
        load2 = np.ascontiguousarray(self.load[1::2])
        half, disp_half, _ = _periods(v0, periods, h2, self.mass, load2, merged(self.wa), merged(self.wb), *coef2, *self.tables)
        change = accel * float(self.h.max())
        spread = max(float(np.max(np.abs(ends - half))), float(np.max(np.abs(disp - disp_half))) / self.period)
        return Run(ends, disp, change, change + spread)


@dataclass(frozen=True)
class Run:
    """Implicit-Euler periods from a set of initial velocities.

    Attributes:
        v_end: the velocity at each period's end, m/s, shape (R, periods).
        displacement: the barycentre's displacement over the last period, m, shape (R,).
        step_change: the largest change of velocity in one step, m/s (``h`` times the largest
            acceleration met): the scale of the error an event (a stick or a slip) leaves.
        error: the scale of the run's error, m/s: ``step_change`` plus the largest change of the
            results (velocities, and displacements over T) on steps twice as long, which measures the
            error a first-order method accumulates over smooth stretches.
    """

    v_end: np.ndarray
    displacement: np.ndarray
    step_change: float
    error: float


_COEFFICIENTS = ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale")
