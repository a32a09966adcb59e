r"""The touchdown during a push: the plans of :class:`lutgen.Push` whose
swing foot lands before the push ends, so that it acts on the next step
too (docs/solvers.md, "A push that still acts").

Pure numerics: no I/O. One plane, state ``(x, xdot)``, force per unit mass
``a`` for ``tau`` more seconds, ``d = a T_c^2``, ``u = exp(T_s0 / T_c)``:

* the current step is the LIP about a pivot moved by ``-d`` throughout:
  ``x_1 = A u + B/u - d``, ``xdot_1 = (A u - B/u) / T_c`` with ``A = (x + d
  + T_c xdot) / 2``, ``B = (x + d - T_c xdot) / 2``;
* the next step starts at ``(-p, xdot_1)`` and is pushed for ``r = tau -
  T_s0`` more; its end is the free LIP's from ``(-p^, v^)`` with
  ``p^ = p + delta``, ``delta = d (cosh(r / T_c) - 1) = d_a u + d_b / u - d``
  (``d_a = d e^{-tau/T_c} / 2``, ``d_b = d e^{tau/T_c} / 2``) and
  ``v^ = xdot_1 + d sinh(r / T_c) / T_c = (A^ u - B^/u) / T_c``, ``A^ = A -
  d_a``, ``B^ = B - d_b``.

Every residual of the objective is then ``alpha u + beta/u + gamma`` in
each foothold case (free, or ``p`` at a bound: ``p^ = b + delta``), as in
the paper's problem, so for a fixed ``T_s1`` the exact minimum over
``T_s0`` is among the interval's ends and the quartics' roots of
:func:`lutgen.solvers._roots._quartic_minima`, each candidate priced with
its own clipped footholds. ``T_s1`` is searched on a grid, refined by
golden section around its best points.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._lip import (
    CACHE,
    LMAX,
    LYMAX,
    LYMIN,
    PLO,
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
    p_ls_to,
)
from ._roots import _quartic_minima

#: The ``T_s1`` grid of the search, and the golden-section steps of each refinement.
N_T1 = 41
N_GOLDEN = 64
_GR = 0.5 * (math.sqrt(5.0) - 1.0)


@njit(cache=CACHE)
def _plane(x: float, xd: float, a: float, tau: float, Tc: float) -> np.ndarray:
    """``[d, A, B, A^, B^, d_a, d_b]`` of one plane (module docstring)."""
    d = a * Tc * Tc
    A = 0.5 * (x + d + Tc * xd)
    B = 0.5 * (x + d - Tc * xd)
    da = 0.5 * d * math.exp(-tau / Tc)
    db = 0.5 * d * math.exp(tau / Tc)
    return np.array([d, A, B, A - da, B - db, da, db])


@njit(cache=CACHE)
def _plane_cost(u: float, c: np.ndarray, C1: float, S1: float, Tc: float, w: np.ndarray,
                t: np.ndarray, lo: float, hi: float) -> tuple[float, float, float, float,
                                                              float, float]:
    """One plane's cost at ``u`` with its foothold clipped to ``[lo, hi]``:
    ``(J, p, x_1, xdot_1, x_2, xdot_2)``; ``w`` = (w1x, w1v, w2x, w2v),
    ``t`` = the targets (t1x, t1v, t2x, t2v)."""
    d, A, B, Ah, Bh, da, db = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    x1 = A * u + B / u - d
    v1 = (A * u - B / u) / Tc
    vh = (Ah * u - Bh / u) / Tc
    delta = da * u + db / u - d
    p = min(max(p_ls_to(vh, C1, S1, w[2], w[3], t[2], t[3], Tc) - delta, lo), hi)
    ph = p + delta
    x2 = -C1 * ph + Tc * S1 * vh
    v2 = -S1 * ph / Tc + C1 * vh
    J = (w[0] * (x1 - t[0]) ** 2 + w[1] * (v1 - t[1]) ** 2 + w[2] * (x2 - t[2]) ** 2
         + w[3] * (v2 - t[3]) ** 2)
    return J, p, x1, v1, x2, v2


@njit(cache=CACHE)
def _plane_case(case: int, c: np.ndarray, C1: float, S1: float, Tc: float, w: np.ndarray,
                t: np.ndarray, lo: float, hi: float) -> tuple[float, float, float, float]:
    """``(P, Q, R, S)`` in ``u`` of one plane's whole cost (both steps) for a
    foothold case: 0 free, 1 at ``hi``, 2 at ``lo``."""
    d, A, B, Ah, Bh, da, db = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    # the current step: x_1 - t1x = A u + B/u - d - t1x, xdot_1 - t1v
    P = w[0] * A * A + w[1] * (A / Tc) ** 2
    Q = w[0] * B * B + w[1] * (B / Tc) ** 2
    R = 2.0 * w[0] * A * (-d - t[0]) - 2.0 * w[1] * (A / Tc) * t[1]
    S = 2.0 * w[0] * B * (-d - t[0]) + 2.0 * w[1] * (B / Tc) * t[1]
    if case == 0:
        # a free foothold leaves k (v^ - v*)^2 (lutgen.solvers._lip._case_coeffs)
        D = w[2] * C1 * C1 + w[3] * S1 * S1 / (Tc * Tc)
        k = w[2] * w[3] / D
        vstar = C1 * t[3] - S1 * t[2] / Tc
        aa = Ah / Tc
        bb = -Bh / Tc
        return (P + k * aa * aa, Q + k * bb * bb, R - 2.0 * k * aa * vstar,
                S - 2.0 * k * bb * vstar)
    b = hi if case == 1 else lo
    ax = S1 * Ah - C1 * da
    bx = -S1 * Bh - C1 * db
    gx = -C1 * (b - d) - t[2]
    av = (C1 * Ah - S1 * da) / Tc
    bv = (-C1 * Bh - S1 * db) / Tc
    gv = -S1 * (b - d) / Tc - t[3]
    return (P + w[2] * ax * ax + w[3] * av * av, Q + w[2] * bx * bx + w[3] * bv * bv,
            R + 2.0 * (w[2] * ax * gx + w[3] * av * gv),
            S + 2.0 * (w[2] * bx * gx + w[3] * bv * gv))


@njit(cache=CACHE)
def _setup(st: np.ndarray, acc: np.ndarray, tau: float, prm: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each plane's coefficients, weights and targets (the lateral plane's
    only with a 4-entry state)."""
    Tc = prm[TC]
    cx = _plane(st[0], st[1], acc[0], tau, Tc)
    wx = np.array([prm[W1X], prm[W1V], prm[W2X], prm[W2V]])
    tx = np.array([prm[XD], prm[VD], prm[XD], prm[VD]])
    if st.shape[0] == 4:
        cy = _plane(st[2], st[3], acc[1], tau, Tc)
        wy = np.array([prm[W1YX], prm[W1YV], prm[W2YX], prm[W2YV]])
        ty = np.array([prm[YR], prm[VYR], prm[YL], prm[VYL]])
    else:
        cy = np.zeros(7)
        wy = np.zeros(4)
        ty = np.zeros(4)
    return cx, wx, tx, cy, wy, ty


@njit(cache=CACHE)
def _cost(u: float, C1: float, S1: float, cx: np.ndarray, wx: np.ndarray, tx: np.ndarray,
          cy: np.ndarray, wy: np.ndarray, ty: np.ndarray, planes: int,
          prm: np.ndarray) -> float:
    Tc = prm[TC]
    J = _plane_cost(u, cx, C1, S1, Tc, wx, tx, prm[PLO], prm[LMAX])[0]
    if planes == 2:
        J += _plane_cost(u, cy, C1, S1, Tc, wy, ty, prm[LYMIN], prm[LYMAX])[0]
    return J


@njit(cache=CACHE)
def _inner(T1: float, ulo: float, uhi: float, cx: np.ndarray, wx: np.ndarray, tx: np.ndarray,
           cy: np.ndarray, wy: np.ndarray, ty: np.ndarray, planes: int,
           prm: np.ndarray) -> tuple[float, float]:
    """Exact ``min over (T_s0, p)`` for a fixed ``T_s1``: ``(H, u)``."""
    Tc = prm[TC]
    C1 = math.cosh(T1 / Tc)
    S1 = math.sinh(T1 / Tc)
    best_u = ulo
    best = _cost(ulo, C1, S1, cx, wx, tx, cy, wy, ty, planes, prm)
    J = _cost(uhi, C1, S1, cx, wx, tx, cy, wy, ty, planes, prm)
    if J < best:
        best, best_u = J, uhi
    ncy = 3 if planes == 2 else 1
    for kx in range(3):
        Px, Qx, Rx, Sx = _plane_case(kx, cx, C1, S1, Tc, wx, tx, prm[PLO], prm[LMAX])
        for ky in range(ncy):
            P, Q, R, S = Px, Qx, Rx, Sx
            if planes == 2:
                Py, Qy, Ry, Sy = _plane_case(ky, cy, C1, S1, Tc, wy, ty, prm[LYMIN],
                                             prm[LYMAX])
                P, Q, R, S = P + Py, Q + Qy, R + Ry, S + Sy
            n, ua, ub = _quartic_minima(P, Q, R, S, ulo, uhi)
            for i in range(n):
                u = ua if i == 0 else ub
                J = _cost(u, C1, S1, cx, wx, tx, cy, wy, ty, planes, prm)
                if J < best:
                    best, best_u = J, u
    return best, best_u


@njit(cache=CACHE)
def solve_during_kernel(st: np.ndarray, acc: np.ndarray, tau: float, lo0: float,
                        prm: np.ndarray, out: np.ndarray) -> None:
    """The best plan with ``lo0 <= T_s0 <= min(tau, T_max)`` (the touchdown
    during the push), a right stance's (the caller mirrors a left one).

    ``out`` = ``[T_s0, T_s1, p_x, p_y, cost, x_1, xdot_1, x_2, xdot_2, y_1,
    ydot_1, y_2, ydot_2]`` (the lateral entries 0 for a 2-entry state);
    ``cost`` is inf when the interval is empty."""
    Tc = prm[TC]
    planes = 2 if st.shape[0] == 4 else 1
    hi0 = min(tau, prm[TMAX])
    out[:] = 0.0
    out[4] = math.inf
    if not hi0 >= lo0:
        return
    cx, wx, tx, cy, wy, ty = _setup(st, acc, tau, prm)
    ulo = math.exp(lo0 / Tc)
    uhi = math.exp(hi0 / Tc)
    T_min, T_max = prm[TMIN], prm[TMAX]
    grid = np.empty(N_T1)
    H = np.empty(N_T1)
    for i in range(N_T1):
        grid[i] = T_min + (T_max - T_min) * i / (N_T1 - 1)
        H[i] = _inner(grid[i], ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)[0]
    best_T1 = grid[0]
    best_H = H[0]
    for i in range(N_T1):
        if H[i] < best_H:
            best_H, best_T1 = H[i], grid[i]
    # refine each grid minimum (its neighbours bracket it) by golden section;
    # a fixed T_s1 (T_min = T_max) has nothing to refine
    for i in range(N_T1 if T_max > T_min else 0):
        left = H[i - 1] if i > 0 else math.inf
        right = H[i + 1] if i < N_T1 - 1 else math.inf
        if not (H[i] <= left and H[i] <= right):
            continue
        a = grid[max(i - 1, 0)]
        b = grid[min(i + 1, N_T1 - 1)]
        c = b - _GR * (b - a)
        e = a + _GR * (b - a)
        fc = _inner(c, ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)[0]
        fe = _inner(e, ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)[0]
        for _ in range(N_GOLDEN):
            if fc < fe:
                b, e, fe = e, c, fc
                c = b - _GR * (b - a)
                fc = _inner(c, ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)[0]
            else:
                a, c, fc = c, e, fe
                e = a + _GR * (b - a)
                fe = _inner(e, ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)[0]
        for T1, f in ((c, fc), (e, fe)):
            if f < best_H:
                best_H, best_T1 = f, T1
    Hb, u = _inner(best_T1, ulo, uhi, cx, wx, tx, cy, wy, ty, planes, prm)
    C1 = math.cosh(best_T1 / Tc)
    S1 = math.sinh(best_T1 / Tc)
    T0 = lo0 if u == ulo else (hi0 if u == uhi else min(max(Tc * math.log(u), lo0), hi0))
    Jx, px, x1, v1, x2, v2 = _plane_cost(u, cx, C1, S1, Tc, wx, tx, prm[PLO], prm[LMAX])
    out[0] = T0
    out[1] = best_T1
    out[2] = px
    out[4] = Jx
    out[5], out[6], out[7], out[8] = x1, v1, x2, v2
    if planes == 2:
        Jy, py, y1, w1, y2, w2 = _plane_cost(u, cy, C1, S1, Tc, wy, ty, prm[LYMIN],
                                             prm[LYMAX])
        out[3] = py
        out[4] = Jx + Jy
        out[9], out[10], out[11], out[12] = y1, w1, y2, w2
