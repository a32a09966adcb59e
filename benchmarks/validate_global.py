"""Validation of the holistic solver's global optimality, larger than the tests.

Run: python benchmarks/validate_global.py [--brute N] [--grid-states N]

1. Against the independent brute force of tests/_reference.py (801 x 801
   grid over (T_s0, T_s1) with the exact foothold, polished by L-BFGS-B) on N
   random states, random robots and weights, half with a random t_elapsed.
2. Against the same solver with an 801-point T_s1 grid instead of 29 (the
   only part that rests on a grid) on 12 parameter sets x N states.
3. The 3-D holistic solver against the 3-D brute force of tests/_reference.py
   (401 x 401 grid with both exact footholds, polished by L-BFGS-B) on
   --brute-3d random states of random robots, both stances, half with a
   random t_elapsed.
Prints how many states the solver ends worse than the reference by more
than 1e-9 relative.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic, brute_holistic_3d  # noqa: E402

from lutgen import LipParams, LipParams3D, solve_holistic, solve_holistic_3d  # noqa: E402
from lutgen.solvers import _kernels as kernels  # noqa: E402


def _random_params(rng: np.random.Generator) -> LipParams:
    return LipParams(z_c=rng.uniform(0.5, 1.2), T_sd=rng.uniform(0.4, 1.0),
                     v_d=rng.uniform(-1, 1.5), T_min=rng.uniform(0.2, 0.6),
                     T_max=rng.uniform(0.8, 2.5), L_max=rng.uniform(0.2, 0.8),
                     W1=tuple(rng.uniform(0.05, 60, 2)), W2=tuple(rng.uniform(0.05, 60, 2)))


@njit
def _with_grid(states, lo0, prm, n):  # type: ignore[no-untyped-def]
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        T1 = kernels.search_T1_holistic(states[i], lo0[i], prm, n)
        out[i] = kernels.inner_T0_any(states[i], T1, lo0[i], prm)[0]
    return out


def _worse_than_801(st: np.ndarray, P: LipParams, rng: np.random.Generator) -> int:
    """States (half with a random t_elapsed) whose optimum with the solver's
    T_s1 grid is worse than with an 801-point one."""
    n = st.shape[0]
    lo0 = np.where(rng.random(n) < 0.5, 0.0, np.maximum(P.T_min - rng.uniform(0, P.T_max, n), 0))
    a = _with_grid(st, lo0, P.as_array(), kernels.N_T1_GRID)
    b = _with_grid(st, lo0, P.as_array(), 801)
    return int(np.sum(a > b * (1 + 1e-9) + 1e-12))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--brute", type=int, default=1500, help="states against brute force")
    ap.add_argument("--grid-states", type=int, default=5000, help="states per parameter set")
    ap.add_argument("--brute-3d", type=int, default=600, help="3-D states against brute force")
    ap.add_argument("--seed", type=int, default=42)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)

    worse = 0
    for k in range(args.brute):
        P = _random_params(rng) if k % 3 else LipParams()
        x, xd = rng.uniform(-0.6, 0.6), rng.uniform(-2.5, 2.5)
        te = None if k % 2 else float(rng.uniform(0, P.T_max))
        lo0 = 0.0 if te is None else max(P.T_min - te, 0.0)
        s = solve_holistic(x, xd, P, t_elapsed=te)
        ref = brute_holistic(x, xd, P, lo0, n=801)
        if s.cost > ref * (1 + 1e-9) + 1e-12:
            worse += 1
            print(f"worse than brute force: x={x}, xdot={xd}, t_elapsed={te}, {P}")
    print(f"brute force: worse on {worse} of {args.brute} states")

    worse = total = 0
    for k in range(12):
        P = LipParams() if k == 0 else _random_params(rng)
        n = args.grid_states
        st = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-2.5, 2.5, n)])
        worse += _worse_than_801(st, P, rng)
        total += n
    print(f"{kernels.N_T1_GRID}-point against 801-point T_s1 grid: worse on {worse} of "
          f"{total} states")

    worse = 0
    for k in range(args.brute_3d):
        P2 = _random_params(rng) if k % 3 else LipParams()
        lo_y = float(rng.uniform(-0.1, 0.1))
        P = LipParams3D(**{f: getattr(P2, f) for f in ("z_c", "T_sd", "v_d", "T_min", "T_max",
                                                       "L_max", "W1", "W2")},
                        w_d=float(rng.uniform(0.0, 0.4)), Ly_min=lo_y,
                        Ly_max=lo_y + float(rng.uniform(0.1, 0.6)),
                        W1y=tuple(rng.uniform(0.05, 60, 2)), W2y=tuple(rng.uniform(0.05, 60, 2)))
        st = (rng.uniform(-0.6, 0.6), rng.uniform(-2.5, 2.5), rng.uniform(-0.3, 0.5),
              rng.uniform(-1.5, 1.5))
        stance = "right" if k % 4 < 2 else "left"
        te = None if k % 2 else float(rng.uniform(0, P.T_max))
        lo0 = 0.0 if te is None else max(P.T_min - te, 0.0)
        s = solve_holistic_3d(*st, P, t_elapsed=te, stance=stance)
        ref = brute_holistic_3d(st, P, lo0, n=401, stance=stance)
        if s.cost > ref * (1 + 1e-9) + 1e-12:
            worse += 1
            print(f"3-D worse than brute force: {st}, {stance}, t_elapsed={te}, {P}")
    print(f"3-D brute force: worse on {worse} of {args.brute_3d} states")

    worse = total = 0
    for k in range(12):
        P = LipParams3D() if k == 0 else LipParams3D(
            W1=tuple(rng.uniform(0.05, 60, 2)), W2=tuple(rng.uniform(0.05, 60, 2)),
            W1y=tuple(rng.uniform(0.05, 60, 2)), W2y=tuple(rng.uniform(0.05, 60, 2)),
            w_d=float(rng.uniform(0, 0.4)))
        n = args.grid_states // 5
        st = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-2.5, 2.5, n),
                              rng.uniform(-0.3, 0.5, n), rng.uniform(-1.5, 1.5, n)])
        worse += _worse_than_801(st, P, rng)
        total += n
    print(f"3-D: {kernels.N_T1_GRID}-point against 801-point T_s1 grid: worse on {worse} of "
          f"{total} states")


if __name__ == "__main__":
    main()
