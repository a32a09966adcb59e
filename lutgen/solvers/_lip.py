"""The LIP model in the kernels' terms: the packed parameter vector, the
propagation of a step, the costs, the least-squares footholds and the
coefficients of the cost in ``u = exp(T_s0 / T_c)``.

Pure numerics: no I/O. Every kernel takes the packed parameter vector of
:meth:`lutgen.LipParams.as_array` (and :meth:`lutgen.LipParams3D.as_array`,
which extends it with the lateral plane).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Indices into the packed parameter vector (LipParams.as_array), which is
# also table.bin's and the C library's layout (lutgen export writes the C
# enum from PARAM_LAYOUT; tests/test_export.py checks the two agree).
# The sagittal foothold's bounds are [PLO, LMAX] (LipParams.foothold_bounds:
# [-L_max, L_max]); every kernel reads them there, so that a constraint that
# moves a bound is written once, in LipParams. CONE is the friction cone's
# radius mu z_c [m] (LipParams.cone_radius): inf without friction, and then
# no kernel of the cone (lutgen.solvers._cone) runs.
TC, XD, VD, TMIN, TMAX, LMAX, W1X, W1V, W2X, W2V, QX, QV, TSD, PLO, CONE = range(15)
# The lateral plane, after the sagittal entries (LipParams3D.as_array): the
# end of the current (right-stance) step y_R = (YR, VYR), the foothold
# bounds, the weights, then the end of the next (left-stance) step
# y_L = (YL, VYL), in the current stance's mirror frame (docs/solvers.md:
# with v_y = 0, y_L = -y_R to the bit), and the step width and lateral speed
# they follow from (WD, VY: read by the C library, which recomputes the
# targets for a query's v_y; no kernel reads them).
YR, VYR, LYMIN, LYMAX, W1YX, W1YV, W2YX, W2YV, QYX, QYV, YL, VYL, WD, VY = range(15, 29)
N_PARAMS_2D = 15
N_PARAMS_3D = 29
#: The names of the indices above, in order.
PARAM_LAYOUT = ("TC", "XD", "VD", "TMIN", "TMAX", "LMAX", "W1X", "W1V", "W2X", "W2V", "QX",
                "QV", "TSD", "PLO", "CONE", "YR", "VYR", "LYMIN", "LYMAX", "W1YX", "W1YV", "W2YX",
                "W2YV", "QYX", "QYV", "YL", "VYL", "WD", "VY")

# numba's on-disk cache of the compiled kernels (beside the package)
CACHE = True

@njit(cache=CACHE, inline="always")
def propagate(x: float, v: float, C: float, S: float, Tc: float) -> tuple[float, float]:
    """LIP state after a step with ``C = cosh(T/T_c)``, ``S = sinh(T/T_c)``
    (paper eq. X1): ``(C x + T_c S v, S x / T_c + C v)``. The next step
    starts from ``(-p, v_1)``, so ``propagate(-p, v_1, C_1, S_1, T_c)`` is
    eq. X2."""
    return C * x + Tc * S * v, S * x / Tc + C * v


@njit(cache=CACHE, inline="always")
def _end_cost(x1: float, v1: float, x2: float, v2: float, prm: np.ndarray) -> float:
    """|x_1 - x_d|^2_W1 + |x_2 - x_d|^2_W2 from the two end-of-step states."""
    return (
        prm[W1X] * (x1 - prm[XD]) ** 2
        + prm[W1V] * (v1 - prm[VD]) ** 2
        + prm[W2X] * (x2 - prm[XD]) ** 2
        + prm[W2V] * (v2 - prm[VD]) ** 2
    )


@njit(cache=CACHE)
def end_states(x: float, xd: float, T0: float, T1: float, p: float,
               prm: np.ndarray) -> tuple[float, float, float, float]:
    """``(x_1, xdot_1, x_2, xdot_2)``: the ends of the current and next step."""
    Tc = prm[TC]
    x1, v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)
    x2, v2 = propagate(-p, v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), Tc)
    return x1, v1, x2, v2


@njit(cache=CACHE)
def plan_cost(x: float, xd: float, T0: float, T1: float, p: float, prm: np.ndarray) -> float:
    """Holistic objective |x_1 - x_d|^2_W1 + |x_2 - x_d|^2_W2 of a plan."""
    x1, v1, x2, v2 = end_states(x, xd, T0, T1, p, prm)
    return _end_cost(x1, v1, x2, v2, prm)


@njit(cache=CACHE)
def plan_cost_batch_kernel(states: np.ndarray, T0: np.ndarray, T1: np.ndarray, p: np.ndarray,
                           prms: np.ndarray, out: np.ndarray) -> None:
    """:func:`plan_cost` of every row; ``prms`` has one parameter row for all
    (shape ``(1, N_PARAMS_2D)``) or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        out[i] = plan_cost(states[i, 0], states[i, 1], T0[i], T1[i], p[i],
                           prms[0] if one else prms[i])


@njit(cache=CACHE, inline="always")
def clip(p: float, lo: float, hi: float) -> float:
    """``p`` clipped to ``[lo, hi]``."""
    if p > hi:
        return hi
    if p < lo:
        return lo
    return p


@njit(cache=CACHE, inline="always")
def p_ls_to(v1: float, C1: float, S1: float, wx: float, wv: float, tx: float, tv: float,
            Tc: float) -> float:
    """Weighted least-squares foothold (paper eq. p_ls), unclipped: the ``p``
    minimising ``wx (x_2 - tx)^2 + wv (xdot_2 - tv)^2`` from ``xdot_1 = v1``."""
    e0 = Tc * S1 * v1 - tx
    e1 = C1 * v1 - tv
    D = wx * C1 * C1 + wv * S1 * S1 / (Tc * Tc)
    return (wx * C1 * e0 + wv * (S1 / Tc) * e1) / D


@njit(cache=CACHE, inline="always")
def _p_ls(v1: float, C1: float, S1: float, wx: float, wv: float, prm: np.ndarray) -> float:
    """:func:`p_ls_to` with the sagittal target ``x_d``."""
    return p_ls_to(v1, C1, S1, wx, wv, prm[XD], prm[VD], prm[TC])


@njit(cache=CACHE, inline="always")
def _foothold(v1: float, C1: float, S1: float, wx: float, wv: float, prm: np.ndarray) -> float:
    """:func:`_p_ls` clipped to its bounds: the exact constrained optimum."""
    return clip(_p_ls(v1, C1, S1, wx, wv, prm), prm[PLO], prm[LMAX])


@njit(cache=CACHE)
def _eval_T(x: float, xd: float, T0: float, T1: float, prm: np.ndarray) -> tuple[float, float]:
    """Objective and exact optimal foothold for fixed durations."""
    Tc = prm[TC]
    v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)[1]
    p = _foothold(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm[W2X], prm[W2V], prm)
    return plan_cost(x, xd, T0, T1, p, prm), p


@njit(cache=CACHE, inline="always")
def _cost_u(a: float, b: float, u: float, C1: float, S1: float, prm: np.ndarray) -> float:
    """Objective at u = exp(T_s0/T_c), for fixed T_s1, with the exact foothold."""
    Tc = prm[TC]
    x1 = a * u + b / u
    v1 = (a * u - b / u) / Tc
    p = _foothold(v1, C1, S1, prm[W2X], prm[W2V], prm)
    x2, v2 = propagate(-p, v1, C1, S1, Tc)
    return _end_cost(x1, v1, x2, v2, prm)


@njit(cache=CACHE, inline="always")
def _relaxed_u(a: float, b: float, u: float, k: float, vstar: float, prm: np.ndarray) -> float:
    """Objective with an unbounded foothold, at u = exp(T_s0/T_c)."""
    Tc = prm[TC]
    x1 = a * u + b / u
    v1 = (a * u - b / u) / Tc
    return (prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2
            + k * (v1 - vstar) ** 2)


@njit(cache=CACHE, inline="always")
def coeffs_to(a: float, b: float, wx: float, wv: float, tx: float, tv: float,
              Tc: float) -> tuple[float, float, float, float]:
    """``(P, Q, R, S)`` of ``wx (x_1 - tx)^2 + wv (xdot_1 - tv)^2 = P u^2 + Q/u^2
    + R u + S/u + K`` with ``x_1 = a u + b/u``, ``xdot_1 = (a u - b/u)/T_c``,
    ``u = exp(T_s0/T_c)``."""
    aa = a / Tc
    bb = -b / Tc
    P = wx * a * a + wv * aa * aa
    Q = wx * b * b + wv * bb * bb
    R = 2.0 * (wx * a * (-tx) + wv * aa * (-tv))
    S = 2.0 * (wx * b * (-tx) + wv * bb * (-tv))
    return P, Q, R, S


@njit(cache=CACHE, inline="always")
def _stage1_coeffs(a: float, b: float, prm: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`coeffs_to` of the current step's sagittal error ``|x_1 - x_d|^2_W1``."""
    return coeffs_to(a, b, prm[W1X], prm[W1V], prm[XD], prm[VD], prm[TC])


@njit(cache=CACHE, inline="always")
def footholds_3d(v1x: float, v1y: float, C1: float, S1: float, prm: np.ndarray,
                 sequential: bool) -> tuple[float, float]:
    """The exact footholds of both planes for fixed durations: each the
    weighted least squares (W2 / W2y, or Q / Qy for the sequential stage 2)
    clipped to its bounds (``PLO <= p_x <= LMAX``, ``Ly_min <= p_y <= Ly_max``)."""
    Tc = prm[TC]
    if sequential:
        px = p_ls_to(v1x, C1, S1, prm[QX], prm[QV], prm[XD], prm[VD], Tc)
        py = p_ls_to(v1y, C1, S1, prm[QYX], prm[QYV], prm[YL], prm[VYL], Tc)
    else:
        px = p_ls_to(v1x, C1, S1, prm[W2X], prm[W2V], prm[XD], prm[VD], Tc)
        py = p_ls_to(v1y, C1, S1, prm[W2YX], prm[W2YV], prm[YL], prm[VYL], Tc)
    return clip(px, prm[PLO], prm[LMAX]), clip(py, prm[LYMIN], prm[LYMAX])


@njit(cache=CACHE, inline="always")
def lateral_cost(y1: float, w1: float, y2: float, w2: float, prm: np.ndarray) -> float:
    """|y_1 - y_R|^2_W1y + |y_2 - y_L|^2_W2y (y_L = -y_R when v_y = 0)."""
    return (prm[W1YX] * (y1 - prm[YR]) ** 2 + prm[W1YV] * (w1 - prm[VYR]) ** 2
            + prm[W2YX] * (y2 - prm[YL]) ** 2 + prm[W2YV] * (w2 - prm[VYL]) ** 2)


@njit(cache=CACHE)
def end_states_3d(st: np.ndarray, T0: float, T1: float, px: float, py: float,
                  prm: np.ndarray) -> tuple[float, float, float, float, float, float, float,
                                            float]:
    """Both planes' ends of the current and the next step:
    ``(x_1, xdot_1, x_2, xdot_2, y_1, ydot_1, y_2, ydot_2)`` (right stance)."""
    Tc = prm[TC]
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
    x1, v1 = propagate(st[0], st[1], C0, S0, Tc)
    x2, v2 = propagate(-px, v1, C1, S1, Tc)
    y1, w1 = propagate(st[2], st[3], C0, S0, Tc)
    y2, w2 = propagate(-py, w1, C1, S1, Tc)
    return x1, v1, x2, v2, y1, w1, y2, w2


@njit(cache=CACHE)
def plan_cost_3d(st: np.ndarray, T0: float, T1: float, px: float, py: float,
                 prm: np.ndarray) -> float:
    """The 3-D holistic objective of a plan (right stance)."""
    x1, v1, x2, v2, y1, w1, y2, w2 = end_states_3d(st, T0, T1, px, py, prm)
    return _end_cost(x1, v1, x2, v2, prm) + lateral_cost(y1, w1, y2, w2, prm)


@njit(cache=CACHE)
def _stage1_cost(x: float, xd: float, T0: float, prm: np.ndarray) -> float:
    Tc = prm[TC]
    x1, v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)
    return prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2


@njit(cache=CACHE, inline="always")
def _seq_stage2_cs(v1: float, C1: float, S1: float, prm: np.ndarray) -> tuple[float, float]:
    """:func:`_seq_stage2` from ``C1 = cosh(T_s1 / T_c)``, ``S1 = sinh(T_s1 / T_c)``."""
    p = _foothold(v1, C1, S1, prm[QX], prm[QV], prm)
    x2, v2 = propagate(-p, v1, C1, S1, prm[TC])
    return prm[W2X] * (x2 - prm[XD]) ** 2 + prm[W2V] * (v2 - prm[VD]) ** 2, p


@njit(cache=CACHE)
def _seq_stage2(v1: float, T1: float, prm: np.ndarray) -> tuple[float, float]:
    """Stage-2 cost |x_2 - x_d|^2_W2 with the Q-weighted clipped foothold."""
    Tc = prm[TC]
    return _seq_stage2_cs(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm)


@njit(cache=CACHE, inline="always")
def first_step_cost_3d(x1: float, v1: float, y1: float, w1: float, prm: np.ndarray) -> float:
    """|x_1 - x_d|^2_W1 + |y_1 - y_R|^2_W1y from the end of the current step."""
    return (prm[W1X] * (x1 - prm[XD]) ** 2 + prm[W1V] * (v1 - prm[VD]) ** 2
            + prm[W1YX] * (y1 - prm[YR]) ** 2 + prm[W1YV] * (w1 - prm[VYR]) ** 2)


@njit(cache=CACHE, inline="always")
def second_step_cost_3d(v1x: float, v1y: float, C1: float, S1: float, px: float, py: float,
                        prm: np.ndarray) -> float:
    """|x_2 - x_d|^2_W2 + |y_2 - y_L|^2_W2y of the next step from the
    end-of-step velocities, for ``C1, S1`` of ``T_s1`` and given footholds."""
    Tc = prm[TC]
    x2, v2 = propagate(-px, v1x, C1, S1, Tc)
    y2, w2 = propagate(-py, v1y, C1, S1, Tc)
    return (prm[W2X] * (x2 - prm[XD]) ** 2 + prm[W2V] * (v2 - prm[VD]) ** 2
            + prm[W2YX] * (y2 - prm[YL]) ** 2 + prm[W2YV] * (w2 - prm[VYL]) ** 2)


@njit(cache=CACHE, inline="always")
def _seq_stage2_3d_cs(v1x: float, v1y: float, C1: float, S1: float, prm: np.ndarray) -> float:
    """:func:`_seq_stage2_3d` from ``C1 = cosh(T_s1 / T_c)``, ``S1 = sinh(T_s1 / T_c)``."""
    px, py = footholds_3d(v1x, v1y, C1, S1, prm, True)
    return second_step_cost_3d(v1x, v1y, C1, S1, px, py, prm)


@njit(cache=CACHE)
def _seq_stage2_3d(v1x: float, v1y: float, T1: float, prm: np.ndarray) -> float:
    """Both planes' second-step errors |x_2 - x_d|^2_W2 + |y_2 - y_L|^2_W2y
    with the Q / Qy-weighted clipped footholds."""
    Tc = prm[TC]
    return _seq_stage2_3d_cs(v1x, v1y, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm)


@njit(cache=CACHE, inline="always")
def _stage2_plane_dc(v1: float, C1: float, S1: float, qx: float, qv: float, tx: float,
                     tv: float, lo: float, hi: float, wx: float, wv: float, Tc: float,
                     case: int | np.int64) -> tuple[float, float, int | np.int64]:
    """One plane's stage-2 cost ``wx (x_2 - tx)^2 + wv (xdot_2 - tv)^2`` with
    the ``(qx, qv)``-weighted foothold clipped to ``[lo, hi]``, its
    derivative in ``T_s1`` [1/s], and the foothold's case: -1 at ``lo``, 1 at
    ``hi``, 0 free. ``case`` 2 decides the case from the foothold; -1, 0 or
    1 imposes it (the one-sided derivative at a clip breakpoint). With ``C'
    = S / T_c`` and ``S' = C / T_c`` the least-squares foothold ``p = N / D``
    (:func:`p_ls_to`) has ``p' = (N' - p D') / D``, zero where it is
    clipped, and

        x_2 = -C p + T_c S v_1,     x_2' = -(S / T_c) p - C p' + C v_1,
        xdot_2 = -S p / T_c + C v_1,  xdot_2' = -(C / T_c^2) p - (S / T_c) p' + (S / T_c) v_1.

    It runs in the live stage 2 only (the touchdown tables' search takes
    :func:`seq_stage2_cs_any`), which calls it a few times per solve: written
    with two divisions. The C export (``steptiming.c``, ``stage2_plane_dc``)
    computes the same expressions in the same order."""
    # one division by T_c and one by D: the rest multiplications
    iT = 1.0 / Tc
    ST = S1 * iT
    CT = C1 * iT
    e0 = Tc * S1 * v1 - tx
    e1 = C1 * v1 - tv
    iD = 1.0 / (qx * C1 * C1 + qv * ST * ST)
    p = (qx * C1 * e0 + qv * ST * e1) * iD
    if case == 2:
        case = 1 if p > hi else (-1 if p < lo else 0)
    dp = 0.0
    if case == 1:
        p = hi
    elif case == -1:
        p = lo
    else:
        dN = qx * (ST * e0 + C1 * C1 * v1) + qv * (CT * iT * e1 + ST * ST * v1)
        dD = 2.0 * C1 * S1 * iT * (qx + qv * iT * iT)
        dp = (dN - p * dD) * iD
    x2 = e0 - C1 * p  # x_2 - tx
    v2 = e1 - ST * p  # xdot_2 - tv
    dx2 = -ST * p - C1 * dp + C1 * v1
    dv2 = -CT * iT * p - ST * dp + ST * v1
    return (wx * x2 ** 2 + wv * v2 ** 2, 2.0 * wx * x2 * dx2 + 2.0 * wv * v2 * dv2, case)


# not inlined: called at many sites of the stage-2 searches, each would
# otherwise compile both planes' expressions again
@njit(cache=CACHE)
def seq_stage2_dc_any(v1: np.ndarray, C1: float, S1: float, prm: np.ndarray,
                      cases: int | np.int64) -> tuple[float, float, int | np.int64]:
    """The sequential stage-2 cost (:func:`seq_stage2_cs_any`, up to rounding)
    and its derivative in ``T_s1``, from ``C1 = cosh(T_s1 / T_c)`` and ``S1 =
    sinh(T_s1 / T_c)``, each plane's foothold case decided (``cases`` -1) or
    imposed; returns ``(J, J', cases)``, the cases coded as ``(c_x + 1) + 3
    (c_y + 1)`` (:func:`_stage2_plane_dc`)."""
    Tc = prm[TC]
    cx = 2 if cases < 0 else cases % 3 - 1
    J, dJ, cx = _stage2_plane_dc(v1[0], C1, S1, prm[QX], prm[QV], prm[XD], prm[VD],
                                 prm[PLO], prm[LMAX], prm[W2X], prm[W2V], Tc, cx)
    if v1.shape[0] == 1:
        return J, dJ, cx + 1
    cy = 2 if cases < 0 else cases // 3 - 1
    Jy, dJy, cy = _stage2_plane_dc(v1[1], C1, S1, prm[QYX], prm[QYV], prm[YL], prm[VYL],
                                   prm[LYMIN], prm[LYMAX], prm[W2YX], prm[W2YV], Tc, cy)
    return J + Jy, dJ + dJy, (cx + 1) + 3 * (cy + 1)


@njit(cache=CACHE)
def seq_stage2_any(v1: np.ndarray, T1: float, prm: np.ndarray) -> float:
    """The sequential stage-2 cost from ``(xdot_1,)`` (2-D) or
    ``(xdot_1, ydot_1)`` (3-D)."""
    Tc = prm[TC]
    return seq_stage2_cs_any(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm)


@njit(cache=CACHE, inline="always")
def _stage2_plane_grid(v1: float, C1: float, TS: float, ST: float, SS: float, qx: float,
                       qv: float, tx: float, tv: float, lo: float, hi: float, wx: float,
                       wv: float) -> float:
    """One plane's stage-2 cost (:func:`_stage2_plane_dc`'s) at a grid point
    of :func:`lutgen.solvers._search.stage2_grid`, from its ``C1``, ``TS = T_c
    S1``, ``ST = S1 / T_c`` and ``SS = ST^2``: one division."""
    e0 = TS * v1 - tx
    e1 = C1 * v1 - tv
    p = clip((qx * C1 * e0 + qv * ST * e1) / (qx * C1 * C1 + qv * SS), lo, hi)
    return wx * (e0 - C1 * p) ** 2 + wv * (e1 - ST * p) ** 2


@njit(cache=CACHE, inline="always")
def seq_stage2_grid_any(v1: np.ndarray, g: np.ndarray, i: int, prm: np.ndarray) -> float:
    """The stage-2 cost at point ``i`` of the grid ``g`` (:func:`seq_stage2_cs_any`
    up to rounding), from the grid's precomputed rows: the live search's
    value grid. The C export's ``grid_value`` is the same."""
    J = _stage2_plane_grid(v1[0], g[1, i], g[3, i], g[4, i], g[5, i], prm[QX], prm[QV],
                           prm[XD], prm[VD], prm[PLO], prm[LMAX], prm[W2X], prm[W2V])
    if v1.shape[0] == 1:
        return J
    return J + _stage2_plane_grid(v1[1], g[1, i], g[3, i], g[4, i], g[5, i], prm[QYX],
                                  prm[QYV], prm[YL], prm[VYL], prm[LYMIN], prm[LYMAX],
                                  prm[W2YX], prm[W2YV])


@njit(cache=CACHE, inline="always")
def seq_stage2_cs_any(v1: np.ndarray, C1: float, S1: float, prm: np.ndarray) -> float:
    """:func:`seq_stage2_any` from ``C1 = cosh(T_s1 / T_c)``, ``S1 = sinh(T_s1 / T_c)``."""
    if v1.shape[0] == 1:
        return _seq_stage2_cs(v1[0], C1, S1, prm)[0]
    return _seq_stage2_3d_cs(v1[0], v1[1], C1, S1, prm)


@njit(cache=CACHE, inline="always")
def _T0_of(u: float, ulo: float, uhi: float, lo0: float, T_max: float, Tc: float) -> float:
    """``T_s0`` of ``u = exp(T_s0/T_c)``, the interval's ends exactly."""
    if u == ulo:
        return lo0
    if u == uhi:
        return T_max
    return min(max(Tc * math.log(u), lo0), T_max)


@njit(cache=CACHE, inline="always")
def _case_coeffs(a: float, b: float, case: int, C1: float, S1: float, wx: float, wv: float,
                 tx: float, tv: float, plo: float, phi: float,
                 Tc: float) -> tuple[float, float, float, float]:
    """``(P, Q, R, S)`` in ``u`` of one plane's next-step error for a foothold
    case: 0 free (the relaxation, ``k (xdot_1 - v*)^2``), 1 at ``phi``, 2 at
    ``plo``."""
    aa = a / Tc
    bb = -b / Tc
    if case == 0:
        D = wx * C1 * C1 + wv * S1 * S1 / (Tc * Tc)
        k = wx * wv / D
        # the only xdot_1 from which a free foothold reaches (tx, tv) exactly
        vstar = C1 * tv - S1 * tx / Tc
        return (k * aa * aa, k * bb * bb, 2.0 * k * aa * (-vstar), 2.0 * k * bb * (-vstar))
    p = phi if case == 1 else plo
    ax = S1 * a
    bx = -S1 * b
    gx = -C1 * p - tx
    av = C1 * a / Tc
    bv = -C1 * b / Tc
    gv = -S1 * p / Tc - tv
    return (wx * ax * ax + wv * av * av, wx * bx * bx + wv * bv * bv,
            2.0 * (wx * ax * gx + wv * av * gv), 2.0 * (wx * bx * gx + wv * bv * gv))
