r"""Compiled kernels of the holistic and sequential solvers.

Pure numerics: no I/O. Every kernel takes the packed parameter vector of
:meth:`lutgen.LipParams.as_array`.

Why the holistic solve is global
--------------------------------
With the durations fixed, the objective is a convex quadratic in ``p``, so
the clipped least-squares foothold is the exact minimiser and ``p`` can be
eliminated. With ``T_s1`` fixed as well as the foothold case (``p`` free,
``p = L_max``, ``p = -L_max``), every residual is of the form
``alpha * u + beta / u + gamma`` in ``u = exp(T_s0 / T_c)`` (eq. X1), so the
objective is ``P u^2 + Q u^-2 + R u + S u^-1 + K`` and its stationary points
are the positive roots of the quartic ``2P u^4 + R u^3 - S u - 2Q``. Those
roots are isolated exactly: the quartic's second derivative has the closed
form root ``-R / 4P``, which splits the interval into pieces where the cubic
derivative is monotone, whose roots split it into pieces where the quartic
is monotone. Every local minimiser of the inner problem in ``(T_s0, p)`` is
among the candidates of the three cases, so the minimum over the candidates
(each evaluated with the exact clipped foothold) is the exact inner minimum
``H(T_s1)``; when the ``p``-free relaxation's minimiser already has a
feasible foothold, it is that minimum and the bound cases are skipped. What
is left is a one-dimensional search over ``T_s1``: a grid of ``H`` and its
envelope derivative, and false-position (or Brent) refinement of the
intervals that can hold a minimum (:func:`search_T1_holistic`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Indices into the packed parameter vector (LipParams.as_array).
TC, XD, VD, TMIN, TMAX, LMAX, W1X, W1V, W2X, W2V, QX, QV, TSD = range(13)

# Outer T_s1 grid of the holistic solve: an 801-point grid finds no better
# optimum on 60,000 random states (benchmarks/validate_global.py).
N_T1_GRID = 29
# Candidate intervals refined per solve, best first.
N_REFINE = 3
# T_s1 grid of the sequential stage 2 (a cheap objective; Brent refines).
N_SEQ_GRID = 57
_XTOL = 1e-11
# A change of the inner optimum T_s0 between neighbouring T_s1 grid points
# larger than this [s] is taken as a jump between basins.
_JUMP = 0.05

_CACHE = True


@njit(cache=_CACHE, inline="always")
def _poly(c4: float, c3: float, c2: float, c1: float, c0: float, u: float) -> float:
    return (((c4 * u + c3) * u + c2) * u + c1) * u + c0


@njit(cache=_CACHE)
def _root_monotone(
    c4: float, c3: float, c2: float, c1: float, c0: float, lo: float, hi: float,
    flo: float, fhi: float,
) -> float:
    """Root of a polynomial that is monotone on [lo, hi] and changes sign there.

    Newton steps safeguarded by bisection, started from the secant point.
    """
    sign = -1.0 if flo > 0.0 else 1.0
    a = lo
    b = hi
    fa = sign * flo
    fb = sign * fhi
    u = a - fa * (b - a) / (fb - fa)
    if not a < u < b:
        u = 0.5 * (a + b)
    d4 = 4.0 * c4
    d3 = 3.0 * c3
    d2 = 2.0 * c2
    for _ in range(100):
        f = sign * _poly(c4, c3, c2, c1, c0, u)
        if f < 0.0:
            a = u
        elif f > 0.0:
            b = u
        else:
            return u
        df = sign * (((d4 * u + d3) * u + d2) * u + c1)
        un = u - f / df if df != 0.0 else 0.5 * (a + b)
        if not a < un < b:
            un = 0.5 * (a + b)
        if abs(un - u) <= 1e-13 * un:
            return un
        u = un
    return u


@njit(cache=_CACHE)
def _quartic_minima(
    P: float, Q: float, R: float, S: float, ulo: float, uhi: float
) -> tuple[int, float, float]:
    """Interior local minimisers of ``P u^2 + Q/u^2 + R u + S/u`` on (ulo, uhi).

    Returns ``(count, u_a, u_b)``; there are at most two.
    """
    if not uhi > ulo:
        return 0, 0.0, 0.0
    # f = u^3 dJ/du = 2P u^4 + R u^3 - S u - 2Q ; f' = 8P u^3 + 3R u^2 - S ;
    # f'' = 24P u^2 + 6R u vanishes at u = -R / (4P): f' is monotone on either side.
    uc = uhi
    if P > 0.0:
        uc = -R / (4.0 * P)
        if not ulo < uc < uhi:
            uc = uhi
    # Roots of f' (at most one on each monotone piece) split [ulo, uhi] into
    # pieces on which f is monotone.
    b1 = uhi
    b2 = uhi
    ga = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo)
    gc = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc)
    if (ga < 0.0 < gc) or (gc < 0.0 < ga):
        b1 = _root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo, uc, ga, gc)
    if uc < uhi:
        gb = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uhi)
        if (gc < 0.0 < gb) or (gb < 0.0 < gc):
            r = _root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc, uhi, gc, gb)
            if b1 < uhi:
                b2 = r
            else:
                b1 = r
    k = 0
    ua = 0.0
    ub = 0.0
    lo = ulo
    flo = _poly(2.0 * P, R, 0.0, -S, -2.0 * Q, lo)
    for j in range(3):
        hi = b1 if j == 0 else (b2 if j == 1 else uhi)
        if hi <= lo:
            continue
        fhi = _poly(2.0 * P, R, 0.0, -S, -2.0 * Q, hi)
        if flo < 0.0 < fhi:
            r = _root_monotone(2.0 * P, R, 0.0, -S, -2.0 * Q, lo, hi, flo, fhi)
            if k == 0:
                ua = r
            else:
                ub = r
            k += 1
        lo = hi
        flo = fhi
        if lo >= uhi:
            break
    return k, ua, ub


@njit(cache=_CACHE, inline="always")
def propagate(x: float, v: float, C: float, S: float, Tc: float) -> tuple[float, float]:
    """LIP state after a step with ``C = cosh(T/T_c)``, ``S = sinh(T/T_c)``
    (paper eq. X1): ``(C x + T_c S v, S x / T_c + C v)``. The next step
    starts from ``(-p, v_1)``, so ``propagate(-p, v_1, C_1, S_1, T_c)`` is
    eq. X2."""
    return C * x + Tc * S * v, S * x / Tc + C * v


@njit(cache=_CACHE, inline="always")
def _end_cost(x1: float, v1: float, x2: float, v2: float, prm: np.ndarray) -> float:
    """|x_1 - x_d|^2_W1 + |x_2 - x_d|^2_W2 from the two end-of-step states."""
    return (
        prm[W1X] * (x1 - prm[XD]) ** 2
        + prm[W1V] * (v1 - prm[VD]) ** 2
        + prm[W2X] * (x2 - prm[XD]) ** 2
        + prm[W2V] * (v2 - prm[VD]) ** 2
    )


@njit(cache=_CACHE)
def end_states(x: float, xd: float, T0: float, T1: float, p: float,
               prm: np.ndarray) -> tuple[float, float, float, float]:
    """``(x_1, xdot_1, x_2, xdot_2)``: the ends of the current and next step."""
    Tc = prm[TC]
    x1, v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)
    x2, v2 = propagate(-p, v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), Tc)
    return x1, v1, x2, v2


@njit(cache=_CACHE)
def plan_cost(x: float, xd: float, T0: float, T1: float, p: float, prm: np.ndarray) -> float:
    """Holistic objective |x_1 - x_d|^2_W1 + |x_2 - x_d|^2_W2 of a plan."""
    x1, v1, x2, v2 = end_states(x, xd, T0, T1, p, prm)
    return _end_cost(x1, v1, x2, v2, prm)


@njit(cache=_CACHE)
def plan_cost_batch_kernel(states: np.ndarray, T0: np.ndarray, T1: np.ndarray, p: np.ndarray,
                           prms: np.ndarray, out: np.ndarray) -> None:
    """:func:`plan_cost` of every row; ``prms`` has one parameter row for all
    (shape ``(1, 13)``) or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        out[i] = plan_cost(states[i, 0], states[i, 1], T0[i], T1[i], p[i],
                           prms[0] if one else prms[i])


@njit(cache=_CACHE, inline="always")
def _p_ls(v1: float, C1: float, S1: float, wx: float, wv: float, prm: np.ndarray) -> float:
    """Weighted least-squares foothold (paper eq. p_ls), unclipped: the ``p``
    minimising ``wx (x_2 - x_d)^2 + wv (xdot_2 - v_d)^2``."""
    Tc = prm[TC]
    e0 = Tc * S1 * v1 - prm[XD]
    e1 = C1 * v1 - prm[VD]
    D = wx * C1 * C1 + wv * S1 * S1 / (Tc * Tc)
    return (wx * C1 * e0 + wv * (S1 / Tc) * e1) / D


@njit(cache=_CACHE, inline="always")
def _foothold(v1: float, C1: float, S1: float, wx: float, wv: float, prm: np.ndarray) -> float:
    """:func:`_p_ls` clipped to |p| <= L_max: the exact constrained optimum."""
    p = _p_ls(v1, C1, S1, wx, wv, prm)
    L = prm[LMAX]
    if p > L:
        return L
    if p < -L:
        return -L
    return p


@njit(cache=_CACHE)
def _eval_T(x: float, xd: float, T0: float, T1: float, prm: np.ndarray) -> tuple[float, float]:
    """Objective and exact optimal foothold for fixed durations."""
    Tc = prm[TC]
    v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)[1]
    p = _foothold(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm[W2X], prm[W2V], prm)
    return plan_cost(x, xd, T0, T1, p, prm), p


@njit(cache=_CACHE, inline="always")
def _cost_u(a: float, b: float, u: float, C1: float, S1: float, prm: np.ndarray) -> float:
    """Objective at u = exp(T_s0/T_c), for fixed T_s1, with the exact foothold."""
    Tc = prm[TC]
    x1 = a * u + b / u
    v1 = (a * u - b / u) / Tc
    p = _foothold(v1, C1, S1, prm[W2X], prm[W2V], prm)
    x2, v2 = propagate(-p, v1, C1, S1, Tc)
    return _end_cost(x1, v1, x2, v2, prm)


@njit(cache=_CACHE, inline="always")
def _relaxed_u(a: float, b: float, u: float, k: float, vstar: float, prm: np.ndarray) -> float:
    """Objective with an unbounded foothold, at u = exp(T_s0/T_c)."""
    Tc = prm[TC]
    x1 = a * u + b / u
    v1 = (a * u - b / u) / Tc
    return (prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2
            + k * (v1 - vstar) ** 2)


@njit(cache=_CACHE, inline="always")
def _stage1_coeffs(a: float, b: float, prm: np.ndarray) -> tuple[float, float, float, float]:
    """``(P, Q, R, S)`` of ``|x_1 - x_d|^2_W1 = P u^2 + Q/u^2 + R u + S/u + K``
    with ``x_1 = a u + b/u``, ``xdot_1 = (a u - b/u)/T_c``, ``u = exp(T_s0/T_c)``."""
    Tc = prm[TC]
    aa = a / Tc
    bb = -b / Tc
    w1x = prm[W1X]
    w1v = prm[W1V]
    P = w1x * a * a + w1v * aa * aa
    Q = w1x * b * b + w1v * bb * bb
    R = 2.0 * (w1x * a * (-prm[XD]) + w1v * aa * (-prm[VD]))
    S = 2.0 * (w1x * b * (-prm[XD]) + w1v * bb * (-prm[VD]))
    return P, Q, R, S


@njit(cache=_CACHE)
def inner_T0(x: float, xd: float, T1: float, lo0: float,
             prm: np.ndarray) -> tuple[float, float, float]:
    """Exact ``min over (T_s0, p)`` of the objective for a fixed ``T_s1``.

    Returns ``(H, T_s0, dH/dT_s1)``. By the envelope theorem the derivative
    is the partial derivative of the objective in ``T_s1`` at the inner
    optimum: ``2 W2x (x2 - x_d) xdot2 + 2 W2v (xdot2 - v_d) x2 / T_c^2``.
    """
    return _inner(x, xd, T1, lo0, math.exp(lo0 / prm[TC]), math.exp(prm[TMAX] / prm[TC]), prm)


@njit(cache=_CACHE)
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
    L = prm[LMAX]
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
    if abs(_p_ls((a * r_u - b / r_u) / Tc, C1, S1, w2x, w2v, prm)) <= L:
        best_u = r_u
        best_J = _cost_u(a, b, r_u, C1, S1, prm)
    else:
        best_J = _cost_u(a, b, ulo, C1, S1, prm)
        best_u = ulo
        J = _cost_u(a, b, uhi, C1, S1, prm)
        if J < best_J:
            best_J = J
            best_u = uhi
        # candidates: the relaxed minima (now with clipped feet), then p = +-L
        for case in range(3):
            if case > 0:
                p = L if case == 1 else -L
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
    if best_u == ulo:
        return best_J, lo0, dH
    if best_u == uhi:
        return best_J, T_max, dH
    return best_J, min(max(Tc * math.log(best_u), lo0), T_max), dH


@njit(cache=_CACHE)
def _brent_H(x: float, xd: float, lo0: float, prm: np.ndarray, a: float, b: float,
             mode: int, v1: float) -> tuple[float, float]:
    """Bounded Brent minimisation of H(T_s1) (mode 0) or the sequential
    stage-2 cost (mode 1) on [a, b]; returns (T_s1, value)."""
    golden = 0.3819660112501051
    xm = a + golden * (b - a)
    w = xm
    v = xm
    fx = _objective_T1(x, xd, lo0, prm, xm, mode, v1)
    fw = fx
    fv = fx
    d = 0.0
    e = 0.0
    for _ in range(200):
        mid = 0.5 * (a + b)
        tol1 = _XTOL + 1e-10 * abs(xm)
        tol2 = 2.0 * tol1
        if abs(xm - mid) <= tol2 - 0.5 * (b - a):
            break
        use_golden = True
        if abs(e) > tol1:
            r = (xm - w) * (fx - fv)
            q = (xm - v) * (fx - fw)
            pp = (xm - v) * q - (xm - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                pp = -pp
            q = abs(q)
            etemp = e
            e = d
            if abs(pp) < abs(0.5 * q * etemp) and pp > q * (a - xm) and pp < q * (b - xm):
                d = pp / q
                u = xm + d
                if u - a < tol2 or b - u < tol2:
                    d = tol1 if mid >= xm else -tol1
                use_golden = False
        if use_golden:
            e = (a - xm) if xm >= mid else (b - xm)
            d = golden * e
        if abs(d) >= tol1:
            u = xm + d
        else:
            u = xm + (tol1 if d > 0 else -tol1)
        fu = _objective_T1(x, xd, lo0, prm, u, mode, v1)
        if fu <= fx:
            if u >= xm:
                a = xm
            else:
                b = xm
            v = w
            fv = fw
            w = xm
            fw = fx
            xm = u
            fx = fu
        else:
            if u < xm:
                a = u
            else:
                b = u
            if fu <= fw or w == xm:
                v = w
                fv = fw
                w = u
                fw = fu
            elif fu <= fv or v == xm or v == w:
                v = u
                fv = fu
    return xm, fx


@njit(cache=_CACHE)
def _seq_stage2(v1: float, T1: float, prm: np.ndarray) -> tuple[float, float]:
    """Stage-2 cost |x_2 - x_d|^2_W2 with the Q-weighted clipped foothold."""
    Tc = prm[TC]
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    p = _foothold(v1, C1, S1, prm[QX], prm[QV], prm)
    x2, v2 = propagate(-p, v1, C1, S1, Tc)
    return prm[W2X] * (x2 - prm[XD]) ** 2 + prm[W2V] * (v2 - prm[VD]) ** 2, p


@njit(cache=_CACHE)
def _objective_T1(x: float, xd: float, lo0: float, prm: np.ndarray, T1: float,
                  mode: int, v1: float) -> float:
    if mode == 0:
        return inner_T0(x, xd, T1, lo0, prm)[0]
    return _seq_stage2(v1, T1, prm)[0]


@njit(cache=_CACHE)
def _search_T1_stage2(v1: float, prm: np.ndarray, n_grid: int) -> float:
    """The sequential stage 2 over T_s1 in [T_min, T_max] from ``xdot_1 = v1``:
    a grid, then Brent on the best grid minima; returns the best T_s1 found
    (the holistic search has its own, derivative-based one).

    Stage 2 is unimodal per the paper; ``tests/test_solvers.py`` checks the
    result against a dense 4001-point grid."""
    T_min = prm[TMIN]
    T_max = prm[TMAX]
    if not T_max > T_min:
        return T_min
    grid = np.empty(n_grid)
    vals = np.empty(n_grid)
    for i in range(n_grid):
        grid[i] = T_min + (T_max - T_min) * i / (n_grid - 1)
        vals[i] = _seq_stage2(v1, grid[i], prm)[0]
    # local minima of the grid sequence, best first
    cand = np.empty(n_grid, dtype=np.int64)
    nc = 0
    for i in range(n_grid):
        left = vals[i - 1] if i > 0 else np.inf
        right = vals[i + 1] if i < n_grid - 1 else np.inf
        if vals[i] <= left and vals[i] <= right:
            cand[nc] = i
            nc += 1
    order = np.argsort(vals[cand[:nc]])
    best_T1 = grid[cand[order[0]]]
    best_f = vals[cand[order[0]]]
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        a = grid[max(i - 1, 0)]
        b = grid[min(i + 1, n_grid - 1)]
        T1, f = _brent_H(0.0, 0.0, 0.0, prm, a, b, 1, v1)
        if f < best_f:
            best_f = f
            best_T1 = T1
    return best_T1


@njit(cache=_CACHE)
def _falsi_dH(x: float, xd: float, lo0: float, prm: np.ndarray, a: float, b: float,
              ga: float, gb: float) -> tuple[float, float]:
    """Root of dH/dT_s1 on [a, b] where it goes from negative to positive
    (Illinois false position); returns (T_s1, H)."""
    side = 0
    t = a
    H = np.inf
    for _ in range(60):
        t = (a * gb - b * ga) / (gb - ga)
        if not a < t < b:
            t = 0.5 * (a + b)
        H, _, g = inner_T0(x, xd, t, lo0, prm)
        if g < 0.0:
            a, ga = t, g
            if side == -1:
                gb *= 0.5
            side = -1
        elif g > 0.0:
            b, gb = t, g
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            break
        if b - a <= _XTOL:
            break
    return t, H


@njit(cache=_CACHE)
def _hermite_has_min(H0: float, H1: float, g0: float, g1: float, h: float) -> bool:
    """Whether the cubic Hermite interpolant of (H, H') on an interval of
    length h has a local minimum strictly inside it."""
    m0 = g0 * h
    m1 = g1 * h
    A = 6.0 * H0 + 3.0 * m0 - 6.0 * H1 + 3.0 * m1
    B = -6.0 * H0 - 4.0 * m0 + 6.0 * H1 - 2.0 * m1
    C = m0
    if A == 0.0:
        return B > 0.0 and 0.0 < -C / B < 1.0
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    for t in ((-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)):
        if 0.0 < t < 1.0 and 2.0 * A * t + B > 0.0:
            return True
    return False


@njit(cache=_CACHE)
def search_T1_holistic(x: float, xd: float, lo0: float, prm: np.ndarray, n_grid: int) -> float:
    """Global search of H(T_s1) = min over (T_s0, p) on [T_min, T_max].

    H is evaluated with its exact derivative on a grid; every grid interval
    where dH/dT_s1 turns from negative to positive holds a local minimum and
    is refined by false position (H's kinks, where the inner optimum jumps,
    only ever turn the derivative down, so they cannot hide a minimum
    there). A grid minimum without such a sign change falls back to Brent.
    """
    T_min = prm[TMIN]
    T_max = prm[TMAX]
    if not T_max > T_min:
        return T_min
    ulo = math.exp(lo0 / prm[TC])
    uhi = math.exp(T_max / prm[TC])
    grid = np.empty(n_grid)
    H = np.empty(n_grid)
    dH = np.empty(n_grid)
    T0 = np.empty(n_grid)
    for i in range(n_grid):
        grid[i] = T_min + (T_max - T_min) * i / (n_grid - 1)
        H[i], T0[i], dH[i] = _inner(x, xd, grid[i], lo0, ulo, uhi, prm)
    ib = np.argmin(H)
    best_T1 = grid[ib]
    best_H = H[ib]
    # candidate intervals, best first
    cand = np.empty(n_grid, dtype=np.int64)
    key = np.empty(n_grid)
    nc = 0
    for i in range(n_grid - 1):
        # A smooth minimum (derivative sign change), or a descent into an
        # interval where the inner optimum jumps: a kink can hide a minimum
        # just before it.
        # A cubic Hermite fit with an interior minimum flags two stationary
        # points closer than the grid spacing.
        if (dH[i] < 0.0 and (
            dH[i + 1] > 0.0 or H[i] <= H[i + 1] or abs(T0[i + 1] - T0[i]) > _JUMP
        )) or _hermite_has_min(H[i], H[i + 1], dH[i], dH[i + 1], grid[i + 1] - grid[i]):
            cand[nc] = i
            key[nc] = min(H[i], H[i + 1])
            nc += 1
    order = np.argsort(key[:nc])
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        if dH[i] < 0.0 < dH[i + 1]:
            T1, f = _falsi_dH(x, xd, lo0, prm, grid[i], grid[i + 1], dH[i], dH[i + 1])
        else:
            T1, f = _brent_H(x, xd, lo0, prm, grid[i], grid[i + 1], 0, 0.0)
        if f < best_H:
            best_H = f
            best_T1 = T1
    return best_T1


@njit(cache=_CACHE)
def solve_holistic_kernel(x: float, xd: float, lo0: float, prm: np.ndarray,
                          out: np.ndarray) -> None:
    """Global holistic plan; writes (T_s0, T_s1, p, cost) to out[0:4]."""
    T1 = search_T1_holistic(x, xd, lo0, prm, N_T1_GRID)
    T0 = inner_T0(x, xd, T1, lo0, prm)[1]
    J, p = _eval_T(x, xd, T0, T1, prm)
    out[0] = T0
    out[1] = T1
    out[2] = p
    out[3] = J


@njit(cache=_CACHE)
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


@njit(cache=_CACHE)
def _stage1_cost(x: float, xd: float, T0: float, prm: np.ndarray) -> float:
    Tc = prm[TC]
    x1, v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)
    return prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2


@njit(cache=_CACHE)
def solve_sequential_kernel(x: float, xd: float, lo0: float, prm: np.ndarray,
                            out: np.ndarray) -> None:
    """Sequential plan (paper Alg. 1); writes (T_s0, T_s1, p, cost) to out[0:4]."""
    Tc = prm[TC]
    T0 = stage1_T0(x, xd, lo0, prm)
    v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)[1]
    T1 = _search_T1_stage2(v1, prm, N_SEQ_GRID)
    _, p = _seq_stage2(v1, T1, prm)
    out[0] = T0
    out[1] = T1
    out[2] = p
    out[3] = plan_cost(x, xd, T0, T1, p, prm)


@njit(cache=_CACHE)
def solve_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                       holistic: bool, out: np.ndarray) -> None:
    """Solve every row of ``states``; ``out`` has shape (n, 4); ``prms`` has
    one parameter row for all (shape ``(1, 13)``) or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        if holistic:
            solve_holistic_kernel(states[i, 0], states[i, 1], lo0[i], prm, out[i])
        else:
            solve_sequential_kernel(states[i, 0], states[i, 1], lo0[i], prm, out[i])
