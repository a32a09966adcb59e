"""3-D solver benchmark: lutgen's 3-D solvers against scipy.optimize.minimize,
every one scored against an independent optimum.

Run: python benchmarks/bench_solvers_3d.py [--states N] [--scored K]

Times, in one run on the same random states (x, xdot, y, ydot) of the
paper's robot with LipParams3D's lateral defaults, half of them in left
stance, the scalar and batch 3-D holistic and sequential solvers, and SLSQP
on the same 4-variable problem (T_s0, T_s1, p_x, p_y) from the nominal start
(T_s0 = T_s1 = T_sd, p_x = x_d, p_y = w_d / 2). Each solver's own plans on
the first K states are scored against the brute force of
tests/_reference.py (a 401 x 401 grid over (T_s0, T_s1) with both exact
footholds, polished by L-BFGS-B; no code shared with lutgen): the share
whose cost exceeds it by more than 1e-9 relative, 1e-6 relative, and
1% + 1e-3. Times are the best of 3 runs (a shared machine only adds time).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe, timed
from scipy.optimize import Bounds, minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic_3d, cost_3d  # noqa: E402

from lutgen import (  # noqa: E402
    LipParams3D,
    plan_cost_3d,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_sequential_3d,
    solve_sequential_3d_batch,
)


def _slsqp(st: np.ndarray, stance: str, P: LipParams3D) -> tuple[float, ...]:
    s = 1.0 if stance == "right" else -1.0

    def f(v: np.ndarray) -> float:
        return plan_cost_3d(*st, v[0], v[1], v[2], s * v[3], P, stance)

    v0 = np.array([P.T_sd, P.T_sd, P.x_d[0], P.w_d / 2])
    bounds = Bounds([0.0, P.T_min, -P.L_max, P.Ly_min], [P.T_max, P.T_max, P.L_max, P.Ly_max])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(f, v0, method="SLSQP", bounds=bounds)
    v = np.clip(res.x, bounds.lb, bounds.ub)
    return float(v[0]), float(v[1]), float(v[2]), float(s * v[3])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=20000)
    ap.add_argument("--scored", type=int, default=200,
                    help="states scored against the brute force and given to SLSQP")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    P = LipParams3D()
    rng = np.random.default_rng(args.seed)
    n = args.states
    k = min(n, args.scored)
    st = np.column_stack([rng.uniform(-0.45, 0.45, n), rng.uniform(-1.8, 1.8, n),
                          rng.uniform(-0.2, 0.45, n), rng.uniform(-1.2, 1.2, n)])
    stance = np.where(rng.random(n) < 0.5, "right", "left")
    for f in (solve_holistic_3d, solve_sequential_3d):  # compile outside the timing
        f(0.0, 0.0, 0.0, 0.0, P)
    solve_holistic_3d_batch(st[:5], P, stance=stance[:5].tolist())
    solve_sequential_3d_batch(st[:5], P, stance=stance[:5].tolist())

    plans: dict[str, np.ndarray] = {}
    times: dict[str, float] = {}
    for name, batch in (("holistic", solve_holistic_3d_batch),
                        ("sequential", solve_sequential_3d_batch)):
        b, t = timed(lambda batch=batch: batch(st, P, stance=stance.tolist()), 3)
        plans[f"lutgen solve_{name}_3d_batch"] = np.column_stack([b.T_s0, b.T_s1, b.p_x, b.p_y])
        times[f"lutgen solve_{name}_3d_batch"] = t / n
    m = min(n, 5000)
    for name, one in (("holistic", solve_holistic_3d), ("sequential", solve_sequential_3d)):
        res, t = timed(lambda one=one: [one(*row, P, stance=s)
                                        for row, s in zip(st[:m], stance[:m], strict=True)], 3)
        plans[f"lutgen solve_{name}_3d (scalar)"] = np.array([[r.T_s0, r.T_s1, r.p_x, r.p_y]
                                                              for r in res])
        times[f"lutgen solve_{name}_3d (scalar)"] = t / m
    res, t = timed(lambda: [_slsqp(row, s, P) for row, s in zip(st[:k], stance[:k],
                                                                 strict=True)], 3)
    plans["scipy minimize SLSQP"] = np.array(res)
    times["scipy minimize SLSQP"] = t / k

    print(f"brute force on {k} states ...", file=sys.stderr)
    ref = np.array([brute_holistic_3d(row, P, 0.0, n=401, stance=s)
                    for row, s in zip(st[:k], stance[:k], strict=True)])
    t_slsqp = times["scipy minimize SLSQP"]
    print(describe())
    print(f"states: {n} timed (scalar: {m}, SLSQP: {k}); {k} scored against the brute force; "
          "paper robot, LipParams3D defaults, half in left stance")
    print(f"{'solver':36s} {'us/state':>9s} {'states/s':>9s} {'worse>1e-9':>11s} "
          f"{'worse>1e-6':>11s} {'worse>1%':>9s} {'vs SLSQP':>9s}")
    for name in ("lutgen solve_holistic_3d (scalar)", "lutgen solve_holistic_3d_batch",
                 "lutgen solve_sequential_3d (scalar)", "lutgen solve_sequential_3d_batch",
                 "scipy minimize SLSQP"):
        v = plans[name][:k]
        cost = np.array([cost_3d(row, *plan, P, s) for row, plan, s in
                         zip(st[:k], v, stance[:k], strict=True)])
        shares = [float(np.mean(cost > ref * (1 + r) + a)) for r, a in
                  ((1e-9, 1e-12), (1e-6, 1e-9), (0.01, 1e-3))]
        tt = times[name]
        print(f"{name:36s} {tt * 1e6:9.1f} {1 / tt:9.0f} {100 * shares[0]:10.2f}% "
              f"{100 * shares[1]:10.2f}% {100 * shares[2]:8.2f}% {t_slsqp / tt:8.0f}x")


if __name__ == "__main__":
    main()
