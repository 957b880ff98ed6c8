"""Compiled kernels: exact integration of the sampled inclusion, Poincare map, fixed points.

The sampled crawler (``sampled.py``) holds, on each of the N steps of a period, constant
data: slip offsets ``w`` (the difference quotient of the shape), friction coefficients
and load at mid-step. On one step ``G(v)`` is then piecewise linear and decreasing in
``v`` (plus the Stribeck part, linearised at the start of the step), with breakpoints
where a contact's slip vanishes. The flow on a step is therefore integrated *exactly*,
event to event: between breakpoints ``v' = a - b v`` has a closed form, the time a
breakpoint is reached is a logarithm, and at a breakpoint where ``G`` jumps across 0 the
contact sticks (``v = -w_i`` exactly) for the rest of the step. No smoothing, no
iteration, no tolerance. The derivative of the Poincare map is propagated alongside
(``exp(-b tau)`` on each segment, the saltation ratio at each crossing, 0 once a contact
sticks).

Arrays for one gait ``g`` are views ``X[g]``; shapes: N steps, P point contacts,
R ramp cells (continuous bodies), L Stribeck knots.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STATUS_OK = 0
STATUS_EVENTS = 1  # more events in one step than breakpoints: cannot happen in exact arithmetic
STATUS_PERIODS = 2  # a bounded search ran out of periods

_INF = np.inf


@njit(cache=True, inline="always", error_model="numpy")
def _psi_eval(u, uu, vv, n):
    """Value and slope of the piecewise-linear table (uu, vv)[:n] at u (constant outside)."""
    if u <= uu[0]:
        return vv[0], 0.0
    if u >= uu[n - 1]:
        return vv[n - 1], 0.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if uu[mid] <= u:
            lo = mid
        else:
            hi = mid
    slope = (vv[hi] - vv[lo]) / (uu[hi] - uu[lo])
    return vv[lo] + slope * (u - uu[lo]), slope


@njit(cache=True, inline="always", error_model="numpy")
def _regime(v, side, k, w, mup, mum, cp, cm, wa, wb, rmp, rmm, a0, b0):
    """Coefficients (a, b) of G = a - b v on the open side ``side`` (+1/-1) of v (unscaled by M)."""
    a = a0
    b = b0
    for i in range(w.shape[1]):
        u = v + w[k, i]
        if u > 0.0 or (u == 0.0 and side > 0):
            a -= mup[k, i] + cp[k, i] * w[k, i]
            b += cp[k, i]
        else:
            a += mum[k, i] - cm[k, i] * w[k, i]
            b += cm[k, i]
    for j in range(wa.shape[1]):
        # conditional expressions: numba's float max/min defeat the optimiser here (45 ns vs 3 ns)
        lo = -(wa[k, j] if wa[k, j] > wb[k, j] else wb[k, j])
        hi = -(wa[k, j] if wa[k, j] < wb[k, j] else wb[k, j])
        if v > hi or (v == hi and side > 0):
            a -= rmp[k, j]
        elif v < lo or (v == lo and side < 0):
            a += rmm[k, j]
        else:
            s = (rmm[k, j] + rmp[k, j]) / (hi - lo)
            a += rmm[k, j] + s * lo
            b += s
    return a, b


@njit(cache=True, inline="always", error_model="numpy")
def _next_breakpoint(v, up, k, w, kink, wa, wb):
    best = _INF if up else -_INF
    for i in range(w.shape[1]):
        if kink[i]:
            bp = -w[k, i]
            if up and v < bp < best:
                best = bp
            elif (not up) and best < bp < v:
                best = bp
    for j in range(wa.shape[1]):
        for bp in (-wa[k, j], -wb[k, j]):
            if up and v < bp < best:
                best = bp
            elif (not up) and best < bp < v:
                best = bp
    return best


@njit(cache=True, inline="always", error_model="numpy")
def _advance(v, a, b, tau):
    """State after ``tau`` under v' = a - b v: (v_end, integral of v, d v_end / d v)."""
    g = a - b * v
    if b == 0.0:
        return v + g * tau, v * tau + 0.5 * g * tau * tau, 1.0
    bt = b * tau
    em1 = math.expm1(-bt)
    phi1 = -em1 / b
    if abs(bt) < 1e-4:
        phi2 = tau * tau * (0.5 - bt / 6.0 + bt * bt / 24.0)
    else:
        phi2 = (tau - phi1) / b
    return v + g * phi1, v * tau + g * phi2, 1.0 + em1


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


@njit(cache=True, inline="always", error_model="numpy")
def _psi_linear(v, k, B, w, ps, psu, psv, psn):
    """Load plus the Stribeck part linearised at v: G gets a0 - b0 v from them."""
    a0 = B[k]
    b0 = 0.0
    for i in range(w.shape[1]):
        if psn[i] > 0 and ps[k, i] != 0.0:
            val, slope = _psi_eval(v + w[k, i], psu[i], psv[i], psn[i])
            a0 += ps[k, i] * (val - slope * v)
            b0 -= ps[k, i] * slope
    return a0, b0


@njit(cache=True, inline="always", error_model="numpy")
def _continued_stick(v, k, kp, h, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm):
    """Carry a contact that stuck through the end of step kp into step k.

    A contact sticking across a smooth part of the shape follows ``v = -z_i'(t)``; the
    step-wise constant ``w`` makes it jump at the node. If the contact can stick under
    the new data (``-z_i'' in G(-w_i)``) and the jump is one a stuck contact can follow (``|dw| <= h G_max``, which
    excludes kinks like ``ex:dry``'s triangle wave), it sticks the whole step (returns
    the new velocity, True). If it unsticks here, the slip starts from the node value
    ``-(w_kp + w_k) / 2`` (second order). Otherwise v is returned unchanged.
    """
    p = w.shape[1]
    c = -1
    for i in range(p):
        if kink[i] and mup[kp, i] + mum[kp, i] > 0.0 and v + w[kp, i] == 0.0:
            c = i
            break
    if c < 0:
        return v, False
    gmax = B[k] if B[k] > 0.0 else -B[k]
    for i in range(p):
        gmax += mup[k, i] + mum[k, i]
    for j in range(wa.shape[1]):
        gmax += rmp[k, j] + rmm[k, j]
    gmax /= M
    dw = w[k, c] - w[kp, c]
    if dw > h * gmax or -dw > h * gmax:
        return v, False
    vc = -w[k, c]
    # sticking on, v must accelerate like -z_c'' (centred difference at step k)
    kn = k + 1 if k + 1 < w.shape[0] else 0
    required = -(w[kn, c] - w[kp, c]) / (2.0 * h)
    a0, b0 = _psi_linear(vc, k, B, w, ps, psu, psv, psn)
    ap, bp = _regime(vc, 1, k, w, mup, mum, cp, cm, wa, wb, rmp, rmm, a0, b0)
    gp = (ap - bp * vc) / M
    gm = gp + (mup[k, c] + mum[k, c]) / M
    if gm >= required >= gp and gm > gp:
        return vc, True
    return v, False


@njit(cache=True, inline="always", error_model="numpy")
def _step(v, k, kp, h, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm, max_events):
    """One step of length h from velocity v (kp: the previous step, periodically).

    Returns (v1, integral of v, dv1/dv, stuck, status).
    """
    v, held = _continued_stick(v, k, kp, h, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
    if held:
        return v, v * h, 0.0, True, STATUS_OK
    a0, b0 = _psi_linear(v, k, B, w, ps, psu, psv, psn)
    tau = h
    x = 0.0
    d = 1.0
    for _ in range(max_events):
        ap, bp = _regime(v, 1, k, w, mup, mum, cp, cm, wa, wb, rmp, rmm, a0, b0)
        gp = ap - bp * v
        if gp > 0.0:
            up = True
            a, b = ap, bp
        else:
            am, bm = _regime(v, -1, k, w, mup, mum, cp, cm, wa, wb, rmp, rmm, a0, b0)
            gm = am - bm * v
            if gm < 0.0:
                up = False
                a, b = am, bm
            else:
                # 0 in G(v): rest (sticking if G jumps here) until the step ends
                if gm > gp:
                    d = 0.0
                else:
                    d *= math.exp(-bp / M * tau)
                return v, x + v * tau, d, True, STATUS_OK
        target = _next_breakpoint(v, up, k, w, kink, wa, wb)
        t_hit = _hit_time(v, a / M, b / M, target)
        if t_hit >= tau:
            v1, dx, e = _advance(v, a / M, b / M, tau)
            return v1, x + dx, d * e, False, STATUS_OK
        v1, dx, e = _advance(v, a / M, b / M, t_hit)
        x += dx
        d *= e
        tau -= t_hit
        v = target
        # saltation ratio G_after / G_before for the crossing (0 or negative: it sticks next)
        side = 1 if up else -1
        a2, b2 = _regime(v, side, k, w, mup, mum, cp, cm, wa, wb, rmp, rmm, a0, b0)
        g_before = a - b * v
        g_after = a2 - b2 * v
        if g_after * side > 0.0 and g_before != 0.0:
            d *= g_after / g_before
    return v, x, d, False, STATUS_EVENTS


@njit(cache=True, error_model="numpy")
def period_map(v, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm):
    """Poincare map of one gait: (v(T), xbar(T) - xbar(0), dv(T)/dv(0), status)."""
    n = w.shape[0]
    h = T / n
    max_events = 2 * (w.shape[1] + 2 * wa.shape[1]) + 4
    x = 0.0
    d = 1.0
    for k in range(n):
        v, dx, dk, _, status = _step(
            v, k, k - 1 if k > 0 else n - 1, h, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm, max_events
        )
        if status != STATUS_OK:
            return v, x, d, status
        x += dx
        d *= dk
    return v, x, d, STATUS_OK


@njit(cache=True, error_model="numpy")
def period_map_batch(gait, v0, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm):
    """``period_map`` for pairs (gait[j], v0[j]); returns arrays v(T), displacement, derivative, status."""
    m = v0.shape[0]
    vT = np.empty(m)
    dx = np.empty(m)
    dv = np.empty(m)
    st = np.zeros(m, dtype=np.int64)
    for j in range(m):
        g = gait[j]
        vT[j], dx[j], dv[j], st[j] = period_map(
            v0[j],
            T[g],
            M[g],
            B[g],
            w[g],
            kink[g],
            mup[g],
            mum[g],
            cp[g],
            cm[g],
            ps[g],
            psu[g],
            psv[g],
            psn[g],
            wa[g],
            wb[g],
            rmp[g],
            rmm[g],
        )
    return vT, dx, dv, st


@njit(cache=True, error_model="numpy")
def trajectory(v, periods, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm):
    """Velocity and displacement at every step end over ``periods`` periods, and stuck contacts."""
    n = w.shape[0]
    h = T / n
    p = w.shape[1]
    max_events = 2 * (p + 2 * wa.shape[1]) + 4
    vs = np.empty(periods * n + 1)
    xs = np.empty(periods * n + 1)
    stuck = np.zeros((periods * n + 1, p), dtype=np.bool_)
    vs[0] = v
    xs[0] = 0.0
    for i in range(p):
        stuck[0, i] = kink[i] and v + w[0, i] == 0.0
    x = 0.0
    for q in range(periods):
        for k in range(n):
            v, dx, _, _, status = _step(
                v,
                k,
                k - 1 if k > 0 else n - 1,
                h,
                M,
                B,
                w,
                kink,
                mup,
                mum,
                cp,
                cm,
                ps,
                psu,
                psv,
                psn,
                wa,
                wb,
                rmp,
                rmm,
                max_events,
            )
            if status != STATUS_OK:
                return vs, xs, stuck, status
            x += dx
            j = q * n + k + 1
            vs[j] = v
            xs[j] = x
            for i in range(p):
                stuck[j, i] = (mup[k, i] + mum[k, i] > 0.0) and v + w[k, i] == 0.0
    return vs, xs, stuck, STATUS_OK


@njit(cache=True, error_model="numpy")
def _search_edge(
    lo, hi, want_low, g_tol, probe, max_periods, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm
):
    """Edge of the fixed-point interval of a non-increasing g = Phi - id inside [lo, hi].

    ``want_low``: find alpha = inf{g <= g_tol} with g(lo) > g_tol; else beta = sup{g >= -g_tol}
    with g(hi) < -g_tol. Newton proposals from the outer end, a probe just beyond each
    proposal, bisection otherwise. Returns (edge, periods used, status).
    """
    used = 0
    out = lo if want_low else hi
    newton = True
    while hi - lo > probe:
        if used >= max_periods:
            return 0.5 * (lo + hi), used, STATUS_PERIODS
        if newton:
            vT, _, d, _ = period_map(out, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
            used += 1
            gv = vT - out
            cand = out + gv / (1.0 - d) if d < 1.0 else 0.5 * (lo + hi)
            if not (lo < cand < hi):
                cand = 0.5 * (lo + hi)
        else:
            cand = 0.5 * (lo + hi)
        vT, _, _, _ = period_map(cand, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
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
                vT, _, _, _ = period_map(pr, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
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
def monotone_attractor(
    v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm
):
    """Attractor [alpha, beta] of a gait with monotone friction (g = Phi - id non-increasing).

    Safeguarded Newton finds one fixed point; two probes at +-width_tol/2 certify that the
    fixed-point interval is narrower than width_tol, else both edges are searched.
    Returns alpha, beta, displacement over the cycles from alpha and beta, Phi'(alpha),
    residual, periods, status.
    """
    lo = v_lo
    hi = v_hi
    v = 0.5 * (lo + hi)
    used = 0
    root = np.nan
    dx_root = 0.0
    d_root = 1.0
    res = np.inf
    while used < max_periods:
        vT, dx, d, st = period_map(v, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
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
    vm, _, _, _ = period_map(root - eps, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
    vp, _, _, _ = period_map(root + eps, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
    used += 2
    if vm - (root - eps) > g_tol and vp - (root + eps) < -g_tol:
        return root, root, dx_root, dx_root, d_root, res, used, STATUS_OK
    probe = 0.25 * width_tol
    if vm - (root - eps) > g_tol:
        alpha = root
        ua = 0
        sa = STATUS_OK
    else:
        alpha, ua, sa = _search_edge(
            lo,
            root - eps,
            True,
            g_tol,
            probe,
            max_periods,
            T,
            M,
            B,
            w,
            kink,
            mup,
            mum,
            cp,
            cm,
            ps,
            psu,
            psv,
            psn,
            wa,
            wb,
            rmp,
            rmm,
        )
    if vp - (root + eps) < -g_tol:
        beta = root
        ub = 0
        sb = STATUS_OK
    else:
        beta, ub, sb = _search_edge(
            root + eps,
            hi,
            False,
            g_tol,
            probe,
            max_periods,
            T,
            M,
            B,
            w,
            kink,
            mup,
            mum,
            cp,
            cm,
            ps,
            psu,
            psv,
            psn,
            wa,
            wb,
            rmp,
            rmm,
        )
    used += ua + ub
    va, dxa, da, _ = period_map(alpha, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
    vb, dxb, _, _ = period_map(beta, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm)
    used += 2
    res = abs(va - alpha) if abs(va - alpha) > abs(vb - beta) else abs(vb - beta)
    status = sa if sa != STATUS_OK else sb
    return alpha, beta, dxa, dxb, da, res, used, status


@njit(cache=True, error_model="numpy")
def monotone_attractor_batch(
    v_lo, v_hi, v_tol, g_tol, width_tol, max_periods, T, M, B, w, kink, mup, mum, cp, cm, ps, psu, psv, psn, wa, wb, rmp, rmm
):
    """``monotone_attractor`` for every gait of a batch; tolerances are per gait, shape (G,)."""
    G = T.shape[0]
    out = np.empty((G, 6))
    used = np.empty(G, dtype=np.int64)
    st = np.empty(G, dtype=np.int64)
    for g in range(G):
        a, b, dxa, dxb, da, res, u, s = monotone_attractor(
            v_lo[g],
            v_hi[g],
            v_tol[g],
            g_tol[g],
            width_tol[g],
            max_periods,
            T[g],
            M[g],
            B[g],
            w[g],
            kink[g],
            mup[g],
            mum[g],
            cp[g],
            cm[g],
            ps[g],
            psu[g],
            psv[g],
            psn[g],
            wa[g],
            wb[g],
            rmp[g],
            rmm[g],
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
