"""The two routes to a query with a t_elapsed, side by side: the time shift
(the table's no-bound plan tau = max(T_min - t_elapsed, 0) later) and the
direct route (the phase axis, or the elapsed-bound check), each scored
against the exact optimum of the bounded problem.

Run: python benchmarks/shift_routes.py TABLE.zarr [--samples N] [--seed S]

On the second half of ``lutserve evaluate``'s states (the ones with a
``t_elapsed ~ U(0, T_min)``, the same seed gives the same states) it
answers each query with ``Policy(time_shift=False)`` and with
``time_shift=True`` (``live=None`` is not used: both with the holistic live
solver), and reports

- which route the table answers: direct only, shift only, both, neither;
- why the shift does not answer (the reason of the shifted state's lookup:
  off the grid, a flag, or ``tau + T_s0' > T_max``);
- over the queries both routes answer from the table, how many miss 1%
  (+1e-3) of the optimum (lutgen's exact holistic solver, itself checked
  against brute force in tests/test_solvers*.py) on each route.
"""

from __future__ import annotations

import argparse

import numpy as np
from _machine import describe

from lutgen import (
    LipParams3D,
    load_table,
    plan_cost_3d_batch,
    plan_cost_batch,
    solve_holistic_3d_batch,
    solve_holistic_batch,
)
from lutserve import REASON_CODES, Policy
from lutserve.policy._interp import shift_rows
from lutserve.sim._evaluate import sample_states


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table")
    ap.add_argument("--samples", type=int, default=100_000,
                    help="as lutserve evaluate's: the second half carry a t_elapsed")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(describe())
    table = load_table(args.table)
    P = table.params
    states, t_el, commands, stance = sample_states(table, args.samples, args.seed)
    half = args.samples // 2
    s, te = states[half:], t_el[half:]
    v = None if "v_d" not in commands else commands["v_d"][half:]
    kw = {} if stance is None else {"stance": stance[half:]}
    direct = Policy(table, live="holistic", time_shift=False).query_batch(s, te, v_d=v, **kw)
    shift = Policy(table, live="holistic", time_shift=True).query_batch(s, te, v_d=v, **kw)
    tau = np.maximum(P.T_min - te, 0.0)
    # the shifted states' own lookups, for why the shift did not answer
    own = Policy(table, live="holistic", time_shift=False).query_batch(
        shift_rows(s, tau, P.T_c), v_d=v, **kw)
    d_tab = direct.source_code == 0
    s_tab = (own.source_code == 0) & (tau + own.T_s0 <= P.T_max) & (tau > 0)
    n = len(te)
    print(f"{args.table}: {n} queries with t_elapsed ~ U(0, T_min)")
    for name, sel in (("direct only", d_tab & ~s_tab), ("shift only", s_tab & ~d_tab),
                      ("both", d_tab & s_tab), ("neither (live)", ~d_tab & ~s_tab)):
        print(f"  table answer by {name:15s} {100 * sel.mean():7.2f}%")
    why = {REASON_CODES[c] or "T_s0 past T_max": float(np.mean(own.reason_code[~s_tab] == c))
           for c in np.unique(own.reason_code[~s_tab])}
    print("  the shift does not answer, because the shifted state is: "
          + ", ".join(f"{k} {100 * r * (~s_tab).mean():.2f}%" for k, r in why.items()))
    if isinstance(P, LipParams3D):
        opt = solve_holistic_3d_batch(s, P, te, stance[half:], v_d=v).cost

        def cost(b):  # type: ignore[no-untyped-def]
            return plan_cost_3d_batch(s, b.T_s0, b.T_s1, b.p_x, b.p_y, P, stance[half:], v_d=v)
    else:
        opt = solve_holistic_batch(s, P, te, v_d=v).cost

        def cost(b):  # type: ignore[no-untyped-def]
            return plan_cost_batch(s, b.T_s0, b.T_s1, b.p, P, v_d=v)
    both = d_tab & s_tab
    for name, b in (("direct", direct), ("shift", shift)):
        miss = ~(cost(b) <= 1.01 * opt + 1e-3)
        print(f"  {name:6s}: misses 1% on {int(miss[both].sum())} of the {int(both.sum())} "
              f"queries both answer; over all {n}: {int(miss.sum())} "
              f"({100 * (1 - miss.mean()):.4f}% within), {100 * b.source_code.mean():.2f}% live")


if __name__ == "__main__":
    main()
