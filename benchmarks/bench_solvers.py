"""Solver benchmark: lutgen's solvers against scipy.optimize.minimize.

Run: python benchmarks/bench_solvers.py [--states N] [--scipy-states M]

Times, in one run on the same random states of the paper's setup, the
scalar and batch holistic and sequential solvers, and SLSQP and
trust-constr on the same 3-variable problem from the nominal start
(T_s0 = T_s1 = T_sd, p = x_d). Prints each one's time per state and the
share of states where it ends worse than the global optimum.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe
from scipy.optimize import Bounds, minimize

from lutgen import (
    LipParams,
    plan_cost,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)


def _scipy_solve(method: str, x: float, xd: float, P: LipParams) -> float:
    def f(v: np.ndarray) -> float:
        return plan_cost(x, xd, v[0], v[1], v[2], P)

    v0 = np.array([P.T_sd, P.T_sd, P.x_d[0]])
    bounds = Bounds([0.0, P.T_min, -P.L_max], [P.T_max, P.T_max, P.L_max])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(f, v0, method=method, bounds=bounds)
    v = np.clip(res.x, bounds.lb, bounds.ub)
    return f(v)



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=20000, help="random states (default 20000)")
    ap.add_argument("--scipy-states", type=int, default=300,
                    help="states given to the scipy solvers (default 300; they are slow)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    P = LipParams()
    rng = np.random.default_rng(args.seed)
    n = args.states
    st = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-2.0, 2.0, n)])
    # warm the compiled kernels so that compile time is not timed
    solve_holistic_batch(st[:10], P)
    solve_sequential_batch(st[:10], P)

    t = time.perf_counter()
    ref = solve_holistic_batch(st, P)
    t_hb = (time.perf_counter() - t) / n
    t = time.perf_counter()
    seq = solve_sequential_batch(st, P)
    t_sb = (time.perf_counter() - t) / n

    m = min(n, 5000)
    t = time.perf_counter()
    for x, xd in st[:m]:
        solve_holistic(x, xd, P)
    t_hs = (time.perf_counter() - t) / m
    t = time.perf_counter()
    for x, xd in st[:m]:
        solve_sequential(x, xd, P)
    t_ss = (time.perf_counter() - t) / m

    def worse(costs: np.ndarray, k: int) -> tuple[float, float]:
        r = ref.cost[:k]
        return (float(np.mean(costs > r * (1 + 1e-6) + 1e-9)),
                float(np.mean(costs > r * 1.01 + 1e-3)))

    rows = [
        ("lutgen solve_holistic (scalar)", t_hs, worse(ref.cost, n)),
        ("lutgen solve_holistic_batch", t_hb, worse(ref.cost, n)),
        ("lutgen solve_sequential (scalar)", t_ss, worse(seq.cost, n)),
        ("lutgen solve_sequential_batch", t_sb, worse(seq.cost, n)),
    ]
    k = min(n, args.scipy_states)
    for method in ("SLSQP", "trust-constr"):
        t = time.perf_counter()
        costs = np.array([_scipy_solve(method, x, xd, P) for x, xd in st[:k]])
        rows.append((f"scipy minimize {method}", (time.perf_counter() - t) / k, worse(costs, k)))

    print(describe())
    print(f"states: {n} (scipy: {k}), paper setup, x in [-0.5, 0.5], xdot in [-2, 2]")
    print(f"{'solver':34s} {'us/state':>9s} {'states/s':>9s} {'worse>1e-6':>11s}"
          f" {'worse>1%':>9s} {'time / batch holistic':>22s}")
    for name, tt, (w6, w1) in rows:
        print(f"{name:34s} {tt * 1e6:9.1f} {1 / tt:9.0f} {100 * w6:10.2f}% {100 * w1:8.2f}%"
              f" {tt / t_hb:22.2f}")


if __name__ == "__main__":
    main()
