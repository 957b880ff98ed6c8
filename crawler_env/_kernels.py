"""Compiled kernels: exact integration of the sampled inclusion, Poincare map, fixed points.

The sampled crawler (``sampled.py``) holds, on each of the N steps of a period, the
friction coefficients and the load at mid-step and each contact's slip offset ``w_i`` as
the difference quotient of the shape. Within a step the kernels take ``w_i`` linear in time
(that mean, and a limited slope from the neighbouring steps: ``fill_tables``), so each
contact's zero-slip velocity ``-w_i(t)`` moves with the shape. Between events ``G`` is then
affine in ``v`` and ``t`` and the flow ``v' = A + beta t - b v`` has a closed form; an event
is a slip reaching zero (a closed form for dry friction, a bracketed Newton iteration when
viscous parts curve the flow); there the contact passes or, when ``G`` jumps across the
rate ``-w_i'`` and the friction holds it, sticks exactly (``v = -w_i(t)``) until another
zero-slip velocity crosses it or the friction bound reaches ``-w_i'``. A Stribeck part is affine
on each cell of its table, and a slip reaching a knot is an event too. No smoothing; stick and
zero-slip tests absorb round-off only (``ROUNDOFF`` of the step's scales). Contacts tied on a
step (equal slip offsets) are merged into one. The derivative of the Poincare map is propagated alongside
(``exp(-b tau)`` on each segment, the saltation ratio of the slip rates at each crossing,
0 once a contact sticks).

Each step's data are one row of a packed table (``TABLE``), built per gait into scratch
inside the batch kernels; the hot loop reads scalars from it and creates no arrays.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

from ._numba_cache import prune_stale_indexes
from ._threads import run_blocks


def borrowed(a):
    """``a`` itself (an array, a NamedTuple of arrays, or None), as views without a reference count, for the
    hot loops: numba counts references to an array (an atomic add) at each call that takes it and each return,
    which cost about half the search's time (measured with perf). The views must not outlive ``a`` (they are
    never returned or stored)."""
    return a


def _view(context, builder, ty, value):
    """The array ``value`` of type ``ty``: its data, shape and strides, with no owner (no reference count)."""
    src = make_array(ty)(context, builder, value)
    out = make_array(ty)(context, builder)
    populate_array(out, data=src.data, shape=src.shape, strides=src.strides, itemsize=src.itemsize, meminfo=None)
    return out._getvalue()


@intrinsic
def _borrowed_view(typingctx, a):
    def codegen(context, builder, sig, args):
        if isinstance(a, types.Array):
            return _view(context, builder, a, args[0])
        items = [_view(context, builder, t, builder.extract_value(args[0], i)) for i, t in enumerate(a.types)]
        return context.make_tuple(builder, a, items)

    return a(a), codegen


@overload(borrowed)
def _borrowed_typed(a):
    arrays = isinstance(a, types.BaseNamedTuple) and all(isinstance(t, types.Array) for t in a.types)
    if isinstance(a, types.Array) or arrays:
        return lambda a: _borrowed_view(a)
    if isinstance(a, types.NoneType):
        return lambda a: None


class Raw(NamedTuple):
    """The arrays of a sampled batch the kernels read (``SampledCrawler.raw()``; see ``sampled.py``
    for shapes and units): numba compiles a NamedTuple, so no kernel reads a field by position.

    ``stribeck`` is None when no contact of the batch has a Stribeck table, else True. It is a
    type, not a value, to numba: a batch without Stribeck friction runs kernels compiled without
    the Stribeck path (numba drops an ``is None`` branch on an argument of that type before typing
    it), so a dry run never waits for that path to compile (about half the cold start).

    ``general`` is None when every gait of the batch is certainly a plain chain (no ramp cells, and
    no contact with a viscous part but no dry one, so nothing is folded into the affine part even
    after ties merge), else True: the general path and the ramps' table filling are compiled only
    for a batch that may need them."""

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
    h: np.ndarray
    kink: np.ndarray
    stribeck: bool | None
    general: bool | None


class Summary(NamedTuple):
    """Per gait, shape (G,) unless noted (``summarize``): dissipation bounds v_-, v_+ (m/s, NaN where that
    side has none), the far mean forces behind them (N, shape (G, 2): forward, backward), the velocity
    scale max |w| (m/s, floored at 1e-3), and whether the friction is monotone."""

    v_minus: np.ndarray
    v_plus: np.ndarray
    far_force: np.ndarray
    velocity_scale: np.ndarray
    monotone: np.ndarray


class Gait(NamedTuple):
    """One gait's data as the integration reads it (``Tables`` of one gait; ``gait_of``).

    Attributes:
        table: packed rows, one per step (see ``TABLE``), shape (N, C).
        has_stribeck: whether any contact has a Stribeck part; None where the batch has no Stribeck
            table at all (``Raw.stribeck``): the Stribeck path is then not even compiled.
        general: ``Raw.general`` (None: the gait is a plain chain; the general path is not compiled).
        stribeck_scale: each contact's Stribeck scale over M, m/s^2, shape (N, P).
        knot_slip: each contact's Stribeck table knots (slips), m/s, shape (P, L).
        knot_psi: the table's values psi at the knots (dimensionless), shape (P, L).
        n_knots: knots used per contact, shape (P,).
    """

    table: np.ndarray
    has_stribeck: bool | None
    stribeck_scale: np.ndarray
    knot_slip: np.ndarray
    knot_psi: np.ndarray
    n_knots: np.ndarray
    general: bool | None


class Tables(NamedTuple):
    """``Gait`` of every gait of a batch, each field with a leading axis G (``build_tables``);
    ``has_stribeck`` is None for a batch without Stribeck tables (see ``Raw.stribeck``); ``general``
    is the batch's ``Raw.general``, not per gait."""

    table: np.ndarray
    has_stribeck: np.ndarray | None
    stribeck_scale: np.ndarray
    knot_slip: np.ndarray
    knot_psi: np.ndarray
    n_knots: np.ndarray
    general: bool | None


class Step(NamedTuple):
    """Which row of a gait's packed table (see ``TABLE``) the table-filling functions write: step k, of
    a table of P point contacts and R ramp cells. Scalars only: the table is passed beside it (an array
    view per step would cost reference counting on every step)."""

    k: int
    P: int
    R: int


class Stribeck(NamedTuple):
    """The Stribeck data the integration reads (``Gait``'s fields: scales (N, P), knots and values
    (P, L), counts (P,)) and where each contact's slip is in its table: ``cell`` (-1 below it,
    n - 1 above) and ``knot`` (the knot it sits on, or -1), shape (P,), rewritten by every
    evaluation of G (``_psi_terms``)."""

    scale: np.ndarray
    knot_slip: np.ndarray
    knot_psi: np.ndarray
    n_knots: np.ndarray
    cell: np.ndarray
    knot: np.ndarray


class Search(NamedTuple):
    """Tolerances of one gait's attractor search, m/s (``monotone_attractor``).

    Attributes:
        v_tol: residual ``|Phi(v) - v|`` accepted at a fixed point.
        g_tol: round-off of ``g = Phi - id``: within it g counts as 0.
        width_tol: fixed-point intervals narrower than this count as one point (a unique cycle).
        max_periods: Poincare-map evaluations allowed.
    """

    v_tol: float
    g_tol: float
    width_tol: float
    max_periods: int


class Searches(NamedTuple):
    """Per gait, shape (G,): the search's start and dissipation bounds ``[v_lo, v_hi]`` (m/s) and
    ``Search``'s tolerances; ``max_periods`` one number for all (``monotone_attractor_batch``)."""

    v_start: np.ndarray
    v_lo: np.ndarray
    v_hi: np.ndarray
    v_tol: np.ndarray
    g_tol: np.ndarray
    width_tol: np.ndarray
    max_periods: int


class Attractor(NamedTuple):
    """One gait's attractor ``[alpha, beta]`` (m/s), the displacements over the cycles from alpha and
    beta (m), ``Phi'(alpha)``, the larger residual ``|Phi(v) - v|`` of the two (m/s), Poincare-map
    evaluations used and the status (``STATUS_OK`` ...). ``AttractorBatch``: the same per gait."""

    alpha: float
    beta: float
    dx_alpha: float
    dx_beta: float
    derivative: float
    residual: float
    periods: int
    status: int


class FixedPoint(NamedTuple):
    """What ``_fixed_point`` found: the root (m/s; NaN if none), its displacement over a period (m),
    Phi'(root), |g(root)| (m/s), the bracket [lo, hi] it narrowed (m/s) with Phi at its ends (-inf / inf
    where an end is still the dissipation bound, not an evaluated point), periods used, status."""

    root: float
    dx: float
    derivative: float
    residual: float
    lo: float
    hi: float
    phi_lo: float
    phi_hi: float
    used: int
    status: int


class AttractorBatch(NamedTuple):
    """``Attractor`` of every gait of a batch, each field of shape (G,)."""

    alpha: np.ndarray
    beta: np.ndarray
    dx_alpha: np.ndarray
    dx_beta: np.ndarray
    derivative: np.ndarray
    residual: np.ndarray
    periods: np.ndarray
    status: np.ndarray


class Orbits(NamedTuple):
    """Iterated Poincare orbits of one gait (``iterate_orbits``), per initial velocity (shape (m,)
    unless noted): v at each period's start (m, max_periods + 1; NaN after settling), the limit
    (m/s), the displacement over the last period (m), periods used, whether settled exactly (a
    contact stuck on the way), whether settled, and the status of the whole call."""

    history: np.ndarray
    limit: np.ndarray
    displacement: np.ndarray
    periods: np.ndarray
    exact: np.ndarray
    settled: np.ndarray
    status: int


class OrbitSearch(NamedTuple):
    """How ``iterate_orbits`` settles an orbit: inside the dissipation bounds ``[v_lo, v_hi]`` (m/s),
    within ``v_tol`` of the fixed point the local linear model predicts or, exactly (a contact
    stuck, ``Phi' = 0``), with ``|Phi(v) - v| <= zero_tol``; within ``max_periods``; with Newton
    jumps when ``accelerate``, never into ``[band_lo, band_hi]`` (m/s; empty: ``band_lo > band_hi``), the
    start velocities from which a contact's slip may reach its Stribeck table within a period: there g
    need not be monotone, and a jump could pass over a fixed point unseen (``limit_cycle.stribeck_band``)."""

    v_lo: float
    v_hi: float
    v_tol: float
    zero_tol: float
    max_periods: int
    accelerate: bool
    band_lo: float
    band_hi: float


STATUS_OK = 0
STATUS_EVENTS = 1  # more events in one step than breakpoints: cannot happen in exact arithmetic
STATUS_PERIODS = 2  # a bounded search ran out of periods

# Constants a compiled helper receives as arguments are numpy scalars, not Python literals: numba types a
# literal argument by its value (``Literal[int](1)``) and compiles the helper once more for each value it
# meets (a dry chain's first solve compiled eight versions of ``_coeffs`` and two of ``_run``, ``_periods``,
# ``_search_edge``, ``_poincare_map``, ``_holds``, ``_arrive`` and the bounds: a fifth of its cold start); a
# numpy scalar is a plain int64 or bool, so each helper compiles once, and LLVM still folds the constant
# where it inlines the call.
_PLUS = np.int64(1)  # a side: slipping forward (also: one period)
_MINUS = np.int64(-1)  # slipping backward
_NO_POINT = np.int64(-1)  # no breakpoint at zero slip
_NO_SIDE = np.int64(0)
_STEP_0 = np.int64(0)  # a motion from the period's start
_TRUE = np.bool_(True)
_FALSE = np.bool_(False)

_INF = np.inf

# events of a step besides breakpoints (numbered 0 ... : contacts, ramp breakpoints, Stribeck knots)
EV_END = np.int64(-1)  # the step's end (numpy scalars, as _PLUS: an event passed on is an int64, not a literal)
EV_RELEASE_FORWARD = np.int64(-2)  # a stuck contact's friction stops holding it: it slips forward
EV_RELEASE_BACKWARD = np.int64(-3)  # ... backward

TABLE = """Columns of a table row (step k), for P point contacts and R ramp cells:
    [9i, 9i + 9)      contact i: w at the step start, its slope over the step, w at the step end,
                      the contact that represents it (itself, or the first of its tied group), then
                      over M: mu^+, mu^-, c^+, c^-, and 1.0 where the law has a breakpoint at zero slip
                      (dry, or c^+ != c^-). Contacts tied on the step (equal slip offsets: a rigid
                      group) are one contact: the first carries the summed friction, the others none
    [9P, 9P + 2R)     the ramps' breakpoints: the distinct zero-slip velocities of the ends of ramp
                      cells with friction (-wa, -wb: fixed over the step), sorted; m_k of them are used
    [9P + 2R, +2R+1)  F_j, [9P + 4R + 1, +2R+1) b_j: the ramps' force over M is F_j - b_j (v - u_{j-1})
                      between breakpoints j - 1 and j (j = 0: below all, F_0 = sum of mu^-, b_0 = 0;
                      j = m_k: above all), so a velocity's ramp force costs a binary search and its
                      next ramp event is one of two neighbours
    9P + 6R + 2 + _LOAD   load / M
            + _GMAX   |load| plus every dry force, over M (the jump a stuck contact can follow, per s)
            + _H      the step's length h, s
            + _KINK   1.0 where the shape has a kink at the step's start (a stuck contact is not carried)
            + _ATOL   round-off of accelerations on the step (stick tests decide within it), m/s^2
            + _VTOL   round-off of velocities (a slip this small is zero; ties are decided within it), m/s
            + _NRAMP  m_k, the number of ramp breakpoints
            + _NEVENT the number of contacts with a breakpoint at zero slip, listed after the globals
            + _A0, _BETA0, _B0  the other contacts' (isotropic viscous) force over M: A0 + BETA0 t - B0 v
            + _PLAIN  1.0 on every row when the gait is a plain chain (no ramps, nothing folded on any step)
    [9P + 6R + 2 + _GLOBAL, + P)  the contacts with a breakpoint at zero slip (the only ones with events)
"""


_CW = 9  # columns per contact
_W0, _SIG, _W1, _REP, _MP, _MM, _CP, _CM, _BP = range(_CW)
_LOAD, _GMAX, _H, _KINK, _ATOL, _VTOL, _NRAMP, _NEVENT, _A0, _BETA0, _B0, _PLAIN = range(12)
_GLOBAL = 12  # columns after the contacts and ramps

ROUNDOFF = 1e-12
"""Relative size of the round-off the stick and tie tests absorb (of the gait's velocity and force scales)."""


@njit(cache=True)
def table_width(n_contacts, n_ramps):
    return (_CW + 1) * n_contacts + 6 * n_ramps + 2 + _GLOBAL


@njit(cache=True, inline="always")
def _col(P, R, q):
    """Column of global quantity q (``_LOAD`` ...) in a table row."""
    return _CW * P + 6 * R + 2 + q


@njit(cache=True, inline="always")
def _ramp_u(P, j):
    """Column of ramp breakpoint j (a zero-slip velocity, m/s)."""
    return _CW * P + j


@njit(cache=True, inline="always")
def _ramp_force(k, table, P, R, J):
    """The ramps' force over M between breakpoints J - 1 and J as (A, b), force A - b v; the table
    holds its value just above breakpoint J - 1 (``_fill_ramps``)."""
    b = table[k, _CW * P + 4 * R + 1 + J]
    if J == 0:
        return table[k, _CW * P + 2 * R], b
    return table[k, _CW * P + 2 * R + J] + b * table[k, _ramp_u(P, J - 1)], b


@njit(cache=True, inline="always")
def _event_contact(k, table, P, R, n):
    """The n-th contact with a breakpoint at zero slip on step k."""
    return int(table[k, _col(P, R, _GLOBAL) + n])


@njit(cache=True, inline="always")
def _n_scanned(k, table, P, R, general):
    """How many contacts an event scan visits: all of a plain chain's (``general`` None), else the listed ones."""
    if general is None:
        return P
    return int(table[k, _col(P, R, _NEVENT)])


@njit(cache=True, inline="always")
def _scanned(k, table, P, R, n, general):
    """The n-th contact of an event scan (see ``_n_scanned``); the scan skips those without a breakpoint."""
    if general is None:
        return n
    return _event_contact(k, table, P, R, n)


@njit(cache=True, inline="always", error_model="numpy")
def _flow_coefficients(b, tau):
    """(exp(-b tau), phi1, phi2, phi3) with phi1 = (1 - exp(-b tau)) / b, phi2 = (tau - phi1) / b,
    phi3 = (tau^2 / 2 - phi2) / b (their limits tau, tau^2 / 2, tau^3 / 6 at b = 0): the flow of
    v' = a + beta t - b v over tau is v + (a - b v) phi1 + beta phi2, its integral v tau + (a - b v) phi2 + beta phi3."""
    if b == 0.0:
        return 1.0, tau, 0.5 * tau * tau, tau * tau * tau / 6.0
    bt = b * tau
    em1 = math.expm1(-bt)
    phi1 = -em1 / b
    if abs(bt) < 1e-3:
        phi2 = tau * tau * (0.5 - bt / 6.0 + bt * bt / 24.0 - bt * bt * bt / 120.0)
        phi3 = tau * tau * tau * (1.0 / 6.0 - bt / 24.0 + bt * bt / 120.0 - bt * bt * bt / 720.0)
    else:
        phi2 = (tau - phi1) / b
        phi3 = (0.5 * tau * tau - phi2) / b
    return 1.0 + em1, phi1, phi2, phi3


@njit(cache=True, inline="always", error_model="numpy")
def _limited_slope(wp, w, wn, inv_b, inv_c, inv_f, back, ahead):
    """Slope of w over a step from its neighbours: monotonised-central limiter, 0 at extrema, so a
    piecewise-linear shape keeps piecewise-constant slip offsets exactly. ``inv_b``, ``inv_c``,
    ``inv_f``: reciprocal distances between the step's middle and the neighbours' (behind, across,
    ahead). ``back``/``ahead``: whether the neighbour behind / ahead may be used (not across a kink of
    the shape, where w jumps); with one of them, the one-sided difference; with none, 0."""
    db = (w - wp) * inv_b
    df = (wn - w) * inv_f
    if back and ahead:
        c = (wn - wp) * inv_c
        if c > 0.0 and df > 0.0 and db > 0.0:
            m = c if c < 2.0 * df else 2.0 * df
            return m if m < 2.0 * db else 2.0 * db
        if c < 0.0 and df < 0.0 and db < 0.0:
            m = c if c > 2.0 * df else 2.0 * df
            return m if m > 2.0 * db else 2.0 * db
        return 0.0
    if back:
        return db
    if ahead:
        return df
    return 0.0


@njit(cache=True, inline="always")
def _tied(table, k, i, j, vtol):
    oi = _CW * i
    oj = _CW * j
    return abs(table[k, oj + _W0] - table[k, oi + _W0]) <= vtol and abs(table[k, oj + _W1] - table[k, oi + _W1]) <= vtol


@njit(cache=True, error_model="numpy")
def _absorb(table, k, P, i, j):
    """Contact j (and any contact tied to it) joins contact i on the step: i takes j's friction, j takes
    i's line and no friction."""
    oi = _CW * i
    oj = _CW * j
    for q in range(P):
        if table[k, _CW * q + _REP] == j:
            table[k, _CW * q + _REP] = i
    for q in (_MP, _MM, _CP, _CM):
        table[k, oi + q] += table[k, oj + q]
        table[k, oj + q] = 0.0
    for q in (_W0, _SIG, _W1):
        table[k, oj + q] = table[k, oi + q]
    table[k, oj + _BP] = 0.0
    table[k, oj + _REP] = i
    table[k, oi + _BP] = (
        1.0 if (table[k, oi + _MP] + table[k, oi + _MM] > 0.0 or table[k, oi + _CP] != table[k, oi + _CM]) else 0.0
    )


@njit(cache=True, inline="always")
def _has_ties(table, k, P, vtol):
    """Whether two contacts with a breakpoint at zero slip are tied on the step (a contact without one,
    isotropic viscous or frictionless, has no events to clash). Every pair for few contacts; with many
    (bodies), any two such contacts send the step to the merge."""
    if P > 16:
        n = 0
        for i in range(P):
            n += table[k, _CW * i + _BP] != 0.0
        return n > 1
    for i in range(P):
        if table[k, _CW * i + _BP] == 0.0:
            continue
        for j in range(i + 1, P):
            if table[k, _CW * j + _BP] != 0.0 and _tied(table, k, i, j, vtol):
                return True
    return False


@njit(cache=True, error_model="numpy")
def _stable_order(table, k, P):
    """The contacts of step k in the order of their slip offsets, ties in index order (a stable
    insertion sort: ties are rare and contacts few, and numba's mergesort took 1.2 s of a first
    solve's compilation)."""
    order = np.empty(P, dtype=np.int64)
    for m in range(P):
        i = m
        x = table[k, _CW * m + _W0]
        while i > 0 and table[k, _CW * order[i - 1] + _W0] > x:
            order[i] = order[i - 1]
            i -= 1
        order[i] = m
    return order


@njit(cache=True, error_model="numpy")
def _merge_ties(table, k, P, vtol):
    """Make contacts tied on the step (slip offsets equal within vtol at both ends of the step) one contact,
    so that a rigid group slides and sticks as one: each joins the first contact of its group, in the
    order of their offsets (a contact that has joined one takes no other)."""
    order = _stable_order(table, k, P)
    rep = order[0]
    for m in range(1, P):
        j = order[m]
        if _tied(table, k, rep, j, vtol):
            a, b = (rep, j) if rep < j else (j, rep)
            _absorb(table, k, P, a, b)
            rep = a
        else:
            rep = j


@njit(cache=True, inline="always", error_model="numpy")
def _list_events(table, step):
    """List the step's contacts with a breakpoint at zero slip after the globals, and fold the others
    (isotropic viscous or frictionless: G is affine in v across their zero slip) into A0, BETA0, B0."""
    k, P, R = step
    n = 0
    a0 = 0.0
    beta0 = 0.0
    b0 = 0.0
    base = _col(P, R, _GLOBAL)
    for i in range(P):
        o = _CW * i
        if table[k, o + _BP] != 0.0:
            table[k, base + n] = i
            n += 1
        elif table[k, o + _CP] != 0.0:
            c = table[k, o + _CP]
            a0 -= c * table[k, o + _W0]
            beta0 -= c * table[k, o + _SIG]
            b0 += c
    table[k, _col(P, R, _NEVENT)] = n
    table[k, _col(P, R, _A0)] = a0
    table[k, _col(P, R, _BETA0)] = beta0
    table[k, _col(P, R, _B0)] = b0


@njit(cache=True, inline="always", error_model="numpy")
def _two_sum(s, c, x):
    """Neumaier's compensated sum: (s, c) plus x. The ramps' running force and slope add terms that
    cancel (a steep cell's slope enters and leaves again), which plain sums would leave behind."""
    t = s + x
    if abs(s) >= abs(x):
        c += (s - t) + x
    else:
        c += (x - t) + s
    return t, c


@njit(cache=True, error_model="numpy")
def _sort_runs(keys, order, tmp, bounds):
    """Indices sorting ``keys`` into ``order`` by a natural merge sort: O(n log runs) for n keys made
    of monotone runs. A body's ramp ends, listed along the body, are a smooth function sampled in
    order, so they form a few runs (one between each two extrema of the slip offset). ``tmp``:
    scratch of size n, ``bounds``: of size n + 1."""
    n = keys.shape[0]
    nr = 0
    i = 0
    while i < n:
        j = i + 1
        while j < n and keys[j] == keys[i]:
            j += 1
        down = j < n and keys[j] < keys[i]
        while j < n and ((keys[j] <= keys[j - 1]) if down else (keys[j] >= keys[j - 1])):
            j += 1
        for q in range(i, j):
            order[q] = i + j - 1 - q if down else q
        bounds[nr] = i
        nr += 1
        i = j
    bounds[nr] = n
    src, dst = order, tmp
    while nr > 1:
        nr = _merge_pass(keys, src, dst, bounds, nr, n)
        src, dst = dst, src
    if src is not order:
        order[:] = src


@njit(cache=True, inline="always", error_model="numpy")
def _merge_pass(keys, src, dst, bounds, nr, n):
    """Merge the sorted runs of ``src`` (``bounds[:nr + 1]``) pairwise into ``dst``; returns how many remain."""
    m = 0
    for r in range(0, nr, 2):
        a, mid = bounds[r], bounds[r + 1]
        end = bounds[r + 2] if r + 2 <= nr else mid
        x, y, q = a, mid, a
        while x < mid and y < end:
            if keys[src[y]] < keys[src[x]]:
                dst[q] = src[y]
                y += 1
            else:
                dst[q] = src[x]
                x += 1
            q += 1
        while x < mid:
            dst[q] = src[x]
            x += 1
            q += 1
        while y < end:
            dst[q] = src[y]
            y += 1
            q += 1
        bounds[m] = a
        m += 1
    bounds[m] = n
    return m


class RampScratch(NamedTuple):
    """Scratch of ``_fill_ramps`` for R cells: per ramp end (2R), its zero-slip velocity, the jump and
    the change of slope of the ramps' force there; the sort's order and buffers."""

    end_u: np.ndarray
    end_jump: np.ndarray
    end_slope: np.ndarray
    order: np.ndarray
    tmp: np.ndarray
    bounds: np.ndarray


@njit(cache=True)
def _ramp_scratch(R):
    n = 2 * R
    return RampScratch(
        np.empty(n), np.empty(n), np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n + 1, np.int64)
    )


@njit(cache=True, error_model="numpy")
def _ramp_ends(wa, wb, rmp, rmm, inv, scratch):
    """One step's ramp cell ends into ``scratch`` (entry 2r: cell r's a end, 2r + 1 its b end, in the
    order of the body), sorted; returns the ramps' force over M below all of them (a compensated sum).
    ``wa``, ``wb``: the cells' slip offsets at their ends, ``rmp``, ``rmm``: their dry forces, shape (R,).

    Ramp cell r's dry force over M is mu^- below its lower end lo = -max(wa, wb), -mu^+ above its
    upper end hi, linear in between (slope (mu^+ + mu^-) / (hi - lo)); a cell with hi = lo (rigid on
    the step) jumps there."""
    eu, ea, eb = scratch.end_u, scratch.end_jump, scratch.end_slope
    a_s = 0.0
    a_c = 0.0
    for r in range(wa.shape[0]):
        mp = rmp[r] * inv
        mm = rmm[r] * inv
        ua, ub = -wa[r], -wb[r]
        eu[2 * r], eu[2 * r + 1] = ua, ub
        ea[2 * r], eb[2 * r], ea[2 * r + 1], eb[2 * r + 1] = 0.0, 0.0, 0.0, 0.0
        if mp + mm <= 0.0:
            continue
        a_s, a_c = _two_sum(a_s, a_c, mm)
        lo, hi = (2 * r, 2 * r + 1) if ua <= ub else (2 * r + 1, 2 * r)
        if eu[hi] <= eu[lo]:
            ea[hi] = -(mp + mm)  # a jump
        else:
            sl = (mm + mp) / (eu[hi] - eu[lo])
            eb[lo], eb[hi] = sl, -sl  # the slope enters and leaves
    _sort_runs(eu, scratch.order, scratch.tmp, scratch.bounds)
    return a_s, a_c


@njit(cache=True, error_model="numpy")
def _fill_ramps(table, k, P, R, a_s, a_c, scratch):
    """Step k's ramp breakpoints and the ramps' affine force between them (see ``TABLE``), from the
    sorted ends ``_ramp_ends`` left in ``scratch`` and the force below them, (a_s, a_c)."""
    eu, ea, eb = scratch.end_u, scratch.end_jump, scratch.end_slope
    base_a = _CW * P + 2 * R
    base_b = _CW * P + 4 * R + 1
    table[k, base_a] = a_s + a_c
    table[k, base_b] = 0.0
    # the force is kept as its value just above each breakpoint, not as an intercept: a steep
    # (nearly rigid) cell's intercept sl * u would leave its rounding in every interval above it
    b_s = 0.0
    b_c = 0.0
    m = 0
    for idx in scratch.order:
        if ea[idx] == 0.0 and eb[idx] == 0.0:  # a cell without friction, or a rigid cell's other end
            continue
        u = eu[idx]
        if m == 0 or u != table[k, _ramp_u(P, m - 1)]:
            if m > 0:
                a_s, a_c = _two_sum(a_s, a_c, -(b_s + b_c) * (u - table[k, _ramp_u(P, m - 1)]))
            table[k, _ramp_u(P, m)] = u
            m += 1
        a_s, a_c = _two_sum(a_s, a_c, ea[idx])
        b_s, b_c = _two_sum(b_s, b_c, eb[idx])
        table[k, base_a + m] = a_s + a_c
        table[k, base_b + m] = b_s + b_c
    table[k, _col(P, R, _NRAMP)] = m


@njit(cache=True, inline="always", error_model="numpy")
def _contact_columns(g, k, raw, table, stribeck_scale, inv):
    """The contacts' columns of row k of gait g's table (see ``TABLE``) and their Stribeck scales over M
    into ``stribeck_scale[k]``. Returns the step's load and dry forces (N), summed viscous coefficients
    (N s/m), largest slope of a slip offset (m/s^2) and velocity scale (m/s), and whether a contact has
    a Stribeck part there.

    Within a step, contact i's slip offset is linear in time, ``w_k + sigma_k (t - t_mid)``
    (mean exactly the difference quotient ``w_k``, so a period still has zero net shape drift;
    ``sigma_k`` from the neighbours, limited, never across a kink of the shape): the zero-slip
    velocities the integrator meets move with the shape, which makes the scheme second order
    for smooth gaits and exact for piecewise-linear ones."""
    N, P = raw.w.shape[1], raw.w.shape[2]
    wm, hg = raw.w, raw.h
    kp = k - 1 if k > 0 else N - 1
    kn = k + 1 if k + 1 < N else 0
    h = hg[g, k]
    back = not raw.kink[g, k]
    ahead = not raw.kink[g, kn]
    inv_b = 2.0 / (hg[g, kp] + h)
    inv_f = 2.0 / (h + hg[g, kn])
    inv_c = 1.0 / (0.5 * hg[g, kp] + h + 0.5 * hg[g, kn])
    Bk = raw.load[g, k]
    gmax = Bk if Bk > 0.0 else -Bk
    visc = 0.0
    slope_max = 0.0
    peak = 1e-3
    stribeck = False
    for i in range(P):
        o = _CW * i
        mp, mm = raw.mu_plus[g, k, i], raw.mu_minus[g, k, i]
        vp, vm = raw.c_plus[g, k, i], raw.c_minus[g, k, i]
        sig = _limited_slope(wm[g, kp, i], wm[g, k, i], wm[g, kn, i], inv_b, inv_c, inv_f, back, ahead)
        table[k, o + _W0] = wm[g, k, i] - 0.5 * h * sig
        table[k, o + _SIG] = sig
        table[k, o + _W1] = wm[g, k, i] + 0.5 * h * sig
        table[k, o + _REP] = i
        table[k, o + _MP] = mp * inv
        table[k, o + _MM] = mm * inv
        table[k, o + _CP] = vp * inv
        table[k, o + _CM] = vm * inv
        table[k, o + _BP] = 1.0 if (mp + mm > 0.0 or vp != vm) else 0.0
        gmax += mp + mm
        visc += vp + vm
        slope_max = abs(sig) if abs(sig) > slope_max else slope_max
        x = abs(wm[g, k, i]) + 0.5 * h * abs(sig)
        peak = x if x > peak else peak
        stribeck_scale[k, i] = raw.psi_scale[g, k, i] * inv if raw.psi_n[g, i] > 0 else 0.0
        stribeck = stribeck or stribeck_scale[k, i] != 0.0
    return gmax, visc, slope_max, peak, stribeck


@njit(cache=True, error_model="numpy")
def _fill_rows(g, raw, table, stribeck_scale, general, scratch):
    """Gait g's table rows (see ``TABLE``), each whole before the next (it stays in cache): the contacts'
    columns (``_contact_columns``), then the row's ties merged, its event list, ramps and global columns.
    Returns whether a Stribeck part is there and whether the gait is a plain chain (``_PLAIN``).
    ``general``: ``Raw.general``; None compiles it without the ramps. ``scratch``: ``_ramp_scratch(R)``."""
    N, P = raw.w.shape[1], raw.w.shape[2]
    R = raw.ramp_wa.shape[2]
    inv = 1.0 / raw.mass[g]
    plain = R == 0
    stribeck = False
    # passed to a helper at every step: borrowed (the caller's arrays, and raw's, outlive this call)
    table = borrowed(table)
    scratch = borrowed(scratch)
    wa, wb, mp, mm = borrowed(raw.ramp_wa), borrowed(raw.ramp_wb), borrowed(raw.ramp_mu_plus), borrowed(raw.ramp_mu_minus)
    for k in range(N):
        gmax, visc, slope_max, peak, row_stribeck = _contact_columns(g, k, raw, table, stribeck_scale, inv)
        stribeck = stribeck or row_stribeck
        vtol = ROUNDOFF * peak
        if _has_ties(table, k, P, vtol):
            _merge_ties(table, k, P, vtol)
        step = Step(k, P, R)
        _list_events(table, step)
        for r in range(R):
            gmax += mp[g, k, r] + mm[g, k, r]
        if general is not None and R > 0:
            a_s, a_c = _ramp_ends(wa[g, k], wb[g, k], mp[g, k], mm[g, k], inv, scratch)
            _fill_ramps(table, k, P, R, a_s, a_c, scratch)
        else:
            table[k, _CW * P] = 0.0
            table[k, _CW * P + 1] = 0.0
            table[k, _col(P, R, _NRAMP)] = 0.0
        table[k, _col(P, R, _LOAD)] = raw.load[g, k] * inv
        table[k, _col(P, R, _GMAX)] = gmax * inv
        table[k, _col(P, R, _H)] = raw.h[g, k]
        table[k, _col(P, R, _KINK)] = 1.0 if raw.kink[g, k] else 0.0
        table[k, _col(P, R, _ATOL)] = ROUNDOFF * (gmax * inv + visc * inv * 2.0 * peak + slope_max)
        table[k, _col(P, R, _VTOL)] = vtol
        plain = plain and table[k, _col(P, R, _B0)] == 0.0
    return stribeck, plain


@njit(cache=True, error_model="numpy")
def fill_tables(g, raw, table, stribeck_scale):
    """Gait g's packed table (see ``TABLE``) into ``table``, shape (N, C), and its Stribeck scales over
    M into ``stribeck_scale``, shape (N, P). ``raw``: a ``Raw`` (``SampledCrawler.raw()``). Returns
    whether the gait has a Stribeck part."""
    N, P = raw.w.shape[1], raw.w.shape[2]
    R = raw.ramp_wa.shape[2]
    stribeck, plain = _fill_rows(g, raw, table, stribeck_scale, raw.general, _ramp_scratch(R))
    for k in range(N):  # a gait-level flag, decided once here rather than in every evaluation
        table[k, _col(P, R, _PLAIN)] = 1.0 if plain else 0.0
    return stribeck


@njit(cache=True, error_model="numpy")
def build_tables(raw):
    """``Tables`` of every gait of ``raw`` (``SampledCrawler.raw()``)."""
    G, N, P = raw.w.shape
    R = raw.ramp_wa.shape[2]
    table = np.empty((G, N, table_width(P, R)))
    scale = np.empty((G, N, P))
    stribeck = np.empty(G, dtype=np.bool_)
    for g in range(G):
        stribeck[g] = fill_tables(g, raw, table[g], scale[g])
    return Tables(table, _if_stribeck(raw.stribeck, stribeck), scale, raw.psi_u, raw.psi_v, raw.psi_n, raw.general)


# The batch markers (``Raw.stribeck``, ``Raw.general``) are read through overloads chosen by type: numba
# drops an ``arg is None`` branch when the argument is None, but keeps it otherwise, which would make a
# helper's result Optional and every later use of it a run-time check (measured: Stribeck 15% slower).


def _if_stribeck(marker, value):
    """``value`` where the batch has Stribeck tables, None where it has none (``marker``: ``Raw.stribeck``)."""
    return None if marker is None else value


@overload(_if_stribeck)
def _if_stribeck_typed(marker, value):
    if isinstance(marker, types.NoneType):
        return lambda marker, value: None
    return lambda marker, value: value


def _flag_of(flags, g):
    """Gait g's entry of ``Tables.has_stribeck``, or None where the batch has no Stribeck table."""
    return None if flags is None else flags[g]


@overload(_flag_of)
def _flag_of_typed(flags, g):
    if isinstance(flags, types.NoneType):
        return lambda flags, g: None
    return lambda flags, g: flags[g]


@njit(cache=True, inline="always")
def gait_of(tables, g):
    """Gait g of a batch's ``Tables``."""
    return Gait(
        tables.table[g],
        _flag_of(tables.has_stribeck, g),
        tables.stribeck_scale[g],
        tables.knot_slip[g],
        tables.knot_psi[g],
        tables.n_knots[g],
        tables.general,
    )


@njit(cache=True, error_model="numpy")
def _psi_find(u, uu, i, n, vtol, hint):
    """Cell of contact i's Stribeck table (knots uu[i, :n]) holding slip u: -1 below the table, n - 1
    above it, else j with uu[j] <= u < uu[j + 1]; and the knot u sits on (within vtol), or -1. On a
    knot the cell is the one above it (``_psi_terms`` picks the side the motion takes). ``hint``: the
    cell of the last call (slips move a cell at a time between events: checked first)."""
    if u < uu[i, 0] - vtol:
        return -1, -1
    if u > uu[i, n - 1] + vtol:
        return n - 1, -1
    lo = -1
    for j in (hint, hint - 1, hint + 1):
        if 0 <= j < n - 1 and uu[i, j] <= u < uu[i, j + 1]:
            lo = j
            break
    if lo < 0:
        lo = 0
        hi = n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if uu[i, mid] <= u:
                lo = mid
            else:
                hi = mid
        if u >= uu[i, hi]:
            lo = hi
    for q in (lo, lo + 1):
        if q < n and abs(u - uu[i, q]) <= vtol:
            return q, q
    return lo, -1


@njit(cache=True, inline="always", error_model="numpy")
def _psi_add(k, table, i, j, s, sc, uu, vv, n):
    """Contact i's Stribeck term on cell j as (dA, dbeta, db) of G (see ``_coeffs``): affine in the slip,
    so the flow stays in closed form; constant beyond the table."""
    if j < 0:
        return sc * vv[i, 0], 0.0, 0.0
    if j >= n - 1:
        return sc * vv[i, n - 1], 0.0, 0.0
    o = _CW * i
    m = (vv[i, j + 1] - vv[i, j]) / (uu[i, j + 1] - uu[i, j])
    return sc * (vv[i, j] + m * (table[k, o + _W0] + table[k, o + _SIG] * s - uu[i, j])), sc * m * table[k, o + _SIG], -sc * m


@njit(cache=True, inline="always")
def _breaks(k, table, i):
    """Contact i (or the group it is tied to) has a breakpoint at zero slip on step k."""
    return table[k, _CW * int(table[k, _CW * i + _REP]) + _BP] != 0.0


@njit(cache=True, inline="always")
def _same_line(k, table, P, i, z):
    """Contact i is breakpoint z, or tied to it (a tied contact carries its group's line bit for bit)."""
    if i == z:
        return True
    if z < 0 or z >= P:
        return False
    return table[k, _CW * i + _W0] == table[k, _CW * z + _W0] and table[k, _CW * i + _SIG] == table[k, _CW * z + _SIG]


@njit(cache=True, error_model="numpy")
def _psi_terms(v, s, k, table, P, R, z1, s1, z2, s2, S, vdot, A, beta, b):
    """Add every Stribeck term to G = A + beta t - b v at (v, s), each on the table cell its slip is in
    (recorded in S's ``cell`` and ``knot``). A slip on a knot takes the cell it moves into: G is
    continuous there, so its value decides the rate (``vdot``, the barycentre's acceleration, when
    it is prescribed, as while a contact sticks; NaN: G itself), or the side of a zero-slip breakpoint."""
    scale, knots, values, n_knots, cell, knot = S.scale, S.knot_slip, S.knot_psi, S.n_knots, S.cell, S.knot
    vtol = table[k, _col(P, R, _VTOL)]
    for i in range(P):
        sc = scale[k, i]
        knot[i] = -1
        if sc == 0.0:
            continue
        o = _CW * i
        n = n_knots[i]
        j, q = _psi_find(v + table[k, o + _W0] + table[k, o + _SIG] * s, knots, i, n, vtol, cell[i])
        cell[i] = j
        knot[i] = q
        dA, dbeta, db = _psi_add(k, table, i, j, s, sc, knots, values, n)
        A += dA
        beta += dbeta
        b += db
    gval = A - b * v
    for i in range(P):
        q = knot[i]
        if q < 0:
            continue
        sig = table[k, _CW * i + _SIG]
        if _same_line(k, table, P, i, z1) and s1 != 0:  # at (or tied to) a breakpoint v sits on: its side
            down = s1 < 0
        elif _same_line(k, table, P, i, z2) and s2 != 0:
            down = s2 < 0
        else:
            down = ((vdot if vdot == vdot else gval) + sig) < 0.0
        if down:
            sc, n = scale[k, i], n_knots[i]
            dA, dbeta, db = _psi_add(k, table, i, cell[i], s, sc, knots, values, n)
            uA, ubeta, ub = _psi_add(k, table, i, q - 1, s, sc, knots, values, n)
            A += uA - dA
            beta += ubeta - dbeta
            b += ub - db
            cell[i] = q - 1
    return A, beta, b


@njit(cache=True)
def _psi_bounds(i, S):
    """Knots bounding contact i's current Stribeck cell: (lower, upper) indices, -1 where there is none."""
    n_knots, cell = S.n_knots, S.cell
    j = cell[i]
    return (j if j >= 0 else -1), (j + 1 if j + 1 <= n_knots[i] - 1 else -1)


@njit(cache=True, inline="always")
def _side(u, idx, z1, s1, z2, s2):
    """Which side of its zero slip breakpoint idx is on: chosen for the breakpoints v sits on (z1, z2)."""
    if idx == z1:
        return s1
    if idx == z2:
        return s2
    if u > 0.0:
        return 1
    if u < 0.0:
        return -1
    return s1 if s1 != 0 else 1


@njit(cache=True, error_model="numpy")
def _ramp_interval(v, k, table, P, R, z1, s1, z2, s2):
    """Ramp interval J of v on step k (between breakpoints J - 1 and J): a breakpoint v sits on (z1,
    z2) takes its side; a breakpoint v equals otherwise takes side s1 (above when s1 is 0)."""
    m = int(table[k, _col(P, R, _NRAMP)])
    if P <= z1 < P + m:
        return z1 - P + (1 if s1 > 0 else 0)
    if P <= z2 < P + m:
        return z2 - P + (1 if s2 > 0 else 0)
    lo = 0
    hi = m
    while lo < hi:
        mid = (lo + hi) // 2
        if table[k, _ramp_u(P, mid)] < v:
            lo = mid + 1
        else:
            hi = mid
    if lo < m and table[k, _ramp_u(P, lo)] == v and s1 >= 0:
        lo += 1
    return lo


@njit(cache=True, error_model="numpy")
def _coeffs(v, s, k, table, P, R, z1, s1, z2, s2, general):
    """G without its Stribeck terms near (v, s) on step k: (A, beta, b) with G(v', s + t) = A + beta t - b v'
    while no slip changes sign.

    Breakpoints are numbered: contact i, then ramp breakpoint j as P + j; those v sits on (z1, z2)
    take the sides s1, s2. Costs the contacts with a breakpoint plus a binary search in the ramps.
    ``general``: None for a plain chain (no ramps, no folded contacts: a compile-time branch keeps its
    loop lean), else 1."""
    if general is None:
        A = table[k, _col(P, R, _LOAD)]
        beta = 0.0
        b = 0.0
    else:
        A = table[k, _col(P, R, _LOAD)] + table[k, _col(P, R, _A0)] + table[k, _col(P, R, _BETA0)] * s
        beta = table[k, _col(P, R, _BETA0)]
        b = table[k, _col(P, R, _B0)]
    for n in range(_n_scanned(k, table, P, R, general)):
        i = _scanned(k, table, P, R, n, general)
        o = _CW * i
        if table[k, o + _BP] == 0.0:
            continue
        w0 = table[k, o + _W0]
        sig = table[k, o + _SIG]
        if _side(v + w0 + sig * s, i, z1, s1, z2, s2) > 0:
            A -= table[k, o + _MP] + table[k, o + _CP] * (w0 + sig * s)
            beta -= table[k, o + _CP] * sig
            b += table[k, o + _CP]
        else:
            A += table[k, o + _MM] - table[k, o + _CM] * (w0 + sig * s)
            beta -= table[k, o + _CM] * sig
            b += table[k, o + _CM]
    if general is not None and R > 0:
        ra, rb = _ramp_force(k, table, P, R, _ramp_interval(v, k, table, P, R, z1, s1, z2, s2))
        A += ra
        b += rb
    return A, beta, b


@njit(cache=True, inline="always", error_model="numpy")
def _G(v, s, k, table, P, R, z1, s1, z2, s2, S, vdot, general):
    """G near (v, s) as ``_coeffs``, Stribeck terms included (while no Stribeck slip leaves its table
    cell). ``S``: the Stribeck data (``_run``); ``vdot``: see ``_psi_terms``."""
    # int64 whatever the caller passes (a literal -1 there would compile another _coeffs: see _PLUS)
    z1, s1, z2, s2 = np.int64(z1), np.int64(s1), np.int64(z2), np.int64(s2)
    A, beta, b = _coeffs(v, s, k, table, P, R, z1, s1, z2, s2, general)
    if S is not None:
        return _psi_terms(v, s, k, table, P, R, z1, s1, z2, s2, S, vdot, A, beta, b)
    return A, beta, b


# the same source compiled inline, for the scan's hottest calls of G (``_G_hot``)
_coeffs_inlined = njit(inline="always", error_model="numpy")(_coeffs.py_func)


@njit(cache=True, inline="always", error_model="numpy")
def _G_hot(v, s, k, table, P, R, z1, s1, z2, s2, S, vdot, general):
    """``_G`` for the free flight and a stuck contact's friction bounds in ``_step`` (at every event of
    every step), with a plain chain's ``_coeffs`` inlined there (``S`` and ``general`` None): measured
    0.88x the dry search's time, for 2-3 s more compilation; the other paths call ``_G`` as it is."""
    if S is None:
        if general is None:
            return _coeffs_inlined(v, s, k, table, P, R, np.int64(z1), np.int64(s1), np.int64(z2), np.int64(s2), general)
    return _G(v, s, k, table, P, R, z1, s1, z2, s2, S, vdot, general)


@njit(cache=True, inline="always", error_model="numpy")
def _slip(fc, g, beta, b, sig, t):
    """Slip after t of free flow (v' = a + beta t - b v, g = a - b v now) relative to a breakpoint
    moving at -sig, and its rate: (f(t), f'(t)) with f(0) = fc."""
    e, p1, p2, _ = _flow_coefficients(b, t)
    return fc + g * p1 + beta * p2 + sig * t, g * e + beta * p1 + sig


@njit(cache=True, inline="always", error_model="numpy")
def _out_of_reach(fc, g, beta, b, sig, tmax):
    """Whether a slip fc is farther from zero than the flow can carry it within tmax:
    |f'| <= |g| e + |beta| p1 + |sig| on [0, tmax] (e, p1 at their largest)."""
    if b >= 0.0:
        reach = (abs(g) + abs(beta) * tmax + abs(sig)) * tmax
    else:
        em1 = math.expm1(-b * tmax)
        reach = (abs(g) * (1.0 + em1) + abs(beta) * em1 / -b + abs(sig)) * tmax
    return abs(fc) > reach * (1.0 + 1e-12)


@njit(cache=True, inline="always", error_model="numpy")
def _extremum(g, beta, b, sig):
    """The time the slip's rate vanishes (its one extremum), or -1.0 when it has none ahead."""
    if b != 0.0:
        den = g - beta / b
        num = -(sig + beta / b)
        if den != 0.0 and num / den > 0.0:
            return -math.log(num / den) / b
        return -1.0
    if beta != 0.0:
        return -(g + sig) / beta
    return -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _bracket(fc, g, beta, b, sig, tmax, on):
    """A bracket (lo, f(lo), hi) of the slip's first root in (0, tmax], or the root itself as (t, 0, t)
    when an end or the extremum hits it exactly; (-1, 0, -1) when there is none."""
    fend, _ = _slip(fc, g, beta, b, sig, tmax)
    tstar = _extremum(g, beta, b, sig)
    if on or fc == 0.0:
        # the slip leaves zero; it comes back only after its extremum, and an extremum within round-off
        # of now is a tangential departure (a release at the friction limit), not a return
        if not (1e-12 * tmax < tstar < tmax):
            return -1.0, 0.0, -1.0
        fs, _ = _slip(fc, g, beta, b, sig, tstar)
        if fs == 0.0:
            return tstar, 0.0, tstar
        if fend == 0.0:
            return tmax, 0.0, tmax
        if (fs > 0.0) == (fend > 0.0):
            return -1.0, 0.0, -1.0
        return tstar, fs, tmax
    if fend == 0.0:
        return tmax, 0.0, tmax
    if (fend > 0.0) != (fc > 0.0):
        return 0.0, fc, tmax
    if 0.0 < tstar < tmax:
        fs, _ = _slip(fc, g, beta, b, sig, tstar)
        if fs == 0.0:
            return tstar, 0.0, tstar
        if (fs > 0.0) == (fc > 0.0):
            return -1.0, 0.0, -1.0
        return 0.0, fc, tstar
    return -1.0, 0.0, -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _linear_root(fc, rate, tmax, on):
    """First time in (0, tmax] the linear slip fc + rate t vanishes, inf if none (``on``: fc = 0 now and
    that crossing does not count), ``-fc / rate`` exactly. A root that cannot lie in (0, tmax] (the slip
    moving away from zero, or twice tmax's reach short of it: its quotient then rounds above tmax) is
    turned down without the division."""
    if on or rate == 0.0 or (fc > 0.0) == (rate > 0.0):
        return _INF
    if abs(fc) > 2.0 * tmax * abs(rate):
        return _INF
    t = -fc / rate
    return t if 0.0 < t <= tmax else _INF


@njit(cache=True, error_model="numpy")
def _next_root(fc, g, beta, b, sig, tmax, on):
    """First time in (0, tmax] the slip f (see ``_slip``) vanishes, inf if none. ``on``: f(0) = 0 now
    and the crossing at 0 does not count. f'' has one sign, so f has at most two roots: the ends
    and the extremum bracket them (``_bracket``); a safeguarded Newton iteration solves the bracket."""
    if b == 0.0 and beta == 0.0:
        return _linear_root(fc, g + sig, tmax, on)
    if not on and fc != 0.0 and _out_of_reach(fc, g, beta, b, sig, tmax):
        return _INF  # most candidates (far knots) end here, without a search
    lo, flo, hi = _bracket(fc, g, beta, b, sig, tmax, on)
    if hi < 0.0:
        return _INF
    if lo == hi:
        return hi
    t = 0.5 * (lo + hi)
    for _ in range(60):
        ft, dft = _slip(fc, g, beta, b, sig, t)
        if ft == 0.0:
            return t
        if (ft > 0.0) == (flo > 0.0):
            lo, flo = t, ft
        else:
            hi = t
        if hi - lo <= 1e-15 * tmax:
            break
        tn = t - ft / dft if dft != 0.0 else lo - 1.0
        t = tn if lo < tn < hi else 0.5 * (lo + hi)
    return hi


@njit(cache=True, inline="always", error_model="numpy")
def _contact_root(fc, g, beta, b, sig, tmax, on):
    """``_next_root`` of a contact's slip, its linear case (no viscous part, no load ramp: every free
    flight of a dry chain) decided here, inlined into the scan, without the call."""
    if b == 0.0 and beta == 0.0:
        return _linear_root(fc, g + sig, tmax, on)
    return _next_root(fc, g, beta, b, sig, tmax, on)


@njit(cache=True, inline="always")
def _line(k, table, P, q):
    """Breakpoint q on step k as a zero-slip velocity -(w0 + sig t): (w0, sig, w at the step end)."""
    if q < P:
        o = _CW * q
        return table[k, o + _W0], table[k, o + _SIG], table[k, o + _W1]
    end = -table[k, _ramp_u(P, q - P)]
    return end, 0.0, end


@njit(cache=True, error_model="numpy")
def _stuck_contact(v, kp, table, P):
    """The contact that sticks at the end of step kp (v = -w_i there, with dry friction), or -1."""
    for i in range(P):
        o = _CW * i
        if table[kp, o + _MP] + table[kp, o + _MM] > 0.0 and v + table[kp, o + _W1] == 0.0:
            return i
    return -1


@njit(cache=True, inline="always")
def _sticks(k, table, P, R, c, gp, gm, sig):
    """Breakpoint c sticks: G jumps there (G^- > G^+; a contact needs dry friction) and -w_c' = -sig
    lies in [G^+, G^-], the accelerations with c slipping forward and backward, within the step's
    round-off (a cycle held with the friction exactly at its limit sticks whatever the last bit says)."""
    if c < P and table[k, _CW * c + _MP] + table[k, _CW * c + _MM] <= 0.0:
        return False
    atol = table[k, _col(P, R, _ATOL)]
    # a real jump (not round-off at a ramp end, where G is continuous) and -w' inside it
    return gm - gp > atol and gp - atol <= -sig <= gm + atol


@njit(cache=True, error_model="numpy")
def _holds(v, s, k, table, P, R, c, j, sj, S, general):
    """Whether breakpoint c can stick at (v, s) (breakpoint j, also at zero slip, on side sj)."""
    _, sig, _ = _line(k, table, P, c)
    Ap, _, bp = _G(v, s, k, table, P, R, c, _PLUS, j, sj, S, -sig, general)
    Am, _, bm = _G(v, s, k, table, P, R, c, _MINUS, j, sj, S, -sig, general)
    return _sticks(k, table, P, R, c, Ap - bp * v, Am - bm * v, sig)


@njit(cache=True, inline="always", error_model="numpy")
def _start_hit(v, k, table, P, R, vtol, general):
    """The breakpoint whose zero-slip velocity v is within vtol of at the start of step k (the first
    such contact, else the nearest ramp breakpoint), or -1."""
    for n in range(_n_scanned(k, table, P, R, general)):
        i = _scanned(k, table, P, R, n, general)
        if table[k, _CW * i + _BP] != 0.0 and abs(v + table[k, _CW * i + _W0]) <= vtol:
            return i
    if general is None or R == 0:
        return _NO_POINT  # an int64 (see _PLUS): the breakpoint goes on to _arrive
    J = _ramp_interval(v, k, table, P, R, _NO_POINT, _NO_SIDE, _NO_POINT, _NO_SIDE)
    best = _NO_POINT
    gap = vtol
    for j in (J - 1, J):
        if 0 <= j < int(table[k, _col(P, R, _NRAMP)]):
            x = abs(v - table[k, _ramp_u(P, j)])
            if x <= gap:
                best, gap = P + j, x
    return best


@njit(cache=True, error_model="numpy")
def _step(v, k, kp, table, P, R, c, S, max_events, general):
    """One step (its length h is in the table) from velocity v (kp: the previous step, periodically).

    ``c``: the contact stuck at the end of step kp (or -1); ``S``: the Stribeck data (``_run``).
    Free flight between events is ``v' = A + beta t - b v`` in closed form; an event is a
    contact's slip reaching zero (its zero-slip velocity moves with the shape), a ramp end, or a
    Stribeck slip reaching a knot of its table (G continuous: only its slope changes there).
    At an event the contact passes (saltation ratio of the slip rates), or sticks: then
    ``v = -w_c(t)`` until another breakpoint crosses it or (viscous laws) the friction can no
    longer hold it; a crossing contact may take the stick over.
    Returns (v1, integral of v, dv1/dv, status).

    One function, sides as scalars: numba compiles ``_coeffs`` and ``_holds`` once for each literal
    side a call passes (a stuck contact's +1 / -1), which a tuple of sides would hide; a split into
    inlined phases carrying a ``Sides`` tuple measured 1.2x slower (``benchmarks/RESULTS.md``).
    """
    h = table[k, _col(P, R, _H)]
    vtol = table[k, _col(P, R, _VTOL)]
    n_events = _n_scanned(k, table, P, R, general)
    s = 0.0
    x = 0.0
    d = 1.0
    stuck = -1
    z1 = -1
    s1 = 0
    z2 = -1
    s2 = 0
    if c >= 0:
        # carried across the node when the jump of w there is one a stuck contact can follow (|dw| <= h G_max:
        # the reconstruction of a smooth shape; not a kink of the shape, where the contact must slip) and the
        # friction holds it
        o = _CW * c
        jump = table[k, o + _W0] - table[kp, o + _W1]
        vc = -table[k, o + _W0]
        small = (jump if jump > 0.0 else -jump) <= h * table[k, _col(P, R, _GMAX)] and table[k, _col(P, R, _KINK)] == 0.0
        if small and _holds(vc, 0.0, k, table, P, R, c, _NO_POINT, _NO_SIDE, S, general):
            stuck = c
            v = vc
            d = 0.0
    if stuck < 0:
        # a step may start exactly at a zero-slip velocity (where the last one stuck): decide there
        # (within round-off of its zero-slip velocity counts as on it, then exactly on it)
        q = _start_hit(v, k, table, P, R, vtol, general)
        if q >= 0:
            v = -_line(k, table, P, q)[0]
            s1, _ = _arrive(v, 0.0, k, table, P, R, q, S, general)
            if s1 == 0:
                stuck = q
                d = 0.0
            else:
                z1 = q
    for _ in range(max_events):
        if stuck >= 0:
            w0c, sc, w1c = _line(k, table, P, stuck)
            Ap, bep, bp = _G_hot(v, s, k, table, P, R, stuck, _PLUS, z2, s2, S, -sc, general)
            Am, bem, bm = _G_hot(v, s, k, table, P, R, stuck, _MINUS, z2, s2, S, -sc, general)
            gp = Ap - bp * v
            gm = Am - bm * v
            r = -sc
            t_ev = h - s
            ev = EV_END
            # viscous parts change the friction bounds along v = -w_c(t): they may stop holding
            dgp = bep + bp * sc
            dgm = bem + bm * sc
            if dgp > 0.0:
                t = (r - gp) / dgp
                if 0.0 < t < t_ev:
                    t_ev, ev = t, EV_RELEASE_FORWARD
            if dgm < 0.0:
                t = (r - gm) / dgm
                if 0.0 < t < t_ev:
                    t_ev, ev = t, EV_RELEASE_BACKWARD
            for n in range(n_events):
                j = _scanned(k, table, P, R, n, general)
                oj = _CW * j
                if j == stuck or j == z2 or table[k, oj + _BP] == 0.0:
                    continue
                rate = table[k, oj + _SIG] - sc
                if rate != 0.0:
                    t = -((table[k, oj + _W0] - w0c) + rate * s) / rate
                    if 0.0 < t < t_ev:
                        t_ev, ev = t, j
            if general is not None and sc != 0.0 and R > 0:
                # v = -w_c(t) moves one way: the next ramp breakpoint ahead of it
                up = 1 if -sc > 0.0 else -1
                j = _ramp_interval(v, k, table, P, R, _NO_POINT, np.int64(up), np.int64(z2), np.int64(s2)) - (0 if up > 0 else 1)
                if 0 <= j < int(table[k, _col(P, R, _NRAMP)]) and P + j != z2:
                    t = (v - table[k, _ramp_u(P, j)]) / sc
                    if 0.0 < t < t_ev:
                        t_ev, ev = t, P + j
            if S is not None:
                # other Stribeck slips move linearly along v = -w_c(t): the next knot they reach
                for j in range(P):
                    rate = table[k, _CW * j + _SIG] - sc
                    if j == stuck or S.scale[k, j] == 0.0 or rate == 0.0:
                        continue
                    u = v + table[k, _CW * j + _W0] + table[k, _CW * j + _SIG] * s
                    lo, up = _psi_bounds(j, S)
                    for side, q in ((0, lo), (1, up)):
                        if q >= 0 and S.knot[j] != q and not (_breaks(k, table, j) and abs(S.knot_slip[j, q]) <= vtol):
                            t = (S.knot_slip[j, q] - u) / rate
                            if 0.0 < t < t_ev:
                                t_ev, ev = t, P + 2 * R + 2 * j + side
            x -= (w0c + sc * (s + 0.5 * t_ev)) * t_ev
            if ev == EV_END:
                return -w1c, x, 0.0, STATUS_OK
            s += t_ev
            v = -(w0c + sc * s)
            z2 = -1
            if ev == EV_RELEASE_FORWARD or ev == EV_RELEASE_BACKWARD:
                z1, s1 = stuck, (1 if ev == EV_RELEASE_FORWARD else -1)
                stuck = -1
                continue
            if ev >= P + 2 * R:  # a Stribeck knot: G continuous, only its slope changes
                continue
            if ev >= P:  # a ramp end: G stays continuous, only its slope changes
                z2, s2 = ev, (1 if -sc > 0.0 else -1)
                continue
            if S is None and _arriving_too(v, s, k, table, P, stuck, vtol, ev) >= 0:
                # a third breakpoint meets the stuck one's line with ev: decided for all, as in free flight
                stuck, v, s, x, d = _through_tie(v, s, x, d, k, table, P, R, vtol, h, general)
                z1, z2 = -1, -1
                continue
            dj = 1 if table[k, _CW * ev + _SIG] > sc else -1  # ev's side if v keeps following the stuck one
            if _holds(v, s, k, table, P, R, stuck, ev, dj, S, general):
                z2, s2 = ev, dj
                continue
            if _holds(v, s, k, table, P, R, ev, stuck, -dj, S, general):
                z2, s2 = stuck, -dj
                stuck = ev
                continue
            # neither holds: both slip, on the sides whose slip rates agree with the motion
            z1, z2 = stuck, ev
            stuck = -1
            _, sa, _ = _line(k, table, P, z1)
            s1, s2 = _slip_sides(v, s, k, table, P, R, z1, sa, z2, table[k, _CW * z2 + _SIG], S, general)
            continue
        # free flight
        A, beta, b = _G_hot(v, s, k, table, P, R, z1, s1, z2, s2, S, np.nan, general)
        g = A - b * v
        t_ev = h - s
        ev = EV_END
        for n in range(n_events):
            i = _scanned(k, table, P, R, n, general)
            o = _CW * i
            if table[k, o + _BP] == 0.0:
                continue
            sig = table[k, o + _SIG]
            t = _contact_root(v + table[k, o + _W0] + sig * s, g, beta, b, sig, t_ev, i == z1 or i == z2)
            if t < t_ev:
                t_ev, ev = t, i
        if general is not None and R > 0:
            # the ramp breakpoints stand still over the step: v meets the nearest one below or above first
            J = _ramp_interval(v, k, table, P, R, np.int64(z1), np.int64(s1), np.int64(z2), np.int64(s2))  # see _G
            for j in (J - 1, J):
                if 0 <= j < int(table[k, _col(P, R, _NRAMP)]):
                    q = P + j
                    t = _next_root(v - table[k, _ramp_u(P, j)], g, beta, b, 0.0, t_ev, q == z1 or q == z2)
                    if t < t_ev:
                        t_ev, ev = t, q
        if S is not None:
            for i in range(P):
                if S.scale[k, i] == 0.0:
                    continue
                o = _CW * i
                lo, up = _psi_bounds(i, S)
                for side, q in ((0, lo), (1, up)):
                    # a knot at zero slip of a breakpoint is that breakpoint's event (it may stick)
                    if q >= 0 and not (_breaks(k, table, i) and abs(S.knot_slip[i, q]) <= vtol):
                        on = S.knot[i] == q
                        fc = 0.0 if on else v + table[k, o + _W0] + table[k, o + _SIG] * s - S.knot_slip[i, q]
                        t = _next_root(fc, g, beta, b, table[k, o + _SIG], t_ev, on)
                        if t < t_ev:
                            t_ev, ev = t, P + 2 * R + 2 * i + side
        e, p1, p2, p3 = _flow_coefficients(b, t_ev)
        x += v * t_ev + g * p2 + beta * p3
        if ev == EV_END:
            return v + g * p1 + beta * p2, x, d * e, STATUS_OK
        if ev >= P + 2 * R:  # a Stribeck knot: lands exactly on it, no saltation (G continuous)
            if S is not None:
                i = (ev - P - 2 * R) // 2
                lo, up = _psi_bounds(i, S)
                s += t_ev
                o = _CW * i
                v = S.knot_slip[i, up if (ev - P - 2 * R) % 2 else lo] - (table[k, o + _W0] + table[k, o + _SIG] * s)
            d *= e
            z1 = -1
            z2 = -1
            continue
        if ev < P:
            sig = table[k, _CW * ev + _SIG]
            rel = g * e + beta * p1 + sig  # slip rate on arrival
            s += t_ev
            v = -(table[k, _CW * ev + _W0] + sig * s)
        else:
            sig = 0.0
            rel = g * e + beta * p1
            s += t_ev
            v = table[k, _ramp_u(P, ev - P)]
        d *= e
        z2 = -1
        j = _arriving_too(v, s, k, table, P, ev, vtol, _NO_POINT) if ev < P else -1
        if j >= 0 and S is None and _arriving_too(v, s, k, table, P, ev, vtol, j) >= 0:
            # three or more at once (mirror-image pairs of proportional strokes): the step's state names two sides
            # at most, so the motion is decided for all of them
            stuck, v, s, x, d = _through_tie(v, s, x, d, k, table, P, R, vtol, h, general)
            z1, z2 = -1, -1
            continue
        if j >= 0:
            # two breakpoints reach v at once (mirror-image shapes): decided as a pair, as a crossing of a stuck
            # one is; alone, each would see the other slip on the side its round-off gives
            dj = 1 if table[k, _CW * j + _SIG] > sig else -1  # j's side if v follows ev's breakpoint
            if _holds(v, s, k, table, P, R, ev, j, dj, S, general):
                stuck, z1, z2, s2 = ev, -1, j, dj
                d = 0.0
                continue
            if _holds(v, s, k, table, P, R, j, ev, -dj, S, general):
                stuck, z1, z2, s2 = j, -1, ev, -dj
                d = 0.0
                continue
            z1, z2 = ev, j
            s1, s2 = _slip_sides(v, s, k, table, P, R, z1, sig, z2, table[k, _CW * j + _SIG], S, general)
            continue
        s1, after = _arrive(v, s, k, table, P, R, ev, S, general)
        if s1 == 0:
            stuck, z1 = ev, -1
            d = 0.0
            continue
        z1 = ev
        if rel != 0.0 and after != 0.0:
            d *= after / rel  # saltation ratio: slip rates after and before the crossing
    return v, x, d, STATUS_EVENTS


@njit(cache=True, error_model="numpy")
def _slip_sides(v, s, k, table, P, R, za, ra, zb, rb, S, general):
    """Breakpoints za and zb, both at zero slip at (v, s), slip away: the sides whose slip rates ``G + r``
    (r: each line's rate ``sig``) agree with the motion they give; forward for both where none does."""
    for sa_side, sb_side in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        A, _, b = _G(v, s, k, table, P, R, za, sa_side, zb, sb_side, S, np.nan, general)
        gg = A - b * v
        if (gg + ra) * sa_side > 0.0 and (gg + rb) * sb_side > 0.0:
            return np.int64(sa_side), np.int64(sb_side)
    return np.int64(1), np.int64(1)


@njit(cache=True, inline="always")
def _at_zero_slip(v, s, k, table, i, vtol):
    """Point contact i has a breakpoint and its slip at (v, s) is zero within vtol (rounded as ``_coeffs`` does)."""
    o = _CW * i
    return table[k, o + _BP] != 0.0 and abs(v + table[k, o + _W0] + table[k, o + _SIG] * s) <= vtol


@njit(cache=True, inline="always")
def _arriving_too(v, s, k, table, P, q, vtol, other):
    """A point breakpoint besides q and other at zero slip (within round-off) at (v, s), or -1."""
    for i in range(P):
        if i != q and i != other and _at_zero_slip(v, s, k, table, i, vtol):
            return i
    return -1


@njit(cache=True, inline="always")
def _side_terms(k, table, o, y, sig, side):
    """A point contact's terms of (A, beta, b) on one side of its zero slip (y = w0 + sig s)."""
    if side > 0:
        return -(table[k, o + _MP] + table[k, o + _CP] * y), -table[k, o + _CP] * sig, table[k, o + _CP]
    return table[k, o + _MM] - table[k, o + _CM] * y, -table[k, o + _CM] * sig, table[k, o + _CM]


@njit(cache=True, error_model="numpy")
def _tie_coeffs(v, s, k, table, P, R, vtol, a, general):
    """(A, beta, b) of G at (v, s) with every point breakpoint at zero slip (within vtol) on the side its slip
    leaves to under v' = a (forward where a + sig > 0), whatever its round-off says."""
    A, beta, b = _coeffs(v, s, k, table, P, R, _NO_POINT, _NO_SIDE, _NO_POINT, _NO_SIDE, general)
    for i in range(P):
        if not _at_zero_slip(v, s, k, table, i, vtol):
            continue
        o = _CW * i
        sig = table[k, o + _SIG]
        y = table[k, o + _W0] + sig * s
        have = _side(v + table[k, o + _W0] + sig * s, i, _NO_POINT, _NO_SIDE, _NO_POINT, _NO_SIDE)  # the side _coeffs took
        want = 1 if a + sig > 0.0 else -1
        if have != want:
            a1, be1, b1 = _side_terms(k, table, o, y, sig, want)
            a0, be0, b0 = _side_terms(k, table, o, y, sig, have)
            A += a1 - a0
            beta += be1 - be0
            b += b1 - b0
    return A, beta, b


@njit(cache=True, error_model="numpy")
def _tie_motion(v, s, k, table, P, R, vtol, general):
    """Three or more point breakpoints at zero slip at (v, s): the one that sticks and its acceleration -sig,
    or (-1, a) with a the acceleration with which every one of them slips away. G(a) falls as a rises (each
    breakpoint passed, a > -sig_i, turns its contact's force from backward to forward): the solution of
    a in G(a) is one of the -sig_i (that contact sticks) or inside an interval between them."""
    idx = np.empty(P, dtype=np.int64)
    n = 0
    for i in range(P):
        if _at_zero_slip(v, s, k, table, i, vtol):
            idx[n] = i
            n += 1
    keys = np.empty(n)
    for m in range(n):
        keys[m] = -table[k, _CW * idx[m] + _SIG]
    order = np.argsort(keys)
    g = np.empty(n + 1)
    for r in range(n + 1):
        lo_c = keys[order[r - 1]] if r > 0 else keys[order[0]] - 1.0
        hi_c = keys[order[r]] if r < n else keys[order[n - 1]] + 1.0
        A, _, b = _tie_coeffs(v, s, k, table, P, R, vtol, 0.5 * (lo_c + hi_c), general)
        g[r] = A - b * v
    atol = table[k, _col(P, R, _ATOL)]
    for m in range(n):  # a breakpoint sticks where G crosses its -sig (within round-off: sticking wins)
        c = keys[order[m]]
        if g[m] >= c - atol and g[m + 1] <= c + atol:
            return idx[order[m]], c
    for r in range(n + 1):
        if (r == 0 or g[r] > keys[order[r - 1]]) and (r == n or g[r] < keys[order[r]]):
            return np.int64(-1), g[r]
    return np.int64(-1), g[n]


@njit(cache=True, error_model="numpy")
def _through_tie(v, s, x, d, k, table, P, R, vtol, h, general):
    """Three or more point breakpoints at zero slip at (v, s), integral x and derivative d so far: the motion
    decided for all of them (``_tie_motion``), followed until their slips leave round-off (about 4 vtol over
    their rates; from there their signs say their sides): (the contact that sticks or -1, v, s, x, d) then."""
    c, a = _tie_motion(v, s, k, table, P, R, vtol, general)
    tau = _tie_clearance(v, s, k, table, P, vtol, a, h)
    if c >= 0:
        w0c, sc, _ = _line(k, table, P, c)
        x -= (w0c + sc * (s + 0.5 * tau)) * tau
        s += tau
        return c, -(w0c + sc * s), s, x, 0.0
    A, beta, b = _tie_coeffs(v, s, k, table, P, R, vtol, a, general)
    e, p1, p2, p3 = _flow_coefficients(b, tau)
    g = A - b * v
    return np.int64(-1), v + g * p1 + beta * p2, s + tau, x + v * tau + g * p2 + beta * p3, d * e


@njit(cache=True, inline="always", error_model="numpy")
def _tie_clearance(v, s, k, table, P, vtol, a, h):
    """How long the slips at zero (within vtol) at (v, s) take to leave round-off under v' = a (each at its
    rate a + sig; those that stay at zero, the stuck one, ignored), at most the rest of the step."""
    tau = 0.0
    for i in range(P):
        if not _at_zero_slip(v, s, k, table, i, vtol):
            continue
        rate = abs(a + table[k, _CW * i + _SIG])
        if rate > 0.0:
            tau = max(tau, 4.0 * vtol / rate)
    return min(tau, h - s)


@njit(cache=True, error_model="numpy")
def _arrive(v, s, k, table, P, R, q, S, general):
    """At breakpoint q's zero-slip velocity v at time s: the side the motion leaves to (+1, -1), or 0
    when it sticks (G jumps across -w_q' there and the friction holds it), and the slip rate after."""
    _, sig, _ = _line(k, table, P, q)
    Ap, _, bp = _G(v, s, k, table, P, R, q, _PLUS, _NO_POINT, _NO_SIDE, S, np.nan, general)
    gp = Ap - bp * v
    atol = table[k, _col(P, R, _ATOL)]
    if gp + sig > atol:  # clearly forward: it cannot stick
        return 1, gp + sig
    Am, _, bm = _G(v, s, k, table, P, R, q, _MINUS, _NO_POINT, _NO_SIDE, S, np.nan, general)
    gm = Am - bm * v
    if gm + sig < -atol:
        return -1, gm + sig
    if _sticks(k, table, P, R, q, gp, gm, sig):
        return 0, 0.0
    if gp + sig > 0.0:
        return 1, gp + sig
    if gm + sig < 0.0:
        return -1, gm + sig
    return 1, 0.0  # G + sig = 0 on both sides: it moves with its breakpoint


MODE_PLAIN = np.int64(0)  # numpy scalars, as ``_PLUS``: one compiled ``_run`` for every mode
MODE_RECORD = np.int64(1)  # keep every step's (v end, displacement, dv1/dv) in rec
MODE_JOIN = np.int64(2)  # record, and stop once the state equals the recorded one at a step end
MODE_MEET = np.int64(3)  # stop once the state equals the recorded one at a step end; the record stays as it is


@njit(cache=True)
def _max_events(P, R, S, stribeck):
    """Events a step may meet: each breakpoint a few times, and a Stribeck slip may sweep its whole table."""
    n = 4 * (P + 2 * R) + 8
    if S is not None and stribeck:
        for i in range(P):
            n += 4 * S.n_knots[i]
    return n


def _fresh_stribeck(stribeck, gait, P):
    # where each Stribeck slip is in its table, rewritten by every evaluation of G; a gait without a
    # Stribeck part in a batch with some runs the dry path and allocates nothing
    cell = np.zeros(P, dtype=np.int64) if stribeck else gait.n_knots
    knot = np.full(P, -1, dtype=np.int64) if stribeck else gait.n_knots
    return Stribeck(gait.stribeck_scale, gait.knot_slip, gait.knot_psi, gait.n_knots, cell, knot)


def _stribeck_state(stribeck, gait, P):
    """The ``Stribeck`` data of ``gait`` with fresh positions in its tables, or None for a gait of a
    batch without Stribeck tables (``stribeck``: ``Gait.has_stribeck``; None then)."""
    return None if stribeck is None else _fresh_stribeck(stribeck, gait, P)


@overload(_stribeck_state)
def _stribeck_state_typed(stribeck, gait, P):
    if isinstance(stribeck, types.NoneType):
        return lambda stribeck, gait, P: None
    return _fresh_stribeck


@njit(cache=True, error_model="numpy")
def _run(v, periods, gait, rec, mode):
    """Integrate ``periods`` periods of ``gait`` (a ``Gait``) from v: (v end, displacement, dv/dv0, status).

    ``rec`` has shape (3, periods * N) (rows: v at each step end, the step's displacement,
    its dv1/dv); size 0 in ``MODE_PLAIN``. In ``MODE_JOIN`` (one period)
    the motion ends where it meets the recorded one at a step end: the state at a step end
    is only v, so from there on both are the same motion and the record supplies the rest
    exactly. Two motions meet when a contact sticks in both, so near a cycle reached in
    finite time an evaluation costs a few steps instead of a period. The record then
    describes this motion.
    """
    P = gait.stribeck_scale.shape[1]
    return _periods(v, periods, gait, rec, mode, _stribeck_state(gait.has_stribeck, gait, P), gait.general, _STEP_0)


@njit(cache=True, error_model="numpy")
def _meets(v, first, gait, rec):
    """Whether the motion from v at the start of step ``first`` meets the motion recorded in ``rec`` (a period
    from step 0, ``MODE_RECORD``) at a step end before the period's end (``MODE_MEET``; the record stays)."""
    P = gait.stribeck_scale.shape[1]
    S = _stribeck_state(gait.has_stribeck, gait, P)
    vT, _, _, status = _periods(v, _PLUS, gait, rec, MODE_MEET, S, gait.general, first)
    return status == STATUS_OK and vT == rec[0, rec.shape[1] - 1]


@njit(cache=True, error_model="numpy")
def _periods(v, periods, gait, rec, mode, S, general, first):
    """``_run`` with the gait's ``Stribeck`` data S (None: the Stribeck path is not compiled) and
    ``Gait.general`` (None: nor is the general one), from the start of step ``first`` (0: a whole period).
    Numba drops a branch on ``arg is None`` before typing, so these arguments, not the gait's fields,
    decide what is compiled."""
    # borrowed: passed to a helper at every step; gait and S are the caller's, so they outlive the views (S
    # itself is not rebound: numba prunes the branches on ``S is None`` only for an argument never assigned)
    table = borrowed(gait.table)
    stribeck = borrowed(S)
    n, P = gait.stribeck_scale.shape
    R = (table.shape[1] - _GLOBAL - 2 - (_CW + 1) * P) // 6
    max_events = _max_events(P, R, S, gait.has_stribeck)
    plain = table[0, _col(P, R, _PLAIN)] != 0.0  # a plain chain runs the lean compiled path
    x = 0.0
    d = 1.0
    for q in range(periods):
        for k in range(first if q == 0 else 0, n):
            kp = k - 1 if k > 0 else n - 1
            c = _stuck_contact(v, kp, table, P)
            if S is not None and gait.has_stribeck:
                v, dx, dk, status = _step(v, k, kp, table, P, R, c, stribeck, max_events, 1)
            elif general is None or plain:
                v, dx, dk, status = _step(v, k, kp, table, P, R, c, None, max_events, None)
            else:
                v, dx, dk, status = _step(v, k, kp, table, P, R, c, None, max_events, 1)
            if status != STATUS_OK:
                return v, x, d, status
            x += dx
            d *= dk
            if mode == MODE_PLAIN:
                continue
            j = q * n + k
            if mode != MODE_RECORD and v == rec[0, j]:
                if mode == MODE_JOIN:
                    rec[1, j] = dx
                    rec[2, j] = dk
                for m in range(j + 1, n):
                    x += rec[1, m]
                    d *= rec[2, m]
                return rec[0, n - 1], x, d, STATUS_OK
            if mode == MODE_MEET:
                continue
            rec[0, j] = v
            rec[1, j] = dx
            rec[2, j] = dk
    return v, x, d, STATUS_OK


@njit(cache=True, error_model="numpy")
def period_map_batch(gait, v0, tables):
    """Poincare map for pairs (gait[j], v0[j]) of a batch's ``Tables``; returns arrays v(T),
    xbar(T) - xbar(0), dv(T)/dv(0), status."""
    m = v0.shape[0]
    vT = np.empty(m)
    dx = np.empty(m)
    dv = np.empty(m)
    st = np.zeros(m, dtype=np.int64)
    none = np.empty((3, 0))
    for j in range(m):
        vT[j], dx[j], dv[j], st[j] = _run(v0[j], _PLUS, gait_of(tables, gait[j]), none, MODE_PLAIN)
    return vT, dx, dv, st


@njit(cache=True, inline="always", error_model="numpy")
def _jump(v, vT, d, frac, gait, none, search):
    """A Newton jump the share ``frac`` of the way to the fixed point the contraction d predicts from
    (v, Phi(v) = vT), kept when the map still moves the same way there: (next v, frac, status);
    a jump that would cross the fixed point is not taken (the orbit goes on to vT) and halves frac.

    That test certifies no fixed point between v and the jump only where g is monotone: a jump stops
    at the edge of the search's Stribeck band (and inside the bounds), and from inside it none is taken."""
    g = vT - v
    jump = v + frac * g / (1.0 - d)
    if search.band_lo <= search.band_hi:
        if search.band_lo <= v <= search.band_hi:
            return vT, frac, STATUS_OK
        jump = max(jump, search.band_hi) if v > search.band_hi else min(jump, search.band_lo)
        jump = min(max(jump, search.v_lo), search.v_hi)
        if jump == v:
            return vT, frac, STATUS_OK
    vJ, _, _, st = _run(jump, _PLUS, gait, none, MODE_PLAIN)
    if (vJ - jump) * g > 0.0:
        return jump, frac, st
    return vT, frac * 0.5, st


@njit(cache=True, error_model="numpy")
def iterate_orbits(v0, search, gait):
    """Iterate the Poincare map of one ``Gait`` from every v0 until each orbit settles (``OrbitSearch``).

    An orbit settles when ``|Phi(v) - v| / (1 - Phi'(v)) <= v_tol`` (the distance to the fixed
    point the local linear model predicts), or exactly, when a contact stuck on the way
    (``Phi' = 0``) and ``|Phi(v) - v| <= zero_tol``. With ``accelerate``, an orbit whose last two
    periods show about the same contraction (``Phi'`` within 10% of ``1 - Phi'``, same direction)
    jumps 9/10 of the way to the predicted fixed point; a jump that crosses it is undone and the next
    ones go half as far, so the orbit approaches its limit from the side it came from.
    Every cycle lies in the dissipation bounds ``[v_lo, v_hi]``: an orbit settles only there (far
    outside, one period's change can vanish in round-off). Returns ``Orbits`` (with ``accelerate``
    the jumps are in its history).
    """
    m = v0.shape[0]
    n = search.max_periods
    history = np.full((m, n + 1), np.nan)
    limit = np.empty(m)
    displacement = np.full(m, np.nan)
    periods = np.full(m, n, dtype=np.int64)
    exact = np.zeros(m, dtype=np.bool_)
    settled = np.zeros(m, dtype=np.bool_)
    none = np.empty((3, 0))
    status = STATUS_OK
    for j in range(m):
        status = _orbit(j, v0[j], search, gait, (history, limit, displacement, periods, exact, settled), none)
        if status != STATUS_OK:
            break
    return Orbits(history, limit, displacement, periods, exact, settled, status)


@njit(cache=True, error_model="numpy")
def _orbit(j, v, search, gait, out, none):
    """Orbit j of ``iterate_orbits`` from v, into row j of ``out`` (``Orbits``' arrays); returns the status."""
    history, limit, displacement, periods, exact, done = out
    history[j, 0] = v
    d_prev = np.nan
    g_prev = 0.0
    frac = 0.9 if search.accelerate else 0.0  # the share of the predicted way a jump takes; halved when one overshoots
    for p in range(1, search.max_periods + 1):
        vT, dx, d, st = _run(v, _PLUS, gait, none, MODE_PLAIN)
        if st != STATUS_OK:
            return st
        g = vT - v
        settled = d == 0.0 and abs(g) <= search.zero_tol
        inside = search.v_lo <= v <= search.v_hi
        if inside and (settled or abs(g) / max(1.0 - min(d, 1.0), 1e-6) <= search.v_tol):
            limit[j], displacement[j], periods[j], exact[j], done[j] = v, dx, p, settled, True
            return STATUS_OK
        nxt = vT
        if frac > 0.1 and d < 1.0 and g * g_prev > 0.0 and abs(d - d_prev) <= 0.1 * (1.0 - d):
            nxt, frac, st = _jump(v, vT, d, frac, gait, none, search)
            if st != STATUS_OK:
                return st
        d_prev = d
        g_prev = g
        v = nxt
        history[j, p] = v
    limit[j] = v
    return STATUS_OK


@njit(cache=True, error_model="numpy")
def trajectory(v, periods, gait):
    """Velocity and displacement at every step end over ``periods`` periods of a ``Gait``, and stuck contacts."""
    table = gait.table
    n, P = gait.stribeck_scale.shape
    rec = np.empty((3, periods * n))
    _, _, _, status = _run(v, periods, gait, rec, MODE_RECORD)
    vs = np.empty(periods * n + 1)
    xs = np.empty(periods * n + 1)
    stuck = np.zeros((periods * n + 1, P), dtype=np.bool_)
    vs[0] = v
    xs[0] = 0.0
    for j in range(-1, periods * n):
        k = j % n if j >= 0 else n - 1
        vj = v if j < 0 else rec[0, j]
        if j >= 0:
            vs[j + 1] = vj
            xs[j + 1] = xs[j] + rec[1, j]
        held = False  # a contact at zero slip with dry friction (tied contacts share its line)
        for i in range(P):
            o = _CW * i
            held = held or (table[k, o + _MP] + table[k, o + _MM] > 0.0 and vj + table[k, o + _W1] == 0.0)
        for i in range(P):
            stuck[j + 1, i] = held and vj + table[k, _CW * i + _W1] == 0.0
    return vs, xs, stuck, status


@njit(cache=True, error_model="numpy")
def _poincare_map(v, gait, rec, joined):
    """Poincare map inside a search: joins the previous evaluation's motion (``rec``) when it can."""
    return _run(v, _PLUS, gait, rec, MODE_JOIN if joined else MODE_RECORD)


@njit(cache=True, inline="always", error_model="numpy")
def _outside(g, g_tol, want_low):
    """g = Phi(v) - v says v lies outside the fixed-point interval, on the side searched."""
    return g > g_tol if want_low else g < -g_tol


@njit(cache=True, error_model="numpy")
def _search_edge(lo, hi, want_low, search, gait, rec):
    """Edge of the fixed-point interval of a non-increasing g = Phi - id inside [lo, hi].

    ``want_low``: find alpha = inf{g <= g_tol} with g(lo) > g_tol; else beta = sup{g >= -g_tol}
    with g(hi) < -g_tol. Newton proposals from the outer end, a probe a quarter of ``width_tol``
    beyond each proposal, bisection otherwise. ``rec`` holds a recorded motion of this gait.
    Returns (edge, periods used, status).
    """
    probe = 0.25 * search.width_tol
    used = 0
    out = lo if want_low else hi
    newton = True
    while hi - lo > probe:
        if used >= search.max_periods:
            return 0.5 * (lo + hi), used, STATUS_PERIODS
        cand = 0.5 * (lo + hi)
        if newton:
            vT, _, d, _ = _poincare_map(out, gait, rec, _TRUE)
            used += 1
            if d < 1.0 and lo < out + (vT - out) / (1.0 - d) < hi:
                cand = out + (vT - out) / (1.0 - d)
        vT, _, _, _ = _poincare_map(cand, gait, rec, _TRUE)
        used += 1
        if _outside(vT - cand, search.g_tol, want_low):
            lo, hi = (cand, hi) if want_low else (lo, cand)
            out = cand
        else:
            lo, hi = (lo, cand) if want_low else (cand, hi)
            # probe just beyond the proposal: closes the bracket when the proposal was exact
            pr = cand - probe if want_low else cand + probe
            if lo < pr < hi:
                vT, _, _, _ = _poincare_map(pr, gait, rec, _TRUE)
                used += 1
                if _outside(vT - pr, search.g_tol, want_low):
                    lo, hi = (pr, hi) if want_low else (lo, pr)
                    out = pr
        newton = not newton
    return hi if want_low else lo, used, STATUS_OK


@njit(cache=True, inline="always", error_model="numpy")
def _settled(gv, d, bracket, search):
    """Newton's stop at a point with ``g = gv``, ``Phi' = d``: the residual ``|g| <= v_tol`` and the point close
    to the fixed point too: ``|g| / (1 - Phi')`` within ``v_tol`` (a weakly contracting map leaves a point with
    a small residual far from it, up to ``v_tol / (1 - Phi')``), or ``|g|`` within the noise tolerance
    (round-off: no step gets closer), or the bracket within ``2 v_tol``, or ``Phi' >= 1`` (no contraction to
    measure the distance by)."""
    if abs(gv) > search.v_tol:
        return False
    if d >= 1.0 or abs(gv) <= search.g_tol or bracket <= 2.0 * search.v_tol:
        return True
    return abs(gv) <= search.v_tol * (1.0 - d)


@njit(cache=True, error_model="numpy")
def _fixed_point(v_start, lo, hi, search, gait, rec):
    """Safeguarded Newton on g = Phi - id inside [lo, hi] from v_start: a ``FixedPoint`` (the root or NaN,
    the bracket it narrowed with Phi at its ends, periods used, status)."""
    v = v_start if lo < v_start < hi else 0.5 * (lo + hi)
    phi_lo, phi_hi = -np.inf, np.inf  # Phi at the bracket's ends once they are evaluated points (not at the bounds)
    used = 0
    while used < search.max_periods:
        vT, dx, d, st = _poincare_map(v, gait, rec, used > 0)
        used += 1
        if st != STATUS_OK:
            return FixedPoint(np.nan, np.nan, np.nan, np.inf, lo, hi, phi_lo, phi_hi, used, st)
        gv = vT - v
        if _settled(gv, d, hi - lo, search):
            return FixedPoint(v, dx, d, abs(gv), lo, hi, phi_lo, phi_hi, used, STATUS_OK)
        if gv > 0:
            if v >= lo:
                lo, phi_lo = v, vT
        elif v <= hi:
            hi, phi_hi = v, vT
        cand = v + gv / (1.0 - d) if d < 1.0 else 0.5 * (lo + hi)
        if not (lo < cand < hi):
            cand = 0.5 * (lo + hi)
        v = cand
    return FixedPoint(np.nan, 0.0, 1.0, np.inf, lo, hi, phi_lo, phi_hi, used, STATUS_PERIODS)


@njit(cache=True, error_model="numpy")
def _held_step(gait, rec):
    """The first step s < N - 1 at whose end and the next's the motion in ``rec`` has a contact stuck
    (v = -w_i there, with dry friction), or -1."""
    table = gait.table
    n, P = gait.stribeck_scale.shape
    held = False
    for k in range(n):
        was = held
        held = _stuck_contact(rec[0, k], k, table, P) >= 0
        if was and held:
            return k - 1
    return -1


@njit(cache=True, error_model="numpy")
def monotone_attractor(v_start, v_lo, v_hi, search, gait, rec):
    """Attractor [alpha, beta] of a gait with monotone friction (g = Phi - id non-increasing), an ``Attractor``.

    Safeguarded Newton from ``v_start`` finds one fixed point in the dissipation bounds
    ``[v_lo, v_hi]``; two probes at ``+-width_tol / 2`` certify that the fixed-point interval is
    narrower than ``width_tol`` (a probe whose side a Newton step's evaluation already bounds is not
    run: Phi is non-decreasing), else both edges are searched. Where the cycle sticks, a probe starts
    from its state at a step where it is held and runs until it meets the cycle, usually one step
    (``_meets``). Every evaluation after the first joins the previous motion where it can
    (``MODE_JOIN``). ``periods`` counts evaluations, each probe one. ``rec``: scratch, shape (3, N).
    """
    fp = _fixed_point(v_start, v_lo, v_hi, search, gait, rec)
    root, dx_root, d_root, res, lo, hi, used = fp.root, fp.dx, fp.derivative, fp.residual, fp.lo, fp.hi, fp.used
    if fp.status != STATUS_OK:
        return Attractor(np.nan, np.nan, np.nan, np.nan, np.nan, np.inf, used, fp.status)
    eps = 0.5 * search.width_tol
    # Phi is non-decreasing (orbits of a scalar inclusion with forward uniqueness do not cross: the paper's
    # th:Abs_gen), so a point the Newton steps evaluated beyond a probe already bounds g there when its
    # image lies past the probe: g(root - eps) >= Phi(lo) - (root - eps) for lo <= root - eps. The margin
    # of twice the noise tolerance leaves room for round-off in either map; the probe is then not run.
    margin = 2.0 * search.g_tol
    # Where the cycle sticks (Phi(root) = root exactly, held at the ends of steps s and s + 1), a probe runs
    # from its state at step s's end instead: a motion from r_s +- eps there that meets the cycle before the
    # period ends leaves g_s = Phi_s - id at -+eps, so (g_s non-increasing, the flow from s to T
    # non-decreasing) no cycle lies beyond that side and the edge at t = 0 is the root itself. The motion
    # sticks again within a step where a period's probe from root +- eps runs until the cycle's stick.
    s = _held_step(gait, rec) if res == 0.0 else -1
    below = lo <= root - eps and fp.phi_lo - (root - eps) > margin  # g > 0 just below the root: alpha is the root
    if not below and s >= 0:
        used += 1
        below = _meets(rec[0, s] - eps, s + 1, gait, rec)
    if not below:
        s = -1  # this probe rewrites the record
        vm, _, _, _ = _poincare_map(root - eps, gait, rec, _TRUE)
        used += 1
        below = vm - (root - eps) > search.g_tol
    above = hi >= root + eps and fp.phi_hi - (root + eps) < -margin
    if not above and s >= 0:
        used += 1
        above = _meets(rec[0, s] + eps, s + 1, gait, rec)
    if not above:
        vp, _, _, _ = _poincare_map(root + eps, gait, rec, _TRUE)
        used += 1
        above = vp - (root + eps) < -search.g_tol
    if below and above:
        return Attractor(root, root, dx_root, dx_root, d_root, res, used, STATUS_OK)
    alpha, ua, sa = (root, 0, STATUS_OK) if below else _search_edge(lo, root - eps, _TRUE, search, gait, rec)
    beta, ub, sb = (root, 0, STATUS_OK) if above else _search_edge(root + eps, hi, _FALSE, search, gait, rec)
    va, dxa, da, _ = _poincare_map(alpha, gait, rec, _TRUE)
    vb, dxb, _, _ = _poincare_map(beta, gait, rec, _TRUE)
    res = abs(va - alpha) if abs(va - alpha) > abs(vb - beta) else abs(vb - beta)
    return Attractor(alpha, beta, dxa, dxb, da, res, used + ua + ub + 2, sa if sa != STATUS_OK else sb)


@njit(cache=True, nogil=True, error_model="numpy")
def _attractor_block(first, last, searches, raw, out):
    """``monotone_attractor`` for gaits first ... last - 1 into ``out`` (an ``AttractorBatch``), with one
    scratch buffer: each gait's table is built into it just before it is solved (and fully rewritten
    by the next)."""
    N, P = raw.w.shape[1], raw.w.shape[2]
    table = np.empty((N, table_width(P, raw.ramp_wa.shape[2])))
    scale = np.empty((N, P))
    rec = np.empty((3, N))
    for g in range(first, last):
        stribeck = _if_stribeck(raw.stribeck, fill_tables(g, raw, table, scale))
        gait = Gait(table, stribeck, scale, raw.psi_u[g], raw.psi_v[g], raw.psi_n[g], raw.general)
        search = Search(searches.v_tol[g], searches.g_tol[g], searches.width_tol[g], searches.max_periods)
        a = monotone_attractor(searches.v_start[g], searches.v_lo[g], searches.v_hi[g], search, gait, rec)
        out.alpha[g], out.beta[g], out.dx_alpha[g], out.dx_beta[g] = a.alpha, a.beta, a.dx_alpha, a.dx_beta
        out.derivative[g], out.residual[g], out.periods[g], out.status[g] = a.derivative, a.residual, a.periods, a.status


def monotone_attractor_batch(searches, raw):
    """``monotone_attractor`` for every gait of ``raw`` (``SampledCrawler.raw()``), on every thread:
    an ``AttractorBatch``. ``searches``: a ``Searches`` (starts, bounds, tolerances per gait).

    The gaits are cut into contiguous blocks, four per thread (``_threads.run_blocks``), each solved
    with its own scratch buffer, so the batch needs no memory per gait. A gait's result does not
    depend on its block: bit-identical for any thread count.
    """
    G = raw.period.shape[0]
    floats, ints = np.empty((6, G)), np.empty((2, G), dtype=np.int64)  # rows: two allocations, not eight
    out = AttractorBatch(*floats, *ints)
    run_blocks(_attractor_block, G, (searches, raw, out), per_thread=4)
    return out


@njit(cache=True, error_model="numpy")
def _psi_sup(sign, far, uu, vv, n):
    """Sup of sign*psi over sign*u >= 0 (far=False) or its value at sign*infinity, of one table."""
    end = sign * (vv[n - 1] if sign > 0 else vv[0])
    if far:
        return end
    best = sign * np.interp(0.0, uu[:n], vv[:n])
    if end > best:
        best = end
    for j in range(n):
        if sign * uu[j] >= 0.0 and sign * vv[j] > best:
            best = sign * vv[j]
    return best


@njit(cache=True, error_model="numpy")
def _psi_sups(sign, psi, P):
    """Per contact the sup of ``sign * psi`` far out and near (``_psi_sup``) and the largest knot reached,
    for ``psi`` a gait's Stribeck tables (knots, values, counts) or None (zeros)."""
    far = np.zeros(P)
    near = np.zeros(P)
    reach = 0.0
    if psi is not None:
        psu, psv, psn = psi
        for i in range(P):
            n = psn[i]
            if n > 0:
                far[i] = _psi_sup(sign, _TRUE, psu[i], psv[i], n)
                near[i] = _psi_sup(sign, _FALSE, psu[i], psv[i], n)
                for x in (abs(psu[i, 0]), abs(psu[i, n - 1])):
                    reach = x if x > reach else reach
    return far, near, reach


@njit(cache=True, inline="always", error_model="numpy")
def _radius(C, A_far, A_near, reach, W):
    """Where every contact slides one way, from a side's mean forces (see ``_bounds``): (R, whether
    the near sup is used)."""
    use_near = A_near < 0.0
    A = A_near if use_near else A_far
    r = 0.0 if use_near else reach
    if A - C * r >= 0.0:
        r = r + (A - C * r) / (C if C > 0.0 else 1.0) + 0.5 * W
    return r, use_near


@njit(cache=True, error_model="numpy")
def _bounds(g, raw, psi):
    """Gait g's bounds v_+ and -v_- from cond:Dcoer, its far mean forces (over M, times T) forward
    and backward, and its velocity scale ``max |w|`` over contacts and ramp ends (floored at 1e-3 m/s).

    For v >= R every contact slides forward and the friction beats the load over a period:
    ``v_+ = R + ||l_d^+||_1`` (mirrored for v_-). ``psi``: the gait's Stribeck tables (knots (P, L),
    values (P, L), counts (P,)), or None in a batch without any. A bound is NaN when its side's
    ``C <= 0`` and ``A_far >= 0`` (no attractor). Both sides in one pass over the steps, each side's
    sums in the order of the steps (their results do not depend on the other side's)."""
    hs, M, B = raw.h[g], raw.mass[g], raw.load[g]
    mup, mum, cp, cm, ps = raw.mu_plus[g], raw.mu_minus[g], raw.c_plus[g], raw.c_minus[g], raw.psi_scale[g]
    rmp, rmm, w, wa, wb = raw.ramp_mu_plus[g], raw.ramp_mu_minus[g], raw.w[g], raw.ramp_wa[g], raw.ramp_wb[g]
    N, P = mup.shape
    R = rmp.shape[1]
    far_p, near_p, reach_p = _psi_sups(_PLUS, psi, P)
    far_m, near_m, reach_m = _psi_sups(_MINUS, psi, P)
    # per-step sums once; the bounds then loop over steps only
    base_p, base_m, ck_p, ck_m = np.empty(N), np.empty(N), np.empty(N), np.empty(N)
    peak = 1e-3
    c_p = far_sum_p = near_sum_p = 0.0
    c_m = far_sum_m = near_sum_m = 0.0
    # conditional expressions: numba's float max() defeats the optimiser here
    for k in range(N):
        for i in range(P):
            x = abs(w[k, i])
            peak = x if x > peak else peak
        for r in range(R):
            x = abs(wa[k, r]) if abs(wa[k, r]) > abs(wb[k, r]) else abs(wb[k, r])
            peak = x if x > peak else peak
        bp = B[k]
        bm = -B[k]
        cpk = 0.0
        cmk = 0.0
        sfp = snp = sfm = snm = 0.0
        for i in range(P):
            bp -= mup[k, i]
            cpk += cp[k, i]
            bm -= mum[k, i]
            cmk += cm[k, i]
        if psi is not None:  # a batch without Stribeck tables neither reads its scales nor adds their zeros
            for i in range(P):
                sfp += ps[k, i] * far_p[i]
                snp += ps[k, i] * near_p[i]
                sfm += ps[k, i] * far_m[i]
                snm += ps[k, i] * near_m[i]
        for q in range(R):
            bp -= rmp[k, q]
            bm -= rmm[k, q]
        base_p[k], base_m[k], ck_p[k], ck_m[k] = bp, bm, cpk, cmk
        c_p += hs[k] * cpk
        far_sum_p += hs[k] * (bp + sfp)
        near_sum_p += hs[k] * (bp + snp)
        c_m += hs[k] * cmk
        far_sum_m += hs[k] * (bm + sfm)
        near_sum_m += hs[k] * (bm + snm)
    C_p, A_far_p, A_near_p = c_p / M, far_sum_p / M, near_sum_p / M
    C_m, A_far_m, A_near_m = c_m / M, far_sum_m / M, near_sum_m / M
    r_p, near_side_p = _radius(C_p, A_far_p, A_near_p, reach_p, peak)
    r_m, near_side_m = _radius(C_m, A_far_m, A_near_m, reach_m, peak)
    sup_p = near_p if near_side_p else far_p
    sup_m = near_m if near_side_m else far_m
    ell_p = 0.0
    ell_m = 0.0
    for k in range(N):
        e_p = base_p[k] - ck_p[k] * r_p
        e_m = base_m[k] - ck_m[k] * r_m
        if psi is not None:
            for i in range(P):
                e_p += ps[k, i] * sup_p[i]
                e_m += ps[k, i] * sup_m[i]
        ell_p += hs[k] * abs(e_p)
        ell_m += hs[k] * abs(e_m)
    ell_p /= M
    ell_m /= M
    up = np.nan if C_p <= 0.0 and A_far_p >= 0.0 else peak + r_p + ell_p
    down = np.nan if C_m <= 0.0 and A_far_m >= 0.0 else peak + r_m + ell_m
    return up, down, A_far_p, A_far_m, peak


@njit(cache=True, nogil=True, error_model="numpy")
def _summary_block(first, last, raw, out):
    """``summarize`` of gaits first ... last - 1 into ``out`` (a ``Summary``)."""
    T, M = raw.period, raw.mass
    ps, psu, psv, psn = raw.psi_scale, raw.psi_u, raw.psi_v, raw.psi_n
    N, P = raw.w.shape[1], raw.w.shape[2]
    for g in range(first, last):
        stribeck = False
        for i in range(P):
            if psn[g, i] > 0:
                for k in range(N):
                    stribeck = stribeck or ps[g, k, i] != 0.0
        psi = _if_stribeck(raw.stribeck, (psu[g], psv[g], psn[g]))
        up, down, fp, fm, peak = _bounds(g, raw, psi)
        out.v_plus[g] = up
        out.v_minus[g] = -down
        out.far_force[g, 0] = fp * M[g] / T[g]
        out.far_force[g, 1] = fm * M[g] / T[g]
        out.velocity_scale[g] = peak
        out.monotone[g] = not stribeck


def summarize(raw) -> Summary:
    """Per gait (a ``Summary``): dissipation bounds (v_-, v_+; NaN where that side has none), the far mean
    forces (N, forward and backward) behind them, the velocity scale ``max |w|`` (floored at 1e-3 m/s),
    and whether the friction is monotone; on every thread (``_threads.run_blocks``)."""
    G = raw.period.shape[0]
    out = Summary(np.empty(G), np.empty(G), np.empty((G, 2)), np.empty(G), np.empty(G, dtype=np.bool_))
    run_blocks(_summary_block, G, (raw, out), min_rows=16)
    return out


prune_stale_indexes(_summary_block)  # before any kernel is loaded from the cache (see ``_numba_cache``)
