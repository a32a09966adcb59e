"""Where the elapsed-time bound binds, is the bounded optimum on it?

The measurement behind the answers at the bound of 3-D tables
(docs/table.md, lutgen.table._touchdown). Uniform right-stance states over a 3-D
config's box, each with ``t_elapsed ~ U(0, T_min)``, solved exactly twice
with the holistic solver: without a bound and with ``T_s0 >= b``, ``b =
T_min - t_elapsed``. The bound binds where the unbounded ``T_s0 < b``; the
script counts how often the bounded optimum is then ``T_s0 = b`` (to 1e-7
s), and how far from it it is where not.

With ``--table T.zarr`` (a table of that config with a touchdown table) it
also scores the policy on the same states: the share it answers at the
bound (where the cell certifies it and the touchdown cell is clear), the
share still live for the elapsed bound, and how many of the plans ``(b,
touchdown plan)`` it answers cost more than 1% + 1e-3 above the exact bounded
optimum (the reference is the exact solver, itself checked against a
brute force in tests/test_solvers_3d.py; never the table).

Run: python benchmarks/elapsed_bound.py [CONFIG] [--table T.zarr] [--samples N] [--seed S]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import describe

from lutgen import load_config, load_table, plan_cost_3d_batch, solve_holistic_3d_batch
from lutserve import Policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", nargs="?", default="tables/walk3d.toml",
                    help="a 3-D config (default tables/walk3d.toml)")
    ap.add_argument("--table", help="a table of that config: score its route too")
    ap.add_argument("--samples", type=int, default=4000, help="states (default 4000)")
    ap.add_argument("--seed", type=int, default=3, help="random seed (default 3)")
    args = ap.parse_args()
    if args.samples < 1:
        ap.error("--samples must be >= 1")
    cfg = load_config(args.config)
    if not cfg.is_3d:
        ap.error(f"{args.config} is not a 3-D config")
    P = cfg.params
    print(describe())
    box = np.array([(a.min, a.max) for a in cfg.axes[:4]])
    rng = np.random.default_rng(args.seed)
    n = args.samples
    s = box[:, 0] + rng.random((n, 4)) * (box[:, 1] - box[:, 0])
    t = rng.uniform(0.0, P.T_min, n)
    b = P.T_min - t
    t0 = time.perf_counter()
    bounded = solve_holistic_3d_batch(s, P, t)
    free = solve_holistic_3d_batch(s, P, None)
    print(f"{n} states, seed {args.seed}: exact solves {time.perf_counter() - t0:.1f} s")
    bind = free.T_s0 < b - 1e-9
    on = np.abs(bounded.T_s0 - b) < 1e-7
    print(f"the bound binds for {100 * bind.mean():.2f}% of the states")
    print(f"  of those, the bounded optimum is at the bound for {100 * on[bind].mean():.3f}% "
          f"({int((bind & ~on).sum())} states off it)")
    off = bind & ~on
    if off.any():
        print(f"  off it: T_s0 - b from {np.min(bounded.T_s0[off] - b[off]):.3f} to "
              f"{np.max(bounded.T_s0[off] - b[off]):.3f} s")
    if not args.table:
        return
    table = load_table(args.table)
    if table.touchdown is None or table.elapsed_from is None:
        ap.error(f"{args.table} has no touchdown table")
    pol = Policy.open(args.table)
    ans = pol.query_batch(s, t)
    at = (ans.source_code == 0) & (ans.T_s0 == b)
    live = ans.reason == "elapsed_bound"
    J = plan_cost_3d_batch(s, ans.T_s0, ans.T_s1, ans.p_x, ans.p_y, P)
    miss = at & (J > 1.01 * bounded.cost + 1e-3)
    print(f"table {args.table}:")
    print(f"  answered at the bound: {100 * at.mean():.2f}% of all states "
          f"({100 * at[bind].mean():.2f}% of the binding ones)")
    print(f"  still live for the elapsed bound: {100 * live.mean():.2f}% of all states")
    print(f"  answers at the bound more than 1% + 1e-3 above the exact bounded optimum: "
          f"{int(miss.sum())} of {int(at.sum())}")


if __name__ == "__main__":
    main()
