"""An independent reference for the solver: implicit Euler on the differential inclusion.

Written apart from ``crawler_env._kernels`` and sharing none of its code or its sampled tables:
it reads a crawler only through its public description (schedules evaluated at any time,
``relative_rates``, the friction laws' coefficient schedules and Stribeck tables, ``total_load``)
and steps ``M (v_{k+1} - v_k) / h_k - B(t_{k+1}) + sum_i g_i(t_{k+1}, v_{k+1} + w_i) ∋ 0`` with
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
def _resistance(x, w, mu_p, mu_m, c_p, c_m, s, tu, tv, tn, upper):
    """``sum_i g_i(x + w_i)``, at zero slip the upper (or lower) end of the dry interval."""
    total = 0.0
    for i in range(w.size):
        u = x + w[i]
        if u > 0.0:
            g = mu_p[i] + c_p[i] * u
        elif u < 0.0:
            g = -mu_m[i] + c_m[i] * u
        else:
            g = mu_p[i] if upper else -mu_m[i]
        if tn[i] > 0:
            g -= s[i] * np.interp(u, tu[i, : tn[i]], tv[i, : tn[i]])
        total += g
    return total


@njit(cache=False)
def _periods(v0, periods, h, mass, load, w, mu_p, mu_m, c_p, c_m, s, tu, tv, tn):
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
                args = (w[k], mu_p[k], mu_m[k], c_p[k], c_m[k], s[k], tu, tv, tn)
                reach = abs(v) + np.max(np.abs(w[k]))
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


class Reference:
    """The implicit-Euler integrator of one crawler on equal steps, built from its public description.

    Build it with ``Reference.chain`` (a ``DiscreteCrawler``) or ``Reference.body`` (a ``ContinuousCrawler``).

    Attributes:
        period: T, s.
        mass: M, kg.
        h: step lengths, s, shape (K,).
        w: mean rates of the contacts relative to the barycentre over each step, m/s, shape (K, n).
        coef: ``mu_plus, mu_minus, c_plus, c_minus, psi_scale`` at each step's end, each shape (K, n).
        load: ``B(t)`` at each step's end, N, shape (K,).
        tables: Stribeck knots, values (n, L) and their counts (n,) (0: no table).
    """

    def __init__(self, period, mass, t, z, coef, load, tables) -> None:
        if (t.size - 1) % 2:
            raise ValueError("the reference takes an even number of steps (its error estimate merges pairs)")
        self.period, self.mass = float(period), float(mass)
        self.h = np.diff(t)
        self.w = np.ascontiguousarray(np.diff(z, axis=0) / self.h[:, None])
        self.coef = [np.ascontiguousarray(c, dtype=float) for c in coef]
        self.load = np.ascontiguousarray(load, dtype=float)
        self.tables = tables
        tu, tv, tn = tables
        steep = sum(np.max(np.abs(np.diff(tv[i, : tn[i]]) / np.diff(tu[i, : tn[i]]))) for i in range(tn.size) if tn[i])
        if steep * float(np.max(np.abs(self.coef[4]))) * self.h.max() >= 0.5 * self.mass:
            raise ValueError("steps too coarse for the Stribeck slopes: the implicit step would not be monotone")

    @classmethod
    def chain(cls, crawler: ce.DiscreteCrawler, steps: int = 20000) -> Reference:
        """A chain of masses: positions from its schedules at the step ends, forces at the step ends."""
        t = np.linspace(0.0, crawler.period, steps + 1)
        end, laws = t[1:], crawler.friction
        coef = [np.stack([getattr(f, n)(end) * np.ones(steps) for f in laws], axis=1) for n in _COEFFICIENTS]
        z = crawler.relative_positions(t)
        return cls(crawler.period, crawler.total_mass, t, z, coef, crawler.total_load(end) * np.ones(steps), _tables(laws))

    @classmethod
    def body(cls, body: ce.ContinuousCrawler, steps: int = 4000, per_cell: int = 8) -> Reference:
        """A continuous body as point contacts: ``per_cell`` in each of its cells for the dry friction, one at
        each cell's midpoint for the viscous friction (the body model's own choice, ``ContinuousCrawler.sample``).

        The body's model takes the stretch, the density and the friction densities as cell averages
        (their values at cell midpoints), so within a cell positions are linear in ``xi`` and so is
        the slip; ``per_cell`` points at the midpoints of equal sub-cells, each with its share of the
        cell's dry friction, integrate it by the midpoint rule: exact where the slip keeps its sign
        over the cell; where it changes sign inside, the force is off by up to one point's dry force,
        an error in velocity that falls as ``1 / per_cell`` (a few hundred points in all keep it within
        the method's own; 4 a cell on 3 cells was 40 % off). Only the total mass enters the inclusion.
        """
        C = body.cells
        edges = np.linspace(body.body[0], body.body[1], C + 1)
        dxi = np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        t = np.linspace(0.0, body.period, steps + 1)
        end = t[1:]
        frac = np.append((np.arange(per_cell) + 0.5) / per_cell, 0.5)  # the dry points, then the viscous one
        nodes = body.node_positions(t)  # (K + 1, C + 1)
        z = (nodes[:, :-1, None] * (1 - frac) + nodes[:, 1:, None] * frac).reshape(steps + 1, C * (per_cell + 1))

        def field(f):
            if not callable(f):
                return np.full((steps, C), float(f))
            return np.broadcast_to(np.asarray(f(end[:, None], mid[None, :]), float), (steps, C))

        def spread(name: str, weights: np.ndarray) -> np.ndarray:
            return (field(getattr(body, name))[:, :, None] * dxi[None, :, None] * weights).reshape(steps, -1)

        dry, wet = np.append(np.full(per_cell, 1.0 / per_cell), 0.0), np.append(np.zeros(per_cell), 1.0)
        coef = [spread("mu_plus", dry), spread("mu_minus", dry), spread("c_plus", wet), spread("c_minus", wet)]
        coef.append(np.ones_like(coef[0]))
        n = C * (per_cell + 1)
        tables = (np.zeros((n, 1)), np.zeros((n, 1)), np.zeros(n, dtype=np.int64))
        return cls(body.period, body.total_mass, t, z, coef, body.total_load(end) * np.ones(steps), tables)

    def run(self, v0, periods: int = 1) -> Run:
        """``periods`` periods from each initial velocity of ``v0`` (m/s), and again on steps twice as long
        (each pair of steps merged) for the error estimate."""
        v0 = np.atleast_1d(np.asarray(v0, dtype=float))
        ends, disp, accel = _periods(v0, periods, self.h, self.mass, self.load, self.w, *self.coef, *self.tables)
        h2 = self.h[0::2] + self.h[1::2]
        w2 = (self.w[0::2] * self.h[0::2, None] + self.w[1::2] * self.h[1::2, None]) / h2[:, None]
        coef2 = [np.ascontiguousarray(c[1::2]) for c in self.coef]
        half, disp_half, _ = _periods(v0, periods, h2, self.mass, np.ascontiguousarray(self.load[1::2]), w2, *coef2, *self.tables)
        change = accel * float(self.h.max())
        spread = max(float(np.max(np.abs(ends - half))), float(np.max(np.abs(disp - disp_half))) / self.period)
        return Run(ends, disp, change, change + spread)

    def poincare(self, v0) -> np.ndarray:
        """``Phi(v0)``, m/s, shape (len(v0),)."""
        return self.run(v0).v_end[:, 0]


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
