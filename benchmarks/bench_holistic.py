"""The holistic search over T_s1 before and after issue 29, side by side in
one run: the tables' search (``search="dense"``: 29 uniform points, Illinois
false position to 1e-11 s) against every other solve's (``search="fast"``:
13 points denser towards T_min, false position started from the Hermite
fit), batch and scalar, 2-D and 3-D, one thread, with ``t_elapsed``.

Run: python benchmarks/bench_holistic.py [--states N] [--scored K]

The states are those of the paper's setup (``lutgen.LipParams()``,
``lutgen.LipParams3D()``: x, xdot (and y, ydot) uniform over the boxes of
benchmarks/bench_stage2.py, half of the 3-D ones in left stance),
``t_elapsed ~ U(0, T_min)``; best of 5 alternating runs. Both searches'
plans on the first K states are scored against the independent brute force
of tests/_reference.py (801 x 801 in 2-D, 401 x 401 in 3-D, polished by
L-BFGS-B), and the two against each other on all N.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _machine import describe, timed

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic, brute_holistic_3d  # noqa: E402

from lutgen import (  # noqa: E402
    LipParams,
    LipParams3D,
    solve_holistic,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_holistic_batch,
)

SEARCHES = ("dense", "fast")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=20_000, help="states timed (default 20000)")
    ap.add_argument("--scored", type=int, default=200,
                    help="states scored against the brute force (default 200; it is slow)")
    args = ap.parse_args()
    if args.states < 1 or args.scored < 0:
        ap.error("--states must be >= 1 and --scored >= 0")
    print(describe())
    rng = np.random.default_rng(2929)
    n, k = args.states, min(args.states, args.scored)
    m = min(n, 2000)
    print(f"{n:,} states (scalar: {m:,}), one thread, t_elapsed ~ U(0, T_min); "
          f"{k} scored against the brute force")
    print(f"{'':4s} {'':7s} {'dense [us]':>11s} {'fast [us]':>10s} {'ratio':>6s} "
          f"{'worse than brute force > 1e-9 (dense / fast)':>46s}")
    for name, P, box in (
        ("2-D", LipParams(), [(-0.5, 0.5), (-1.5, 1.5)]),
        ("3-D", LipParams3D(), [(-0.5, 0.5), (-1.5, 1.5), (-0.3, 0.3), (-1.0, 1.0)]),
    ):
        st = np.column_stack([rng.uniform(a, b, n) for a, b in box])
        te = rng.uniform(0.0, P.T_min, n)
        stance = np.where(rng.random(n) < 0.5, "left", "right")
        three_d = name == "3-D"

        def batch(search, st=st, te=te, stance=stance, P=P, three_d=three_d):
            if three_d:
                return solve_holistic_3d_batch(st, P, te, stance, search=search)
            return solve_holistic_batch(st, P, te, search=search)

        def scalar(search, st=st, te=te, stance=stance, P=P, three_d=three_d):
            if three_d:
                return [solve_holistic_3d(*st[i], P, float(te[i]), str(stance[i]), search=search)
                        for i in range(m)]
            return [solve_holistic(*st[i], P, float(te[i]), search=search) for i in range(m)]

        for s in SEARCHES:  # compiled outside the timing
            batch(s)
        t = {("batch", s): np.inf for s in SEARCHES} | {("scalar", s): np.inf for s in SEARCHES}
        plans = {}
        for _ in range(5):  # alternating: this machine's speed moves within minutes
            for s in SEARCHES:
                plans[s], dt = timed(lambda s=s: batch(s))
                t["batch", s] = min(t["batch", s], dt / n)
                _, dt = timed(lambda s=s: scalar(s))
                t["scalar", s] = min(t["scalar", s], dt / m)
        lo0 = np.maximum(P.T_min - te[:k], 0.0)
        ref = np.array([brute_holistic_3d(st[i], P, lo0[i], n=401, stance=str(stance[i]))
                        if three_d else brute_holistic(st[i, 0], st[i, 1], P, lo0[i], n=801)
                        for i in range(k)])
        worse = {s: int(np.sum(plans[s].cost[:k] > ref * (1 + 1e-9) + 1e-12)) for s in SEARCHES}
        d, f = plans["dense"].cost, plans["fast"].cost
        for kind in ("batch", "scalar"):
            a, b = 1e6 * t[kind, "dense"], 1e6 * t[kind, "fast"]
            tail = (f"{worse['dense']:>27d} of {k} / {worse['fast']} of {k}"
                    if kind == "batch" else "")
            print(f"{name:4s} {kind:7s} {a:11.2f} {b:10.2f} {a / b:6.2f} {tail}")
        print(f"{name:4s} fast against dense on all {n:,}: worse by > 1e-9 on "
              f"{int(np.sum(f > d * (1 + 1e-9) + 1e-12))}, better on "
              f"{int(np.sum(d > f * (1 + 1e-9) + 1e-12))}; largest relative difference "
              f"{float(np.max(np.abs(f - d) / np.maximum(np.abs(d), 1e-300))):.1e}")


if __name__ == "__main__":
    main()
