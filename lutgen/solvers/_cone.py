r"""The friction cone: the CoM kept within ``m = mu z_c`` of the stance foot
over the rest of the current step and the whole next one (docs/solvers.md,
"The friction cone"), in the sagittal plane and, in 3-D, in the lateral one
too (the pyramid ``|x| <= m``, ``|y| <= m``).

Pure numerics: no I/O. Only a parameter row with a finite cone radius
(``prm[CONE]``) reaches these kernels; every other row keeps the solves
without one, bit for bit. A state is ``(x, xdot)`` or ``(x, xdot, y,
ydot)``: one plane or two, with one timing; each plane's inequalities are
its own, so every function here loops over the planes.

Why four inequalities per plane hold the whole plan
---------------------------------------------------
Over a step the CoM relative to its stance foot is ``x(t) = A e^(t/T_c) + B
e^(-t/T_c)`` with ``x'' = x / T_c^2``: convex where it is positive, concave
where negative, and it changes sign at most once. So ``|x|`` on ``[0, T]`` is
largest at an end, and the cone over the plan is ``|x_0| <= m`` (the state:
nothing to choose), ``|x_1| <= m`` (the end of this step), ``|p| <= m`` (the
next step starts with the CoM at ``-p`` from the new foot) and ``|x_2| <= m``.

With the durations fixed a plane's foothold is a convex quadratic over the
interval

    max(p_lo, -m, (T_c S_1 xdot_1 - m) / C_1) <= p <= min(p_hi, m, (T_c S_1 xdot_1 + m) / C_1),

which is not empty exactly when ``max(p_lo, -m) <= min(p_hi, m)`` and
``v_lo(T_s1) <= xdot_1 <= v_hi(T_s1)``, ``v_hi = (C_1 min(p_hi, m) + m) /
(T_c S_1)``, ``v_lo = (C_1 max(p_lo, -m) - m) / (T_c S_1)``. That window
narrows as ``T_s1`` grows, so the next steps that can be taken are ``T_s1``
in ``[T_min, T_hi]``, and a first step can be followed by one at all exactly
when its end velocities are in the windows of ``T_min``. In ``u = exp(T_s0
/ T_c)`` every inequality is a quadratic one (``x_1 = a u + b / u``,
``xdot_1 = (a u - b / u) / T_c``), so the ``T_s0`` that keep a plan inside
the cone are a few intervals with closed-form ends.

At a cone bound ``p = (T_c S_1 xdot_1 + s m) / C_1`` the next step ends at
``x_2 = -s m`` with ``xdot_2 = xdot_1 / C_1 - s S_1 m / (T_c C_1)``: still
``alpha u + beta / u + gamma``, so each bound is one more foothold case with
its quartic (five per plane: free, the two fixed bounds, the two cone
bounds; 25 pairs in 3-D). The cost in ``u`` is continuously differentiable
where a foothold leaves or meets a bound (the bound's multiplier is 0 there)
and has a kink where a plane's binding bound changes from a fixed one to a
cone one; those ``u`` are roots of a quadratic too. The least cost over the
ends of the intervals, the stationary points of the case pairs and the
kinks is the exact minimum over ``(T_s0, p)`` for a fixed ``T_s1``.

A state from which no plan stays inside gets the plan of the least radius
``r > m`` that has one (bisection on the same test): the least-violating
plan, its cone excess reported with it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._lip import (
    CACHE,
    CONE,
    LMAX,
    LYMAX,
    LYMIN,
    PLO,
    QV,
    QX,
    QYV,
    QYX,
    TC,
    TMAX,
    TMIN,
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
    _T0_of,
    clip,
    coeffs_to,
    p_ls_to,
    propagate,
)
from ._roots import _quartic_minima

#: Why a plan's cone excess is what it is (the ``reason`` column of the cone
#: solves): inside the cone; the state itself is outside (``|x_0| > m``); no
#: plan stays inside, so the least-violating one.
CONE_INSIDE, CONE_STATE, CONE_NO_PLAN = 0, 1, 2
_MAX_INTERVALS = 10
# [m]: an excess this small is the rounding of the ends recomputed from T_s0
# and T_s1 (about 1e-15 m on a plan at the cone's edge), reported as 0
_ROUNDING = 1e-12


@njit(cache=CACHE, inline="always")
def _plane(prm: np.ndarray, k: int) -> tuple[float, float, float, float, float, float, float,
                                             float, float, float, float, float]:
    """Plane ``k``'s ``(p_lo, p_hi, W1x, W1v, W2x, W2v, Qx, Qv, t1x, t1v,
    t2x, t2v)``: the foothold's box, the weights and the targets of the ends
    of the current step (``t1``) and of the next (``t2``)."""
    if k == 0:
        return (prm[PLO], prm[LMAX], prm[W1X], prm[W1V], prm[W2X], prm[W2V], prm[QX], prm[QV],
                prm[XD], prm[VD], prm[XD], prm[VD])
    return (prm[LYMIN], prm[LYMAX], prm[W1YX], prm[W1YV], prm[W2YX], prm[W2YV], prm[QYX],
            prm[QYV], prm[YR], prm[VYR], prm[YL], prm[VYL])


@njit(cache=CACHE, inline="always")
def _quad_roots(A: float, B: float, C: float, lo: float, hi: float, out: np.ndarray,
                n: int) -> int:
    """The roots of ``A u^2 + B u + C`` strictly inside (lo, hi), appended to
    ``out[n:]``; returns the new count."""
    if A == 0.0:
        if B != 0.0:
            r = -C / B
            if lo < r < hi:
                out[n] = r
                n += 1
        return n
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return n
    q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
    r1 = q / A
    r2 = C / q if q != 0.0 else r1
    if lo < r1 < hi:
        out[n] = r1
        n += 1
    if r2 != r1 and lo < r2 < hi:
        out[n] = r2
        n += 1
    return n


@njit(cache=CACHE, inline="always")
def _window(C1: float, S1: float, m: float, lo: float, hi: float,
            Tc: float) -> tuple[float, float]:
    """``(v_lo, v_hi)``: the end velocities from which a next step of ``C1 =
    cosh(T_s1 / T_c)``, ``S1 = sinh(T_s1 / T_c)`` can stay inside the cone
    with its foothold in ``[lo, hi]``; ``(inf, -inf)`` when none can."""
    lo = max(lo, -m)
    hi = min(hi, m)
    if lo > hi:
        return np.inf, -np.inf
    TS = Tc * S1
    return (C1 * lo - m) / TS, (C1 * hi + m) / TS


@njit(cache=CACHE)
def _windows(C1: float, S1: float, m: float, prm: np.ndarray, planes: int,
             out: np.ndarray) -> None:
    """Every plane's :func:`_window`, as ``out[k] = (v_lo, v_hi)``."""
    for k in range(planes):
        pl = _plane(prm, k)
        out[k, 0], out[k, 1] = _window(C1, S1, m, pl[0], pl[1], prm[TC])


@njit(cache=CACHE)
def _inside(ab: np.ndarray, u: float, m: float, win: np.ndarray, Tc: float) -> bool:
    """Whether ``T_s0 = T_c log u`` ends inside the cone in every plane with
    its end velocity in that plane's window."""
    for k in range(ab.shape[0]):
        x1 = ab[k, 0] * u + ab[k, 1] / u
        v1 = (ab[k, 0] * u - ab[k, 1] / u) / Tc
        if not (abs(x1) <= m and win[k, 0] <= v1 <= win[k, 1]):
            return False
    return True


@njit(cache=CACHE)
def cone_intervals(ab: np.ndarray, m: float, win: np.ndarray, Tc: float, ulo: float,
                   uhi: float, out: np.ndarray) -> int:
    """The ``u`` in ``[ulo, uhi]`` with every plane's ``|x_1| <= m`` and its
    ``xdot_1`` in its window ``win[k]`` (``x_1 = a u + b/u``, ``xdot_1 = (a
    u - b/u) / T_c``, ``ab[k] = (a, b)``) as intervals ``out[i] = (u_a,
    u_b)``; returns their count. Each inequality times ``u > 0`` is a
    quadratic one, so the set's ends are among the roots of four quadratics
    per plane; a piece between two neighbouring ends is in or out as its
    midpoint is."""
    if not uhi > ulo:
        if _inside(ab, ulo, m, win, Tc):
            out[0, 0] = ulo
            out[0, 1] = ulo
            return 1
        return 0
    pts = np.empty(2 + 8 * ab.shape[0])
    pts[0] = ulo
    n = 1
    for k in range(ab.shape[0]):
        if win[k, 0] > win[k, 1]:
            return 0
        a = ab[k, 0]
        b = ab[k, 1]
        n = _quad_roots(a, -m, b, ulo, uhi, pts, n)                # x_1 = m
        n = _quad_roots(a, m, b, ulo, uhi, pts, n)                 # x_1 = -m
        n = _quad_roots(a, -Tc * win[k, 1], -b, ulo, uhi, pts, n)  # xdot_1 = v_hi
        n = _quad_roots(a, -Tc * win[k, 0], -b, ulo, uhi, pts, n)  # xdot_1 = v_lo
    for i in range(2, n):  # insertion sort of the roots
        x = pts[i]
        j = i - 1
        while j >= 1 and pts[j] > x:
            pts[j + 1] = pts[j]
            j -= 1
        pts[j + 1] = x
    pts[n] = uhi
    n += 1
    c = 0
    for i in range(n - 1):
        ua = pts[i]
        ub = pts[i + 1]
        if not ub > ua:
            continue
        if _inside(ab, 0.5 * (ua + ub), m, win, Tc):
            if c > 0 and out[c - 1, 1] == ua:
                out[c - 1, 1] = ub
            else:
                out[c, 0] = ua
                out[c, 1] = ub
                c += 1
    return c


@njit(cache=CACHE, inline="always")
def _foothold(v1: float, C1: float, S1: float, m: float, lo: float, hi: float, qx: float,
              qv: float, tx: float, tv: float, Tc: float) -> float:
    """One plane's ``(qx, qv)``-weighted least-squares foothold clipped to
    its box and the bounds the cone adds (``|p| <= m``, ``|x_2| <= m``): the
    exact constrained optimum for fixed durations."""
    TSv = Tc * S1 * v1
    lo = max(max(lo, -m), (TSv - m) / C1)
    hi = min(min(hi, m), (TSv + m) / C1)
    return clip(p_ls_to(v1, C1, S1, qx, qv, tx, tv, Tc), lo, hi)


@njit(cache=CACHE, inline="always")
def cone_foothold(v1: float, C1: float, S1: float, m: float, prm: np.ndarray, k: int,
                  sequential: bool) -> float:
    """Plane ``k``'s foothold inside the cone for fixed durations: weighted
    by ``W2`` (holistic) or ``Q`` (the sequential stage 2)."""
    pl = _plane(prm, k)
    qx, qv = (pl[6], pl[7]) if sequential else (pl[4], pl[5])
    return _foothold(v1, C1, S1, m, pl[0], pl[1], qx, qv, pl[10], pl[11], prm[TC])


@njit(cache=CACHE)
def _cost_u(ab: np.ndarray, u: float, C1: float, S1: float, m: float,
            prm: np.ndarray) -> float:
    """The objective at ``u`` with the exact footholds inside the cone."""
    Tc = prm[TC]
    J = 0.0
    for k in range(ab.shape[0]):
        pl = _plane(prm, k)
        x1 = ab[k, 0] * u + ab[k, 1] / u
        v1 = (ab[k, 0] * u - ab[k, 1] / u) / Tc
        p = _foothold(v1, C1, S1, m, pl[0], pl[1], pl[4], pl[5], pl[10], pl[11], Tc)
        x2, v2 = propagate(-p, v1, C1, S1, Tc)
        J += (pl[2] * (x1 - pl[8]) ** 2 + pl[3] * (v1 - pl[9]) ** 2
              + pl[4] * (x2 - pl[10]) ** 2 + pl[5] * (v2 - pl[11]) ** 2)
    return J


@njit(cache=CACHE)
def _coeffs(ab: np.ndarray, C1: float, S1: float, m: float, prm: np.ndarray,
            first: np.ndarray, co: np.ndarray) -> None:
    """``first``: ``(P, Q, R, S)`` in ``u`` of every plane's current-step
    error, summed; ``co[k, c]``: plane ``k``'s next-step error with its
    foothold in case ``c`` (0 free, the relaxation ``k (xdot_1 - v*)^2``; 1
    and 2 on its fixed bounds; 3 and 4 on the cone's upper and lower bound,
    where ``x_2 = -s m`` and ``xdot_2 = xdot_1 / C_1 - s S_1 m / (T_c
    C_1)``)."""
    Tc = prm[TC]
    first[:] = 0.0
    for k in range(ab.shape[0]):
        a = ab[k, 0]
        b = ab[k, 1]
        pl = _plane(prm, k)
        f = coeffs_to(a, b, pl[2], pl[3], pl[8], pl[9], Tc)
        for j in range(4):
            first[j] += f[j]
        lo = max(pl[0], -m)
        hi = min(pl[1], m)
        for c in range(3):
            cc = _case_coeffs(a, b, c, C1, S1, pl[4], pl[5], pl[10], pl[11], lo, hi, Tc)
            for j in range(4):
                co[k, c, j] = cc[j]
        for c in range(2):
            s = 1.0 if c == 0 else -1.0
            al = a / (Tc * C1)
            be = -b / (Tc * C1)
            ga = -s * S1 * m / (Tc * C1) - pl[11]
            w = pl[5]
            co[k, 3 + c, 0] = w * al * al
            co[k, 3 + c, 1] = w * be * be
            co[k, 3 + c, 2] = 2.0 * w * al * ga
            co[k, 3 + c, 3] = 2.0 * w * be * ga


@njit(cache=CACHE)
def _free_ok(ab: np.ndarray, u: float, C1: float, S1: float, m: float,
             prm: np.ndarray) -> bool:
    """Whether every plane's free least-squares foothold at ``u`` is inside
    its bounds (then the relaxation's plan is feasible)."""
    Tc = prm[TC]
    for k in range(ab.shape[0]):
        pl = _plane(prm, k)
        v1 = (ab[k, 0] * u - ab[k, 1] / u) / Tc
        TSv = Tc * S1 * v1
        p = p_ls_to(v1, C1, S1, pl[4], pl[5], pl[10], pl[11], Tc)
        if not (max(max(pl[0], -m), (TSv - m) / C1) <= p <= min(min(pl[1], m), (TSv + m) / C1)):
            return False
    return True


@njit(cache=CACHE)
def cone_inner(ab: np.ndarray, C1: float, S1: float, m: float, ulo: float, uhi: float,
               prm: np.ndarray) -> tuple[float, float]:
    """The exact ``min over (T_s0, p)`` inside the cone for a fixed ``T_s1``
    (``C1``, ``S1`` its cosh and sinh): ``(H, u)``, ``u = exp(T_s0 / T_c)``;
    ``(inf, nan)`` when no ``T_s0`` in ``[ulo, uhi]`` has a plan inside.

    First the relaxation with every foothold free over the same ``T_s0``:
    if its minimiser's footholds are inside their bounds it is feasible,
    hence optimal (most ``T_s1`` of a state whose cone binds little end
    here). Otherwise every case pair's stationary points, every plane's
    kinks and the intervals' ends."""
    Tc = prm[TC]
    planes = ab.shape[0]
    win = np.empty((planes, 2))
    _windows(C1, S1, m, prm, planes, win)
    iv = np.empty((_MAX_INTERVALS, 2))
    n_iv = cone_intervals(ab, m, win, Tc, ulo, uhi, iv)
    if n_iv == 0:
        return np.inf, math.nan
    first = np.empty(4)
    co = np.empty((planes, 5, 4))
    _coeffs(ab, C1, S1, m, prm, first, co)
    best_J = np.inf
    best_u = iv[0, 0]
    # the relaxation: candidates the ends and its quartic's minima; its value
    # there is the objective's where the footholds are free
    r_J = np.inf
    r_u = iv[0, 0]
    for i in range(n_iv):
        P = first[0]
        Q = first[1]
        R = first[2]
        S = first[3]
        for k in range(planes):
            P += co[k, 0, 0]
            Q += co[k, 0, 1]
            R += co[k, 0, 2]
            S += co[k, 0, 3]
        n, r1, r2 = _quartic_minima(P, Q, R, S, iv[i, 0], iv[i, 1])
        for j in range(n + 2):
            u = iv[i, 0] if j == n else (iv[i, 1] if j == n + 1 else (r1 if j == 0 else r2))
            J = P * u * u + Q / (u * u) + R * u + S / u
            if J < r_J:
                r_J = J
                r_u = u
    if _free_ok(ab, r_u, C1, S1, m, prm):
        return _cost_u(ab, r_u, C1, S1, m, prm), r_u
    kn = np.empty(4)
    n_pairs = 5 if planes == 1 else 25
    for i in range(n_iv):
        ua = iv[i, 0]
        ub = iv[i, 1]
        for u in (ua, ub):
            J = _cost_u(ab, u, C1, S1, m, prm)
            if J < best_J:
                best_J = J
                best_u = u
        for c in range(n_pairs):
            cx = c % 5
            cy = c // 5
            P = first[0] + co[0, cx, 0]
            Q = first[1] + co[0, cx, 1]
            R = first[2] + co[0, cx, 2]
            S = first[3] + co[0, cx, 3]
            if planes == 2:
                P += co[1, cy, 0]
                Q += co[1, cy, 1]
                R += co[1, cy, 2]
                S += co[1, cy, 3]
            n, r1, r2 = _quartic_minima(P, Q, R, S, ua, ub)
            for j in range(n):
                u = r1 if j == 0 else r2
                J = _cost_u(ab, u, C1, S1, m, prm)
                if J < best_J:
                    best_J = J
                    best_u = u
        # the kinks: where a plane's cone bound takes over from a fixed one
        for k in range(planes):
            pl = _plane(prm, k)
            lo = max(pl[0], -m)
            hi = min(pl[1], m)
            nk = _quad_roots(ab[k, 0], -(C1 * hi - m) / S1, -ab[k, 1], ua, ub, kn, 0)
            nk = _quad_roots(ab[k, 0], -(C1 * lo + m) / S1, -ab[k, 1], ua, ub, kn, nk)
            for j in range(nk):
                J = _cost_u(ab, kn[j], C1, S1, m, prm)
                if J < best_J:
                    best_J = J
                    best_u = kn[j]
    return best_J, best_u


@njit(cache=CACHE, inline="always")
def _ab(st: np.ndarray, Tc: float) -> np.ndarray:
    """``(a, b)`` of every plane of a state: ``x_1 = a u + b / u``."""
    planes = st.shape[0] // 2
    ab = np.empty((planes, 2))
    for k in range(planes):
        ab[k, 0] = 0.5 * (st[2 * k] + Tc * st[2 * k + 1])
        ab[k, 1] = 0.5 * (st[2 * k] - Tc * st[2 * k + 1])
    return ab


@njit(cache=CACHE)
def cone_inner_any(st: np.ndarray, T1: float, lo0: float, ulo: float, uhi: float,
                   prm: np.ndarray) -> tuple[float, float, float]:
    """:func:`lutgen.solvers._inner.inner_any` inside the cone of
    ``prm[CONE]``: ``(H, T_s0, dH/dT_s1)``. The derivative is the
    objective's at the inner optimum with each foothold's case held: where
    it is free or on a fixed bound, that of the free problem (envelope
    theorem); on a cone bound ``x_2 = -s m`` does not move with ``T_s1`` and
    ``xdot_2' = -xdot_1 S_1 / (T_c C_1^2) - s m / (T_c^2 C_1^2)``. ``(inf,
    lo0, nan)`` where no plan with this ``T_s1`` is inside."""
    Tc = prm[TC]
    m = prm[CONE]
    ab = _ab(st, Tc)
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    H, u = cone_inner(ab, C1, S1, m, ulo, uhi, prm)
    if u != u:
        return H, lo0, math.nan
    dH = 0.0
    for k in range(ab.shape[0]):
        pl = _plane(prm, k)
        v1 = (ab[k, 0] * u - ab[k, 1] / u) / Tc
        lo = max(pl[0], -m)
        hi = min(pl[1], m)
        TSv = Tc * S1 * v1
        clo = (TSv - m) / C1
        chi = (TSv + m) / C1
        pls = p_ls_to(v1, C1, S1, pl[4], pl[5], pl[10], pl[11], Tc)
        s = 0.0
        if pls > min(hi, chi) and chi <= hi:
            s = 1.0
        elif pls < max(lo, clo) and clo >= lo:
            s = -1.0
        if s != 0.0:
            v2 = v1 / C1 - s * S1 * m / (Tc * C1)
            dv2 = -v1 * S1 / (Tc * C1 * C1) - s * m / (Tc * Tc * C1 * C1)
            dH += 2.0 * pl[5] * (v2 - pl[11]) * dv2
            continue
        p = min(max(pls, max(lo, clo)), min(hi, chi))
        x2, v2 = propagate(-p, v1, C1, S1, Tc)
        dH += (2.0 * pl[4] * (x2 - pl[10]) * v2
               + 2.0 * pl[5] * (v2 - pl[11]) * x2 / (Tc * Tc))
    return H, _T0_of(u, ulo, uhi, lo0, prm[TMAX], Tc), dH


@njit(cache=CACHE)
def _any_plan(ab: np.ndarray, m: float, T1: float, ulo: float, uhi: float,
              prm: np.ndarray) -> bool:
    """Whether some plan with this ``T_s1`` (and a ``T_s0`` in ``[ulo,
    uhi]``) stays inside a cone of radius ``m``."""
    Tc = prm[TC]
    win = np.empty((ab.shape[0], 2))
    _windows(math.cosh(T1 / Tc), math.sinh(T1 / Tc), m, prm, ab.shape[0], win)
    iv = np.empty((_MAX_INTERVALS, 2))
    return cone_intervals(ab, m, win, Tc, ulo, uhi, iv) > 0


# The three searches below find where a test that is monotone in one
# variable turns: the least radius with a plan, the longest next step with
# one, the longest next step whose windows hold given end velocities. Each
# bisects to the last bit, where the test is its rounding: within a few
# ulps of the edge its answer can flip back and forth, so the float found
# depends on the points tested. They therefore take the bisection's own
# path from the whole span, always, and skip only the tests whose answer is
# known: those outside a bracket of :data:`_FUZZ` around a closed-form
# estimate of the edge (its two ends tested). The same float, in some
# fifteen tests instead of some fifty, but where the test flips back
# further out than the bracket (15 of 700,000 random states, by 1e-15 at
# most, when the estimates came in).
_RADIUS, _SPAN, _WINDOW = 0, 1, 2
# the bracket's half width, relative: thousands of ulps, against the few
# the rounding of a test and of an estimate span
_FUZZ = 2.0 ** -40


@njit(cache=CACHE)
def _test(kind: int, z: float, ab: np.ndarray, v1: np.ndarray, m: float, ulo: float,
          uhi: float, prm: np.ndarray) -> bool:
    """The search ``kind``'s test at ``z``: a plan with ``T_s1 = T_min``
    inside the cone of radius ``z`` (:data:`_RADIUS`); a plan with ``T_s1 =
    z`` inside that of ``m`` (:data:`_SPAN`); the windows of ``T_s1 = z``
    holding ``v1`` (:data:`_WINDOW`)."""
    if kind == _RADIUS:
        return _any_plan(ab, z, prm[TMIN], ulo, uhi, prm)
    if kind == _SPAN:
        return _any_plan(ab, m, z, ulo, uhi, prm)
    return _holds(v1, z, m, prm)


@njit(cache=CACHE, inline="always")
def _test_at(kind: int, z: float, a: float, b: float, ab: np.ndarray, v1: np.ndarray,
             m: float, ulo: float, uhi: float, prm: np.ndarray) -> bool:
    """:func:`_test`, known without it at ``z <= a`` (the side below the
    edge) and at ``z >= b`` (the side above)."""
    up = kind == _RADIUS
    if z <= a:
        return not up
    if z >= b:
        return up
    return _test(kind, z, ab, v1, m, ulo, uhi, prm)


@njit(cache=CACHE)
def _edge(kind: int, lo: float, hi: float, est: float, ab: np.ndarray, v1: np.ndarray,
          m: float, ulo: float, uhi: float, prm: np.ndarray) -> float:
    """The edge of the search ``kind``'s test between ``lo`` and ``hi``
    (whose results differ), to the last bit: the least radius that passes
    (:data:`_RADIUS`, which passes above its edge; ``hi`` inf: doubling from
    ``lo``) or the longest ``T_s1`` that does (which pass below theirs).
    ``est``: where the edge is thought to be (nan or inf: unknown)."""
    up = kind == _RADIUS
    a = -np.inf
    b = np.inf
    if abs(est) < np.inf:
        d = _FUZZ * abs(est)
        for _ in range(4):
            if (_test(kind, est - d, ab, v1, m, ulo, uhi, prm) != up
                    and _test(kind, est + d, ab, v1, m, ulo, uhi, prm) == up):
                a = est - d
                b = est + d
                break
            d *= 64.0
    if hi == np.inf:
        hi = 2.0 * lo
        for _ in range(2000):
            if _test_at(kind, hi, a, b, ab, v1, m, ulo, uhi, prm):
                break
            lo = hi
            hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        if _test_at(kind, mid, a, b, ab, v1, m, ulo, uhi, prm) == up:
            hi = mid
        else:
            lo = mid
    return hi if up else lo


@njit(cache=CACHE, inline="always")
def _pieces_min(pc: np.ndarray, n: int, floor: float, ulo: float, uhi: float) -> float:
    """``min over u in [ulo, uhi] of max(floor, max_j pc[j, 0] u + pc[j, 1] / u
    + pc[j, 2])``: the least of the maximum at the ends, at each piece's own
    minimum and where two pieces cross (a quadratic in ``u``)."""
    cand = np.empty(2 + n + n * (n - 1))
    cand[0] = ulo
    cand[1] = uhi
    c = 2
    for i in range(n):
        if pc[i, 0] > 0.0 and pc[i, 1] > 0.0:
            u = math.sqrt(pc[i, 1] / pc[i, 0])
            if ulo < u < uhi:
                cand[c] = u
                c += 1
        for j in range(i + 1, n):
            c = _quad_roots(pc[i, 0] - pc[j, 0], pc[i, 2] - pc[j, 2], pc[i, 1] - pc[j, 1],
                            ulo, uhi, cand, c)
    best = np.inf
    for i in range(c):
        u = cand[i]
        top = floor
        for j in range(n):
            top = max(top, pc[j, 0] * u + pc[j, 1] / u + pc[j, 2])
        best = min(best, top)
    return best


@njit(cache=CACHE)
def _radius_estimate(ab: np.ndarray, ulo: float, uhi: float, prm: np.ndarray) -> float:
    """The least radius of a cone some plan with ``T_s1 = T_min`` stays
    inside, from its closed form: at a given ``u`` each plane needs ``r >=
    |x_1|``, ``r >= max(p_lo, -p_hi)`` (a foothold at all) and, for its end
    velocity in the window, ``r >= max(w / (C_1 + 1), w - C_1 p_hi)`` with
    ``w = T_c S_1 xdot_1`` (and its mirror with ``p_lo``): each ``alpha u +
    beta / u + gamma``, so the least over ``u`` of their maximum is at an
    end, a piece's minimum or a crossing."""
    Tc = prm[TC]
    C1 = math.cosh(prm[TMIN] / Tc)
    S1 = math.sinh(prm[TMIN] / Tc)
    planes = ab.shape[0]
    pc = np.empty((6 * planes, 3))
    floor = 0.0
    s = S1 / (C1 + 1.0)
    for k in range(planes):
        pl = _plane(prm, k)
        a = ab[k, 0]
        b = ab[k, 1]
        floor = max(floor, max(pl[0], -pl[1]))
        j = 6 * k
        pc[j] = (a, b, 0.0)
        pc[j + 1] = (-a, -b, 0.0)
        pc[j + 2] = (s * a, -s * b, 0.0)
        pc[j + 3] = (S1 * a, -S1 * b, -C1 * pl[1])
        pc[j + 4] = (-s * a, s * b, 0.0)
        pc[j + 5] = (-S1 * a, S1 * b, C1 * pl[0])
    return _pieces_min(pc, 6 * planes, floor, ulo, uhi)


@njit(cache=CACHE)
def least_radius(st: np.ndarray, lo0: float, prm: np.ndarray) -> float:
    """The least radius ``r >= prm[CONE]`` of a cone that some plan of the
    state stays inside (``prm[CONE]`` itself when one does): a plan with
    ``T_s1 = T_min`` (the widest windows), to the last bits (:func:`_edge`
    from :func:`_radius_estimate`); the radius returned is one that has a
    plan."""
    Tc = prm[TC]
    ab = _ab(st, Tc)
    ulo = math.exp(lo0 / Tc)
    uhi = math.exp(prm[TMAX] / Tc)
    m = prm[CONE]
    if _any_plan(ab, m, prm[TMIN], ulo, uhi, prm):
        return m
    v1 = np.empty(0)
    return _edge(_RADIUS, m, np.inf, _radius_estimate(ab, ulo, uhi, prm), ab, v1, m, ulo,
                 uhi, prm)


@njit(cache=CACHE, inline="always")
def _tau(V: float, hi: float, m: float, Tc: float) -> float:
    """The longest ``T`` with ``V sinh(T / T_c) - hi cosh(T / T_c) <= m``
    (``V = T_c xdot_1``: the end velocity under its window's top, ``hi =
    min(p_hi, m)``): in ``e = exp(T / T_c)`` the quadratic ``(V - hi) e^2 -
    2 m e - (V + hi) <= 0``; inf where every ``T`` holds."""
    A = V - hi
    if A <= 0.0:
        return np.inf
    disc = m * m + A * (V + hi)
    if disc < 0.0:
        return -np.inf
    e = (m + math.sqrt(disc)) / A
    return Tc * math.log(e) if e > 0.0 else -np.inf


@njit(cache=CACHE, inline="always")
def _tau_plane(V: float, m: float, prm: np.ndarray, k: int) -> float:
    """The longest ``T_s1`` whose window of plane ``k`` holds ``xdot_1 = V /
    T_c``: under its top and above its bottom (the top's mirror)."""
    pl = _plane(prm, k)
    Tc = prm[TC]
    return min(_tau(V, min(pl[1], m), m, Tc), _tau(-V, -max(pl[0], -m), m, Tc))


@njit(cache=CACHE)
def _span_estimate(ab: np.ndarray, m: float, ulo: float, uhi: float,
                   prm: np.ndarray) -> float:
    """The longest ``T_s1`` with a plan inside the cone, from the closed form
    of each plane's window (:func:`_tau_plane`) at the ``u`` where it can
    change: the ends, where an ``|x_1|`` meets ``m``, where an ``xdot_1`` is
    stationary or meets ``min(p_hi, m)`` or ``max(p_lo, -m)``. Exact with one
    plane; with two, a lower bound where the planes' windows cross."""
    planes = ab.shape[0]
    cand = np.empty(2 + 9 * planes)
    cand[0] = ulo
    cand[1] = uhi
    c = 2
    for k in range(planes):
        pl = _plane(prm, k)
        a = ab[k, 0]
        b = ab[k, 1]
        c = _quad_roots(a, -m, b, ulo, uhi, cand, c)
        c = _quad_roots(a, m, b, ulo, uhi, cand, c)
        c = _quad_roots(a, 0.0, b, ulo, uhi, cand, c)
        c = _quad_roots(a, -min(pl[1], m), -b, ulo, uhi, cand, c)
        c = _quad_roots(a, -max(pl[0], -m), -b, ulo, uhi, cand, c)
    best = -np.inf
    slack = m * (1.0 + 1e-12)
    for i in range(c):
        u = cand[i]
        T = np.inf
        for k in range(planes):
            if abs(ab[k, 0] * u + ab[k, 1] / u) > slack:
                T = -np.inf
                break
            T = min(T, _tau_plane(ab[k, 0] * u - ab[k, 1] / u, m, prm, k))
        best = max(best, T)
    return best


@njit(cache=CACHE)
def cone_T_hi(st: np.ndarray, lo0: float, prm: np.ndarray) -> float:
    """The longest ``T_s1`` with a plan inside the cone of ``prm[CONE]`` (one
    with ``T_min`` exists): the windows are nested, so :func:`_edge` from
    :func:`_span_estimate`. The holistic search's span is ``[T_min,
    T_hi]``."""
    Tc = prm[TC]
    ab = _ab(st, Tc)
    ulo = math.exp(lo0 / Tc)
    uhi = math.exp(prm[TMAX] / Tc)
    m = prm[CONE]
    if _any_plan(ab, m, prm[TMAX], ulo, uhi, prm):
        return prm[TMAX]
    v1 = np.empty(0)
    return _edge(_SPAN, prm[TMIN], prm[TMAX], _span_estimate(ab, m, ulo, uhi, prm), ab, v1,
                 m, ulo, uhi, prm)


@njit(cache=CACHE)
def cone_stage1(st: np.ndarray, lo0: float, m: float, prm: np.ndarray) -> float:
    """The sequential stage 1 inside the cone of radius ``m``: the ``T_s0``
    of the least first-step error (every plane's ``|x_1 - t_1|^2_W1``) among
    those a next step can follow inside the cone (the windows of ``T_min``);
    exact, as each interval's candidates are its ends and the stage-1
    quartic's minima."""
    Tc = prm[TC]
    ab = _ab(st, Tc)
    ulo = math.exp(lo0 / Tc)
    uhi = math.exp(prm[TMAX] / Tc)
    planes = ab.shape[0]
    win = np.empty((planes, 2))
    _windows(math.cosh(prm[TMIN] / Tc), math.sinh(prm[TMIN] / Tc), m, prm, planes, win)
    iv = np.empty((_MAX_INTERVALS, 2))
    n_iv = cone_intervals(ab, m, win, Tc, ulo, uhi, iv)
    P = Q = R = S = 0.0
    for k in range(planes):
        pl = _plane(prm, k)
        c4 = coeffs_to(ab[k, 0], ab[k, 1], pl[2], pl[3], pl[8], pl[9], Tc)
        P += c4[0]
        Q += c4[1]
        R += c4[2]
        S += c4[3]
    best = np.inf
    best_u = ulo if n_iv == 0 else iv[0, 0]
    for i in range(n_iv):
        n, r1, r2 = _quartic_minima(P, Q, R, S, iv[i, 0], iv[i, 1])
        for j in range(n + 2):
            u = iv[i, 0] if j == n else (iv[i, 1] if j == n + 1 else (r1 if j == 0 else r2))
            f = 0.0
            for k in range(planes):
                pl = _plane(prm, k)
                x1 = ab[k, 0] * u + ab[k, 1] / u
                v1 = (ab[k, 0] * u - ab[k, 1] / u) / Tc
                f += pl[2] * (x1 - pl[8]) ** 2 + pl[3] * (v1 - pl[9]) ** 2
            if f < best:
                best = f
                best_u = u
    return _T0_of(best_u, ulo, uhi, lo0, prm[TMAX], Tc)


@njit(cache=CACHE)
def cone_stage2_value(v1: np.ndarray, T1: float, m: float, prm: np.ndarray) -> float:
    """The sequential stage-2 cost at ``T1`` (every plane's ``|x_2 -
    t_2|^2_W2``) with each ``Q``-weighted foothold inside the cone."""
    Tc = prm[TC]
    return cone_stage2_value_at(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), m, prm)


@njit(cache=CACHE)
def cone_stage2_value_at(v1: np.ndarray, C1: float, S1: float, m: float,
                         prm: np.ndarray) -> float:
    """:func:`cone_stage2_value` at the ``T1`` of ``C1 = cosh(T1 / T_c)``,
    ``S1 = sinh(T1 / T_c)``."""
    Tc = prm[TC]
    J = 0.0
    for k in range(v1.shape[0]):
        pl = _plane(prm, k)
        p = _foothold(v1[k], C1, S1, m, pl[0], pl[1], pl[6], pl[7], pl[10], pl[11], Tc)
        x2, w2 = propagate(-p, v1[k], C1, S1, Tc)
        J += pl[4] * (x2 - pl[10]) ** 2 + pl[5] * (w2 - pl[11]) ** 2
    return J


@njit(cache=CACHE, inline="always")
def _holds(v1: np.ndarray, T1: float, m: float, prm: np.ndarray) -> bool:
    """Whether every plane's window of ``T1`` holds its end velocity."""
    Tc = prm[TC]
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    for k in range(v1.shape[0]):
        pl = _plane(prm, k)
        vlo, vhi = _window(C1, S1, m, pl[0], pl[1], Tc)
        if not vlo <= v1[k] <= vhi:
            return False
    return True


@njit(cache=CACHE)
def cone_window_top(v1: np.ndarray, m: float, prm: np.ndarray) -> float:
    """The longest ``T_s1`` whose windows hold the end velocities ``v1``
    (nested: :func:`_edge` from each plane's closed form,
    :func:`_tau_plane`), ``T_min`` when none does: the sequential stage 2's
    span inside the cone."""
    if _holds(v1, prm[TMAX], m, prm):
        return prm[TMAX]
    est = np.inf
    for k in range(v1.shape[0]):
        est = min(est, _tau_plane(prm[TC] * v1[k], m, prm, k))
    ab = np.empty((0, 2))
    return _edge(_WINDOW, prm[TMIN], prm[TMAX], est, ab, v1, m, 0.0, 0.0, prm)


@njit(cache=CACHE, inline="always")
def _plane_reach(x: float, v: float, foot: float, C0: float, S0: float, C1: float,
                 S1: float, Tc: float) -> float:
    """One plane's largest ``|c - p|`` of a plan: at the state, the end of
    this step, the start and the end of the next (the magnitude is largest
    at an end)."""
    x1, v1 = propagate(x, v, C0, S0, Tc)
    x2 = propagate(-foot, v1, C1, S1, Tc)[0]
    return max(max(abs(x), abs(x1)), max(abs(foot), abs(x2)))


@njit(cache=CACHE)
def plan_reach(st: np.ndarray, T0: float, T1: float, feet: np.ndarray,
               Tc: float) -> tuple[float, float]:
    """``(reach, state)``: the largest ``|c - p|`` of every plane of a plan
    (:func:`_plane_reach`), and the state's own."""
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
    reach = 0.0
    state = 0.0
    for k in range(st.shape[0] // 2):
        state = max(state, abs(st[2 * k]))
        reach = max(reach, _plane_reach(st[2 * k], st[2 * k + 1], feet[k], C0, S0, C1, S1, Tc))
    return reach, state


@njit(cache=CACHE)
def plan_reach_floats(x: float, v: float, y: float, w: float, T0: float, T1: float,
                      p_x: float, p_y: float, planes: int, Tc: float) -> float:
    """:func:`plan_reach`'s reach of one plan given as numbers (the second
    plane's ignored with ``planes`` 1): the same float, without the arrays
    whose dispatch is most of a control loop's call."""
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
    reach = _plane_reach(x, v, p_x, C0, S0, C1, S1, Tc)
    if planes == 2:
        reach = max(reach, _plane_reach(y, w, p_y, C0, S0, C1, S1, Tc))
    return reach


@njit(cache=CACHE, nogil=True)
def cone_excess_rows(states: np.ndarray, T0: np.ndarray, T1: np.ndarray, feet: np.ndarray,
                     Tc: float, radius: np.ndarray, out: np.ndarray) -> None:
    """:func:`plan_reach` past ``radius`` (one value, or one per row) of
    every row, 0 below :data:`_ROUNDING`, into ``out``."""
    one = radius.shape[0] == 1
    for i in range(states.shape[0]):
        excess = plan_reach(states[i], T0[i], T1[i], feet[i], Tc)[0] - radius[0 if one else i]
        out[i] = excess if excess > _ROUNDING else 0.0


@njit(cache=CACHE)
def finish_cone(st: np.ndarray, T0: float, T1: float, feet: np.ndarray, reason: int,
                prm: np.ndarray) -> tuple[float, int]:
    """``(cone excess, reason)`` of a plan: the largest ``|c - p| - m`` of
    every plane at the state, the end of this step, the start and the end of
    the next (0 below :data:`_ROUNDING`), and the reason, ``CONE_STATE``
    where the state itself is outside and nothing worse."""
    reach, state = plan_reach(st, T0, T1, feet, prm[TC])
    m = prm[CONE]
    excess = reach - m
    if reason == CONE_INSIDE and state > m:
        reason = CONE_STATE
    return (excess if excess > _ROUNDING else 0.0), reason
