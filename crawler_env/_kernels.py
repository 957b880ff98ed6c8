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
from numba import njit, prange


class Raw(NamedTuple):
    """The arrays of a sampled batch the kernels read (``SampledCrawler.raw()``; see ``sampled.py``
    for shapes and units): numba compiles a NamedTuple, so no kernel reads a field by position."""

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


class Summary(NamedTuple):
    """Per gait, shape (G,) unless noted (``summarize``): dissipation bounds v_-, v_+ (m/s, NaN where that
    side has none), the far mean forces behind them (N, shape (G, 2): forward, backward), the velocity
    scale max |w| (m/s, floored at 1e-3), and whether the friction is monotone."""

    v_minus: np.ndarray
    v_plus: np.ndarray
    far_force: np.ndarray
    velocity_scale: np.ndarray
    monotone: np.ndarray


STATUS_OK = 0
STATUS_EVENTS = 1  # more events in one step than breakpoints: cannot happen in exact arithmetic
STATUS_PERIODS = 2  # a bounded search ran out of periods

_INF = np.inf

# events of a step besides breakpoints (numbered 0 ... : contacts, ramp breakpoints, Stribeck knots)
EV_END = -1  # the step's end
EV_RELEASE_FORWARD = -2  # a stuck contact's friction stops holding it: it slips forward
EV_RELEASE_BACKWARD = -3  # ... backward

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
def _dims(D, sps):
    P = sps.shape[1]
    R = (D.shape[1] - _GLOBAL - 2 - (_CW + 1) * P) // 6
    return P, R


@njit(cache=True, inline="always")
def _col(P, R, q):
    """Column of global quantity q (``_LOAD`` ...) in a table row."""
    return _CW * P + 6 * R + 2 + q


@njit(cache=True, inline="always")
def _ramp_u(P, j):
    """Column of ramp breakpoint j (a zero-slip velocity, m/s)."""
    return _CW * P + j


@njit(cache=True, inline="always")
def _ramp_force(k, D, P, R, J):
    """The ramps' force over M between breakpoints J - 1 and J as (A, b), force A - b v; the table
    holds its value just above breakpoint J - 1 (``_fill_ramps``)."""
    b = D[k, _CW * P + 4 * R + 1 + J]
    if J == 0:
        return D[k, _CW * P + 2 * R], b
    return D[k, _CW * P + 2 * R + J] + b * D[k, _ramp_u(P, J - 1)], b


@njit(cache=True, inline="always")
def _event_contact(k, D, P, R, n):
    """The n-th contact with a breakpoint at zero slip on step k."""
    return int(D[k, _col(P, R, _GLOBAL) + n])


@njit(cache=True, inline="always")
def _n_scanned(k, D, P, R, X):
    """How many contacts an event scan visits: all of a plain chain's (``X`` None), else the listed ones."""
    if X is None:
        return P
    return int(D[k, _col(P, R, _NEVENT)])


@njit(cache=True, inline="always")
def _scanned(k, D, P, R, n, X):
    """The n-th contact of an event scan (see ``_n_scanned``); the scan skips those without a breakpoint."""
    if X is None:
        return n
    return _event_contact(k, D, P, R, n)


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


@njit(cache=True, error_model="numpy")
def _velocity_peak(g, raw):
    """max |w| over contacts, ramp ends and steps of gait g, floored at 1e-3 m/s: its velocity scale."""
    w, wa, wb = raw.w, raw.ramp_wa, raw.ramp_wb
    N, P = w.shape[1], w.shape[2]
    R = wa.shape[2]
    peak = 1e-3
    # conditional expressions: numba's float max() defeats the optimiser here
    for k in range(N):
        for i in range(P):
            x = abs(w[g, k, i])
            peak = x if x > peak else peak
        for r in range(R):
            x = abs(wa[g, k, r]) if abs(wa[g, k, r]) > abs(wb[g, k, r]) else abs(wb[g, k, r])
            peak = x if x > peak else peak
    return peak


@njit(cache=True, inline="always")
def _tied(k, D, i, j, vtol):
    oi = _CW * i
    oj = _CW * j
    return abs(D[k, oj + _W0] - D[k, oi + _W0]) <= vtol and abs(D[k, oj + _W1] - D[k, oi + _W1]) <= vtol


@njit(cache=True, error_model="numpy")
def _absorb(k, D, P, i, j):
    """Contact j (and any contact tied to it) joins contact i on step k: i takes j's friction, j takes
    i's line and no friction."""
    oi = _CW * i
    oj = _CW * j
    for q in range(P):
        if D[k, _CW * q + _REP] == j:
            D[k, _CW * q + _REP] = i
    for q in (_MP, _MM, _CP, _CM):
        D[k, oi + q] += D[k, oj + q]
        D[k, oj + q] = 0.0
    for q in (_W0, _SIG, _W1):
        D[k, oj + q] = D[k, oi + q]
    D[k, oj + _BP] = 0.0
    D[k, oj + _REP] = i
    D[k, oi + _BP] = 1.0 if (D[k, oi + _MP] + D[k, oi + _MM] > 0.0 or D[k, oi + _CP] != D[k, oi + _CM]) else 0.0


@njit(cache=True, inline="always")
def _has_ties(k, D, P, vtol):
    """Whether two contacts with a breakpoint at zero slip are tied on step k (a contact without one,
    isotropic viscous or frictionless, has no events to clash). Every pair for few contacts; with many
    (bodies), any two such contacts send the step to the merge."""
    if P > 16:
        n = 0
        for i in range(P):
            n += D[k, _CW * i + _BP] != 0.0
        return n > 1
    for i in range(P):
        if D[k, _CW * i + _BP] == 0.0:
            continue
        for j in range(i + 1, P):
            if D[k, _CW * j + _BP] != 0.0 and _tied(k, D, i, j, vtol):
                return True
    return False


@njit(cache=True, error_model="numpy")
def _merge_ties(k, D, P, vtol):
    """Make contacts tied on step k (slip offsets equal within vtol at both ends of the step) one contact,
    so that a rigid group slides and sticks as one: each joins the first contact of its group, in the
    order of their offsets (a contact that has joined one takes no other)."""
    w0 = np.empty(P)
    for i in range(P):
        w0[i] = D[k, _CW * i + _W0]
    order = np.argsort(w0, kind="mergesort")
    rep = order[0]
    for m in range(1, P):
        j = order[m]
        if _tied(k, D, rep, j, vtol):
            a, b = (rep, j) if rep < j else (j, rep)
            _absorb(k, D, P, a, b)
            rep = a
        else:
            rep = j


@njit(cache=True, inline="always", error_model="numpy")
def _list_events(k, D, P, R):
    """List step k's contacts with a breakpoint at zero slip after the globals, and fold the others
    (isotropic viscous or frictionless: G is affine in v across their zero slip) into A0, BETA0, B0."""
    n = 0
    a0 = 0.0
    beta0 = 0.0
    b0 = 0.0
    base = _col(P, R, _GLOBAL)
    for i in range(P):
        o = _CW * i
        if D[k, o + _BP] != 0.0:
            D[k, base + n] = i
            n += 1
        elif D[k, o + _CP] != 0.0:
            c = D[k, o + _CP]
            a0 -= c * D[k, o + _W0]
            beta0 -= c * D[k, o + _SIG]
            b0 += c
    D[k, _col(P, R, _NEVENT)] = n
    D[k, _col(P, R, _A0)] = a0
    D[k, _col(P, R, _BETA0)] = beta0
    D[k, _col(P, R, _B0)] = b0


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
        nr = m
        src, dst = dst, src
    if src is not order:
        order[:] = src


@njit(cache=True, error_model="numpy")
def _fill_ramps(k, D, P, R, wa, wb, rmp, rmm, inv, scratch):
    """Step k's ramp breakpoints and the ramps' affine force between them (see ``TABLE``).

    Ramp cell r's dry force over M is mu^- below its lower end lo = -max(wa, wb), -mu^+ above its
    upper end hi, linear in between (slope (mu^+ + mu^-) / (hi - lo)); a cell with hi = lo (rigid on
    the step) jumps there. Entry 2r is cell r's a end, 2r + 1 its b end: in the order of the body.
    ``scratch``: ``_ramp_scratch(R)``."""
    eu, ea, eb, order, tmp, bounds = scratch
    a_s = 0.0
    a_c = 0.0
    for r in range(R):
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
    _sort_runs(eu, order, tmp, bounds)
    base_a = _CW * P + 2 * R
    base_b = _CW * P + 4 * R + 1
    D[k, base_a] = a_s + a_c
    D[k, base_b] = 0.0
    # the force is kept as its value just above each breakpoint, not as an intercept: a steep
    # (nearly rigid) cell's intercept sl * u would leave its rounding in every interval above it
    b_s = 0.0
    b_c = 0.0
    m = 0
    for idx in order:
        if ea[idx] == 0.0 and eb[idx] == 0.0:  # a cell without friction, or a rigid cell's other end
            continue
        u = eu[idx]
        if m == 0 or u != D[k, _ramp_u(P, m - 1)]:
            if m > 0:
                a_s, a_c = _two_sum(a_s, a_c, -(b_s + b_c) * (u - D[k, _ramp_u(P, m - 1)]))
            D[k, _ramp_u(P, m)] = u
            m += 1
        a_s, a_c = _two_sum(a_s, a_c, ea[idx])
        b_s, b_c = _two_sum(b_s, b_c, eb[idx])
        D[k, base_a + m] = a_s + a_c
        D[k, base_b + m] = b_s + b_c
    D[k, _col(P, R, _NRAMP)] = m


@njit(cache=True)
def _ramp_scratch(R):
    """Scratch of ``_fill_ramps`` for R cells: keys and coefficients of the 2R ends, sort buffers."""
    n = 2 * R
    return np.empty(n), np.empty(n), np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n + 1, np.int64)


@njit(cache=True, error_model="numpy")
def fill_tables(g, raw, D, sps):
    """Gait g's packed table (see ``TABLE``) into D, shape (N, C), and its Stribeck scales over M
    into sps, shape (N, P). ``raw``: a ``Raw`` (``SampledCrawler.raw()``). Returns whether the
    gait has a Stribeck part.

    Within a step, contact i's slip offset is linear in time, ``w_k + sigma_k (t - t_mid)``
    (mean exactly the difference quotient ``w_k``, so a period still has zero net shape drift;
    ``sigma_k`` from the neighbours, limited, never across a kink of the shape): the zero-slip
    velocities the integrator meets move with the shape, which makes the scheme second order
    for smooth gaits and exact for piecewise-linear ones.
    """
    M, load, w, ps = raw.mass, raw.load, raw.w, raw.psi_scale
    mup, mum, cp, cm = raw.mu_plus, raw.mu_minus, raw.c_plus, raw.c_minus
    psn, wa, wb, rmp, rmm, hs, kink = raw.psi_n, raw.ramp_wa, raw.ramp_wb, raw.ramp_mu_plus, raw.ramp_mu_minus, raw.h, raw.kink
    P = w.shape[2]
    R = wa.shape[2]
    N = w.shape[1]
    inv = 1.0 / M[g]
    wm = w[g]
    hg = hs[g]
    stri = False
    plain = R == 0
    inv_f = 0.0
    scratch = _ramp_scratch(R)
    for k in range(N):
        kp = k - 1 if k > 0 else N - 1
        kn = k + 1 if k + 1 < N else 0
        h = hg[k]
        back = not kink[g, k]
        ahead = not kink[g, kn]
        inv_b = inv_f if k > 0 else 2.0 / (hg[kp] + h)  # the previous step's distance ahead
        inv_f = 2.0 / (h + hg[kn])
        inv_c = 1.0 / (0.5 * hg[kp] + h + 0.5 * hg[kn])
        Bk = load[g, k]
        gmax = Bk if Bk > 0.0 else -Bk
        visc = 0.0
        slope_max = 0.0
        peak = 1e-3  # the step's velocity scale
        for i in range(P):
            o = _CW * i
            mp, mm, vp, vm = mup[g, k, i], mum[g, k, i], cp[g, k, i], cm[g, k, i]
            sc = ps[g, k, i]
            sig = _limited_slope(wm[kp, i], wm[k, i], wm[kn, i], inv_b, inv_c, inv_f, back, ahead)
            D[k, o + _W0] = wm[k, i] - 0.5 * h * sig
            D[k, o + _SIG] = sig
            D[k, o + _W1] = wm[k, i] + 0.5 * h * sig
            D[k, o + _REP] = i
            D[k, o + _MP] = mp * inv
            D[k, o + _MM] = mm * inv
            D[k, o + _CP] = vp * inv
            D[k, o + _CM] = vm * inv
            D[k, o + _BP] = 1.0 if (mp + mm > 0.0 or vp != vm) else 0.0
            gmax += mp + mm
            visc += vp + vm
            slope_max = abs(sig) if abs(sig) > slope_max else slope_max
            x = abs(wm[k, i]) + 0.5 * h * abs(sig)
            peak = x if x > peak else peak
            sps[k, i] = sc * inv if psn[g, i] > 0 else 0.0
            stri = stri or sps[k, i] != 0.0
        vtol = ROUNDOFF * peak
        if _has_ties(k, D, P, vtol):
            _merge_ties(k, D, P, vtol)
        _list_events(k, D, P, R)
        for r in range(R):
            gmax += rmp[g, k, r] + rmm[g, k, r]
        if R > 0:
            _fill_ramps(k, D, P, R, wa[g, k], wb[g, k], rmp[g, k], rmm[g, k], inv, scratch)
        else:  # no call (array arguments cost reference counting on every step)
            D[k, _CW * P] = 0.0
            D[k, _CW * P + 1] = 0.0
            D[k, _col(P, R, _NRAMP)] = 0.0
        D[k, _col(P, R, _LOAD)] = Bk * inv
        D[k, _col(P, R, _GMAX)] = gmax * inv
        D[k, _col(P, R, _H)] = h
        D[k, _col(P, R, _KINK)] = 1.0 if kink[g, k] else 0.0
        D[k, _col(P, R, _ATOL)] = ROUNDOFF * (gmax * inv + visc * inv * 2.0 * peak + slope_max)
        D[k, _col(P, R, _VTOL)] = vtol
        plain = plain and D[k, _col(P, R, _B0)] == 0.0
    for k in range(N):  # a gait-level flag, decided once here rather than in every evaluation
        D[k, _col(P, R, _PLAIN)] = 1.0 if plain else 0.0
    return stri


@njit(cache=True, error_model="numpy")
def build_tables(raw):
    """Kernel arguments of every gait: (tables (G, N, C), Stribeck flag (G,), scales (G, N, P))."""
    w = raw.w
    G, N, P = w.shape
    R = raw.ramp_wa.shape[2]
    D = np.empty((G, N, table_width(P, R)))
    sps = np.empty((G, N, P))
    stri = np.empty(G, dtype=np.bool_)
    for g in range(G):
        stri[g] = fill_tables(g, raw, D[g], sps[g])
    return D, stri, sps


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
def _psi_add(k, D, i, j, s, sc, uu, vv, n):
    """Contact i's Stribeck term on cell j as (dA, dbeta, db) of G (see ``_coeffs``): affine in the slip,
    so the flow stays in closed form; constant beyond the table."""
    if j < 0:
        return sc * vv[i, 0], 0.0, 0.0
    if j >= n - 1:
        return sc * vv[i, n - 1], 0.0, 0.0
    o = _CW * i
    m = (vv[i, j + 1] - vv[i, j]) / (uu[i, j + 1] - uu[i, j])
    return sc * (vv[i, j] + m * (D[k, o + _W0] + D[k, o + _SIG] * s - uu[i, j])), sc * m * D[k, o + _SIG], -sc * m


@njit(cache=True, inline="always")
def _breaks(k, D, i):
    """Contact i (or the group it is tied to) has a breakpoint at zero slip on step k."""
    return D[k, _CW * int(D[k, _CW * i + _REP]) + _BP] != 0.0


@njit(cache=True, inline="always")
def _same_line(k, D, P, i, z):
    """Contact i is breakpoint z, or tied to it (a tied contact carries its group's line bit for bit)."""
    if i == z:
        return True
    if z < 0 or z >= P:
        return False
    return D[k, _CW * i + _W0] == D[k, _CW * z + _W0] and D[k, _CW * i + _SIG] == D[k, _CW * z + _SIG]


@njit(cache=True, error_model="numpy")
def _psi_terms(v, s, k, D, P, R, z1, s1, z2, s2, S, vdot, A, beta, b):
    """Add every Stribeck term to G = A + beta t - b v at (v, s), each on the table cell its slip is in
    (recorded in S's ``cell`` and ``knot``). A slip on a knot takes the cell it moves into: G is
    continuous there, so its value decides the rate (``vdot``, the barycentre's acceleration, when
    it is prescribed, as while a contact sticks; NaN: G itself), or the side of a zero-slip breakpoint."""
    _, sps, psu, psv, psn, cell, knot = S
    vtol = D[k, _col(P, R, _VTOL)]
    for i in range(P):
        sc = sps[k, i]
        knot[i] = -1
        if sc == 0.0:
            continue
        o = _CW * i
        n = psn[i]
        j, q = _psi_find(v + D[k, o + _W0] + D[k, o + _SIG] * s, psu, i, n, vtol, cell[i])
        cell[i] = j
        knot[i] = q
        dA, dbeta, db = _psi_add(k, D, i, j, s, sc, psu, psv, n)
        A += dA
        beta += dbeta
        b += db
    gval = A - b * v
    for i in range(P):
        q = knot[i]
        if q < 0:
            continue
        sig = D[k, _CW * i + _SIG]
        if _same_line(k, D, P, i, z1) and s1 != 0:  # at (or tied to) a breakpoint v sits on: its side
            down = s1 < 0
        elif _same_line(k, D, P, i, z2) and s2 != 0:
            down = s2 < 0
        else:
            down = ((vdot if vdot == vdot else gval) + sig) < 0.0
        if down:
            sc, n = sps[k, i], psn[i]
            dA, dbeta, db = _psi_add(k, D, i, cell[i], s, sc, psu, psv, n)
            uA, ubeta, ub = _psi_add(k, D, i, q - 1, s, sc, psu, psv, n)
            A += uA - dA
            beta += ubeta - dbeta
            b += ub - db
            cell[i] = q - 1
    return A, beta, b


@njit(cache=True)
def _psi_bounds(i, S):
    """Knots bounding contact i's current Stribeck cell: (lower, upper) indices, -1 where there is none."""
    _, _, _, _, psn, cell, _ = S
    j = cell[i]
    return (j if j >= 0 else -1), (j + 1 if j + 1 <= psn[i] - 1 else -1)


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
def _ramp_interval(v, k, D, P, R, z1, s1, z2, s2):
    """Ramp interval J of v on step k (between breakpoints J - 1 and J): a breakpoint v sits on (z1,
    z2) takes its side; a breakpoint v equals otherwise takes side s1 (above when s1 is 0)."""
    m = int(D[k, _col(P, R, _NRAMP)])
    if P <= z1 < P + m:
        return z1 - P + (1 if s1 > 0 else 0)
    if P <= z2 < P + m:
        return z2 - P + (1 if s2 > 0 else 0)
    lo = 0
    hi = m
    while lo < hi:
        mid = (lo + hi) // 2
        if D[k, _ramp_u(P, mid)] < v:
            lo = mid + 1
        else:
            hi = mid
    if lo < m and D[k, _ramp_u(P, lo)] == v and s1 >= 0:
        lo += 1
    return lo


@njit(cache=True, error_model="numpy")
def _coeffs(v, s, k, D, P, R, z1, s1, z2, s2, X):
    """G without its Stribeck terms near (v, s) on step k: (A, beta, b) with G(v', s + t) = A + beta t - b v'
    while no slip changes sign.

    Breakpoints are numbered: contact i, then ramp breakpoint j as P + j; those v sits on (z1, z2)
    take the sides s1, s2. Costs the contacts with a breakpoint plus a binary search in the ramps.
    ``X``: None for a plain chain (no ramps, no folded contacts: a compile-time branch keeps its
    loop lean), else 1."""
    if X is None:
        A = D[k, _col(P, R, _LOAD)]
        beta = 0.0
        b = 0.0
    else:
        A = D[k, _col(P, R, _LOAD)] + D[k, _col(P, R, _A0)] + D[k, _col(P, R, _BETA0)] * s
        beta = D[k, _col(P, R, _BETA0)]
        b = D[k, _col(P, R, _B0)]
    for n in range(_n_scanned(k, D, P, R, X)):
        i = _scanned(k, D, P, R, n, X)
        o = _CW * i
        if D[k, o + _BP] == 0.0:
            continue
        w0 = D[k, o + _W0]
        sig = D[k, o + _SIG]
        if _side(v + w0 + sig * s, i, z1, s1, z2, s2) > 0:
            A -= D[k, o + _MP] + D[k, o + _CP] * (w0 + sig * s)
            beta -= D[k, o + _CP] * sig
            b += D[k, o + _CP]
        else:
            A += D[k, o + _MM] - D[k, o + _CM] * (w0 + sig * s)
            beta -= D[k, o + _CM] * sig
            b += D[k, o + _CM]
    if X is not None and R > 0:
        ra, rb = _ramp_force(k, D, P, R, _ramp_interval(v, k, D, P, R, z1, s1, z2, s2))
        A += ra
        b += rb
    return A, beta, b


@njit(cache=True, inline="always", error_model="numpy")
def _G(v, s, k, D, P, R, z1, s1, z2, s2, S, vdot, X):
    """G near (v, s) as ``_coeffs``, Stribeck terms included (while no Stribeck slip leaves its table
    cell). ``S``: the Stribeck data (``_run``); ``vdot``: see ``_psi_terms``."""
    A, beta, b = _coeffs(v, s, k, D, P, R, z1, s1, z2, s2, X)
    if S is not None:
        return _psi_terms(v, s, k, D, P, R, z1, s1, z2, s2, S, vdot, A, beta, b)
    return A, beta, b


@njit(cache=True, inline="always", error_model="numpy")
def _slip(fc, g, beta, b, sig, t):
    """Slip after t of free flow (v' = a + beta t - b v, g = a - b v now) relative to a breakpoint
    moving at -sig, and its rate: (f(t), f'(t)) with f(0) = fc."""
    e, p1, p2, _ = _flow_coefficients(b, t)
    return fc + g * p1 + beta * p2 + sig * t, g * e + beta * p1 + sig


@njit(cache=True, error_model="numpy")
def _next_root(fc, g, beta, b, sig, tmax, on):
    """First time in (0, tmax] the slip f (see ``_slip``) vanishes, inf if none. ``on``: f(0) = 0 now
    and the crossing at 0 does not count. f'' has one sign, so f has at most two roots: the ends
    and the extremum bracket them; a safeguarded Newton iteration solves the bracket."""
    if b == 0.0 and beta == 0.0:
        rate = g + sig
        if on or rate == 0.0:
            return _INF
        t = -fc / rate
        return t if 0.0 < t <= tmax else _INF
    if not on and fc != 0.0:
        # |f'| <= |g| e + |beta| p1 + |sig| on [0, tmax] (e, p1 at their largest): a slip farther than
        # that rate can carry it has no root here, and most candidates (far knots) end without a search
        if b >= 0.0:
            reach = (abs(g) + abs(beta) * tmax + abs(sig)) * tmax
        else:
            em1 = math.expm1(-b * tmax)
            reach = (abs(g) * (1.0 + em1) + abs(beta) * em1 / -b + abs(sig)) * tmax
        if abs(fc) > reach * (1.0 + 1e-12):
            return _INF
    fend, _ = _slip(fc, g, beta, b, sig, tmax)
    tstar = -1.0
    if b != 0.0:
        den = g - beta / b
        num = -(sig + beta / b)
        if den != 0.0 and num / den > 0.0:
            tstar = -math.log(num / den) / b
    elif beta != 0.0:
        tstar = -(g + sig) / beta
    if on or fc == 0.0:
        # the slip leaves zero; it comes back only after its extremum, and an extremum within round-off
        # of now is a tangential departure (a release at the friction limit), not a return
        if not (1e-12 * tmax < tstar < tmax):
            return _INF
        fs, _ = _slip(fc, g, beta, b, sig, tstar)
        if fs == 0.0:
            return tstar
        if fend == 0.0:
            return tmax
        if (fs > 0.0) == (fend > 0.0):
            return _INF
        lo, flo, hi = tstar, fs, tmax
    else:
        if fend == 0.0:
            return tmax
        if (fend > 0.0) != (fc > 0.0):
            lo, flo, hi = 0.0, fc, tmax
        elif 0.0 < tstar < tmax:
            fs, _ = _slip(fc, g, beta, b, sig, tstar)
            if fs == 0.0:
                return tstar
            if (fs > 0.0) == (fc > 0.0):
                return _INF
            lo, flo, hi = 0.0, fc, tstar
        else:
            return _INF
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


@njit(cache=True, inline="always")
def _line(k, D, P, q):
    """Breakpoint q on step k as a zero-slip velocity -(w0 + sig t): (w0, sig, w at the step end)."""
    if q < P:
        o = _CW * q
        return D[k, o + _W0], D[k, o + _SIG], D[k, o + _W1]
    end = -D[k, _ramp_u(P, q - P)]
    return end, 0.0, end


@njit(cache=True, error_model="numpy")
def _stuck_contact(v, kp, D, P):
    """The contact that sticks at the end of step kp (v = -w_i there, with dry friction), or -1."""
    for i in range(P):
        o = _CW * i
        if D[kp, o + _MP] + D[kp, o + _MM] > 0.0 and v + D[kp, o + _W1] == 0.0:
            return i
    return -1


@njit(cache=True, inline="always")
def _sticks(k, D, P, R, c, gp, gm, sig):
    """Breakpoint c sticks: G jumps there (G^- > G^+; a contact needs dry friction) and -w_c' = -sig
    lies in [G^+, G^-], the accelerations with c slipping forward and backward, within the step's
    round-off (a cycle held with the friction exactly at its limit sticks whatever the last bit says)."""
    if c < P and D[k, _CW * c + _MP] + D[k, _CW * c + _MM] <= 0.0:
        return False
    atol = D[k, _col(P, R, _ATOL)]
    # a real jump (not round-off at a ramp end, where G is continuous) and -w' inside it
    return gm - gp > atol and gp - atol <= -sig <= gm + atol


@njit(cache=True, error_model="numpy")
def _holds(v, s, k, D, P, R, c, j, sj, S, X):
    """Whether breakpoint c can stick at (v, s) (breakpoint j, also at zero slip, on side sj)."""
    _, sig, _ = _line(k, D, P, c)
    Ap, _, bp = _G(v, s, k, D, P, R, c, 1, j, sj, S, -sig, X)
    Am, _, bm = _G(v, s, k, D, P, R, c, -1, j, sj, S, -sig, X)
    return _sticks(k, D, P, R, c, Ap - bp * v, Am - bm * v, sig)


@njit(cache=True, inline="always", error_model="numpy")
def _start_hit(v, k, D, P, R, vtol, X):
    """The breakpoint whose zero-slip velocity v is within vtol of at the start of step k (the first
    such contact, else the nearest ramp breakpoint), or -1."""
    for n in range(_n_scanned(k, D, P, R, X)):
        i = _scanned(k, D, P, R, n, X)
        if D[k, _CW * i + _BP] != 0.0 and abs(v + D[k, _CW * i + _W0]) <= vtol:
            return i
    if X is None or R == 0:
        return -1
    J = _ramp_interval(v, k, D, P, R, -1, 0, -1, 0)
    best = -1
    gap = vtol
    for j in (J - 1, J):
        if 0 <= j < int(D[k, _col(P, R, _NRAMP)]):
            x = abs(v - D[k, _ramp_u(P, j)])
            if x <= gap:
                best, gap = P + j, x
    return best


@njit(cache=True, error_model="numpy")
def _step(v, k, kp, D, P, R, c, S, max_events, X):
    """One step (its length h is in the table) from velocity v (kp: the previous step, periodically).

    ``c``: the contact stuck at the end of step kp (or -1); ``S``: the Stribeck data (``_run``).
    Free flight between events is ``v' = A + beta t - b v`` in closed form; an event is a
    contact's slip reaching zero (its zero-slip velocity moves with the shape), a ramp end, or a
    Stribeck slip reaching a knot of its table (G continuous: only its slope changes there).
    At an event the contact passes (saltation ratio of the slip rates), or sticks: then
    ``v = -w_c(t)`` until another breakpoint crosses it or (viscous laws) the friction can no
    longer hold it; a crossing contact may take the stick over.
    Returns (v1, integral of v, dv1/dv, status).
    """
    h = D[k, _col(P, R, _H)]
    vtol = D[k, _col(P, R, _VTOL)]
    n_events = _n_scanned(k, D, P, R, X)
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
        jump = D[k, o + _W0] - D[kp, o + _W1]
        vc = -D[k, o + _W0]
        small = (jump if jump > 0.0 else -jump) <= h * D[k, _col(P, R, _GMAX)] and D[k, _col(P, R, _KINK)] == 0.0
        if small and _holds(vc, 0.0, k, D, P, R, c, -1, 0, S, X):
            stuck = c
            v = vc
            d = 0.0
    if stuck < 0:
        # a step may start exactly at a zero-slip velocity (where the last one stuck): decide there
        # (within round-off of its zero-slip velocity counts as on it, then exactly on it)
        q = _start_hit(v, k, D, P, R, vtol, X)
        if q >= 0:
            v = -_line(k, D, P, q)[0]
            s1, _ = _arrive(v, 0.0, k, D, P, R, q, S, X)
            if s1 == 0:
                stuck = q
                d = 0.0
            else:
                z1 = q
    for _ in range(max_events):
        if stuck >= 0:
            w0c, sc, w1c = _line(k, D, P, stuck)
            Ap, bep, bp = _G(v, s, k, D, P, R, stuck, 1, z2, s2, S, -sc, X)
            Am, bem, bm = _G(v, s, k, D, P, R, stuck, -1, z2, s2, S, -sc, X)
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
                j = _scanned(k, D, P, R, n, X)
                oj = _CW * j
                if j == stuck or j == z2 or D[k, oj + _BP] == 0.0:
                    continue
                rate = D[k, oj + _SIG] - sc
                if rate != 0.0:
                    t = -((D[k, oj + _W0] - w0c) + rate * s) / rate
                    if 0.0 < t < t_ev:
                        t_ev, ev = t, j
            if X is not None and sc != 0.0 and R > 0:
                # v = -w_c(t) moves one way: the next ramp breakpoint ahead of it
                up = 1 if -sc > 0.0 else -1
                j = _ramp_interval(v, k, D, P, R, -1, up, z2, s2) - (0 if up > 0 else 1)
                if 0 <= j < int(D[k, _col(P, R, _NRAMP)]) and P + j != z2:
                    t = (v - D[k, _ramp_u(P, j)]) / sc
                    if 0.0 < t < t_ev:
                        t_ev, ev = t, P + j
            if S is not None:
                # other Stribeck slips move linearly along v = -w_c(t): the next knot they reach
                for j in range(P):
                    rate = D[k, _CW * j + _SIG] - sc
                    if j == stuck or S[1][k, j] == 0.0 or rate == 0.0:
                        continue
                    u = v + D[k, _CW * j + _W0] + D[k, _CW * j + _SIG] * s
                    lo, up = _psi_bounds(j, S)
                    for side, q in ((0, lo), (1, up)):
                        if q >= 0 and S[6][j] != q and not (_breaks(k, D, j) and abs(S[2][j, q]) <= vtol):
                            t = (S[2][j, q] - u) / rate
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
            dj = 1 if D[k, _CW * ev + _SIG] > sc else -1  # ev's side if v keeps following the stuck one
            if _holds(v, s, k, D, P, R, stuck, ev, dj, S, X):
                z2, s2 = ev, dj
                continue
            if _holds(v, s, k, D, P, R, ev, stuck, -dj, S, X):
                z2, s2 = stuck, -dj
                stuck = ev
                continue
            # neither holds: both slip, on the sides whose slip rates agree with the motion
            z1, z2 = stuck, ev
            stuck = -1
            _, sa, _ = _line(k, D, P, z1)
            sb = D[k, _CW * z2 + _SIG]
            s1, s2 = 1, 1
            for sa_side, sb_side in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
                A, _, b = _G(v, s, k, D, P, R, z1, sa_side, z2, sb_side, S, np.nan, X)
                gg = A - b * v
                if (gg + sa) * sa_side > 0.0 and (gg + sb) * sb_side > 0.0:
                    s1, s2 = sa_side, sb_side
                    break
            continue
        # free flight
        A, beta, b = _G(v, s, k, D, P, R, z1, s1, z2, s2, S, np.nan, X)
        g = A - b * v
        t_ev = h - s
        ev = EV_END
        for n in range(n_events):
            i = _scanned(k, D, P, R, n, X)
            o = _CW * i
            if D[k, o + _BP] == 0.0:
                continue
            sig = D[k, o + _SIG]
            t = _next_root(v + D[k, o + _W0] + sig * s, g, beta, b, sig, t_ev, i == z1 or i == z2)
            if t < t_ev:
                t_ev, ev = t, i
        if X is not None and R > 0:
            # the ramp breakpoints stand still over the step: v meets the nearest one below or above first
            J = _ramp_interval(v, k, D, P, R, z1, s1, z2, s2)
            for j in (J - 1, J):
                if 0 <= j < int(D[k, _col(P, R, _NRAMP)]):
                    q = P + j
                    t = _next_root(v - D[k, _ramp_u(P, j)], g, beta, b, 0.0, t_ev, q == z1 or q == z2)
                    if t < t_ev:
                        t_ev, ev = t, q
        if S is not None:
            for i in range(P):
                if S[1][k, i] == 0.0:
                    continue
                o = _CW * i
                lo, up = _psi_bounds(i, S)
                for side, q in ((0, lo), (1, up)):
                    # a knot at zero slip of a breakpoint is that breakpoint's event (it may stick)
                    if q >= 0 and not (_breaks(k, D, i) and abs(S[2][i, q]) <= vtol):
                        on = S[6][i] == q
                        fc = 0.0 if on else v + D[k, o + _W0] + D[k, o + _SIG] * s - S[2][i, q]
                        t = _next_root(fc, g, beta, b, D[k, o + _SIG], t_ev, on)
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
                v = S[2][i, up if (ev - P - 2 * R) % 2 else lo] - (D[k, o + _W0] + D[k, o + _SIG] * s)
            d *= e
            z1 = -1
            z2 = -1
            continue
        if ev < P:
            sig = D[k, _CW * ev + _SIG]
            rel = g * e + beta * p1 + sig  # slip rate on arrival
            s += t_ev
            v = -(D[k, _CW * ev + _W0] + sig * s)
        else:
            sig = 0.0
            rel = g * e + beta * p1
            s += t_ev
            v = D[k, _ramp_u(P, ev - P)]
        d *= e
        z2 = -1
        s1, after = _arrive(v, s, k, D, P, R, ev, S, X)
        if s1 == 0:
            stuck, z1 = ev, -1
            d = 0.0
            continue
        z1 = ev
        if rel != 0.0 and after != 0.0:
            d *= after / rel  # saltation ratio: slip rates after and before the crossing
    return v, x, d, STATUS_EVENTS


@njit(cache=True, error_model="numpy")
def _arrive(v, s, k, D, P, R, q, S, X):
    """At breakpoint q's zero-slip velocity v at time s: the side the motion leaves to (+1, -1), or 0
    when it sticks (G jumps across -w_q' there and the friction holds it), and the slip rate after."""
    _, sig, _ = _line(k, D, P, q)
    Ap, _, bp = _G(v, s, k, D, P, R, q, 1, -1, 0, S, np.nan, X)
    gp = Ap - bp * v
    atol = D[k, _col(P, R, _ATOL)]
    if gp + sig > atol:  # clearly forward: it cannot stick
        return 1, gp + sig
    Am, _, bm = _G(v, s, k, D, P, R, q, -1, -1, 0, S, np.nan, X)
    gm = Am - bm * v
    if gm + sig < -atol:
        return -1, gm + sig
    if _sticks(k, D, P, R, q, gp, gm, sig):
        return 0, 0.0
    if gp + sig > 0.0:
        return 1, gp + sig
    if gm + sig < 0.0:
        return -1, gm + sig
    return 1, 0.0  # G + sig = 0 on both sides: it moves with its breakpoint


MODE_PLAIN = 0
MODE_RECORD = 1  # keep every step's (v end, displacement, dv1/dv) in rec
MODE_JOIN = 2  # record, and stop once the state equals the recorded one at a step end


@njit(cache=True, error_model="numpy")
def _run(v, periods, D, stri, sps, psu, psv, psn, rec, mode):
    """Integrate ``periods`` periods from v: (v end, displacement, dv/dv0, status).

    ``rec`` has shape (3, periods * N) (rows: v at each step end, the step's displacement,
    its dv1/dv); size 0 in ``MODE_PLAIN``. In ``MODE_JOIN`` (one period)
    the motion ends where it meets the recorded one at a step end: the state at a step end
    is only v, so from there on both are the same motion and the record supplies the rest
    exactly. Two motions meet when a contact sticks in both, so near a cycle reached in
    finite time an evaluation costs a few steps instead of a period. The record then
    describes this motion.
    """
    P, R = _dims(D, sps)
    n = D.shape[0]
    max_events = 4 * (P + 2 * R) + 8
    if stri:
        for i in range(P):
            max_events += 4 * psn[i]  # a slip may sweep a whole table within a step
    # Stribeck data: the cell and knot of each slip, rewritten by every _G call; None (a compile-time
    # branch: the dry path is compiled without any of it) when the gait has no Stribeck part
    if stri:
        S = (stri, sps, psu, psv, psn, np.zeros(P, dtype=np.int64), np.full(P, -1, dtype=np.int64))
    else:  # never read (the dry _step gets None): no allocation for an evaluation that may last a few steps
        S = (stri, sps, psu, psv, psn, psn, psn)
    plain = D[0, _col(P, R, _PLAIN)] != 0.0  # a plain chain runs the lean compiled path
    x = 0.0
    d = 1.0
    for q in range(periods):
        for k in range(n):
            kp = k - 1 if k > 0 else n - 1
            c = _stuck_contact(v, kp, D, P)
            if stri:
                v, dx, dk, status = _step(v, k, kp, D, P, R, c, S, max_events, 1)
            elif plain:
                v, dx, dk, status = _step(v, k, kp, D, P, R, c, None, max_events, None)
            else:
                v, dx, dk, status = _step(v, k, kp, D, P, R, c, None, max_events, 1)
            if status != STATUS_OK:
                return v, x, d, status
            x += dx
            d *= dk
            if mode == MODE_PLAIN:
                continue
            j = q * n + k
            if mode == MODE_JOIN and v == rec[0, j]:
                rec[1, j] = dx
                rec[2, j] = dk
                for m in range(j + 1, n):
                    x += rec[1, m]
                    d *= rec[2, m]
                return rec[0, n - 1], x, d, STATUS_OK
            rec[0, j] = v
            rec[1, j] = dx
            rec[2, j] = dk
    return v, x, d, STATUS_OK


@njit(cache=True, error_model="numpy")
def period_map_batch(gait, v0, D, stri, sps, psu, psv, psn):
    """Poincare map for pairs (gait[j], v0[j]); returns arrays v(T), xbar(T) - xbar(0), dv(T)/dv(0), status."""
    m = v0.shape[0]
    vT = np.empty(m)
    dx = np.empty(m)
    dv = np.empty(m)
    st = np.zeros(m, dtype=np.int64)
    none = np.empty((3, 0))
    for j in range(m):
        g = gait[j]
        vT[j], dx[j], dv[j], st[j] = _run(v0[j], 1, D[g], stri[g], sps[g], psu[g], psv[g], psn[g], none, MODE_PLAIN)
    return vT, dx, dv, st


@njit(cache=True, error_model="numpy")
def iterate_orbits(v0, v_lo, v_hi, v_tol, zero_tol, max_periods, accelerate, D, stri, sps, psu, psv, psn):
    """Iterate the Poincare map of one gait from every v0 until each orbit settles.

    An orbit settles when ``|Phi(v) - v| / (1 - Phi'(v)) <= v_tol`` (the distance to the fixed
    point the local linear model predicts), or exactly, when a contact stuck on the way
    (``Phi' = 0``) and ``|Phi(v) - v| <= zero_tol``. With ``accelerate``, an orbit whose last two
    periods show about the same contraction (``Phi'`` within 10% of ``1 - Phi'``, same direction)
    jumps 9/10 of the way to the predicted fixed point; a jump that crosses it is undone and the next
    ones go half as far, so the orbit approaches its limit from the side it came from.
    Returns v at the start of each period, shape (m, max_periods + 1) (NaN after settling; with
    ``accelerate`` the jumps are in it), the limit, the displacement over the last period, the
    periods used, whether settled exactly, whether settled, and the status. Every cycle lies in
    the dissipation bounds ``[v_lo, v_hi]``: an orbit settles only there (far outside, one
    period's change can vanish in round-off).
    """
    m = v0.shape[0]
    hist = np.full((m, max_periods + 1), np.nan)
    limit = np.empty(m)
    disp = np.full(m, np.nan)
    used = np.full(m, max_periods, dtype=np.int64)
    exact = np.zeros(m, dtype=np.bool_)
    done = np.zeros(m, dtype=np.bool_)
    none = np.empty((3, 0))
    for j in range(m):
        v = v0[j]
        hist[j, 0] = v
        d_prev = np.nan
        g_prev = 0.0
        frac = 0.9 if accelerate else 0.0  # the share of the predicted way a jump takes; halved when one overshoots
        for p in range(1, max_periods + 1):
            vT, dx, d, st = _run(v, 1, D, stri, sps, psu, psv, psn, none, MODE_PLAIN)
            if st != STATUS_OK:
                return hist, limit, disp, used, exact, done, st
            g = vT - v
            settled = d == 0.0 and abs(g) <= zero_tol
            inside = v_lo <= v <= v_hi
            if inside and (settled or abs(g) / max(1.0 - min(d, 1.0), 1e-6) <= v_tol):
                limit[j], disp[j], used[j], exact[j], done[j] = v, dx, p, settled, True
                break
            nxt = vT
            if frac > 0.1 and d < 1.0 and g * g_prev > 0.0 and abs(d - d_prev) <= 0.1 * (1.0 - d):
                jump = v + frac * g / (1.0 - d)
                vJ, _, _, st = _run(jump, 1, D, stri, sps, psu, psv, psn, none, MODE_PLAIN)
                if st != STATUS_OK:
                    return hist, limit, disp, used, exact, done, st
                if (vJ - jump) * g > 0.0:
                    nxt = jump
                else:
                    frac *= 0.5
            d_prev = d
            g_prev = g
            v = nxt
            hist[j, p] = v
        if not done[j]:
            limit[j] = v
    return hist, limit, disp, used, exact, done, STATUS_OK


@njit(cache=True, error_model="numpy")
def trajectory(v, periods, D, stri, sps, psu, psv, psn):
    """Velocity and displacement at every step end over ``periods`` periods, and stuck contacts."""
    P, _ = _dims(D, sps)
    n = D.shape[0]
    rec = np.empty((3, periods * n))
    _, _, _, status = _run(v, periods, D, stri, sps, psu, psv, psn, rec, MODE_RECORD)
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
            held = held or (D[k, o + _MP] + D[k, o + _MM] > 0.0 and vj + D[k, o + _W1] == 0.0)
        for i in range(P):
            stuck[j + 1, i] = held and vj + D[k, _CW * i + _W1] == 0.0
    return vs, xs, stuck, status


@njit(cache=True, error_model="numpy")
def _phi(v, D, stri, sps, psu, psv, psn, rec, joined):
    """Poincare map inside a search: joins the previous evaluation's motion (``rec``) when it can."""
    return _run(v, 1, D, stri, sps, psu, psv, psn, rec, MODE_JOIN if joined else MODE_RECORD)


@njit(cache=True, error_model="numpy")
def _search_edge(lo, hi, want_low, g_tol, probe, max_periods, D, stri, sps, psu, psv, psn, rec):
    """Edge of the fixed-point interval of a non-increasing g = Phi - id inside [lo, hi].

    ``want_low``: find alpha = inf{g <= g_tol} with g(lo) > g_tol; else beta = sup{g >= -g_tol}
    with g(hi) < -g_tol. Newton proposals from the outer end, a probe just beyond each
    proposal, bisection otherwise. ``rec`` holds a recorded motion of this gait.
    Returns (edge, periods used, status).
    """
    used = 0
    out = lo if want_low else hi
    newton = True
    while hi - lo > probe:
        if used >= max_periods:
            return 0.5 * (lo + hi), used, STATUS_PERIODS
        if newton:
            vT, _, d, _ = _phi(out, D, stri, sps, psu, psv, psn, rec, True)
            used += 1
            gv = vT - out
            cand = out + gv / (1.0 - d) if d < 1.0 else 0.5 * (lo + hi)
            if not (lo < cand < hi):
                cand = 0.5 * (lo + hi)
        else:
            cand = 0.5 * (lo + hi)
        vT, _, _, _ = _phi(cand, D, stri, sps, psu, psv, psn, rec, True)
        used += 1
        gc = vT - cand
        outside = gc > g_tol if want_low else gc < -g_tol
        if outside:
            if want_low:
                lo = cand
            else:
                hi = cand
            out = cand
        else:
            if want_low:
                hi = cand
            else:
                lo = cand
            # probe just beyond the proposal: closes the bracket when the proposal was exact
            pr = cand - probe if want_low else cand + probe
            if lo < pr < hi:
                vT, _, _, _ = _phi(pr, D, stri, sps, psu, psv, psn, rec, True)
                used += 1
                gp = vT - pr
                if (gp > g_tol) if want_low else (gp < -g_tol):
                    if want_low:
                        lo = pr
                    else:
                        hi = pr
                    out = pr
        newton = not newton
    return hi if want_low else lo, used, STATUS_OK


@njit(cache=True, error_model="numpy")
def monotone_attractor(v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, D, stri, sps, psu, psv, psn, rec):
    """Attractor [alpha, beta] of a gait with monotone friction (g = Phi - id non-increasing).

    Safeguarded Newton from ``v_start`` finds one fixed point; two probes at
    ``+-width_tol / 2`` certify that the fixed-point interval is narrower than
    ``width_tol``, else both edges are searched. Every evaluation after the first joins
    the previous motion where it can (``MODE_JOIN``). ``rec``: scratch, shape (3, N).
    Returns alpha, beta, displacement over the cycles from alpha and beta, Phi'(alpha),
    residual, periods (Poincare-map evaluations), status.
    """
    lo = v_lo
    hi = v_hi
    v = v_start if lo < v_start < hi else 0.5 * (lo + hi)
    used = 0
    root = np.nan
    dx_root = 0.0
    d_root = 1.0
    res = np.inf
    while used < max_periods:
        vT, dx, d, st = _phi(v, D, stri, sps, psu, psv, psn, rec, used > 0)
        used += 1
        if st != STATUS_OK:
            return np.nan, np.nan, np.nan, np.nan, np.nan, np.inf, used, st
        gv = vT - v
        if abs(gv) <= v_tol:
            root, dx_root, d_root, res = v, dx, d, abs(gv)
            break
        if gv > 0:
            lo = lo if lo > v else v
        else:
            hi = hi if hi < v else v
        cand = v + gv / (1.0 - d) if d < 1.0 else 0.5 * (lo + hi)
        if not (lo < cand < hi):
            cand = 0.5 * (lo + hi)
        v = cand
    if np.isnan(root):
        return np.nan, np.nan, np.nan, np.nan, np.nan, np.inf, used, STATUS_PERIODS
    eps = 0.5 * width_tol
    vm, _, _, _ = _phi(root - eps, D, stri, sps, psu, psv, psn, rec, True)
    vp, _, _, _ = _phi(root + eps, D, stri, sps, psu, psv, psn, rec, True)
    used += 2
    if vm - (root - eps) > g_tol and vp - (root + eps) < -g_tol:
        return root, root, dx_root, dx_root, d_root, res, used, STATUS_OK
    probe = 0.25 * width_tol
    if vm - (root - eps) > g_tol:
        alpha = root
        ua = 0
        sa = STATUS_OK
    else:
        alpha, ua, sa = _search_edge(lo, root - eps, True, g_tol, probe, max_periods, D, stri, sps, psu, psv, psn, rec)
    if vp - (root + eps) < -g_tol:
        beta = root
        ub = 0
        sb = STATUS_OK
    else:
        beta, ub, sb = _search_edge(root + eps, hi, False, g_tol, probe, max_periods, D, stri, sps, psu, psv, psn, rec)
    used += ua + ub
    va, dxa, da, _ = _phi(alpha, D, stri, sps, psu, psv, psn, rec, True)
    vb, dxb, _, _ = _phi(beta, D, stri, sps, psu, psv, psn, rec, True)
    used += 2
    res = abs(va - alpha) if abs(va - alpha) > abs(vb - beta) else abs(vb - beta)
    status = sa if sa != STATUS_OK else sb
    return alpha, beta, dxa, dxb, da, res, used, status


@njit(cache=True, error_model="numpy")
def _scratch(raw):
    """Table, Stribeck scales and motion record for one gait at a time (reused across a batch)."""
    w = raw.w
    N = w.shape[1]
    P = w.shape[2]
    D = np.empty((N, table_width(P, raw.ramp_wa.shape[2])))
    return D, np.empty((N, P)), np.empty((3, N))


@njit(cache=True, error_model="numpy")
def _attractor_block(first, last, v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, raw, out, used, st):
    """``monotone_attractor`` for gaits first ... last - 1 into out, used, st, with one scratch buffer:
    each gait's table is built into it just before it is solved (and fully rewritten by the next)."""
    psu, psv, psn = raw.psi_u, raw.psi_v, raw.psi_n
    D, sps, rec = _scratch(raw)
    for g in range(first, last):
        stri = fill_tables(g, raw, D, sps)
        a, b, dxa, dxb, da, res, u, s = monotone_attractor(
            v_start[g], v_lo[g], v_hi[g], v_tol[g], g_tol[g], width_tol[g], max_periods, D, stri, sps, psu[g], psv[g], psn[g], rec
        )
        out[g, 0] = a
        out[g, 1] = b
        out[g, 2] = dxa
        out[g, 3] = dxb
        out[g, 4] = da
        out[g, 5] = res
        used[g] = u
        st[g] = s


@njit(cache=True, parallel=True, error_model="numpy")
def monotone_attractor_batch(v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, raw, blocks):
    """``monotone_attractor`` for every gait of ``raw`` (``SampledCrawler.raw()``), on every thread.

    Starts and tolerances are per gait, shape (G,). The gaits are cut into ``blocks`` contiguous
    blocks (a few per thread: ``numba.get_num_threads()``, which ``NUMBA_NUM_THREADS`` or
    ``numba.set_num_threads`` bound), each solved with its own scratch buffer, so the batch needs no
    memory per gait. A gait's result does not depend on its block: bit-identical for any thread count.
    """
    G = raw.period.shape[0]
    out = np.empty((G, 6))
    used = np.empty(G, dtype=np.int64)
    st = np.empty(G, dtype=np.int64)
    blocks = max(1, min(G, blocks))
    for j in prange(blocks):
        first = j * G // blocks
        last = (j + 1) * G // blocks
        _attractor_block(first, last, v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, raw, out, used, st)
    return out, used, st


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
def _bound(sign, hs, M, W, B, mu, c, rmu, ps, psu, psv, psn):
    """Bound v_+ (sign=+1) or -v_- (sign=-1) of one gait from cond:Dcoer; and the far mean force (N).

    For v >= R every contact slides forward and the friction beats the load over a period:
    ``v_+ = R + ||l_d^+||_1``. Returns (bound, mean force at far velocities / M over a period
    times T, i.e. ``A_far``); bound is NaN when ``C <= 0`` and ``A_far >= 0`` (no attractor).
    """
    N, P = mu.shape
    far = np.zeros(P)
    near = np.zeros(P)
    reach = 0.0
    for i in range(P):
        n = psn[i]
        if n > 0:
            far[i] = _psi_sup(sign, True, psu[i], psv[i], n)
            near[i] = _psi_sup(sign, False, psu[i], psv[i], n)
            for x in (abs(psu[i, 0]), abs(psu[i, n - 1])):
                reach = x if x > reach else reach
    # per-step sums once; the bound itself then loops over steps only
    base = np.empty(N)
    c_k = np.empty(N)
    c_sum = 0.0
    far_sum = 0.0
    near_sum = 0.0
    for k in range(N):
        bk = sign * B[k]
        ck = 0.0
        sf = 0.0
        sn = 0.0
        for i in range(P):
            bk -= mu[k, i]
            ck += c[k, i]
            sf += ps[k, i] * far[i]
            sn += ps[k, i] * near[i]
        for q in range(rmu.shape[1]):
            bk -= rmu[k, q]
        base[k] = bk
        c_k[k] = ck
        c_sum += hs[k] * ck
        far_sum += hs[k] * (bk + sf)
        near_sum += hs[k] * (bk + sn)
    C = c_sum / M
    A_far = far_sum / M
    A_near = near_sum / M
    if C <= 0.0 and A_far >= 0.0:
        return np.nan, A_far
    use_near = A_near < 0.0
    A = A_near if use_near else A_far
    r = 0.0 if use_near else reach
    if A - C * r >= 0.0:
        r = r + (A - C * r) / (C if C > 0.0 else 1.0) + 0.5 * W
    psi = near if use_near else far
    ell = 0.0
    for k in range(N):
        e = base[k] - c_k[k] * r
        for i in range(P):
            e += ps[k, i] * psi[i]
        ell += hs[k] * abs(e)
    ell /= M
    return W + r + ell, A_far


@njit(cache=True, error_model="numpy")
def summarize(raw):
    """Per gait: dissipation bounds (v_-, v_+; NaN where that side has none), the far mean forces (N, forward
    and backward) behind them, the velocity scale ``max |w|`` (floored at 1e-3 m/s), and whether the
    friction is monotone."""
    T, M, B, w = raw.period, raw.mass, raw.load, raw.w
    mup, mum, cp, cm, ps = raw.mu_plus, raw.mu_minus, raw.c_plus, raw.c_minus, raw.psi_scale
    psu, psv, psn = raw.psi_u, raw.psi_v, raw.psi_n
    rmp, rmm, hs = raw.ramp_mu_plus, raw.ramp_mu_minus, raw.h
    G, N, P = w.shape
    lo = np.empty(G)
    hi = np.empty(G)
    force = np.empty((G, 2))
    scale = np.empty(G)
    mono = np.empty(G, dtype=np.bool_)
    for g in range(G):
        peak = _velocity_peak(g, raw)
        stribeck = False
        for i in range(P):
            if psn[g, i] > 0:
                for k in range(N):
                    stribeck = stribeck or ps[g, k, i] != 0.0
        up, fp = _bound(1, hs[g], M[g], peak, B[g], mup[g], cp[g], rmp[g], ps[g], psu[g], psv[g], psn[g])
        down, fm = _bound(-1, hs[g], M[g], peak, B[g], mum[g], cm[g], rmm[g], ps[g], psu[g], psv[g], psn[g])
        hi[g] = up
        lo[g] = -down
        force[g, 0] = fp * M[g] / T[g]
        force[g, 1] = fm * M[g] / T[g]
        scale[g] = peak
        mono[g] = not stribeck
    return lo, hi, force, scale, mono
