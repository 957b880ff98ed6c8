"""A crawler sampled on N steps per period: the arrays every solver path works on.

Discrete and continuous crawlers, single or batched, all become one ``SampledCrawler``
with a leading batch axis of G gaits of the same structure. On step k,
``[t_k, t_k + h]`` with ``h = T / N``:

* ``w[g, k, i]`` is the difference quotient ``(z_i(t_{k+1}) - z_i(t_k)) / h`` of contact
  i's position relative to the barycentre: summed over a period it is exactly 0, so the
  sampled crawler keeps the paper's structure (no spurious drift, ``ex:incomp`` gives 0);
* friction coefficients, the Stribeck scale and the load are taken at mid-step;
* ramp cells (continuous bodies) carry the dry friction of a body cell whose slip varies
  linearly from ``v + wa`` to ``v + wb``: integrated exactly, a continuous ramp in ``v``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from . import _kernels as K

__all__ = ["SampledCrawler", "build_sampled", "stack_sampled"]


@dataclass(frozen=True)
class SampledCrawler:
    """Sampled data of G crawlers of one structure (arrays; see the module docstring).

    Attributes:
        period: T per gait, s, shape (G,).
        mass: total mass M, kg, shape (G,).
        load: B at mid-step, N, shape (G, N).
        w: slip offsets of the P point contacts, m/s, shape (G, N, P).
        mu_plus, mu_minus: dry forces, N, shape (G, N, P).
        c_plus, c_minus: viscous coefficients, N s/m, shape (G, N, P).
        psi_scale: Stribeck scale, shape (G, N, P).
        psi_u, psi_v: Stribeck tables (knots m/s, values N), shape (G, P, L).
        psi_n: used knots per table (0: no Stribeck part), shape (G, P).
        ramp_wa, ramp_wb: slip offsets at the two ends of each ramp cell, m/s, shape (G, N, R).
        ramp_mu_plus, ramp_mu_minus: dry force of each cell, N, shape (G, N, R).
        z: positions relative to the barycentre of the Q tracked points (masses or body
            nodes) at the N + 1 step ends, m, shape (G, N + 1, Q).
    """

    period: np.ndarray
    mass: np.ndarray
    load: np.ndarray
    w: np.ndarray
    mu_plus: np.ndarray
    mu_minus: np.ndarray
    c_plus: np.ndarray
    c_minus: np.ndarray
    psi_scale: np.ndarray
    psi_u: np.ndarray
    psi_v: np.ndarray
    psi_n: np.ndarray
    ramp_wa: np.ndarray
    ramp_wb: np.ndarray
    ramp_mu_plus: np.ndarray
    ramp_mu_minus: np.ndarray
    z: np.ndarray

    @property
    def n_gaits(self) -> int:
        return int(self.period.shape[0])

    @property
    def n_steps(self) -> int:
        return int(self.w.shape[1])

    @property
    def monotone(self) -> np.ndarray:
        """Per gait: no Stribeck part anywhere, so ``g = Phi - id`` is non-increasing."""
        return self._summary[4]

    @property
    def velocity_scale(self) -> np.ndarray:
        """max |w| over contacts, ramps and steps (m/s), floored at 1e-3 m/s: the scale of tolerances."""
        return self._summary[3]

    def raw(self) -> tuple:
        """The arrays the compiled kernels read, in their order (``_kernels.fill_tables``)."""
        return (
            self.period,
            self.mass,
            self.load,
            self.w,
            self.mu_plus,
            self.mu_minus,
            self.c_plus,
            self.c_minus,
            self.psi_scale,
            self.psi_u,
            self.psi_v,
            self.psi_n,
            self.ramp_wa,
            self.ramp_wb,
            self.ramp_mu_plus,
            self.ramp_mu_minus,
        )

    @cached_property
    def _summary(self) -> tuple:
        return K.summarize(*self.raw())

    @cached_property
    def _tables(self) -> tuple:
        # built once per batch: the packed per-step tables of G (see ``_kernels.TABLE``)
        h, D, stri, sps = K.build_tables(self.raw())
        return h, D, stri, sps, self.psi_u, self.psi_v, self.psi_n

    def kernel_args(self) -> tuple:
        """Arrays in the order the kernels take them: step h (G,), tables, Stribeck data."""
        return self._tables

    def gait(self, g: int) -> tuple:
        """Kernel arguments of gait g alone."""
        return tuple(a[g] for a in self.kernel_args())

    def select(self, index: np.ndarray | Sequence[int]) -> SampledCrawler:
        idx = np.asarray(index)
        return SampledCrawler(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def dissipation_bounds(self, strict: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Velocities ``v_- < v_+`` with ``Phi(v_-) > v_-`` and ``Phi(v_+) < v_+`` (section 2).

        Built from ``cond:Dcoer``: above ``R`` every contact slides forward and the
        friction beats the load over a period; ``v_+ = R + ||l_d^+||_1`` (mirrored for ``v_-``).

        Args:
            strict: raise for a gait without attractor; else its bounds are NaN.

        Raises:
            ValueError: if the friction can never hold the load (no attractor).
        """
        lo, hi, force, _, _ = self._summary
        bad = np.isnan(lo) | np.isnan(hi)
        if strict and np.any(bad):
            g = int(np.argmax(bad))
            side = 0 if np.isnan(hi[g]) else 1
            word = "forward" if side == 0 else "backward"
            raise ValueError(
                f"the friction can never hold the load: for large {word} velocities the mean force over a period "
                f"is {force[g, side]:+.6g} N (>= 0), so the dissipativity condition "
                "cond:Dcoer fails and there is no attractor (e.g. a slope steeper than the friction allows, "
                "or no friction at all)"
            )
        return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)


def build_sampled(
    period: np.ndarray,
    mass: np.ndarray,
    load: np.ndarray,
    z_contacts: np.ndarray,
    mu_plus: np.ndarray,
    mu_minus: np.ndarray,
    c_plus: np.ndarray,
    c_minus: np.ndarray,
    psi_scale: np.ndarray | None = None,
    psi_tables: Sequence[Sequence[tuple[np.ndarray, np.ndarray] | None]] | None = None,
    ramp_z: tuple[np.ndarray, np.ndarray] | None = None,
    ramp_mu: tuple[np.ndarray, np.ndarray] | None = None,
    z_tracked: np.ndarray | None = None,
) -> SampledCrawler:
    """Assemble a batch from positions at step ends and coefficients at mid-step.

    Args:
        period, mass: shape (G,).
        load: shape (G, N).
        z_contacts: contact positions relative to the barycentre at the N + 1 step ends,
            shape (G, N + 1, P).
        mu_plus, mu_minus, c_plus, c_minus: shape (G, N, P).
        psi_scale: shape (G, N, P), or None.
        psi_tables: per gait, per contact, (knots, values) or None.
        ramp_z: positions of the two ends of each ramp cell at step ends, each (G, N + 1, R).
        ramp_mu: dry forces of each ramp cell at mid-step, each (G, N, R).
        z_tracked: points reported in trajectories, (G, N + 1, Q); defaults to the contacts.
    """
    period = np.asarray(period, dtype=float)
    G = period.shape[0]
    N = z_contacts.shape[1] - 1
    P = z_contacts.shape[2]
    h = (period / N)[:, None, None]
    w = np.diff(z_contacts, axis=1) / h
    if psi_scale is None:
        psi_scale = np.ones((G, N, P))
    L = 2
    if psi_tables is not None:
        L = max([2] + [len(t[0]) for row in psi_tables for t in row if t is not None])
    psi_u = np.tile(np.array([-1.0, 1.0] + [2.0 + j for j in range(L - 2)]), (G, P, 1))
    psi_v = np.zeros((G, P, L))
    psi_n = np.zeros((G, P), dtype=np.int64)
    if psi_tables is not None:
        for g, row in enumerate(psi_tables):
            for i, table in enumerate(row):
                if table is not None:
                    n = len(table[0])
                    psi_u[g, i, :n], psi_v[g, i, :n], psi_n[g, i] = table[0], table[1], n
    if ramp_z is None:
        empty = np.zeros((G, N, 0))
        wa = wb = rmp = rmm = empty
    else:
        wa = np.diff(ramp_z[0], axis=1) / h
        wb = np.diff(ramp_z[1], axis=1) / h
        rmp, rmm = (np.ascontiguousarray(a, dtype=float) for a in ramp_mu)
    arrays = dict(
        period=period,
        mass=np.asarray(mass, dtype=float),
        load=np.asarray(load, dtype=float),
        w=w,
        mu_plus=mu_plus,
        mu_minus=mu_minus,
        c_plus=c_plus,
        c_minus=c_minus,
        psi_scale=psi_scale,
        psi_u=psi_u,
        psi_v=psi_v,
        psi_n=psi_n,
        ramp_wa=wa,
        ramp_wb=wb,
        ramp_mu_plus=rmp,
        ramp_mu_minus=rmm,
        z=z_contacts if z_tracked is None else z_tracked,
    )
    return SampledCrawler(**{k: np.ascontiguousarray(v) for k, v in arrays.items()})


def stack_sampled(parts: Sequence[SampledCrawler]) -> SampledCrawler:
    """Concatenate batches of the same structure (same N, P, R) along the gait axis."""
    if not parts:
        raise ValueError("nothing to stack")
    shapes = {(p.n_steps, p.w.shape[2], p.ramp_wa.shape[2], p.z.shape[2]) for p in parts}
    if len(shapes) != 1:
        raise ValueError(f"crawlers of different structure cannot be batched together: {sorted(shapes)}")
    L = max(p.psi_u.shape[2] for p in parts)
    padded = []
    for p in parts:
        extra = L - p.psi_u.shape[2]
        if extra:
            last = p.psi_u[:, :, -1:]
            pu = np.concatenate([p.psi_u, last + 1.0 + np.arange(extra)], axis=2)
            pv = np.concatenate([p.psi_v, np.zeros(p.psi_v.shape[:2] + (extra,))], axis=2)
            p = SampledCrawler(**{**{f.name: getattr(p, f.name) for f in fields(p)}, "psi_u": pu, "psi_v": pv})
        padded.append(p)
    return SampledCrawler(
        **{f.name: np.ascontiguousarray(np.concatenate([getattr(p, f.name) for p in padded])) for f in fields(SampledCrawler)}
    )
