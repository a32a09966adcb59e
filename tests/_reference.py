"""Independent brute-force references for the solver tests.

Written with numpy and scipy only, from the paper's equations, sharing no
code with lutgen's kernels.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from lutgen import LipParams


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
        p = np.clip(p, -P.L_max, P.L_max)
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
