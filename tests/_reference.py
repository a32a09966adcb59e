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
    e1 = C0 * p0 + Tc * S0 * v0
    d1 = S0 * p0 / Tc + C0 * v0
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
