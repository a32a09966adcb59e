"""The friction cone's solves (issue 41), 2-D and 3-D, scored and timed in one run.

Run: python benchmarks/bench_cone.py [--robots N] [--states N] [--table T.zarr]

Scored: on N random robots (tests/test_cone.py's: heights, step bounds,
reaches, weights and ``Q`` at random, ``mu ~ U(0.1, 1)``), one state each
within 1.2 ``mu z_c`` of the foot and a speed up to 1.5 ``mu z_c / T_c``:
how many holistic plans cost more than the independent brute force of
tests/_reference.py (a dense (T_s0, T_s1) grid with the exact foothold,
then SLSQP in (T_s0, T_s1, p) with the cone's inequalities) by more than
1e-6 relative; how many plans of either solver leave the cone by more than
1e-9 m (sampled along both steps) where a plan inside exists; and how many
states have none (the least-violating plan).

The same in 3-D (tests/test_cone.py's 3-D robots: those and a random
lateral plane, ``v_y`` up to 0.2 m/s; ``y`` within ``mu z_c``), against the
3-D brute force with the pyramid ``|x|, |y| <= mu z_c``.

Timed: the paper's robot (``LipParams()``, ``LipParams3D()``) on the same
random states with ``mu = inf`` (the solves without a cone), 100, 0.5 and
0.2, batch, one thread, best of 5 alternating runs; the ratios are to ``mu
= inf``. With ``--table``: ``Policy.query`` on that table (2,000 states of
the middle half of its domain) without ``mu`` and with each finite one, and
the share it answers from the table (the rest live with the cone), and of
the answers on the cone (within 1 mm: where it binds) the share from the
table.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from _machine import describe, timed

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import (  # noqa: E402
    brute_holistic_3d_cone,
    brute_holistic_cone,
    cone_reach,
    cone_reach_3d,
)
from test_cone import _robot, _robot_3d  # noqa: E402

from lutgen import (  # noqa: E402
    CONE_ABS,
    LipParams,
    LipParams3D,
    plan_cone_excess_batch,
    solve_holistic,
    solve_holistic_3d,
    solve_holistic_3d_batch,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_3d,
    solve_sequential_3d_batch,
    solve_sequential_batch,
)

MUS = (math.inf, 100.0, 0.5, 0.2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=300,
                    help="random robots scored against the brute force (default 300)")
    ap.add_argument("--states", type=int, default=20_000, help="states timed (default 20000)")
    ap.add_argument("--table", default=None, metavar="T.zarr",
                    help="also time Policy.query on this table with and without mu")
    args = ap.parse_args()
    if args.robots < 0 or args.states < 1:
        ap.error("--robots must be >= 0 and --states >= 1")
    if args.table is not None and not Path(args.table).is_dir():
        ap.error(f"--table {args.table}: no such table (lutgen generate CONFIG --out T.zarr)")
    print(describe())
    rng = np.random.default_rng(4141)
    for kind in ("2-D", "3-D"):
        worse = outside = none = binds = 0
        worst = 0.0
        for _ in range(args.robots):
            if kind == "2-D":
                P: LipParams = _robot(rng)
                m = P.cone_radius
                st = np.array([rng.uniform(-1.2, 1.2) * m, rng.uniform(-1.5, 1.5) * m / P.T_c])
                solves = (solve_holistic, solve_sequential)
            else:
                P = _robot_3d(rng)
                m, w = P.cone_radius, P.cone_radius / P.T_c
                st = np.array([rng.uniform(-1.2, 1.2) * m, rng.uniform(-1.5, 1.5) * w,
                               rng.uniform(-1.0, 1.0) * m, rng.uniform(-1.0, 1.0) * w])
                solves = (solve_holistic_3d, solve_sequential_3d)

            def reach(plan, P=P, st=st, kind=kind):
                if kind == "2-D":
                    return cone_reach(*st, plan.T_s0, plan.T_s1, plan.p, P)
                return cone_reach_3d(st, plan.T_s0, plan.T_s1, plan.p_x, plan.p_y, P)

            binds += reach(solves[0](*st, P.replace(mu=math.inf))) > m + 1e-9
            for solve in solves:
                plan = solve(*st, P)
                if plan.cone_reason.startswith("no plan"):
                    none += solve is solves[0]
                    continue
                outside += reach(plan) > max(m, *np.abs(st[::2])) + 1e-9
                if solve is solves[0]:
                    ref = (brute_holistic_cone(*st, P) if kind == "2-D"
                           else brute_holistic_3d_cone(st, P))
                    rel = (plan.cost - ref) / max(ref, 1e-12)
                    worst = max(worst, rel)
                    worse += rel > 1e-6
        print(f"{kind}: {args.robots} random robots, mu ~ U(0.1, 1): the cone binds the plan "
              f"without it on {binds}; no plan inside on {none}; holistic plans worse than the "
              f"brute force by > 1e-6 relative: {worse} (largest {worst:.1e}); plans of either "
              f"solver outside the cone by > 1e-9 m where one inside exists: {outside}")
    n = args.states
    st2 = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-1.0, 1.5, n)])
    st3 = np.column_stack([st2, rng.uniform(-0.05, 0.25, n), rng.uniform(-0.5, 0.5, n)])
    print(f"{n:,} states of the paper's robot, batch, one thread [us/state]:")
    print(f"{'':14s}" + "".join(f"{'mu = ' + str(mu):>16s}" for mu in MUS))
    for name, solve, params, st in (
            ("holistic", solve_holistic_batch, LipParams, st2),
            ("sequential", solve_sequential_batch, LipParams, st2),
            ("holistic 3-D", solve_holistic_3d_batch, LipParams3D, st3),
            ("sequential 3-D", solve_sequential_3d_batch, LipParams3D, st3)):
        best = {mu: np.inf for mu in MUS}
        for mu in MUS:
            solve(st[:5], params(mu=mu))  # compiled outside the timing
        for _ in range(5):
            for mu in MUS:
                _, dt = timed(lambda mu=mu, solve=solve, params=params, st=st:
                              solve(st, params(mu=mu)))
                best[mu] = min(best[mu], dt / n)
        cells = [f"{1e6 * best[mu]:9.2f} ({best[mu] / best[math.inf]:.1f}x)" for mu in MUS]
        print(f"{name:14s}" + "".join(cells))
    if args.table is not None:
        _policy(args.table, min(n, 2000), rng)


def _policy(table: str, n: int, rng: np.random.Generator) -> None:
    """``Policy.query`` without ``mu`` and with each of :data:`MUS` on the
    same states of a table's domain, and the share answered from the table."""
    from lutserve import Policy

    pol = Policy.open(table)
    lo, hi = (np.array([a[i] for a in pol.table.axes[:pol.state_dims]]) for i in (0, -1))
    st = rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo), (n, pol.state_dims))
    names = pol.walker.state_axes

    def run(mu: float | None) -> None:
        cmd = None if mu is None else {"mu": mu}
        for row in st:
            kw = dict(zip(names[2:], row[2:], strict=True))
            pol.query(row[0], row[1], commands=cmd, **kw)

    cases = (None, *MUS[1:])
    best = {mu: np.inf for mu in cases}
    for _ in range(5):
        for mu in cases:
            run(mu)  # every kernel loaded, every branch taken once before the timing
            best[mu] = min(best[mu], timed(lambda mu=mu: run(mu))[1] / n)
    print(f"Policy.query on {table}, {n:,} states of the middle half of its domain [us/query]:")
    for mu in cases:
        b = pol.query_batch(st, commands=None if mu is None else {"mu": mu})
        table = b.source == "table"
        on = ""
        if mu is not None:
            # the answers on the cone (within 1 mm): where it binds
            feet = np.column_stack([b.p_x, b.p_y]) if pol.is_3d else b.p
            reach = plan_cone_excess_batch(st, b.T_s0, b.T_s1, feet, pol.params, mu=1e-300)
            cone = np.abs(reach - mu * pol.params.z_c) <= CONE_ABS
            on = (f"; {100 * cone.mean():.1f}% on the cone, "
                  f"{100 * (table & cone).sum() / max(cone.sum(), 1):.0f}% of them from the table")
        print(f"  {'no mu' if mu is None else f'mu = {mu:g}':10s} {1e6 * best[mu]:8.2f} "
              f"({best[mu] / best[None]:.1f}x)   {100 * table.mean():5.1f}% from the table{on}")


if __name__ == "__main__":
    main()
