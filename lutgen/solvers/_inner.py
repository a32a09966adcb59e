"""The exact minimum over ``T_s0`` (and the footholds) for a fixed ``T_s1``:
the inner problem of the holistic solve, and the sequential stage 1.

Pure numerics: no I/O. See :mod:`lutgen.solvers._kernels` for why it is exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._cone import cone_inner_any
from ._lip import (
    CACHE,
    CONE,
    LMAX,
    LYMAX,
    LYMIN,
    PLO,
    TC,
    TMAX,
    TSD,
    VD,
    VYL,
    VYR,
    W1V,
    W1X,
    W1YV,
    W1YX,
    W2V,
    W2X,
    W2YV,
    W2YX,
    XD,
    YL,
    YR,
    _case_coeffs,
    _cost_u,
    _end_cost,
    _foothold,
    _p_ls,
    _relaxed_u,
    _stage1_coeffs,
    _stage1_cost,
    _T0_of,
    coeffs_to,
    first_step_cost_3d,
    footholds_3d,
    lateral_cost,
    p_ls_to,
    propagate,
)
from ._roots import _quartic_minima


@njit(cache=CACHE)
def inner_T0(x: float, xd: float, T1: float, lo0: float,
             prm: np.ndarray) -> tuple[float, float, float]:
    """Exact ``min over (T_s0, p)`` of the objective for a fixed ``T_s1``.

    Returns ``(H, T_s0, dH/dT_s1)``. By the envelope theorem the derivative
    is the partial derivative of the objective in ``T_s1`` at the inner
    optimum: ``2 W2x (x2 - x_d) xdot2 + 2 W2v (xdot2 - v_d) x2 / T_c^2``.
    """
    return _inner(x, xd, T1, lo0, math.exp(lo0 / prm[TC]), math.exp(prm[TMAX] / prm[TC]), prm)


@njit(cache=CACHE)
def _inner(x: float, xd: float, T1: float, lo0: float, ulo: float, uhi: float,
           prm: np.ndarray) -> tuple[float, float, float]:
    """:func:`inner_T0` with ``u``'s bounds precomputed (the grid calls it
    with one state many times)."""
    Tc = prm[TC]
    T_max = prm[TMAX]
    a = 0.5 * (x + Tc * xd)
    b = 0.5 * (x - Tc * xd)
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    w2x = prm[W2X]
    w2v = prm[W2V]
    aa = a / Tc
    bb = -b / Tc
    # current-step residuals x1 - x_d and v1 - v_d
    P1, Q1, R1, S1c = _stage1_coeffs(a, b, prm)

    h = prm[TSD] / (2.0 * Tc)
    lo, hi = prm[PLO], prm[LMAX]
    # p free (the relaxation |p| < inf): min_p |x2 - x_d|^2_W2 = k (v1 - v*)^2
    # (docs/solvers.md). If its minimiser over T_s0 has a foothold within the
    # bounds, it is feasible for the real problem and hence optimal, and the
    # two bound cases need not be solved.
    D = w2x * C1 * C1 + w2v * S1 * S1 / (Tc * Tc)
    k = w2x * w2v / D
    vstar = prm[VD] * math.cosh(T1 / Tc - h) / math.cosh(h)
    n, ua, ub = _quartic_minima(P1 + k * aa * aa, Q1 + k * bb * bb,
                                R1 + 2.0 * k * aa * (-vstar), S1c + 2.0 * k * bb * (-vstar),
                                ulo, uhi)
    r_u = ulo
    r_J = _relaxed_u(a, b, ulo, k, vstar, prm)
    for i in range(n + 1):
        u = uhi if i == n else (ua if i == 0 else ub)
        J = _relaxed_u(a, b, u, k, vstar, prm)
        if J < r_J:
            r_J = J
            r_u = u
    if lo <= _p_ls((a * r_u - b / r_u) / Tc, C1, S1, w2x, w2v, prm) <= hi:
        best_u = r_u
        best_J = _cost_u(a, b, r_u, C1, S1, prm)
    else:
        best_J = _cost_u(a, b, ulo, C1, S1, prm)
        best_u = ulo
        J = _cost_u(a, b, uhi, C1, S1, prm)
        if J < best_J:
            best_J = J
            best_u = uhi
        # candidates: the relaxed minima (now with clipped feet), then p at each bound
        for case in range(3):
            if case > 0:
                p = hi if case == 1 else lo
                ax = S1 * a
                bx = -S1 * b
                gx = -C1 * p - prm[XD]
                av = C1 * a / Tc
                bv = -C1 * b / Tc
                gv = -S1 * p / Tc - prm[VD]
                n, ua, ub = _quartic_minima(
                    P1 + w2x * ax * ax + w2v * av * av, Q1 + w2x * bx * bx + w2v * bv * bv,
                    R1 + 2.0 * (w2x * ax * gx + w2v * av * gv),
                    S1c + 2.0 * (w2x * bx * gx + w2v * bv * gv), ulo, uhi)
            for i in range(n):
                u = ua if i == 0 else ub
                J = _cost_u(a, b, u, C1, S1, prm)
                if J < best_J:
                    best_J = J
                    best_u = u
    v1 = (a * best_u - b / best_u) / Tc
    x2, v2 = propagate(-_foothold(v1, C1, S1, w2x, w2v, prm), v1, C1, S1, Tc)
    dH = 2.0 * w2x * (x2 - prm[XD]) * v2 + 2.0 * w2v * (v2 - prm[VD]) * x2 / (Tc * Tc)
    return best_J, _T0_of(best_u, ulo, uhi, lo0, T_max, Tc), dH


@njit(cache=CACHE)
def stage1_T0(x: float, xd: float, lo0: float, prm: np.ndarray) -> float:
    """Exact minimiser over T_s0 of |x_1 - x_d|^2_W1 (paper eq. first_stage)."""
    Tc = prm[TC]
    T_max = prm[TMAX]
    P, Q, R, S = _stage1_coeffs(0.5 * (x + Tc * xd), 0.5 * (x - Tc * xd), prm)
    n, ua, ub = _quartic_minima(P, Q, R, S, math.exp(lo0 / Tc), math.exp(T_max / Tc))
    best_T0 = lo0
    best = _stage1_cost(x, xd, lo0, prm)
    f = _stage1_cost(x, xd, T_max, prm)
    if f < best:
        best = f
        best_T0 = T_max
    for i in range(n):
        T0 = min(max(Tc * math.log(ua if i == 0 else ub), lo0), T_max)
        f = _stage1_cost(x, xd, T0, prm)
        if f < best:
            best = f
            best_T0 = T0
    return best_T0


# --- 3-D: sagittal and lateral planes with one timing -------------------------

@njit(cache=CACHE, inline="always")
def _case_mask(a: float, b: float, C1: float, S1: float, wx: float, wv: float, tx: float,
               tv: float, plo: float, phi: float, ulo: float, uhi: float, Tc: float) -> int:
    """Which foothold cases can occur for some ``u`` in ``[ulo, uhi]``: bit 1
    free, bit 2 at ``phi``, bit 4 at ``plo``. The least-squares foothold is
    affine in ``xdot_1 = (a u - b/u) / T_c``, which has at most one extremum
    in ``u`` (at ``u^2 = -b/a``), so its range over the interval is exact."""
    u = ulo
    pa = p_ls_to((a * u - b / u) / Tc, C1, S1, wx, wv, tx, tv, Tc)
    u = uhi
    pb = p_ls_to((a * u - b / u) / Tc, C1, S1, wx, wv, tx, tv, Tc)
    pmin = min(pa, pb)
    pmax = max(pa, pb)
    if a * b < 0.0:
        u = math.sqrt(-b / a)
        if ulo < u < uhi:
            pc = p_ls_to((a * u - b / u) / Tc, C1, S1, wx, wv, tx, tv, Tc)
            pmin = min(pmin, pc)
            pmax = max(pmax, pc)
    mask = 0
    if pmax >= plo and pmin <= phi:
        mask |= 1
    if pmax > phi:
        mask |= 2
    if pmin < plo:
        mask |= 4
    return mask


# The order of the case pairs of _inner3d: (p_x case, p_y case).
_CX = (0, 0, 0, 1, 2, 1, 1, 2, 2)
_CY = (0, 1, 2, 0, 0, 1, 2, 1, 2)


@njit(cache=CACHE, inline="always")
def _relaxed3_u(ax: float, bx: float, ay: float, by: float, u: float, C1: float, S1: float,
                kx: float, vxs: float, ky: float, vys: float,
                prm: np.ndarray) -> tuple[float, float, float]:
    """At ``u``: the objective with the sagittal foothold unbounded (the
    lateral one exact), with the lateral one unbounded (the sagittal one
    exact), and with both unbounded."""
    Tc = prm[TC]
    x1 = ax * u + bx / u
    v1 = (ax * u - bx / u) / Tc
    y1 = ay * u + by / u
    w1 = (ay * u - by / u) / Tc
    first = (prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2
             + prm[W1YX] * (y1 - prm[YR]) ** 2 + prm[W1YV] * (w1 - prm[VYR]) ** 2)
    px, py = footholds_3d(v1, w1, C1, S1, prm, False)
    x2, v2 = propagate(-px, v1, C1, S1, Tc)
    y2, w2 = propagate(-py, w1, C1, S1, Tc)
    ex = prm[W2X] * (x2 - prm[XD]) ** 2 + prm[W2V] * (v2 - prm[VD]) ** 2
    ey = prm[W2YX] * (y2 - prm[YL]) ** 2 + prm[W2YV] * (w2 - prm[VYL]) ** 2
    rx = kx * (v1 - vxs) ** 2
    ry = ky * (w1 - vys) ** 2
    return first + rx + ey, first + ex + ry, first + rx + ry


@njit(cache=CACHE, inline="always")
def _cost3_u(ax: float, bx: float, ay: float, by: float, u: float, C1: float, S1: float,
             prm: np.ndarray) -> float:
    """The 3-D objective at ``u = exp(T_s0/T_c)`` for fixed ``T_s1``, with
    both exact footholds."""
    Tc = prm[TC]
    x1 = ax * u + bx / u
    v1 = (ax * u - bx / u) / Tc
    y1 = ay * u + by / u
    w1 = (ay * u - by / u) / Tc
    px, py = footholds_3d(v1, w1, C1, S1, prm, False)
    x2, v2 = propagate(-px, v1, C1, S1, Tc)
    y2, w2 = propagate(-py, w1, C1, S1, Tc)
    return _end_cost(x1, v1, x2, v2, prm) + lateral_cost(y1, w1, y2, w2, prm)


@njit(cache=CACHE)
def _inner3d(st: np.ndarray, T1: float, lo0: float, ulo: float, uhi: float,
             prm: np.ndarray) -> tuple[float, float, float]:
    """:func:`_inner` for the 3-D problem: the exact ``min over (T_s0, p_x,
    p_y)`` for a fixed ``T_s1``; returns ``(H, T_s0, dH/dT_s1)``.

    With the timing fixed the footholds are separable clipped least squares;
    with ``T_s1`` and each plane's foothold case (free, upper, lower bound)
    fixed, every residual is ``alpha u + beta/u + gamma``, so each of the 9
    case pairs is a quartic whose stationary points are isolated exactly.
    Two relaxations cut the work: with ``p_x`` unbounded (the pairs with
    ``p_x`` free), and with ``p_y`` unbounded; if a relaxation's minimiser
    has its relaxed foothold within the bounds, it is feasible, hence
    optimal, and the remaining pairs are skipped. A case a
    plane's foothold cannot take for any ``T_s0`` of the interval is skipped
    too (:func:`_case_mask`): the candidates of the cases that remain hold
    every minimiser.
    """
    Tc = prm[TC]
    T_max = prm[TMAX]
    ax = 0.5 * (st[0] + Tc * st[1])
    bx = 0.5 * (st[0] - Tc * st[1])
    ay = 0.5 * (st[2] + Tc * st[3])
    by = 0.5 * (st[2] - Tc * st[3])
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    lo, hi = prm[PLO], prm[LMAX]
    # current-step residuals of both planes
    Px, Qx, Rx, Sx = coeffs_to(ax, bx, prm[W1X], prm[W1V], prm[XD], prm[VD], Tc)
    Py, Qy, Ry, Sy = coeffs_to(ay, by, prm[W1YX], prm[W1YV], prm[YR], prm[VYR], Tc)
    P1 = Px + Py
    Q1 = Qx + Qy
    R1 = Rx + Ry
    S1c = Sx + Sy
    best_J = _cost3_u(ax, bx, ay, by, ulo, C1, S1, prm)
    best_u = ulo
    J = _cost3_u(ax, bx, ay, by, uhi, C1, S1, prm)
    if J < best_J:
        best_J = J
        best_u = uhi
    mx = _case_mask(ax, bx, C1, S1, prm[W2X], prm[W2V], prm[XD], prm[VD], lo, hi, ulo, uhi,
                    Tc)
    my = _case_mask(ay, by, C1, S1, prm[W2YX], prm[W2YV], prm[YL], prm[VYL], prm[LYMIN],
                    prm[LYMAX], ulo, uhi, Tc)
    # the relaxations: one plane's foothold (or both) unbounded, its next-step
    # error then k (xdot_1 - v*)^2
    Dx = prm[W2X] * C1 * C1 + prm[W2V] * S1 * S1 / (Tc * Tc)
    kx = prm[W2X] * prm[W2V] / Dx
    vxs = C1 * prm[VD] - S1 * prm[XD] / Tc
    Dy = prm[W2YX] * C1 * C1 + prm[W2YV] * S1 * S1 / (Tc * Tc)
    ky = prm[W2YX] * prm[W2YV] / Dy
    vys = C1 * prm[VYL] - S1 * prm[YL] / Tc
    # their minimisers so far, among the candidates of their case pairs
    xr_J = np.inf
    xr_u = ulo
    yr_J = np.inf
    yr_u = ulo
    fr_J = np.inf
    fr_u = ulo
    for e in range(2):  # the interval's ends are candidates of every problem
        u = ulo if e == 0 else uhi
        Jx, Jy, Jf = _relaxed3_u(ax, bx, ay, by, u, C1, S1, kx, vxs, ky, vys, prm)
        if Jx < xr_J:
            xr_J = Jx
            xr_u = u
        if Jy < yr_J:
            yr_J = Jy
            yr_u = u
        if Jf < fr_J:
            fr_J = Jf
            fr_u = u
    done = False
    # case pairs: first those with p_x free (the sagittal relaxation), then p_y
    # free (the lateral one), then the rest
    for k in range(9):
        cx = _CX[k]
        cy = _CY[k]
        if done:
            break
        if (mx >> cx) & 1 and (my >> cy) & 1:
            a2 = _case_coeffs(ax, bx, cx, C1, S1, prm[W2X], prm[W2V], prm[XD], prm[VD], lo, hi,
                              Tc)
            b2 = _case_coeffs(ay, by, cy, C1, S1, prm[W2YX], prm[W2YV], prm[YL], prm[VYL],
                              prm[LYMIN], prm[LYMAX], Tc)
            n, ua, ub = _quartic_minima(P1 + a2[0] + b2[0], Q1 + a2[1] + b2[1],
                                        R1 + a2[2] + b2[2], S1c + a2[3] + b2[3], ulo, uhi)
            for i in range(n):
                u = ua if i == 0 else ub
                J = _cost3_u(ax, bx, ay, by, u, C1, S1, prm)
                if J < best_J:
                    best_J = J
                    best_u = u
                if cx == 0 or cy == 0:
                    Jx, Jy, Jf = _relaxed3_u(ax, bx, ay, by, u, C1, S1, kx, vxs, ky, vys, prm)
                    if cx == 0 and Jx < xr_J:
                        xr_J = Jx
                        xr_u = u
                    if cy == 0 and Jy < yr_J:
                        yr_J = Jy
                        yr_u = u
                    if k == 0 and Jf < fr_J:
                        fr_J = Jf
                        fr_u = u
        # after the last pair of a relaxation: if its minimiser has the relaxed
        # foothold(s) within the bounds, it is feasible, hence optimal
        if k == 0 and mx & 1 and my & 1:
            v1 = (ax * fr_u - bx / fr_u) / Tc
            w1 = (ay * fr_u - by / fr_u) / Tc
            px = p_ls_to(v1, C1, S1, prm[W2X], prm[W2V], prm[XD], prm[VD], Tc)
            py = p_ls_to(w1, C1, S1, prm[W2YX], prm[W2YV], prm[YL], prm[VYL], Tc)
            if lo <= px <= hi and prm[LYMIN] <= py <= prm[LYMAX]:
                best_u = fr_u
                best_J = _cost3_u(ax, bx, ay, by, fr_u, C1, S1, prm)
                done = True
        if k == 2 and mx & 1 and not done:
            v1 = (ax * xr_u - bx / xr_u) / Tc
            if lo <= p_ls_to(v1, C1, S1, prm[W2X], prm[W2V], prm[XD], prm[VD], Tc) <= hi:
                best_u = xr_u
                best_J = _cost3_u(ax, bx, ay, by, xr_u, C1, S1, prm)
                done = True
        if k == 4 and my & 1 and not done:
            w1 = (ay * yr_u - by / yr_u) / Tc
            py = p_ls_to(w1, C1, S1, prm[W2YX], prm[W2YV], prm[YL], prm[VYL], Tc)
            if prm[LYMIN] <= py <= prm[LYMAX]:
                best_u = yr_u
                best_J = _cost3_u(ax, bx, ay, by, yr_u, C1, S1, prm)
                done = True
    v1 = (ax * best_u - bx / best_u) / Tc
    w1 = (ay * best_u - by / best_u) / Tc
    px, py = footholds_3d(v1, w1, C1, S1, prm, False)
    x2, v2 = propagate(-px, v1, C1, S1, Tc)
    y2, w2 = propagate(-py, w1, C1, S1, Tc)
    dH = (2.0 * prm[W2X] * (x2 - prm[XD]) * v2 + 2.0 * prm[W2V] * (v2 - prm[VD]) * x2 / (Tc * Tc)
          + 2.0 * prm[W2YX] * (y2 - prm[YL]) * w2
          + 2.0 * prm[W2YV] * (w2 - prm[VYL]) * y2 / (Tc * Tc))
    return best_J, _T0_of(best_u, ulo, uhi, lo0, T_max, Tc), dH


@njit(cache=CACHE)
def inner_any(st: np.ndarray, T1: float, lo0: float, ulo: float, uhi: float,
              prm: np.ndarray) -> tuple[float, float, float]:
    """The inner solve of a state ``(x, xdot)`` (2-D) or ``(x, xdot, y, ydot)``;
    a row with a friction cone (a finite ``prm[CONE]``) solves inside it
    (:func:`lutgen.solvers._cone.cone_inner_any`)."""
    if prm[CONE] < np.inf:
        return cone_inner_any(st, T1, lo0, ulo, uhi, prm)
    if st.shape[0] == 2:
        return _inner(st[0], st[1], T1, lo0, ulo, uhi, prm)
    return _inner3d(st, T1, lo0, ulo, uhi, prm)


@njit(cache=CACHE)
def inner_T0_any(st: np.ndarray, T1: float, lo0: float,
                 prm: np.ndarray) -> tuple[float, float, float]:
    """:func:`inner_any` with ``u``'s bounds computed here."""
    return inner_any(st, T1, lo0, math.exp(lo0 / prm[TC]), math.exp(prm[TMAX] / prm[TC]), prm)


@njit(cache=CACHE, inline="always")
def _stage1_cost_3d(st: np.ndarray, T0: float, prm: np.ndarray) -> float:
    Tc = prm[TC]
    C0 = math.cosh(T0 / Tc)
    S0 = math.sinh(T0 / Tc)
    x1, v1 = propagate(st[0], st[1], C0, S0, Tc)
    y1, w1 = propagate(st[2], st[3], C0, S0, Tc)
    return first_step_cost_3d(x1, v1, y1, w1, prm)


@njit(cache=CACHE)
def stage1_T0_3d(st: np.ndarray, lo0: float, prm: np.ndarray) -> float:
    """Exact minimiser over T_s0 of both planes' first-step error
    |x_1 - x_d|^2_W1 + |y_1 - y_R|^2_W1y (the 3-D sequential stage 1)."""
    Tc = prm[TC]
    T_max = prm[TMAX]
    Px, Qx, Rx, Sx = coeffs_to(0.5 * (st[0] + Tc * st[1]), 0.5 * (st[0] - Tc * st[1]),
                               prm[W1X], prm[W1V], prm[XD], prm[VD], Tc)
    Py, Qy, Ry, Sy = coeffs_to(0.5 * (st[2] + Tc * st[3]), 0.5 * (st[2] - Tc * st[3]),
                               prm[W1YX], prm[W1YV], prm[YR], prm[VYR], Tc)
    n, ua, ub = _quartic_minima(Px + Py, Qx + Qy, Rx + Ry, Sx + Sy, math.exp(lo0 / Tc),
                                math.exp(T_max / Tc))
    best_T0 = lo0
    best = _stage1_cost_3d(st, lo0, prm)
    f = _stage1_cost_3d(st, T_max, prm)
    if f < best:
        best = f
        best_T0 = T_max
    for i in range(n):
        T0 = min(max(Tc * math.log(ua if i == 0 else ub), lo0), T_max)
        f = _stage1_cost_3d(st, T0, prm)
        if f < best:
            best = f
            best_T0 = T0
    return best_T0
