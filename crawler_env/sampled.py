"""A crawler sampled on N steps per period: the arrays every solver path works on.

Discrete and continuous crawlers, single or batched, all become one ``SampledCrawler``
with a leading batch axis of G gaits of the same structure. On step k,
``[t_k, t_k + h_k]`` (uniform ``h = T / N`` unless a schedule's kinks were put on the grid):

* ``w[g, k, i]`` is the difference quotient ``(z_i(t_{k+1}) - z_i(t_k)) / h`` of contact
  i's position relative to the barycentre: summed over a period it is exactly 0, so the
  sampled crawler keeps the paper's structure (no spurious drift, ``ex:incomp`` gives 0);
* friction coefficients, the Stribeck scale and the load are taken at mid-step;
* ramp cells (continuous bodies) carry the dry friction of a body cell whose slip varies
  linearly from ``v + wa`` to ``v + wb``: integrated exactly, a continuous ramp in ``v``.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from . import _kernels as K
from . import tiers
from . import validation as check

# Raw's arrays by position, its two markers (its last fields) by name: were they not last, building one raises
_RAW_ARRAYS = operator.attrgetter(*(name for name in K.Raw._fields if name not in ("stribeck", "general")))

__all__ = ["SampledCrawler", "build_sampled", "dry_point_batch", "one_allocation", "stack_sampled"]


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
        h: step lengths, s, shape (G, N), summing to the period.
        kink: whether the shape has a kink at the start of each step (w may jump there), shape (G, N).

    Raises:
        ValueError: for arrays of inconsistent shapes, non-finite values, negative friction,
            a non-positive mass or step, or Stribeck tables that are not increasing.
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
    h: np.ndarray
    kink: np.ndarray

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def n_gaits(self) -> int:
        """G, the batch size."""
        return int(self.period.shape[0])

    @property
    def n_steps(self) -> int:
        """N, steps per period."""
        return int(self.w.shape[1])

    @property
    def monotone(self) -> np.ndarray:
        """Per gait: no Stribeck part anywhere, so ``g = Phi - id`` is non-increasing."""
        return self._summary.monotone

    @property
    def velocity_scale(self) -> np.ndarray:
        """max |w| over contacts, ramps and steps (m/s), floored at 1e-3 m/s: the scale of tolerances."""
        return self._summary.velocity_scale

    def to_dict(self) -> dict[str, list]:
        """Every array as nested lists (JSON: Python floats round-trip exactly), keyed by field name,
        and their shapes under ``"shapes"`` (empty axes do not survive as lists)."""
        data: dict = {f.name: getattr(self, f.name).tolist() for f in fields(self)}
        data["shapes"] = {f.name: list(getattr(self, f.name).shape) for f in fields(self)}
        return data

    @classmethod
    def from_dict(cls, data: dict) -> SampledCrawler:
        """The inverse of ``to_dict`` (validated as any ``SampledCrawler``).

        Raises:
            ValueError: for a missing or unknown field, or arrays that do not make a crawler.
        """
        names = [f.name for f in fields(cls)]
        shapes = data.get("shapes", {})
        missing, unknown = sorted(set(names) - set(data)), sorted(set(data) - set(names) - {"shapes"})
        if missing or unknown:
            raise ValueError(f"a SampledCrawler needs the fields {names}; missing {missing}, unknown {unknown}")
        ints = {"psi_n": np.int64, "kink": np.bool_}
        arrays = {n: np.asarray(data[n], dtype=ints.get(n, np.float64)) for n in names}
        try:
            arrays = {n: a.reshape(shapes[n]) if n in shapes else a for n, a in arrays.items()}
        except ValueError as err:
            raise ValueError(f"SampledCrawler arrays do not match their shapes: {err}") from None
        return cls(**arrays)

    def raw(self) -> K.Raw:
        """The arrays the compiled kernels read, by name (``_kernels.Raw``), with the batch's path markers
        (``_paths``: None where the batch cannot need the Stribeck or the general path, which the
        kernels then neither run nor compile). Built once per batch (its bounds and its search both read it)."""
        return self._raw

    @cached_property
    def _raw(self) -> K.Raw:
        return K.Raw(*_RAW_ARRAYS(self), **self._paths)

    @cached_property
    def _paths(self) -> dict[str, bool | None]:
        """``Raw.stribeck`` and ``Raw.general`` by name: whether the batch may need the Stribeck path (a
        contact with a table) and the general one (ramp cells, or a contact with a viscous part but no
        dry one, which the table folds into its affine part); None where not."""
        stribeck = True if self.psi_n.any() else None  # counts are >= 0
        folded = self.viscous and np.any((self.mu_plus + self.mu_minus <= 0.0) & ((self.c_plus != 0.0) | (self.c_minus != 0.0)))
        return {"stribeck": stribeck, "general": True if self.ramp_wa.shape[2] > 0 or folded else None}

    @cached_property
    def viscous(self) -> bool:
        """Whether any contact of the batch has a viscous part (computed once per batch)."""
        return bool(self.c_plus.any() or self.c_minus.any())

    @property
    def t(self) -> np.ndarray:
        """Step ends over one period, s, shape (G, N + 1)."""
        return np.concatenate([np.zeros((self.n_gaits, 1)), np.cumsum(self.h, axis=1)], axis=1)

    @cached_property
    def _summary(self) -> K.Summary:
        return K.summarize(self.raw())

    @cached_property
    def tables(self) -> K.Tables:
        """The integration's data of every gait (``_kernels.Tables``: packed per-step rows, see
        ``_kernels.TABLE``, and Stribeck tables), built once per batch."""
        return tiers.call(K.build_tables, self.raw())

    def gait(self, g: int) -> K.Gait:
        """The integration's data of gait g alone (``_kernels.Gait``)."""
        # Tables holds Gait's fields with a batch axis, but for the batch's markers (``Raw``'s None)
        fields = self.tables._asdict()
        return K.Gait(**{n: f if f is None or n == "general" else f[g] for n, f in fields.items()})

    def select(self, index: np.ndarray | Sequence[int]) -> SampledCrawler:
        """The gaits at ``index`` as a new batch (every array indexed on its batch axis)."""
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
        lo, hi, force = self._summary.v_minus, self._summary.v_plus, self._summary.far_force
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
        lo, hi = lo.copy(), hi.copy()  # (the summary's own stay as they are)
        if np.count_nonzero(bad):  # masks rather than np.where, whose SIMD select slows the kernels run next (measured)
            lo[bad] = hi[bad] = np.nan
        return lo, hi


def _validate(s: SampledCrawler) -> None:
    """Every array of a batch is consistent with the others (the kernels index them unchecked)."""
    for f in fields(s):
        arr = getattr(s, f.name)
        if not isinstance(arr, np.ndarray):
            raise ValueError(f"SampledCrawler.{f.name} must be a numpy array, got {type(arr).__name__}")
        if f.name not in ("psi_n", "kink") and (arr.dtype != np.float64 or not check.all_finite(arr)):
            raise ValueError(f"SampledCrawler.{f.name} must be finite float64 values")
    G = s.period.shape[0] if s.period.ndim == 1 else -1
    if G < 1 or s.w.ndim != 3 or s.w.shape[0] != G:
        raise ValueError("SampledCrawler: period must have shape (G,) with G >= 1 and w shape (G, N, P)")
    _, N, P = s.w.shape
    R = s.ramp_wa.shape[2] if s.ramp_wa.ndim == 3 else -1
    L = s.psi_u.shape[2] if s.psi_u.ndim == 3 else -1
    expected = {
        "mass": (G,),
        "load": (G, N),
        "h": (G, N),
        "kink": (G, N),
        "psi_n": (G, P),
        "psi_u": (G, P, L),
        "psi_v": (G, P, L),
        **{n: (G, N, P) for n in ("mu_plus", "mu_minus", "c_plus", "c_minus", "psi_scale")},
        **{n: (G, N, R) for n in ("ramp_wa", "ramp_wb", "ramp_mu_plus", "ramp_mu_minus")},
    }
    for name, shape in expected.items():
        if getattr(s, name).shape != shape:
            raise ValueError(f"SampledCrawler.{name} must have shape {shape}, got {getattr(s, name).shape}")
    if N < 4 or s.z.ndim != 3 or s.z.shape[:2] != (G, N + 1):
        raise ValueError(f"SampledCrawler: N >= 4 steps and z of shape (G, N + 1, Q) needed, got w {s.w.shape}, z {s.z.shape}")
    if s.kink.dtype != np.bool_ or s.psi_n.dtype != np.int64:
        raise ValueError("SampledCrawler.kink must be bool and psi_n int64")
    if s.mass.min() <= 0 or s.period.min() <= 0 or s.h.min() <= 0:
        raise ValueError("SampledCrawler: masses, periods and steps must be positive")
    if np.max(np.abs(s.h.sum(axis=1) - s.period) / s.period) > 1e-9:
        raise ValueError("SampledCrawler: the steps of each gait must add up to its period")
    for name in ("mu_plus", "mu_minus", "c_plus", "c_minus", "ramp_mu_plus", "ramp_mu_minus"):
        arr = getattr(s, name)
        if arr.size and arr.min() < 0:
            raise ValueError(f"SampledCrawler.{name} must be non-negative")
    if s.psi_n.size and (s.psi_n.min() < 0 or s.psi_n.max() > L or np.any(s.psi_n == 1)):
        raise ValueError(f"SampledCrawler.psi_n must be 0 or between 2 and {L}")
    if s.psi_n.size and s.psi_n.max() > 0:
        used = np.arange(L)[None, None, 1:] < s.psi_n[:, :, None]
        if np.any(used & (np.diff(s.psi_u, axis=2) <= 0)):
            raise ValueError("SampledCrawler.psi_u must increase strictly over the used knots")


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
    w: np.ndarray | None = None,
    ramp_w: tuple[np.ndarray, np.ndarray] | None = None,
    h: np.ndarray | None = None,
    kink: np.ndarray | None = None,
    validate: bool = True,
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
        w: the contacts' slip offsets (mean rates of ``z_contacts`` over each step, m/s, shape
            (G, N, P)) when known more exactly than by differencing ``z_contacts``.
        ramp_w: the ramp cells' ends' slip offsets (mean rates of ``ramp_z`` over each step, m/s, each
            (G, N, R)) when already computed (``ramp_z`` is then not needed).
        h: step lengths, s, shape (G, N); default ``period / N``.
        kink: kinks of the shape at step starts, shape (G, N); default none.
        validate: check every array (``SampledCrawler``); False only for arrays valid by construction
            from checked inputs (a gait space's compiled sampler, whose outputs it checks are finite),
            already C-contiguous float64 (they are taken as they are): the checks are most of a single
            gait's sampling cost.
    """
    period = np.asarray(period, dtype=float)
    G = period.shape[0]
    N = z_contacts.shape[1] - 1
    P = z_contacts.shape[2]
    h = np.repeat((period / N)[:, None], N, axis=1) if h is None else np.asarray(h, dtype=float)
    w = np.diff(z_contacts, axis=1) / h[:, :, None] if w is None else w
    if psi_scale is None:
        psi_scale = np.ones((G, N, P))
    psi_u, psi_v, psi_n = _packed_stribeck_tables(psi_tables, G, P)
    wa, wb, rmp, rmm = _ramp_arrays(ramp_z, ramp_mu, h, ramp_w)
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
        h=h,
        kink=np.zeros((G, N), dtype=bool) if kink is None else np.asarray(kink, dtype=bool),
    )
    if not validate:
        return _unchecked(arrays)
    exact = ("psi_n", "kink")  # integer and boolean arrays keep their types
    arrays = {k: np.ascontiguousarray(v, dtype=None if k in exact else float) for k, v in arrays.items()}
    return SampledCrawler(**arrays)


def one_allocation(shapes: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """Uninitialised float64 arrays of these shapes (C-contiguous views of one buffer), by name.

    A batch's arrays made as one allocation rather than one each: glibc serves a freed block again
    from its heap only while the heap's free top stays under twice the largest block freed, so a
    batch of several ~1 MB arrays was returned to the system on every free and page-faulted back
    in on every step (a third of a vector env's sampling time).
    """
    size, layout = _layout(tuple(shapes.items()))
    buffer = np.empty(size)
    return {name: buffer[start:stop].reshape(shape) for name, start, stop, shape in layout}


@functools.lru_cache(maxsize=256)
def _layout(shapes: tuple[tuple[str, tuple[int, ...]], ...]) -> tuple[int, tuple[tuple[str, int, int, tuple[int, ...]], ...]]:
    """``one_allocation``'s buffer size and each array's (name, start, stop, shape) in it."""
    layout, start = [], 0
    for name, shape in shapes:
        stop = start + math.prod(shape)
        layout.append((name, start, stop, shape))
        start = stop
    return start, tuple(layout)


def _unchecked(arrays: dict[str, np.ndarray], known: dict | None = None) -> SampledCrawler:
    """A ``SampledCrawler`` of arrays valid by construction, without ``_validate``; ``known``: cached
    properties (``_paths``, ``viscous``) the builder knows (else found from the arrays when first needed)."""
    sampled = object.__new__(SampledCrawler)
    sampled.__dict__.update(arrays)  # what the frozen dataclass's __init__ stores, without its checks
    sampled.__dict__.update(known or {})
    return sampled


_DRY_POINTS = {"stribeck": None, "general": None}  # point contacts, dry friction only: the plain path


def dry_point_batch(
    period: np.ndarray,
    mass: np.ndarray,
    load: np.ndarray,
    z: np.ndarray,
    w: np.ndarray,
    mu_plus: np.ndarray,
    mu_minus: np.ndarray,
    zero: np.ndarray,
    ones: np.ndarray,
    psi_u: np.ndarray,
    psi_v: np.ndarray,
    h: np.ndarray,
    kink: np.ndarray,
) -> SampledCrawler:
    """A batch of G point-contact crawlers with dry friction only, from a compiled sampler's arrays,
    unchecked: valid by construction from checked inputs, C-contiguous float64 and finite (its caller
    checks that), the batch's kernel paths known (neither Stribeck nor general).

    Args:
        period, mass: (G,). load, h: (G, N). z: contact positions at the step ends, (G, N + 1, P).
        w, mu_plus, mu_minus: (G, N, P). zero: zeros (the viscous coefficients), (G, N, P). ones: ones
        (the Stribeck scale), (G, N, P). psi_u, psi_v: the unused Stribeck tables as
        ``build_sampled`` pads them (knots ``[-1, 1]``, values 0), (G, P, 2). kink: the shape's kinks
        at the step starts, (G, N) bool.
    """
    G, N, P = w.shape
    empty = np.empty((G, N, 0))
    arrays = dict(
        period=period, mass=mass, load=load, w=w, mu_plus=mu_plus, mu_minus=mu_minus, c_plus=zero, c_minus=zero,
        psi_scale=ones, psi_u=psi_u, psi_v=psi_v, psi_n=np.zeros((G, P), dtype=np.int64), ramp_wa=empty,
        ramp_wb=empty, ramp_mu_plus=empty, ramp_mu_minus=empty, z=z, h=h, kink=kink,
    )  # fmt: skip
    return _unchecked(arrays, {"_paths": dict(_DRY_POINTS), "viscous": False})


def _ramp_arrays(ramp_z, ramp_mu, h: np.ndarray, ramp_w=None) -> tuple[np.ndarray, ...]:
    """The ramp cells' slip offsets at both ends (mean rates of ``ramp_z`` over each step, m/s, or
    ``ramp_w`` as given) and their dry forces (N), each (G, N, R); R = 0 without ramps."""
    if ramp_z is None and ramp_w is None:
        empty = np.zeros(h.shape + (0,))
        return empty, empty, empty, empty
    if ramp_w is not None:
        wa, wb = ramp_w
    else:
        wa = np.diff(ramp_z[0], axis=1) / h[:, :, None]
        wb = np.diff(ramp_z[1], axis=1) / h[:, :, None]
    rmp, rmm = (np.ascontiguousarray(a, dtype=float) for a in ramp_mu)
    return wa, wb, rmp, rmm


def _packed_stribeck_tables(
    psi_tables: Sequence[Sequence[tuple[np.ndarray, np.ndarray] | None]] | None, G: int, P: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-contact Stribeck tables padded to one length L: knots (G, P, L), values (G, P, L) and the
    knots used (G, P). Unused knots continue increasing past the last (the kernels' searches need it)."""
    L = max([2] + [len(t[0]) for row in psi_tables or () for t in row if t is not None])
    psi_u = np.empty((G, P, L))
    psi_u[...] = [-1.0, 1.0] + [2.0 + j for j in range(L - 2)]  # broadcast: np.tile costs several times this
    psi_v = np.zeros((G, P, L))
    psi_n = np.zeros((G, P), dtype=np.int64)
    for g, row in enumerate(psi_tables or ()):
        for i, table in enumerate(row):
            if table is not None:
                n = len(table[0])
                psi_u[g, i, :n], psi_v[g, i, :n], psi_n[g, i] = table[0], table[1], n
                psi_u[g, i, n:] = psi_u[g, i, n - 1] + 1.0 + np.arange(L - n)
    return psi_u, psi_v, psi_n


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
