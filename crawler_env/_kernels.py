"""Compiled kernels: exact integration of the sampled inclusion, Poincare map, fixed points.

The sampled crawler (``sampled.py``) holds, on each of the N steps of a period, constant
data: slip offsets ``w`` (the difference quotient of the shape), friction coefficients
and load at mid-step. On one step ``G(v)`` is then piecewise linear and decreasing in
``v`` (plus the Stribeck part, linearised at the start of the step), with breakpoints
where a contact's slip vanishes. The flow on a step is therefore integrated *exactly*,
event to event: between breakpoints ``v' = a - b v`` has a closed form, the time a
breakpoint is reached is a logarithm, and at a breakpoint where ``G`` jumps across 0 the
contact sticks (``v = -w_i`` exactly) for the rest of the step. No smoothing, no
iteration, no tolerance. The derivatives of the Poincare map and of the displacement are
propagated alongside (``exp(-b tau)`` on each segment, the saltation ratio at each
crossing, 0 once a contact sticks).

``build_tables`` turns the data of each step into one row of a packed table (``TABLE``
below): the sorted breakpoints of ``G`` and its coefficients ``(a_j, b_j)`` on every
interval between them, per unit mass. The integrator then reads scalars from one
contiguous row per step and never loops over contacts to evaluate ``G``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STATUS_OK = 0
STATUS_EVENTS = 1  # more events in one step than breakpoints: cannot happen in exact arithmetic
STATUS_PERIODS = 2  # a bounded search ran out of periods

_INF = np.inf

TABLE = """Columns of a table row (step k), for K breakpoints and P point contacts:
    [0, K)                  breakpoints of G, ascending, padded with +inf
    A  = [K, 2K + 1)        a_j: G(v) = a_j - b_j v on interval j (between breakpoints j - 1 and j), 1/M included
    B  = [2K + 1, 3K + 2)   b_j
    E  = [3K + 2, 4K + 3)   exp(-b_j h): the flow over a whole step without events, precomputed
    P1 = [4K + 3, 5K + 4)   (1 - exp(-b_j h)) / b_j
    P2 = [5K + 4, 6K + 5)   (h - P1_j) / b_j
    GM = 6K + 5             |load| plus every dry force, over M (the jump a stuck contact can follow, per s)
    W  = [6K + 6, 6K + 6 + P)   w_i, the slip offset of contact i
    DRY = [6K + 6 + P, ...)     (mu_i^+ + mu_i^-) / M: positive where contact i can stick
"""


@njit(cache=True)
def table_width(n_breakpoints, n_contacts):
    return 6 * n_breakpoints + 6 + 2 * n_contacts


@njit(cache=True, inline="always")
def _dims(D, sps):
    P = sps.shape[1]
    K = (D.shape[1] - 6 - 2 * P) // 6
    return P, K


@njit(cache=True, inline="always", error_model="numpy")
def _flow_coefficients(b, tau):
    """(exp(-b tau), (1 - exp(-b tau)) / b, (tau - that) / b): v' = a - b v over tau in closed form."""
    if b == 0.0:
        return 1.0, tau, 0.5 * tau * tau
    bt = b * tau
    em1 = math.expm1(-bt)
    phi1 = -em1 / b
    if abs(bt) < 1e-4:
        phi2 = tau * tau * (0.5 - bt / 6.0 + bt * bt / 24.0)
    else:
        phi2 = (tau - phi1) / b
    return 1.0 + em1, phi1, phi2


@njit(cache=True, error_model="numpy")
def fill_tables(g, merge, raw, D, sps):
    """Gait g's packed table (see ``TABLE``) into D, shape (N / merge, C), and its Stribeck scales
    over M into sps, shape (N / merge, P). ``raw``: the arrays of ``SampledCrawler.raw()``;
    ``merge = 2`` builds the half-resolution gait (pairs of steps merged: w exactly, coefficients
    averaged, as ``SampledCrawler.coarsened``). Returns whether the gait has a Stribeck part."""
    T, M, load, w, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm = raw
    P = w.shape[2]
    R = wa.shape[2]
    N = w.shape[1] // merge
    K = P + 2 * R
    h = T[g] / N
    inv = 1.0 / M[g]
    val = np.empty(K)
    own = np.empty(K, dtype=np.int64)
    pos = np.empty(P + 2 * R, dtype=np.int64)
    wk = np.empty(P)
    mp = np.empty(P)
    mm = np.empty(P)
    vp = np.empty(P)
    vm = np.empty(P)
    ra = np.empty(R)
    rb = np.empty(R)
    rp = np.empty(R)
    rm = np.empty(R)
    stri = False
    for k in range(N):
        if merge == 1:
            Bk = load[g, k]
            for i in range(P):
                wk[i] = w[g, k, i]
                mp[i] = mup[g, k, i]
                mm[i] = mum[g, k, i]
                vp[i] = cp[g, k, i]
                vm[i] = cm[g, k, i]
                sps[k, i] = ps[g, k, i] * inv if psn[g, i] > 0 else 0.0
            for r in range(R):
                ra[r] = wa[g, k, r]
                rb[r] = wb[g, k, r]
                rp[r] = rmp[g, k, r]
                rm[r] = rmm[g, k, r]
        else:  # pairs of steps merged (w exactly, the rest averaged), as SampledCrawler.coarsened
            Bk = 0.5 * (load[g, 2 * k] + load[g, 2 * k + 1])
            for i in range(P):
                wk[i] = 0.5 * (w[g, 2 * k, i] + w[g, 2 * k + 1, i])
                mp[i] = 0.5 * (mup[g, 2 * k, i] + mup[g, 2 * k + 1, i])
                mm[i] = 0.5 * (mum[g, 2 * k, i] + mum[g, 2 * k + 1, i])
                vp[i] = 0.5 * (cp[g, 2 * k, i] + cp[g, 2 * k + 1, i])
                vm[i] = 0.5 * (cm[g, 2 * k, i] + cm[g, 2 * k + 1, i])
                sps[k, i] = 0.5 * (ps[g, 2 * k, i] + ps[g, 2 * k + 1, i]) * inv if psn[g, i] > 0 else 0.0
            for r in range(R):
                ra[r] = 0.5 * (wa[g, 2 * k, r] + wa[g, 2 * k + 1, r])
                rb[r] = 0.5 * (wb[g, 2 * k, r] + wb[g, 2 * k + 1, r])
                rp[r] = 0.5 * (rmp[g, 2 * k, r] + rmp[g, 2 * k + 1, r])
                rm[r] = 0.5 * (rmm[g, 2 * k, r] + rmm[g, 2 * k + 1, r])
        for i in range(P):
            stri = stri or sps[k, i] != 0.0
        # breakpoints with their owners: contact i, or ramp r's lower (P + 2r) / upper (P + 2r + 1) end
        nb = 0
        for i in range(P):
            if mp[i] + mm[i] > 0.0 or vp[i] != vm[i]:
                val[nb] = -wk[i]
                own[nb] = i
                nb += 1
        for r in range(R):
            if rp[r] + rm[r] > 0.0:
                val[nb] = -(ra[r] if ra[r] > rb[r] else rb[r])
                own[nb] = P + 2 * r
                val[nb + 1] = -(ra[r] if ra[r] < rb[r] else rb[r])
                own[nb + 1] = P + 2 * r + 1
                nb += 2
        for j in range(1, nb):  # insertion sort; stable, so a ramp's ends keep their order on ties
            x = val[j]
            o = own[j]
            m = j - 1
            while m >= 0 and val[m] > x:
                val[m + 1] = val[m]
                own[m + 1] = own[m]
                m -= 1
            val[m + 1] = x
            own[m + 1] = o
        for j in range(P + 2 * R):
            pos[j] = K
        for j in range(nb):
            pos[own[j]] = j
        for j in range(K):
            D[k, j] = val[j] if j < nb else _INF
        # interval 0 (below every breakpoint): contacts with a breakpoint slip backward, ramps push forward;
        # crossing breakpoint j changes its owner's part only
        a = Bk
        b = 0.0
        for i in range(P):
            if pos[i] == K:
                a -= vp[i] * wk[i]
                b += vp[i]
            else:
                a += mm[i] - vm[i] * wk[i]
                b += vm[i]
        for r in range(R):
            if pos[P + 2 * r] < K:
                a += rm[r]
        for j in range(K + 1):
            if 0 < j <= nb:
                o = own[j - 1]
                if o < P:
                    a += -(mm[o] - vm[o] * wk[o]) - (mp[o] + vp[o] * wk[o])
                    b += vp[o] - vm[o]
                else:
                    r = (o - P) // 2
                    lo = val[pos[P + 2 * r]]
                    hi = val[pos[P + 2 * r + 1]]
                    s = (rm[r] + rp[r]) / (hi - lo) if hi > lo else 0.0
                    if (o - P) % 2 == 0:  # lower end: from +mu^- to the ramp rm - s (v - lo)
                        a += s * lo
                        b += s
                    else:  # upper end: from the ramp to -mu^+
                        a += -(rm[r] + s * lo) - rp[r]
                        b -= s
            e, phi1, phi2 = _flow_coefficients(b * inv, h)
            D[k, K + j] = a * inv
            D[k, 2 * K + 1 + j] = b * inv
            D[k, 3 * K + 2 + j] = e
            D[k, 4 * K + 3 + j] = phi1
            D[k, 5 * K + 4 + j] = phi2
        gmax = Bk if Bk > 0.0 else -Bk
        for i in range(P):
            gmax += mp[i] + mm[i]
        for r in range(R):
            gmax += rp[r] + rm[r]
        D[k, 6 * K + 5] = gmax * inv
        for i in range(P):
            D[k, 6 * K + 6 + i] = wk[i]
            D[k, 6 * K + 6 + P + i] = (mp[i] + mm[i]) * inv
    return stri


@njit(cache=True, error_model="numpy")
def build_tables(merge, raw):
    """Kernel arguments of every gait: (h (G,), tables (G, N, C), Stribeck flag (G,), scales (G, N, P))."""
    T = raw[0]
    w = raw[3]
    G, N, P = w.shape
    R = raw[12].shape[2]
    N //= merge
    D = np.empty((G, N, table_width(P + 2 * R, P)))
    sps = np.empty((G, N, P))
    stri = np.empty(G, dtype=np.bool_)
    for g in range(G):
        stri[g] = fill_tables(g, merge, raw, D[g], sps[g])
    return T / N, D, stri, sps


@njit(cache=True, error_model="numpy")
def _psi_eval(u, uu, vv, i, n):
    """Value and slope of contact i's piecewise-linear table (uu, vv)[i, :n] at u (constant outside)."""
    if u <= uu[i, 0]:
        return vv[i, 0], 0.0
    if u >= uu[i, n - 1]:
        return vv[i, n - 1], 0.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if uu[i, mid] <= u:
            lo = mid
        else:
            hi = mid
    slope = (vv[i, hi] - vv[i, lo]) / (uu[i, hi] - uu[i, lo])
    return vv[i, lo] + slope * (u - uu[i, lo]), slope


@njit(cache=True, error_model="numpy")
def _psi_linear(v, k, D, W, sps, psu, psv, psn):
    """The Stribeck part linearised at v, per unit mass: G gets a0 - b0 v from it."""
    a0 = 0.0
    b0 = 0.0
    for i in range(sps.shape[1]):
        if psn[i] > 0 and sps[k, i] != 0.0:
            val, slope = _psi_eval(v + D[k, W + i], psu, psv, i, psn[i])
            a0 += sps[k, i] * (val - slope * v)
            b0 -= sps[k, i] * slope
    return a0, b0


@njit(cache=True, error_model="numpy")
def _locate(v, k, D, K):
    """(number of breakpoints < v, number <= v): the intervals left and right of v."""
    jl = 0
    while jl < K and D[k, jl] < v:
        jl += 1
    jr = jl
    while jr < K and D[k, jr] == v:
        jr += 1
    return jl, jr


@njit(cache=True, inline="always", error_model="numpy")
def _hit_time(v, a, b, target):
    """Time for v' = a - b v to go from v to target (inf if never)."""
    if target == _INF or target == -_INF:
        return _INF
    g = a - b * v
    if g == 0.0:
        return _INF
    if b == 0.0:
        t = (target - v) / g
        return t if t > 0 else _INF
    x = -b * (target - v) / g
    if x <= -1.0:
        return _INF
    t = -math.log1p(x) / b
    return t if t > 0 else _INF


@njit(cache=True, error_model="numpy")
def _stuck_contact(v, kp, D, P, K):
    """The contact that sticks at the end of step kp (v = -w_i there, with dry friction), or -1."""
    W = 6 * K + 6
    for i in range(P):
        if D[kp, W + P + i] > 0.0 and v + D[kp, W + i] == 0.0:
            return i
    return -1


@njit(cache=True, error_model="numpy")
def _stays_stuck(c, k, kp, kn, h, D, K, a0, b0):
    """Whether contact c, stuck at the end of step kp, sticks through step k.

    A contact sticking across a smooth part of the shape follows ``v = -z_c'(t)``; the
    step-wise constant ``w`` makes it jump at the node. It sticks the whole step if it
    can under the new data (``-z_c'' in G(-w_c)``, with ``a0 - b0 v`` the Stribeck part
    at ``-w_c``) and the jump is one a stuck contact can follow (``|dw| <= h G_max``,
    which excludes kinks like ``ex:dry``'s triangle wave).
    """
    W = 6 * K + 6
    dw = D[k, W + c] - D[kp, W + c]
    lim = h * D[k, 6 * K + 5]
    if dw > lim or -dw > lim:
        return False
    vc = -D[k, W + c]
    # sticking on, v must accelerate like -z_c'' (centred difference at step k)
    required = -(D[kn, W + c] - D[kp, W + c]) / (2.0 * h)
    jl, jr = _locate(vc, k, D, K)
    gp = D[k, K + jr] + a0 - (D[k, 2 * K + 1 + jr] + b0) * vc
    gm = D[k, K + jl] + a0 - (D[k, 2 * K + 1 + jl] + b0) * vc
    return gm >= required >= gp and gm > gp


@njit(cache=True, error_model="numpy")
def _step(v, k, kp, kn, h, D, K, c, a0, b0, a0c, b0c, max_events):
    """One step of length h from velocity v (kp, kn: the previous and next step, periodically).

    ``c``: the contact stuck at the end of step kp (or -1); ``a0 - b0 v``: the Stribeck part
    linearised at v, and ``a0c, b0c`` at ``-w_c`` (zeros without Stribeck friction).
    Returns (v1, integral of v, dv1/dv, d integral/dv, status).
    """
    if c >= 0 and _stays_stuck(c, k, kp, kn, h, D, K, a0c, b0c):
        vc = -D[k, 6 * K + 6 + c]
        return vc, vc * h, 0.0, 0.0, STATUS_OK
    A = K
    Bc = 2 * K + 1
    tau = h
    x = 0.0
    d = 1.0
    xd = 0.0
    side = 0
    g_before = 0.0
    for _ in range(max_events):
        jl, jr = _locate(v, k, D, K)
        ar = D[k, A + jr] + a0
        br = D[k, Bc + jr] + b0
        gp = ar - br * v
        if gp > 0.0:
            j = jr
            a, b = ar, br
            target = D[k, jr] if jr < K else _INF
            if side > 0 and g_before != 0.0:
                d *= gp / g_before  # saltation ratio of the crossing just made
            side = 1
        else:
            al = D[k, A + jl] + a0
            bl = D[k, Bc + jl] + b0
            gm = al - bl * v
            if gm < 0.0:
                j = jl
                a, b = al, bl
                target = D[k, jl - 1] if jl > 0 else -_INF
                if side < 0 and g_before != 0.0:
                    d *= gm / g_before
                side = -1
            elif gm > gp:
                # G jumps across 0 here: the contact sticks until the step ends
                return v, x + v * tau, 0.0, xd, STATUS_OK
            else:
                j = jr  # G = 0 on both sides: an equilibrium of the smooth flow
                a, b = ar, br
                target = _INF
                side = 1
        g = a - b * v
        if tau == h and b0 == 0.0:
            e, phi1, phi2 = D[k, 3 * K + 2 + j], D[k, 4 * K + 3 + j], D[k, 5 * K + 4 + j]
        else:
            e, phi1, phi2 = _flow_coefficients(b, tau)
        # v moves monotonically to v + g phi1 (b >= 0 outside Stribeck parts): a target beyond is not reached
        if b >= 0.0 and (target > v + g * phi1 if side > 0 else target < v + g * phi1):
            t_hit = _INF
        else:
            t_hit = _hit_time(v, a, b, target)
        if t_hit >= tau:
            return v + g * phi1, x + v * tau + g * phi2, d * e, xd + d * phi1, STATUS_OK
        e, phi1, phi2 = _flow_coefficients(b, t_hit)
        x += v * t_hit + g * phi2
        xd += d * phi1
        d *= e
        tau -= t_hit
        g_before = a - b * target
        v = target
    return v, x, d, xd, STATUS_EVENTS


MODE_PLAIN = 0
MODE_RECORD = 1  # keep every step's (v end, displacement, dv, d displacement) in rec
MODE_JOIN = 2  # record, and stop once the state equals the recorded one at a step end


@njit(cache=True, error_model="numpy")
def _run(v, periods, h, D, stri, sps, psu, psv, psn, rec, mode):
    """Integrate ``periods`` periods from v: (v end, displacement, dv/dv0, d displacement/dv0, status).

    ``rec`` has shape (4, periods * N) (rows: v at each step end, the step's displacement,
    its dv1/dv and d displacement/dv); size 0 in ``MODE_PLAIN``. In ``MODE_JOIN`` (one period)
    the motion ends where it meets the recorded one at a step end: the state at a step end
    is only v, so from there on both are the same motion and the record supplies the rest
    exactly. Two motions meet when a contact sticks in both, so near a cycle reached in
    finite time an evaluation costs a few steps instead of a period. The record then
    describes this motion.
    """
    P, K = _dims(D, sps)
    n = D.shape[0]
    W = 6 * K + 6
    max_events = 2 * K + 4
    x = 0.0
    d = 1.0
    xd = 0.0
    for q in range(periods):
        for k in range(n):
            kp = k - 1 if k > 0 else n - 1
            kn = k + 1 if k + 1 < n else 0
            c = _stuck_contact(v, kp, D, P, K)
            a0 = 0.0
            b0 = 0.0
            a0c = 0.0
            b0c = 0.0
            if stri:
                a0, b0 = _psi_linear(v, k, D, W, sps, psu, psv, psn)
                if c >= 0:
                    a0c, b0c = _psi_linear(-D[k, W + c], k, D, W, sps, psu, psv, psn)
            v, dx, dk, dq, status = _step(v, k, kp, kn, h, D, K, c, a0, b0, a0c, b0c, max_events)
            if status != STATUS_OK:
                return v, x, d, xd, status
            x += dx
            xd += d * dq
            d *= dk
            if mode == MODE_PLAIN:
                continue
            j = q * n + k
            if mode == MODE_JOIN and v == rec[0, j]:
                rec[1, j] = dx
                rec[2, j] = dk
                rec[3, j] = dq
                for m in range(j + 1, n):
                    x += rec[1, m]
                    xd += d * rec[3, m]
                    d *= rec[2, m]
                return rec[0, n - 1], x, d, xd, STATUS_OK
            rec[0, j] = v
            rec[1, j] = dx
            rec[2, j] = dk
            rec[3, j] = dq
    return v, x, d, xd, STATUS_OK


@njit(cache=True, error_model="numpy")
def period_map(v, h, D, stri, sps, psu, psv, psn):
    """Poincare map of one gait: (v(T), xbar(T) - xbar(0), dv(T)/dv(0), d displacement / dv(0), status)."""
    return _run(v, 1, h, D, stri, sps, psu, psv, psn, np.empty((4, 0)), MODE_PLAIN)


@njit(cache=True, error_model="numpy")
def period_map_batch(gait, v0, h, D, stri, sps, psu, psv, psn):
    """``period_map`` for pairs (gait[j], v0[j]); returns arrays v(T), displacement, derivative, status."""
    m = v0.shape[0]
    vT = np.empty(m)
    dx = np.empty(m)
    dv = np.empty(m)
    st = np.zeros(m, dtype=np.int64)
    none = np.empty((4, 0))
    for j in range(m):
        g = gait[j]
        vT[j], dx[j], dv[j], _, st[j] = _run(
            v0[j], 1, h[g], D[g], stri[g], sps[g], psu[g], psv[g], psn[g], none, MODE_PLAIN
        )
    return vT, dx, dv, st


@njit(cache=True, error_model="numpy")
def trajectory(v, periods, h, D, stri, sps, psu, psv, psn):
    """Velocity and displacement at every step end over ``periods`` periods, and stuck contacts."""
    P, K = _dims(D, sps)
    n = D.shape[0]
    W = 6 * K + 6
    rec = np.empty((4, periods * n))
    _, _, _, _, status = _run(v, periods, h, D, stri, sps, psu, psv, psn, rec, MODE_RECORD)
    vs = np.empty(periods * n + 1)
    xs = np.empty(periods * n + 1)
    stuck = np.zeros((periods * n + 1, P), dtype=np.bool_)
    vs[0] = v
    xs[0] = 0.0
    for i in range(P):
        stuck[0, i] = D[n - 1, W + P + i] > 0.0 and v + D[n - 1, W + i] == 0.0
    for j in range(periods * n):
        k = j % n
        vs[j + 1] = rec[0, j]
        xs[j + 1] = xs[j] + rec[1, j]
        for i in range(P):
            stuck[j + 1, i] = D[k, W + P + i] > 0.0 and rec[0, j] + D[k, W + i] == 0.0
    return vs, xs, stuck, status


@njit(cache=True, error_model="numpy")
def _phi(v, h, D, stri, sps, psu, psv, psn, rec, joined):
    """Poincare map inside a search: joins the previous evaluation's motion (``rec``) when it can."""
    return _run(v, 1, h, D, stri, sps, psu, psv, psn, rec, MODE_JOIN if joined else MODE_RECORD)


@njit(cache=True, error_model="numpy")
def _search_edge(lo, hi, want_low, g_tol, probe, max_periods, h, D, stri, sps, psu, psv, psn, rec):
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
            vT, _, d, _, _ = _phi(out, h, D, stri, sps, psu, psv, psn, rec, True)
            used += 1
            gv = vT - out
            cand = out + gv / (1.0 - d) if d < 1.0 else 0.5 * (lo + hi)
            if not (lo < cand < hi):
                cand = 0.5 * (lo + hi)
        else:
            cand = 0.5 * (lo + hi)
        vT, _, _, _, _ = _phi(cand, h, D, stri, sps, psu, psv, psn, rec, True)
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
                vT, _, _, _, _ = _phi(pr, h, D, stri, sps, psu, psv, psn, rec, True)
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
def monotone_attractor(v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, h, D, stri, sps, psu, psv, psn, rec):
    """Attractor [alpha, beta] of a gait with monotone friction (g = Phi - id non-increasing).

    Safeguarded Newton from ``v_start`` finds one fixed point; two probes at
    ``+-width_tol / 2`` certify that the fixed-point interval is narrower than
    ``width_tol``, else both edges are searched. Every evaluation after the first joins
    the previous motion where it can (``MODE_JOIN``). ``rec``: scratch, shape (4, N).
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
        vT, dx, d, _, st = _phi(v, h, D, stri, sps, psu, psv, psn, rec, used > 0)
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
    vm, _, _, _, _ = _phi(root - eps, h, D, stri, sps, psu, psv, psn, rec, True)
    vp, _, _, _, _ = _phi(root + eps, h, D, stri, sps, psu, psv, psn, rec, True)
    used += 2
    if vm - (root - eps) > g_tol and vp - (root + eps) < -g_tol:
        return root, root, dx_root, dx_root, d_root, res, used, STATUS_OK
    probe = 0.25 * width_tol
    if vm - (root - eps) > g_tol:
        alpha = root
        ua = 0
        sa = STATUS_OK
    else:
        alpha, ua, sa = _search_edge(lo, root - eps, True, g_tol, probe, max_periods, h, D, stri, sps, psu, psv, psn, rec)
    if vp - (root + eps) < -g_tol:
        beta = root
        ub = 0
        sb = STATUS_OK
    else:
        beta, ub, sb = _search_edge(root + eps, hi, False, g_tol, probe, max_periods, h, D, stri, sps, psu, psv, psn, rec)
    used += ua + ub
    va, dxa, da, _, _ = _phi(alpha, h, D, stri, sps, psu, psv, psn, rec, True)
    vb, dxb, _, _, _ = _phi(beta, h, D, stri, sps, psu, psv, psn, rec, True)
    used += 2
    res = abs(va - alpha) if abs(va - alpha) > abs(vb - beta) else abs(vb - beta)
    status = sa if sa != STATUS_OK else sb
    return alpha, beta, dxa, dxb, da, res, used, status


@njit(cache=True, error_model="numpy")
def _scratch(merge, raw):
    """Table, Stribeck scales and motion record for one gait at a time (reused across a batch)."""
    w = raw[3]
    N = w.shape[1] // merge
    P = w.shape[2]
    D = np.empty((N, table_width(P + 2 * raw[12].shape[2], P)))
    return D, np.empty((N, P)), np.empty((4, N))


@njit(cache=True, error_model="numpy")
def monotone_attractor_batch(v_start, v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, raw):
    """``monotone_attractor`` for every gait of ``raw`` (``SampledCrawler.raw()``).

    Starts and tolerances are per gait, shape (G,). Each gait's table is built into one
    scratch buffer just before it is solved, so the batch needs no memory per gait.
    """
    T, psu, psv, psn = raw[0], raw[9], raw[10], raw[11]
    G = T.shape[0]
    out = np.empty((G, 6))
    used = np.empty(G, dtype=np.int64)
    st = np.empty(G, dtype=np.int64)
    D, sps, rec = _scratch(1, raw)
    for g in range(G):
        stri = fill_tables(g, 1, raw, D, sps)
        a, b, dxa, dxb, da, res, u, s = monotone_attractor(
            v_start[g],
            v_lo[g],
            v_hi[g],
            v_tol[g],
            g_tol[g],
            width_tol[g],
            max_periods,
            T[g] / D.shape[0],
            D,
            stri,
            sps,
            psu[g],
            psv[g],
            psn[g],
            rec,
        )
        out[g, 0] = a
        out[g, 1] = b
        out[g, 2] = dxa
        out[g, 3] = dxb
        out[g, 4] = da
        out[g, 5] = res
        used[g] = u
        st[g] = s
    return out, used, st


@njit(cache=True, error_model="numpy")
def cycle_displacement_batch(v_start, step_tol, max_periods, merge, raw):
    """Displacement over the (unique) cycle of each gait of ``raw`` by Newton from ``v_start`` (G,).

    ``merge = 2``: on the half-resolution gaits (for the Richardson extrapolation, started
    from the fine cycle). Stops once the Newton step is below ``step_tol`` (G,) and corrects
    the displacement to first order with the propagated d displacement / dv (error
    O(step^2); 0 when the cycle is reached exactly). Returns displacement (NaN where it
    failed), periods used, status.
    """
    T, psu, psv, psn = raw[0], raw[9], raw[10], raw[11]
    G = T.shape[0]
    x_out = np.full(G, np.nan)
    used = np.zeros(G, dtype=np.int64)
    st = np.zeros(G, dtype=np.int64)
    D, sps, rec = _scratch(merge, raw)
    h = 0.0
    for g in range(G):
        v = v_start[g]
        st[g] = STATUS_PERIODS
        if not np.isfinite(v):
            continue
        stri = fill_tables(g, merge, raw, D, sps)
        h = T[g] / D.shape[0]
        while used[g] < max_periods:
            vT, x, d, xd, s = _phi(v, h, D, stri, sps, psu[g], psv[g], psn[g], rec, used[g] > 0)
            used[g] += 1
            if s != STATUS_OK:
                st[g] = s
                break
            step = (vT - v) / (1.0 - d) if d < 1.0 else vT - v
            if abs(step) <= step_tol[g]:
                x_out[g] = x + xd * step
                st[g] = STATUS_OK
                break
            v += step
            if not np.isfinite(v):
                break
    return x_out, used, st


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
def _bound(sign, h, M, W, B, mu, c, rmu, ps, psu, psv, psn):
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
        c_sum += ck
        far_sum += bk + sf
        near_sum += bk + sn
    C = h * c_sum / M
    A_far = h * far_sum / M
    A_near = h * near_sum / M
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
        ell += abs(e)
    ell *= h / M
    return W + r + ell, A_far


@njit(cache=True, error_model="numpy")
def summarize(T, M, B, w, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm):
    """Per gait: dissipation bounds (v_-, v_+; NaN where that side has none), the far mean forces (N, forward
    and backward) behind them, the velocity scale
    ``max |w|`` (floored at 1e-3 m/s), whether the friction is monotone and whether it has a dry part."""
    G, N, P = w.shape
    R = wa.shape[2]
    lo = np.empty(G)
    hi = np.empty(G)
    force = np.empty((G, 2))
    scale = np.empty(G)
    mono = np.empty(G, dtype=np.bool_)
    dry = np.empty(G, dtype=np.bool_)
    for g in range(G):
        peak = 1e-3
        has_dry = False
        # conditional expressions: numba's float max() defeats the optimiser here
        for k in range(N):
            for i in range(P):
                x = abs(w[g, k, i])
                peak = x if x > peak else peak
                has_dry = has_dry or mup[g, k, i] + mum[g, k, i] > 0.0
            for r in range(R):
                x = abs(wa[g, k, r]) if abs(wa[g, k, r]) > abs(wb[g, k, r]) else abs(wb[g, k, r])
                peak = x if x > peak else peak
                has_dry = has_dry or rmp[g, k, r] + rmm[g, k, r] > 0.0
        stribeck = False
        for i in range(P):
            if psn[g, i] > 0:
                for k in range(N):
                    stribeck = stribeck or ps[g, k, i] != 0.0
        h = T[g] / N
        up, fp = _bound(1, h, M[g], peak, B[g], mup[g], cp[g], rmp[g], ps[g], psu[g], psv[g], psn[g])
        down, fm = _bound(-1, h, M[g], peak, B[g], mum[g], cm[g], rmm[g], ps[g], psu[g], psv[g], psn[g])
        hi[g] = up
        lo[g] = -down
        force[g, 0] = fp * M[g] / T[g]
        force[g, 1] = fm * M[g] / T[g]
        scale[g] = peak
        mono[g] = not stribeck
        dry[g] = has_dry
    return lo, hi, force, scale, mono, dry
