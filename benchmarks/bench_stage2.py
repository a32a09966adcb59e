"""The sequential solve's stage 2 before and after issue 29, side by side in
one run: Brent on the cost's values (``search_T1_stage2_on``, which the
touchdown tables still use) against false position on its exact derivative
(``search_T1_stage2_fast``, every live solve), each inside the whole
sequential solve, 2-D and 3-D, one thread, with ``t_elapsed``.

Run: python benchmarks/bench_stage2.py [--states N]

Both solves run in a compiled loop over the same random states of the
paper's setup (``tables/paper.toml``, ``tables/walk3d.toml``: x, xdot (and y,
ydot) uniform over their grid boxes, ``t_elapsed ~ U(0, T_min)``, both
stances for 3-D); the best of 5 runs. Each stage-2 answer is scored against
an independent optimum: a 4001-point grid of the stage-2 cost polished by
``scipy.optimize.minimize_scalar`` (bounded), on the first 2,000 states.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from _machine import describe
from numba import njit
from scipy.optimize import minimize_scalar

from lutgen import LipParams, LipParams3D
from lutgen.solvers._inner import stage1_T0, stage1_T0_3d
from lutgen.solvers._kernels import N_SEQ_GRID
from lutgen.solvers._lip import TC, propagate, seq_stage2_any
from lutgen.solvers._search import search_T1_stage2_fast, search_T1_stage2_on, stage2_grid


@njit(cache=True)
def _run(states: np.ndarray, lo0: np.ndarray, prm: np.ndarray, g: np.ndarray, fast: bool,
         out: np.ndarray) -> None:
    Tc = prm[TC]
    three_d = states.shape[1] == 4
    v = np.empty(2 if three_d else 1)
    for i in range(states.shape[0]):
        st = states[i]
        if three_d:
            T0 = stage1_T0_3d(st, lo0[i], prm)
        else:
            T0 = stage1_T0(st[0], st[1], lo0[i], prm)
        C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
        v[0] = propagate(st[0], st[1], C0, S0, Tc)[1]
        if three_d:
            v[1] = propagate(st[2], st[3], C0, S0, Tc)[1]
        T1 = search_T1_stage2_fast(v, prm, g) if fast else search_T1_stage2_on(v, prm, g)
        out[i, 0] = T1
        out[i, 1] = v[0]
        out[i, 2] = v[1] if three_d else 0.0


def _best(fn, repeat: int = 5) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=200_000)
    args = ap.parse_args()
    print(describe())
    rng = np.random.default_rng(29)
    n = args.states
    cases = (("2-D", LipParams(), [(-0.5, 0.5), (-1.5, 1.5)]),
             ("3-D", LipParams3D(), [(-0.5, 0.5), (-1.5, 1.5), (-0.3, 0.3), (-1.0, 1.0)]))
    print(f"{n:,} states, one thread, t_elapsed ~ U(0, T_min); per state [us]")
    print(f"{'':4s} {'Brent (before)':>15s} {'false position':>15s} {'ratio':>6s} "
          f"{'worst rel. cost vs brute force (before / after)':>49s}")
    for name, P, box in cases:
        prm = P.as_array()
        g = stage2_grid(prm, N_SEQ_GRID)
        states = np.column_stack([rng.uniform(a, b, n) for a, b in box])
        if name == "3-D":  # a left stance is the mirror of a right one: y, ydot negated
            left = rng.random(n) < 0.5
            states[left, 2:] *= -1.0
        lo0 = rng.uniform(0.0, P.T_min, n)
        out = {k: np.empty((n, 3)) for k in ("old", "new")}
        for fast, k in ((False, "old"), (True, "new")):
            _run(states[:10], lo0[:10], prm, g, fast, out[k][:10])
        t = {}
        for fast, k in ((False, "old"), (True, "new")):
            args_k = (states, lo0, prm, g, fast, out[k])
            t[k] = _best(lambda a=args_k: _run(*a))
        worst = {"old": 0.0, "new": 0.0}
        for i in range(min(n, 2000)):
            v1 = out["new"][i, 1:2] if name == "2-D" else out["new"][i, 1:3]
            v1 = np.ascontiguousarray(v1)
            f = lambda T, v1=v1, prm=prm: seq_stage2_any(v1, T, prm)  # noqa: E731
            ts = np.linspace(P.T_min, P.T_max, 4001)
            ref = min(min(f(T) for T in ts),
                      minimize_scalar(f, bounds=(P.T_min, P.T_max), method="bounded").fun)
            for k in worst:
                worst[k] = max(worst[k], (f(out[k][i, 0]) - ref) / max(ref, 1e-300))
        us = {k: 1e6 * t[k] / n for k in t}
        print(f"{name:4s} {us['old']:15.3f} {us['new']:15.3f} {us['old'] / us['new']:6.2f} "
              f"{worst['old']:>24.1e} / {worst['new']:.1e}")


if __name__ == "__main__":
    main()
