"""Validation of the holistic solver's global optimality, larger than the
tests, for both of its searches over T_s1: "fast" (13 points denser towards
T_min, every solve's default) and "dense" (29 uniform points, the tables').

Run: python benchmarks/validate_global.py [--brute N] [--grid-states N]

1. Against the independent brute force of tests/_reference.py (801 x 801
   grid over (T_s0, T_s1) with the exact foothold, polished by L-BFGS-B) on N
   random states, random robots and weights, half with a random t_elapsed.
2. Against the same solver with an 801-point uniform T_s1 grid (the only
   part that rests on a grid) on 12 parameter sets x N states.
3. The 3-D holistic solver against the 3-D brute force of tests/_reference.py
   (401 x 401 grid with both exact footholds, polished by L-BFGS-B) on
   --brute-3d random states of random robots, both stances, half with a
   random t_elapsed.
4. As 2, in 3-D, on 12 parameter sets x N/5 states, both stances.
Prints how many states each search ends worse than the reference by more
than 1e-9 relative.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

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


SEARCHES = (("fast", kernels.N_T1_FAST, True), ("dense", kernels.N_T1_GRID, False))


@njit
def _with_grid(states, lo0, prm, n, fast):  # type: ignore[no-untyped-def]
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        T1 = kernels.search_T1_holistic(states[i], lo0[i], prm, n, fast)[0]
        out[i] = kernels.inner_T0_any(states[i], T1, lo0[i], prm)[0]
    return out


def _worse_than_801(st: np.ndarray, P: LipParams, rng: np.random.Generator) -> list[int]:
    """States (half with a random t_elapsed) whose optimum with each
    search's T_s1 grid is worse than with an 801-point uniform one."""
    n = st.shape[0]
    lo0 = np.where(rng.random(n) < 0.5, 0.0, np.maximum(P.T_min - rng.uniform(0, P.T_max, n), 0))
    b = _with_grid(st, lo0, P.as_array(), 801, False)
    return [int(np.sum(_with_grid(st, lo0, P.as_array(), g, fast) > b * (1 + 1e-9) + 1e-12))
            for _, g, fast in SEARCHES]


def _tally(worse: list[int], ref: float, solve: Callable[..., Any], what: str) -> None:
    """Count, per search, whether ``solve(search=...)`` ends above the brute
    force ``ref`` by more than 1e-9 relative (+ 1e-12); say which."""
    for j, (name, _, _) in enumerate(SEARCHES):
        if solve(search=name).cost > ref * (1 + 1e-9) + 1e-12:
            worse[j] += 1
            print(f"{name} worse than brute force: {what}")


def _line(what: str, worse: list[int], total: int) -> str:
    return f"{what}: worse on " + ", ".join(
        f"{w} of {total} ({name}, {g} points)" for w, (name, g, _) in zip(worse, SEARCHES,
                                                                         strict=True))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--brute", type=int, default=1500, help="states against brute force")
    ap.add_argument("--grid-states", type=int, default=5000, help="states per parameter set")
    ap.add_argument("--brute-3d", type=int, default=600, help="3-D states against brute force")
    ap.add_argument("--seed", type=int, default=42)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)

    worse = [0, 0]
    for k in range(args.brute):
        P = _random_params(rng) if k % 3 else LipParams()
        x, xd = rng.uniform(-0.6, 0.6), rng.uniform(-2.5, 2.5)
        te = None if k % 2 else float(rng.uniform(0, P.T_max))
        lo0 = 0.0 if te is None else max(P.T_min - te, 0.0)
        _tally(worse, brute_holistic(x, xd, P, lo0, n=801),
               partial(solve_holistic, x, xd, P, t_elapsed=te),
               f"x={x}, xdot={xd}, t_elapsed={te}, {P}")
    print(_line("brute force", worse, args.brute))

    worse = [0, 0]
    total = 0
    for k in range(12):
        P = LipParams() if k == 0 else _random_params(rng)
        n = args.grid_states
        st = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-2.5, 2.5, n)])
        worse = [a + b for a, b in zip(worse, _worse_than_801(st, P, rng), strict=True)]
        total += n
    print(_line("against an 801-point T_s1 grid", worse, total))

    worse = [0, 0]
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
        _tally(worse, brute_holistic_3d(st, P, lo0, n=401, stance=stance),
               partial(solve_holistic_3d, *st, P, t_elapsed=te, stance=stance),
               f"3-D {st}, {stance}, t_elapsed={te}, {P}")
    print(_line("3-D brute force", worse, args.brute_3d))

    worse = [0, 0]
    total = 0
    for k in range(12):
        P = LipParams3D() if k == 0 else LipParams3D(
            W1=tuple(rng.uniform(0.05, 60, 2)), W2=tuple(rng.uniform(0.05, 60, 2)),
            W1y=tuple(rng.uniform(0.05, 60, 2)), W2y=tuple(rng.uniform(0.05, 60, 2)),
            w_d=float(rng.uniform(0, 0.4)))
        n = args.grid_states // 5
        st = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-2.5, 2.5, n),
                              rng.uniform(-0.3, 0.5, n), rng.uniform(-1.5, 1.5, n)])
        st[::2, 2:] *= -1  # the mirrored rows: a left stance, solved as a right one
        worse = [a + b for a, b in zip(worse, _worse_than_801(st, P, rng), strict=True)]
        total += n
    print(_line("3-D against an 801-point T_s1 grid", worse, total))


if __name__ == "__main__":
    main()
