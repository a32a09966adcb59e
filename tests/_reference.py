"""Independent brute-force references for the solver tests.

Written with numpy and scipy only, from the paper's equations, sharing no
code with lutgen's kernels.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from lutgen import LipParams, LipParams3D


def _objective(x, xd, T0, T1, P: LipParams, p=None):
    """Holistic objective; with p=None the exact clipped W2 foothold."""
    Tc = P.T_c
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    x1 = C0 * x + Tc * S0 * xd
    v1 = S0 * x / Tc + C0 * xd
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    A = np.stack(np.broadcast_arrays(-C1, -S1 / Tc))
    B = np.stack(np.broadcast_arrays(Tc * S1 * v1, C1 * v1))
    xdv = np.array(P.x_d).reshape((2,) + (1,) * np.ndim(T1 * T0))
    w = np.array(P.W2).reshape(xdv.shape)
    if p is None:
        e = B - xdv
        p = -(w * A * e).sum(0) / (w * A * A).sum(0)
        p = np.clip(p, *P.foothold_bounds)
    x2 = A * p + B
    J = (
        P.W1[0] * (x1 - P.x_d[0]) ** 2
        + P.W1[1] * (v1 - P.x_d[1]) ** 2
        + (w * (x2 - xdv) ** 2).sum(0)
    )
    return J, p


def brute_holistic(x, xd, P: LipParams, lo0=0.0, n=601):
    """Dense (T0, T1) grid with the exact foothold, polished by L-BFGS-B."""
    T0 = np.linspace(lo0, P.T_max, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    J, _ = _objective(x, xd, T0, T1, P)
    i, j = np.unravel_index(np.argmin(J), J.shape)
    best = float(J[i, j])
    if P.T_max > P.T_min:
        res = minimize(
            lambda v: float(_objective(x, xd, v[0], v[1], P)[0]),
            x0=[T0[i, 0], T1[0, j]],
            method="L-BFGS-B",
            bounds=[(lo0, P.T_max), (P.T_min, P.T_max)],
        )
        best = min(best, float(res.fun))
    return best


def holistic_cost(x, xd, T0, T1, p, P: LipParams) -> float:
    return float(_objective(x, xd, np.float64(T0), np.float64(T1), P, p=np.float64(p))[0])


def stage1_cost(x, xd, T0, P: LipParams) -> float:
    """|x_1 - x_d|^2_W1 of the sequential stage 1."""
    Tc, (xdes, vdes) = P.T_c, P.x_d
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    return float(P.W1[0] * (C0 * x + Tc * S0 * xd - xdes) ** 2
                 + P.W1[1] * (S0 * x / Tc + C0 * xd - vdes) ** 2)


def stage2_cost(v1, T1, P: LipParams) -> tuple[float, float]:
    """|x_2 - x_d|^2_W2 of the sequential stage 2 with the Q-weighted
    least-squares foothold clipped to the bound; returns (cost, p)."""
    Tc, (xdes, vdes), q = P.T_c, P.x_d, P.Q_eff
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    e0, e1 = Tc * S1 * v1 - xdes, C1 * v1 - vdes
    p = (q[0] * C1 * e0 + q[1] * S1 / Tc * e1) / (q[0] * C1**2 + q[1] * S1**2 / Tc**2)
    p = min(max(float(p), P.foothold_bounds[0]), P.foothold_bounds[1])
    return float(P.W2[0] * (e0 - C1 * p) ** 2 + P.W2[1] * (e1 - S1 * p / Tc) ** 2), p


def brute_stage1(x, xd, P: LipParams, lo0=0.0, n=4001) -> float:
    """Minimum of stage 1 over T_s0 in [lo0, T_max]: dense grid, then bounded Brent."""
    best = min(stage1_cost(x, xd, t, P) for t in np.linspace(lo0, P.T_max, n))
    if P.T_max > lo0:
        res = minimize_scalar(lambda t: stage1_cost(x, xd, t, P), bounds=(lo0, P.T_max),
                              method="bounded")
        best = min(best, float(res.fun))
    return best


def brute_stage2(v1, P: LipParams, n=4001) -> float:
    """Minimum of stage 2 over T_s1 in [T_min, T_max] from xdot_1 = v1."""
    best = min(stage2_cost(v1, t, P)[0] for t in np.linspace(P.T_min, P.T_max, n))
    if P.T_max > P.T_min:
        res = minimize_scalar(lambda t: stage2_cost(v1, t, P)[0], bounds=(P.T_min, P.T_max),
                              method="bounded")
        best = min(best, float(res.fun))
    return best


# --- 3-D: sagittal and lateral planes, one timing (docs/solvers.md) -----------

def _plane(p0, v0, T0, T1, Tc, w1, w2, t1, t2, lo, hi, p=None):
    """One plane's two step errors for durations T0, T1 (broadcast), with the
    exact W2-weighted foothold clipped to [lo, hi] (or the given p)."""
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    return plane_from_touchdown(C0 * p0 + Tc * S0 * v0, S0 * p0 / Tc + C0 * v0, T1, Tc, w1, w2,
                                t1, t2, lo, hi, p)


def plane_from_touchdown(e1, d1, T1, Tc, w1, w2, t1, t2, lo, hi, p=None):
    """:func:`_plane` from the state ``(e1, d1)`` at the touchdown (however
    the current step got there)."""
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    # x_2 = -C1 p + Tc S1 d1, xdot_2 = -S1 p / Tc + C1 d1
    b0, b1 = Tc * S1 * d1 - t2[0], C1 * d1 - t2[1]
    if p is None:
        p = (w2[0] * C1 * b0 + w2[1] * S1 / Tc * b1) / (w2[0] * C1**2 + w2[1] * S1**2 / Tc**2)
        p = np.clip(p, lo, hi)
    J = (w1[0] * (e1 - t1[0]) ** 2 + w1[1] * (d1 - t1[1]) ** 2
         + w2[0] * (b0 - C1 * p) ** 2 + w2[1] * (b1 - S1 * p / Tc) ** 2)
    return J, p


def lateral_targets(P, stance="right"):
    """The periodic gait's lateral end-of-step states ``(y_R, y_L)`` of the
    current and the next step, in the current stance's mirror frame, found
    as the fixed point of two LIP steps (not from lutgen's closed form): the
    next foot lands ``w_d + u`` to the side of the stance foot, the one after
    ``w_d - u`` back, ``u = v_y T_sd`` (negated for a left stance)."""
    u = (1.0 if stance == "right" else -1.0) * getattr(P, "v_y", 0.0) * P.T_sd
    Tc, T = P.T_c, P.T_sd
    F = np.array([[np.cosh(T / Tc), Tc * np.sinh(T / Tc)],
                  [np.sinh(T / Tc) / Tc, np.cosh(T / Tc)]])
    e = np.array([1.0, 0.0])
    dL, dR = P.w_d + u, P.w_d - u
    # X_L = F (X_R - e dL) (the next stance starts dL to the side), and
    # X_R = F (X_L + e dR) (the one after dR back): 4 linear equations
    A = np.block([[-F, np.eye(2)], [np.eye(2), -F]])
    b = np.concatenate([-F @ e * dL, F @ e * dR])
    z = np.linalg.solve(A, b)
    return z[:2], z[2:]


def objective_3d(st, T0, T1, P, px=None, py=None, stance="right"):
    """The 3-D holistic objective of a state in the current stance's mirror
    frame; with px/py None the exact clipped footholds. Returns (J, px, py)."""
    x, xd, y, yd = st
    yR, yL = lateral_targets(P, stance)
    Jx, px = _plane(x, xd, T0, T1, P.T_c, P.W1, P.W2, P.x_d, P.x_d, *P.foothold_bounds, px)
    Jy, py = _plane(y, yd, T0, T1, P.T_c, P.W1y, P.W2y, yR, yL, P.Ly_min, P.Ly_max, py)
    return Jx + Jy, px, py


def brute_holistic_3d(st, P, lo0=0.0, n=401, stance="right"):
    """Dense (T0, T1) grid with both exact footholds, polished by L-BFGS-B."""
    s = 1.0 if stance == "right" else -1.0
    st = (st[0], st[1], s * st[2], s * st[3])
    T0 = np.linspace(lo0, P.T_max, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    J, _, _ = objective_3d(st, T0, T1, P, stance=stance)
    i, j = np.unravel_index(np.argmin(J), J.shape)
    best = float(J[i, j])
    if P.T_max > P.T_min:
        res = minimize(lambda v: float(objective_3d(st, v[0], v[1], P, stance=stance)[0]),
                       x0=[T0[i, 0], T1[0, j]], method="L-BFGS-B",
                       bounds=[(lo0, P.T_max), (P.T_min, P.T_max)])
        best = min(best, float(res.fun))
    return best


def cost_3d(st, T0, T1, px, py, P, stance="right") -> float:
    s = 1.0 if stance == "right" else -1.0
    st = (st[0], st[1], s * st[2], s * st[3])
    return float(objective_3d(st, np.float64(T0), np.float64(T1), P, np.float64(px),
                              np.float64(s * py), stance)[0])


def stage2_reference(P, v1, w1, stance="right"):
    """The stage-2 cost of T_s1 from the end-of-step velocities, written
    out again (not lutgen's): each plane's Q-weighted least-squares foothold
    clipped to its bounds, the W2-weighted second-step error. ``w1 = None``
    is the planar problem; ``w1`` in the ``stance``'s mirror frame."""
    Tc = P.T_c
    yL = lateral_targets(P, stance)[1] if w1 is not None else None

    def f(T1):
        C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
        planes = [(v1, P.x_d, P.W2, P.Q_eff, *P.foothold_bounds)]
        if w1 is not None:
            planes.append((w1, yL, P.W2y, P.Qy_eff, P.Ly_min, P.Ly_max))
        out = 0.0
        for d1, t, w2, q, lo, hi in planes:
            b0, b1 = Tc * S1 * d1 - t[0], C1 * d1 - t[1]
            p = (q[0] * C1 * b0 + q[1] * S1 / Tc * b1) / (q[0] * C1**2 + q[1] * S1**2 / Tc**2)
            p = np.clip(p, lo, hi)
            out = out + w2[0] * (b0 - C1 * p) ** 2 + w2[1] * (b1 - S1 * p / Tc) ** 2
        return out

    return f


def stage2_optimum(P, ref, n=4001):
    """The least of ``ref`` (:func:`stage2_reference`) on an ``n``-point grid
    over [T_min, T_max], polished by bounded Brent around it."""
    ts = np.linspace(P.T_min, P.T_max, n)
    vals = ref(ts)
    i = int(np.argmin(vals))
    return min(vals[i], minimize_scalar(ref, bounds=(ts[max(i - 1, 0)], ts[min(i + 1, n - 1)]),
                                        method="bounded").fun)


def wide_robot(rng):
    """A random robot of the kind where the sequential stage 2 has narrow
    dips: a short reach and foothold weights Q far from W2 (both planes)."""
    return LipParams3D(z_c=rng.uniform(0.5, 1.2), T_min=rng.uniform(0.1, 0.6),
                       T_max=rng.uniform(0.7, 2.5), L_max=rng.uniform(0.05, 0.6),
                       v_d=rng.uniform(-0.5, 1.2), T_sd=rng.uniform(0.3, 1.0),
                       W2=tuple(rng.uniform(0.1, 50, 2)), Q=tuple(rng.uniform(0.1, 50, 2)),
                       Ly_min=rng.uniform(-0.1, 0.1), Ly_max=rng.uniform(0.12, 0.5),
                       w_d=rng.uniform(0.0, 0.4), W2y=tuple(rng.uniform(0.1, 50, 2)),
                       Qy=tuple(rng.uniform(0.1, 50, 2)), v_y=rng.uniform(-0.3, 0.3))


# --- the friction cone (2-D): |c - p| <= r over the plan (docs/solvers.md) ---

def _p_interval(v1, C1, S1, Tc, r, lo, hi):
    """The footholds with |p| <= r and |x_2| = |-C1 p + Tc S1 v1| <= r in the
    box [lo, hi]: an interval (empty when its ends cross)."""
    d = Tc * S1 * v1
    return np.maximum(np.maximum(lo, -r), (d - r) / C1), np.minimum(np.minimum(hi, r), (d + r) / C1)


def cone_objective(x, xd, T0, T1, P: LipParams, r, weights=None):
    """Holistic objective (broadcast over T0, T1) with the foothold that
    minimises the ``weights``-weighted (W2 by default) next-step error inside
    the cone of radius ``r``; inf where no foothold keeps the plan inside.
    Returns (J, p)."""
    Tc, (xdes, vdes) = P.T_c, P.x_d
    q = P.W2 if weights is None else weights
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    x1 = C0 * x + Tc * S0 * xd
    v1 = S0 * x / Tc + C0 * xd
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    e0, e1 = Tc * S1 * v1 - xdes, C1 * v1 - vdes
    p = (q[0] * C1 * e0 + q[1] * S1 / Tc * e1) / (q[0] * C1**2 + q[1] * S1**2 / Tc**2)
    lo, hi = _p_interval(v1, C1, S1, Tc, r, *P.foothold_bounds)
    p = np.minimum(np.maximum(p, lo), hi)
    J = (P.W1[0] * (x1 - xdes) ** 2 + P.W1[1] * (v1 - vdes) ** 2
         + P.W2[0] * (e0 - C1 * p) ** 2 + P.W2[1] * (e1 - S1 * p / Tc) ** 2)
    ok = (np.abs(x1) <= r) & (lo <= hi)
    return np.where(ok, J, np.inf), p


def cone_reach(x, xd, T0, T1, p, P: LipParams) -> float:
    """The largest |c - p| of a plan over the rest of this step and the next,
    sampled densely along both steps (not only at their ends)."""
    Tc = P.T_c
    t = np.linspace(0.0, 1.0, 2001)
    s0 = T0 * t
    xa = np.cosh(s0 / Tc) * x + Tc * np.sinh(s0 / Tc) * xd
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    v1 = S0 * x / Tc + C0 * xd
    s1 = T1 * t
    xb = -np.cosh(s1 / Tc) * p + Tc * np.sinh(s1 / Tc) * v1
    return float(max(np.abs(xa).max(), np.abs(xb).max()))


def brute_holistic_cone(x, xd, P: LipParams, r=None, lo0=0.0, n=801):
    """The least holistic cost inside the cone of radius ``r`` (the params'
    by default): a dense (T0, T1) grid with the exact foothold, then SLSQP in
    (T0, T1, p) with the cone's inequalities as constraints from the best
    grid points; inf when no grid point has a plan inside."""
    r = P.cone_radius if r is None else r
    T0 = np.linspace(lo0, P.T_max, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    J, p = cone_objective(x, xd, T0, T1, P, r)
    best = float(J.min())
    if not np.isfinite(best):
        return best
    Tc = P.T_c
    lo, hi = P.foothold_bounds

    def ends(v):
        C0, S0 = np.cosh(v[0] / Tc), np.sinh(v[0] / Tc)
        x1 = C0 * x + Tc * S0 * xd
        v1 = S0 * x / Tc + C0 * xd
        C1, S1 = np.cosh(v[1] / Tc), np.sinh(v[1] / Tc)
        return x1, v1, -C1 * v[2] + Tc * S1 * v1, -S1 * v[2] / Tc + C1 * v1

    def f(v):
        x1, v1, x2, v2 = ends(v)
        return (P.W1[0] * (x1 - P.x_d[0]) ** 2 + P.W1[1] * (v1 - P.x_d[1]) ** 2
                + P.W2[0] * (x2 - P.x_d[0]) ** 2 + P.W2[1] * (v2 - P.x_d[1]) ** 2)

    def g(v):
        x1, _, x2, _ = ends(v)
        return np.array([r - x1, r + x1, r - v[2], r + v[2], r - x2, r + x2])

    order = np.argsort(J, axis=None)[:5]
    for k in order:
        i, j = np.unravel_index(k, J.shape)
        if not np.isfinite(J[i, j]):
            continue
        res = minimize(f, x0=[T0[i, 0], T1[0, j], p[i, j]], method="SLSQP",
                       bounds=[(lo0, P.T_max), (P.T_min, P.T_max), (lo, hi)],
                       constraints=[{"type": "ineq", "fun": g}], options={"ftol": 1e-14,
                                                                         "maxiter": 200})
        if res.success and (g(res.x) >= -1e-12).all():
            best = min(best, float(res.fun))
    return best


def brute_least_radius(x, xd, P: LipParams, lo0=0.0, n=241):
    """The least max |c - p| over plans (T0, T1, p) on a dense 3-D grid: an
    upper bound of the least radius of a cone some plan stays inside."""
    Tc = P.T_c
    T0 = np.linspace(lo0, P.T_max, n)[:, None, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :, None]
    p = np.linspace(*P.foothold_bounds, 4 * n + 1)[None, None, :]
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    x1 = C0 * x + Tc * S0 * xd
    v1 = S0 * x / Tc + C0 * xd
    x2 = -np.cosh(T1 / Tc) * p + Tc * np.sinh(T1 / Tc) * v1
    reach = np.maximum(np.maximum(np.abs(x1), np.abs(p)), np.abs(x2))
    return float(max(abs(x), reach.min()))


def brute_stage1_cone(x, xd, P: LipParams, r, lo0=0.0, n=20001):
    """The sequential stage 1 inside the cone: the least |x_1 - x_d|^2_W1
    over a dense T0 grid among the T0 that end inside the cone with some
    next step (a dense T1 grid) that stays inside, polished by bounded Brent
    beside the best point; returns (cost, T0 of the best point)."""
    Tc = P.T_c
    T0 = np.linspace(lo0, P.T_max, n)
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    x1 = C0 * x + Tc * S0 * xd
    v1 = S0 * x / Tc + C0 * xd
    T1 = np.linspace(P.T_min, P.T_max, 201)[:, None]
    lo, hi = _p_interval(v1[None, :], np.cosh(T1 / Tc), np.sinh(T1 / Tc), Tc, r,
                         *P.foothold_bounds)
    ok = (np.abs(x1) <= r) & (lo <= hi).any(0)
    f = np.array([stage1_cost(x, xd, t, P) for t in T0])
    f = np.where(ok, f, np.inf)
    i = int(np.argmin(f))
    return float(f[i]), float(T0[i])


def stage2_cost_cone(v1, T1, P: LipParams, r):
    """|x_2 - x_d|^2_W2 of the sequential stage 2 (broadcast over T1) with
    the Q-weighted least-squares foothold clipped to the footholds that keep
    the plan inside the cone of radius ``r``; inf where none does."""
    Tc, (xdes, vdes), q = P.T_c, P.x_d, P.Q_eff
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    e0, e1 = Tc * S1 * v1 - xdes, C1 * v1 - vdes
    p = (q[0] * C1 * e0 + q[1] * S1 / Tc * e1) / (q[0] * C1**2 + q[1] * S1**2 / Tc**2)
    lo, hi = _p_interval(v1, C1, S1, Tc, r, *P.foothold_bounds)
    p = np.minimum(np.maximum(p, lo), hi)
    J = P.W2[0] * (e0 - C1 * p) ** 2 + P.W2[1] * (e1 - S1 * p / Tc) ** 2
    return np.where(lo <= hi, J, np.inf)


def brute_stage2_cone(v1, P: LipParams, r, n=20001) -> float:
    """The sequential stage 2 inside the cone: the least stage-2 cost over a
    dense T1 grid on [T_min, T_max] among the T1 some foothold keeps inside,
    polished by bounded Brent between the best point's neighbours."""
    T1 = np.linspace(P.T_min, P.T_max, n)
    f = stage2_cost_cone(v1, T1, P, r)
    i = int(np.argmin(f))
    best = float(f[i])
    a, b = T1[max(i - 1, 0)], T1[min(i + 1, n - 1)]
    if best < np.inf and b > a:
        res = minimize_scalar(lambda t: float(stage2_cost_cone(v1, t, P, r)), bounds=(a, b),
                              method="bounded")
        best = min(best, float(res.fun))
    return best


def _plane_cone(p0, v0, T0, T1, Tc, w1, w2, t1, t2, lo, hi, r):
    """One plane's two step errors (broadcast over T0, T1) with the exact
    W2-weighted foothold inside the cone of radius r; inf where none is."""
    C0, S0 = np.cosh(T0 / Tc), np.sinh(T0 / Tc)
    e1 = C0 * p0 + Tc * S0 * v0
    d1 = S0 * p0 / Tc + C0 * v0
    C1, S1 = np.cosh(T1 / Tc), np.sinh(T1 / Tc)
    b0, b1 = Tc * S1 * d1 - t2[0], C1 * d1 - t2[1]
    p = (w2[0] * C1 * b0 + w2[1] * S1 / Tc * b1) / (w2[0] * C1**2 + w2[1] * S1**2 / Tc**2)
    plo, phi = _p_interval(d1, C1, S1, Tc, r, lo, hi)
    p = np.minimum(np.maximum(p, plo), phi)
    J = (w1[0] * (e1 - t1[0]) ** 2 + w1[1] * (d1 - t1[1]) ** 2
         + w2[0] * (b0 - C1 * p) ** 2 + w2[1] * (b1 - S1 * p / Tc) ** 2)
    return np.where((np.abs(e1) <= r) & (plo <= phi), J, np.inf), p


def brute_holistic_3d_cone(st, P, r=None, lo0=0.0, n=401):
    """The least 3-D holistic cost (right stance) with both planes inside the
    pyramid |x|, |y| <= r: a dense (T0, T1) grid with both exact footholds,
    then SLSQP in (T0, T1, p_x, p_y) with the 12 inequalities; inf when no
    grid point has a plan inside."""
    r = P.cone_radius if r is None else r
    x, xd, y, yd = st
    yR, yL = lateral_targets(P)
    Tc = P.T_c
    T0 = np.linspace(lo0, P.T_max, n)[:, None]
    T1 = np.linspace(P.T_min, P.T_max, n)[None, :]
    Jx, px = _plane_cone(x, xd, T0, T1, Tc, P.W1, P.W2, P.x_d, P.x_d, *P.foothold_bounds, r)
    Jy, py = _plane_cone(y, yd, T0, T1, Tc, P.W1y, P.W2y, yR, yL, P.Ly_min, P.Ly_max, r)
    J = Jx + Jy
    best = float(J.min())
    if not np.isfinite(best):
        return best

    def ends(v):
        C0, S0 = np.cosh(v[0] / Tc), np.sinh(v[0] / Tc)
        C1, S1 = np.cosh(v[1] / Tc), np.sinh(v[1] / Tc)
        out = []
        for p0, v0, p in ((x, xd, v[2]), (y, yd, v[3])):
            e1, d1 = C0 * p0 + Tc * S0 * v0, S0 * p0 / Tc + C0 * v0
            out.append((e1, d1, -C1 * p + Tc * S1 * d1, -S1 * p / Tc + C1 * d1))
        return out

    def f(v):
        (x1, v1, x2, v2), (y1, w1, y2, w2) = ends(v)
        return (P.W1[0] * (x1 - P.x_d[0]) ** 2 + P.W1[1] * (v1 - P.x_d[1]) ** 2
                + P.W2[0] * (x2 - P.x_d[0]) ** 2 + P.W2[1] * (v2 - P.x_d[1]) ** 2
                + P.W1y[0] * (y1 - yR[0]) ** 2 + P.W1y[1] * (w1 - yR[1]) ** 2
                + P.W2y[0] * (y2 - yL[0]) ** 2 + P.W2y[1] * (w2 - yL[1]) ** 2)

    def g(v):
        (x1, _, x2, _), (y1, _, y2, _) = ends(v)
        q = np.array([x1, v[2], x2, y1, v[3], y2])
        return np.concatenate([r - q, r + q])

    for k in np.argsort(J, axis=None)[:5]:
        i, j = np.unravel_index(k, J.shape)
        if not np.isfinite(J[i, j]):
            continue
        res = minimize(f, x0=[T0[i, 0], T1[0, j], px[i, j], py[i, j]], method="SLSQP",
                       bounds=[(lo0, P.T_max), (P.T_min, P.T_max), P.foothold_bounds,
                               (P.Ly_min, P.Ly_max)],
                       constraints=[{"type": "ineq", "fun": g}],
                       options={"ftol": 1e-14, "maxiter": 200})
        if res.success and (g(res.x) >= -1e-12).all():
            best = min(best, float(res.fun))
    return best


def cone_reach_3d(st, T0, T1, px, py, P) -> float:
    """The largest of |x - p_x| and |y - p_y| along both steps of a 3-D plan
    (right stance), sampled densely."""
    return max(cone_reach(st[0], st[1], T0, T1, px, P), cone_reach(st[2], st[3], T0, T1, py, P))
