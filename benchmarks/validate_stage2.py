"""The sequential stage 2 on wide random robots whose foothold weight Q is not
their W2: the value grid alone (search_T1_stage2_on, the touchdown tables'
search) against the live search (search_T1_stage2_fast, which finds the clip
breakpoints exactly and searches piece by piece where there are any).

Run: python benchmarks/validate_stage2.py [--robots N] [--states M] [--seed S]

Robots: z_c, T_sd, v_d, T_min in [0.1, 0.6], T_max in [0.7, 2.5], L_max in
[0.05, 0.6], the lateral bounds and width, W2, W2y, Q and Qy in [0.1, 50]^2
drawn at random; alternately planar and 3-D; end-of-step velocities
uniform in [-3, 3] (and [-2, 2] laterally). Each search's T_s1 is scored by
the independent stage-2 cost of tests/_reference.py (numpy, written out
again) against that cost's best on a 4001-point grid polished by scipy's
bounded Brent. Prints how many states each search ends worse than it by
more than 1e-9 (the live goal), 1e-6 and 0.1% relative (+ 1e-15), and its
largest relative excess where that best cost exceeds 1e-9.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _machine import describe
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import stage2_optimum, stage2_reference, wide_robot  # noqa: E402

from lutgen.solvers._kernels import N_SEQ_GRID  # noqa: E402
from lutgen.solvers._search import (  # noqa: E402
    search_T1_stage2_fast,
    search_T1_stage2_on,
    stage2_grid,
)


@njit(cache=True)
def _searched(V, prm, g, fast, out):  # type: ignore[no-untyped-def]
    """Each search's T_s1 for every row of end-of-step velocities ``V``."""
    for i in range(V.shape[0]):
        v = V[i]
        out[i] = search_T1_stage2_fast(v, prm, g) if fast else search_T1_stage2_on(v, prm, g)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=300)
    ap.add_argument("--states", type=int, default=400, help="states per robot")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if args.robots < 1 or args.states < 1:
        ap.error("--robots and --states must be >= 1")
    print(describe())
    rng = np.random.default_rng(args.seed)
    names = ("value grid (touchdown tables)", "live (clip breakpoints)")
    worse = {k: [0, 0, 0] for k in names}
    top = dict.fromkeys(names, 0.0)
    n = args.states
    for k in range(args.robots):
        P = wide_robot(rng)
        prm = P.as_array()
        V = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-2, 2, n)])
        V = np.ascontiguousarray(V[:, : 1 + k % 2])
        costs = [stage2_reference(P, v[0], v[1] if v.size == 2 else None) for v in V]
        ref = np.array([stage2_optimum(P, f) for f in costs])
        g = stage2_grid(prm, N_SEQ_GRID)
        for name, fast in zip(names, (False, True), strict=True):
            T = np.empty(n)
            _searched(V, prm, g, fast, T)
            c = np.array([f(t) for f, t in zip(costs, T, strict=True)])
            big = ref > 1e-9  # a relative excess over a cost of ~0 says nothing
            excess = (c[big] - ref[big]) / ref[big]
            for j, rel in enumerate((1e-9, 1e-6, 1e-3)):
                worse[name][j] += int(np.sum(c > ref * (1 + rel) + 1e-15))
            top[name] = max(top[name], float(np.max(excess, initial=0.0)))
    total = args.robots * n
    print(f"{args.robots} random robots x {n} states = {total:,}, against the independent "
          "cost's 4001-point grid polished by bounded Brent")
    for name in names:
        w = worse[name]
        print(f"{name:30s} worse by > 1e-9 on {w[0]}, by > 1e-6 on {w[1]}, by > 0.1% on "
              f"{w[2]}; largest excess {top[name]:.1e}")


if __name__ == "__main__":
    main()
