"""Solver benchmark: lutgen's solvers against scipy.optimize.minimize, 2-D
and 3-D, every one scored against an independent optimum.

Run: python benchmarks/bench_solvers.py [--kind 2d|3d|both] [--states N] [--scored K]

Times, in one run on the same random states, the scalar and batch holistic
and sequential solvers, and scipy's SLSQP (and, in 2-D, trust-constr) on
the same problem from the nominal start (T_s0 = T_s1 = T_sd, p_x = x_d,
p_y = w_d / 2). 2-D: the paper's setup, x in [-0.5, 0.5], xdot in [-2, 2].
3-D: the paper's robot with LipParams3D's lateral defaults, half the states
in left stance. Each solver's own plans on the first K states are scored
against the brute force of tests/_reference.py (an 801 x 801 grid over
(T_s0, T_s1) in 2-D, 401 x 401 in 3-D, with the exact footholds, polished by
L-BFGS-B; it shares no code with lutgen): the share of states where the
plan's cost exceeds the brute-force optimum by more than 1e-9 relative,
1e-6 relative, and 1% + 1e-3. In 2-D the sequential rows are also scored
against brute forces of their own two stages (4001-point grids polished by
Brent). Times are the best of 3 runs (a shared machine only adds time).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe, timed
from scipy.optimize import Bounds, minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import (  # noqa: E402
    brute_holistic,
    brute_holistic_3d,
    brute_stage1,
    brute_stage2,
    cost_3d,
    holistic_cost,
    stage1_cost,
    stage2_cost,
)

from lutgen import PLANAR, SPATIAL, LipParams, Walker, plan_cost, plan_cost_3d  # noqa: E402


@dataclass(frozen=True)
class _Kind:
    """What differs between the 2-D and the 3-D benchmark."""

    walker: Walker
    P: Any
    lows: tuple[float, ...]      # the states' sampling box
    highs: tuple[float, ...]
    scipy_methods: tuple[str, ...]
    brute_n: int
    objective: Callable[..., float]  # lutgen's cost of (state, plan, stance), for scipy
    reference_cost: Callable[..., float]  # the independent cost
    brute: Callable[..., Any]


_KINDS = {
    "2d": _Kind(PLANAR, LipParams(), (-0.5, -2.0), (0.5, 2.0), ("SLSQP", "trust-constr"), 801,
                lambda st, v, s, P: plan_cost(*st, *v, P),
                lambda st, v, s, P: holistic_cost(*st, *v, P),
                lambda st, s, P, n: brute_holistic(*st, P, 0.0, n=n)),
    "3d": _Kind(SPATIAL, SPATIAL.params(), (-0.45, -1.8, -0.2, -1.2), (0.45, 1.8, 0.45, 1.2),
                ("SLSQP",), 401,
                lambda st, v, s, P: plan_cost_3d(*st, *v, P, s),
                lambda st, v, s, P: cost_3d(st, *v, P, s),
                lambda st, s, P, n: brute_holistic_3d(st, P, 0.0, n=n, stance=s)),
}


def _scipy_solve(kind: _Kind, method: str, st: np.ndarray, stance: str) -> tuple[float, ...]:
    """scipy's plan from the nominal start; ``p_y`` is searched on the swing
    side (mirrored for a left stance) so that its bounds are a box."""
    P = kind.P
    s = 1.0 if stance == "right" else -1.0
    lo, hi = [0.0, P.T_min, P.foothold_bounds[0]], [P.T_max, P.T_max, P.foothold_bounds[1]]
    v0 = [P.T_sd, P.T_sd, P.x_d[0]]
    if kind.walker.is_3d:
        lo.append(P.Ly_min)
        hi.append(P.Ly_max)
        v0.append(P.w_d / 2)

    def signed(v: np.ndarray) -> tuple[float, ...]:
        return (*v[:3], s * v[3]) if len(v) == 4 else tuple(v)

    bounds = Bounds(lo, hi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = minimize(lambda v: kind.objective(st, signed(v), stance, P), np.array(v0),
                       method=method, bounds=bounds)
    return tuple(float(c) for c in signed(np.clip(res.x, bounds.lb, bounds.ub)))


def _bench(kind: _Kind, n: int, k: int, seed: int) -> None:
    P, w = kind.P, kind.walker
    rng = np.random.default_rng(seed)
    st = np.column_stack([rng.uniform(a, b, n) for a, b in zip(kind.lows, kind.highs,
                                                                strict=True)])
    stance = np.where(rng.random(n) < 0.5, "right", "left") if w.is_3d else np.full(n, "right")
    kw = (lambda s: {"stance": s}) if w.is_3d else (lambda s: {})
    # each solver's own plans on the states it was timed on
    plans: dict[str, np.ndarray] = {}
    times: dict[str, float] = {}
    m = min(n, 5000)
    for approach in ("holistic", "sequential"):
        one, batch = w.solvers(approach)
        one(*st[0], P, **kw("right"))  # compile outside the timing
        batch(st[:5], P, None, **kw(stance[:5].tolist()))
        b, t = timed(lambda batch=batch: batch(st, P, None, **kw(stance.tolist())), 3)
        name = f"solve_{approach}{'_3d' if w.is_3d else ''}"
        plans[f"lutgen {name}_batch"] = np.column_stack([getattr(b, f) for f in w.fields])
        times[f"lutgen {name}_batch"] = t / n
        res, t = timed(lambda one=one: [one(*row, P, **kw(s))
                                        for row, s in zip(st[:m], stance[:m], strict=True)], 3)
        plans[f"lutgen {name} (scalar)"] = np.array([[getattr(r, f) for f in w.fields]
                                                      for r in res])
        times[f"lutgen {name} (scalar)"] = t / m
    for method in kind.scipy_methods:
        res, t = timed(lambda method=method: [
            _scipy_solve(kind, method, row, s) for row, s in zip(st[:k], stance[:k],
                                                                  strict=True)])
        plans[f"scipy minimize {method}"] = np.array(res)
        times[f"scipy minimize {method}"] = t / k

    print(f"{w.name}: brute force on {k} states ...", file=sys.stderr)
    ref = np.array([kind.brute(row, s, P, kind.brute_n)
                    for row, s in zip(st[:k], stance[:k], strict=True)])
    t_ref = times[f"lutgen solve_holistic{'_3d' if w.is_3d else ''}_batch"]
    print(f"\n{'3-D' if w.is_3d else '2-D'} solvers: {n} states timed (scalar: {m}, "
          f"scipy: {k}); {k} scored against the brute force; {', '.join(w.state_axes)} "
          f"uniform in {list(zip(kind.lows, kind.highs, strict=True))}"
          f"{', half in left stance' if w.is_3d else ''}")
    print(f"{'solver':36s} {'us/state':>9s} {'states/s':>9s} {'worse>1e-9':>11s} "
          f"{'worse>1e-6':>11s} {'worse>1%':>9s} {'time / batch holistic':>22s}")
    for name, v in plans.items():
        cost = np.array([kind.reference_cost(row, plan, s, P) for row, plan, s in
                         zip(st[:k], v[:k], stance[:k], strict=True)])
        shares = [float(np.mean(cost > ref * (1 + r) + a)) for r, a in
                  ((1e-9, 1e-12), (1e-6, 1e-9), (0.01, 1e-3))]
        t = times[name]
        print(f"{name:36s} {t * 1e6:9.1f} {1 / t:9.0f} {100 * shares[0]:10.2f}% "
              f"{100 * shares[1]:10.2f}% {100 * shares[2]:8.2f}% {t / t_ref:22.2f}")
    if w.is_3d:
        return
    # the sequential approach's own problem: each stage against its brute force
    for name in ("lutgen solve_sequential (scalar)", "lutgen solve_sequential_batch"):
        worse1 = worse2 = 0
        for (x, xd), (T0, T1, _) in zip(st[:k], plans[name][:k], strict=True):
            worse1 += stage1_cost(x, xd, T0, P) > brute_stage1(x, xd, P) * (1 + 1e-9) + 1e-12
            v1 = np.sinh(T0 / P.T_c) * x / P.T_c + np.cosh(T0 / P.T_c) * xd
            worse2 += stage2_cost(v1, T1, P)[0] > brute_stage2(v1, P) * (1 + 1e-9) + 1e-12
        print(f"{name}: stage 1 worse than its brute force (>1e-9) on {worse1} of {k}, "
              f"stage 2 on {worse2} of {k}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=("2d", "3d", "both"), default="both",
                    help="which solvers (default both)")
    ap.add_argument("--states", type=int, default=20000,
                    help="random states timed per lutgen solver (default 20000)")
    ap.add_argument("--scored", type=int, default=None,
                    help="states scored against the brute force, and given to the scipy "
                    "solvers (default 300 in 2-D, 200 in 3-D; both are slow)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.states < 1:
        ap.error(f"--states must be at least 1, got {args.states}")
    if args.scored is not None and args.scored < 1:
        ap.error(f"--scored must be at least 1, got {args.scored}")
    print(describe())
    for name in (("2d", "3d") if args.kind == "both" else (args.kind,)):
        k = args.scored if args.scored is not None else (300 if name == "2d" else 200)
        _bench(_KINDS[name], args.states, min(args.states, k), args.seed)


if __name__ == "__main__":
    main()
