"""Solver benchmark: lutgen's solvers against scipy.optimize.minimize, every
one scored against an independent optimum.

Run: python benchmarks/bench_solvers.py [--states N] [--scored K]

Times, in one run on the same random states of the paper's setup, the
scalar and batch holistic and sequential solvers, and SLSQP and
trust-constr on the same 3-variable problem from the nominal start
(T_s0 = T_s1 = T_sd, p = x_d). Each solver's own plans on the first K
states are scored against the brute force of tests/_reference.py (an
801 x 801 grid over (T_s0, T_s1) with the exact foothold, polished by
L-BFGS-B; it shares no code with lutgen): the share of states where the
plan's cost exceeds the brute-force optimum by more than 1e-9 relative,
1e-6 relative, and 1% + 1e-3. The sequential rows are also scored against
brute forces of their own two stages (4001-point grids polished by Brent).
lutgen's times are the best of 3 runs; scipy's are of one.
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

from _reference import (  # noqa: E402
    brute_holistic,
    brute_stage1,
    brute_stage2,
    holistic_cost,
    stage1_cost,
    stage2_cost,
)

from lutgen import (  # noqa: E402
    LipParams,
    plan_cost,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)


def _scipy_solve(method: str, x: float, xd: float, P: LipParams) -> tuple[float, float, float]:
    def f(v: np.ndarray) -> float:
        return plan_cost(x, xd, v[0], v[1], v[2], P)

    v0 = np.array([P.T_sd, P.T_sd, P.x_d[0]])
    bounds = Bounds([0.0, P.T_min, -P.L_max], [P.T_max, P.T_max, P.L_max])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(f, v0, method=method, bounds=bounds)
    v = np.clip(res.x, bounds.lb, bounds.ub)
    return float(v[0]), float(v[1]), float(v[2])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=20000,
                    help="random states timed per lutgen solver (default 20000)")
    ap.add_argument("--scored", type=int, default=300,
                    help="states scored against the brute force, and given to the scipy "
                    "solvers (default 300; both are slow)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    P = LipParams()
    rng = np.random.default_rng(args.seed)
    n = args.states
    k = min(n, args.scored)
    st = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-2.0, 2.0, n)])
    # warm the compiled kernels so that compile time is not timed
    solve_holistic_batch(st[:10], P)
    solve_sequential_batch(st[:10], P)
    solve_holistic(0.0, 0.0, P)
    solve_sequential(0.0, 0.0, P)

    # each solver's own plans (T_s0, T_s1, p) on the states it was timed on
    plans: dict[str, np.ndarray] = {}
    times: dict[str, float] = {}
    for name, batch in (("holistic", solve_holistic_batch), ("sequential",
                                                             solve_sequential_batch)):
        b, t = timed(lambda batch=batch: batch(st, P), 3)
        plans[f"lutgen solve_{name}_batch"] = np.column_stack([b.T_s0, b.T_s1, b.p])
        times[f"lutgen solve_{name}_batch"] = t / n
    m = min(n, 5000)
    for name, one in (("holistic", solve_holistic), ("sequential", solve_sequential)):
        res, t = timed(lambda one=one: [one(x, xd, P) for x, xd in st[:m]], 3)
        plans[f"lutgen solve_{name} (scalar)"] = np.array([[s.T_s0, s.T_s1, s.p] for s in res])
        times[f"lutgen solve_{name} (scalar)"] = t / m
    for method in ("SLSQP", "trust-constr"):
        res, t = timed(lambda method=method: [_scipy_solve(method, x, xd, P)
                                               for x, xd in st[:k]])
        plans[f"scipy minimize {method}"] = np.array(res)
        times[f"scipy minimize {method}"] = t / k

    # the independent optimum of the first k states
    print(f"brute force on {k} states ...", file=sys.stderr)
    ref = np.array([brute_holistic(x, xd, P, 0.0, n=801) for x, xd in st[:k]])
    order = ["lutgen solve_holistic (scalar)", "lutgen solve_holistic_batch",
             "lutgen solve_sequential (scalar)", "lutgen solve_sequential_batch",
             "scipy minimize SLSQP", "scipy minimize trust-constr"]
    t_hb = times["lutgen solve_holistic_batch"]

    print(describe())
    print(f"states: {n} timed (scalar: {m}, scipy: {k}); {k} scored against the brute force; "
          "paper setup, x in [-0.5, 0.5], xdot in [-2, 2]")
    print(f"{'solver':34s} {'us/state':>9s} {'states/s':>9s} {'worse>1e-9':>11s} "
          f"{'worse>1e-6':>11s} {'worse>1%':>9s} {'time / batch holistic':>22s}")
    for name in order:
        v = plans[name][:k]
        cost = np.array([holistic_cost(x, xd, *row, P) for (x, xd), row in zip(st[:k], v,
                                                                                 strict=True)])
        shares = [float(np.mean(cost > ref * (1 + r) + a)) for r, a in
                  ((1e-9, 1e-12), (1e-6, 1e-9), (0.01, 1e-3))]
        t = times[name]
        print(f"{name:34s} {t * 1e6:9.1f} {1 / t:9.0f} {100 * shares[0]:10.2f}% "
              f"{100 * shares[1]:10.2f}% {100 * shares[2]:8.2f}% {t / t_hb:22.2f}")

    # the sequential approach's own problem: each stage against its brute force
    for name in ("lutgen solve_sequential (scalar)", "lutgen solve_sequential_batch"):
        worse1 = worse2 = 0
        for (x, xd), (T0, T1, _) in zip(st[:k], plans[name][:k], strict=True):
            worse1 += stage1_cost(x, xd, T0, P) > brute_stage1(x, xd, P) * (1 + 1e-9) + 1e-12
            v1 = np.sinh(T0 / P.T_c) * x / P.T_c + np.cosh(T0 / P.T_c) * xd
            worse2 += stage2_cost(v1, T1, P)[0] > brute_stage2(v1, P) * (1 + 1e-9) + 1e-12
        print(f"{name}: stage 1 worse than its brute force (>1e-9) on {worse1} of {k}, "
              f"stage 2 on {worse2} of {k}")


if __name__ == "__main__":
    main()
