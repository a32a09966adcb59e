"""3-D policy benchmark: lutserve.Policy over a 3-D table against scipy's
RegularGridInterpolator on the same arrays.

Run: python benchmarks/bench_policy_3d.py [TABLE] [--batch N] [--scalar M] [--scored K]

In one run: scalar queries answered from the table (states drawn from cells
the policy interpolates, half of them left stances) against scalar RGI
calls; query_batch (critical-state checks, mirror of left stances) against
RGI's batch call; scalar live queries (3-D sequential and holistic). Prints
times and ratios.

Scored against independent references: the table answers against RGI's
interpolation of the same arrays (largest difference, left stances
mirrored), and the plans of each policy and of plain RGI on --scored
uniform states against the brute force of tests/_reference.py
(``brute_holistic_3d``: share within 1% + 1e-3, bound violations).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from _machine import describe, timed
from scipy.interpolate import RegularGridInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic_3d, cost_3d  # noqa: E402

from lutserve import Policy  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="tables/walk3d.zarr")
    ap.add_argument("--batch", type=int, default=1_000_000)
    ap.add_argument("--scalar", type=int, default=20_000)
    ap.add_argument("--scored", type=int, default=200,
                    help="uniform states scored against the brute force (default 200)")
    args = ap.parse_args()

    pol = Policy.open(args.table)
    if not pol.is_3d:
        sys.exit(f"{args.table} is a 2-D table; use benchmarks/bench_policy.py")
    plain = Policy(pol.table, live=None)
    axes = pol.table.axes
    # queried without t_elapsed and at the table's own v_d: RGI then
    # interpolates the grid at t_elapsed = T_min and v_d = params.v_d
    fixed = [pol.params.T_min if n == "t_elapsed" else pol.params.v_d
             for n in pol.table.axis_names[4:]]
    full = RegularGridInterpolator(tuple(axes), pol.table.values)

    def rgi(q: np.ndarray) -> np.ndarray:
        if not fixed:
            return full(q)
        return full(np.hstack([q, np.broadcast_to(fixed, (q.shape[0], len(fixed)))]))

    rng = np.random.default_rng(0)
    lo = np.array([a[0] for a in axes[:4]])
    hi = np.array([a[-1] for a in axes[:4]])
    right = rng.uniform(lo, hi, (args.batch, 4))  # the table's own (right-stance) frame
    left = rng.random(args.batch) < 0.5
    stance = np.where(left, "left", "right")
    st = right * np.where(left, -1.0, 1.0)[:, None] ** np.array([0, 0, 1, 1])
    head = slice(0, 200_000)
    plans = pol.query_batch(st[head], stance=stance[head])
    on = np.flatnonzero(plans.source == "table")[: args.scalar]
    live_rows = np.flatnonzero(plans.source == "live")[:2000]
    q0 = st[on[0]]
    pol.query(q0[0], q0[1], y=q0[2], ydot=q0[3], stance=stance[on[0]])
    rgi(right[:1])

    # a control loop's arguments are Python floats and strings: converted
    # once here, so that the loop times the policy, not numpy's scalars
    calls = [(*st[i].tolist(), str(stance[i])) for i in on]

    def scalar_policy() -> None:
        for a, b, c, d, side in calls:
            pol.query(a, b, y=c, ydot=d, stance=side)

    _, t = timed(scalar_policy, 3)
    t_q = t / on.size
    _, t = timed(lambda: [rgi(right[i][None, :]) for i in on[:2000]], 2)
    t_r = t / min(2000, on.size)
    _, t = timed(lambda: plain.query_batch(st, stance=stance), 3)
    t_bp = t / len(st)
    batch, t = timed(lambda: pol.query_batch(st, stance=stance), 1)
    t_bl = t / len(st)
    _, t = timed(lambda: rgi(right), 3)
    t_br = t / len(st)
    seq_live = Policy(pol.table, live="sequential")
    hol_live = Policy(pol.table, live="holistic")

    def live_loop(p: Policy) -> None:
        for i in live_rows:
            a, b, c, d = st[i]
            p.query(a, b, y=c, ydot=d, stance=stance[i])

    _, t = timed(lambda: live_loop(seq_live), 1)
    t_ls = t / live_rows.size
    _, t = timed(lambda: live_loop(hol_live), 1)
    t_lh = t / live_rows.size
    share = float(np.mean(batch.source == "live"))

    print(describe())
    print(f"table {args.table}: {' x '.join(str(a.size) for a in axes)} "
          f"({', '.join(pol.table.axis_names)}); batch {len(st)} uniform states (half left "
          f"stances), scalar {on.size} table-answered states, {live_rows.size} live states")
    rows = [
        ("Policy.query, table answer", t_q, t_r),
        ("RGI scalar call", t_r, t_r),
        ("Policy.query_batch, live=None (checks, no live)", t_bp, t_br),
        (f"Policy.query_batch, live=sequential ({100 * share:.1f}% live)", t_bl, t_br),
        ("RGI batch call", t_br, t_br),
        ("Policy.query, live sequential 3-D", t_ls, t_r),
        ("Policy.query, live holistic 3-D", t_lh, t_r),
    ]
    print(f"{'':52s} {'us/query':>9s} {'queries/s':>12s} {'speed-up vs RGI':>16s}")
    for name, tt, ref in rows:
        print(f"{name:52s} {tt * 1e6:9.3f} {1 / tt:12,.0f} {ref / tt:15.1f}x")

    # the table answers against RGI on the same arrays (a left stance mirrored)
    got = np.column_stack([batch.T_s0, batch.T_s1, batch.p_x,
                           np.where(left, -batch.p_y, batch.p_y)])
    tab = batch.source == "table"
    print(f"table answers vs RGI on the same arrays ({int(tab.sum())} states): largest "
          f"difference {float(np.max(np.abs(got[tab] - rgi(right[tab])))):.3g}")
    P = pol.params
    k = args.scored
    ref = np.array([brute_holistic_3d(st[i], P, n=301, stance=stance[i]) for i in range(k)])
    answers = {"Policy live=sequential": seq_live.query_batch(st[:k], stance=stance[:k]),
               "Policy live=holistic": hol_live.query_batch(st[:k], stance=stance[:k]),
               "Policy live=None (plain interpolation)": plain.query_batch(st[:k],
                                                                           stance=stance[:k])}
    rgi_plans = rgi(right[:k])
    rgi_plans[:, 3] *= np.where(left[:k], -1.0, 1.0)
    print(f"{'plans of ' + str(k) + ' uniform states':52s} {'within 1% of optimum':>21s} "
          f"{'bound violations':>17s}")
    for name, plan in [*answers.items(), ("RGI", None)]:
        cols = ((plan.T_s0, plan.T_s1, plan.p_x, plan.p_y) if plan is not None
                else rgi_plans.T)
        cost = np.array([cost_3d(st[i], *(c[i] for c in cols), P, stance[i])
                         for i in range(k)])
        within = float(np.mean(cost <= ref * 1.01 + 1e-3))
        own_py = cols[3] * np.where(left[:k], -1.0, 1.0)
        bad = int(np.sum((cols[0] < -1e-12) | (cols[1] < P.T_min - 1e-12)
                         | (np.abs(cols[2]) > P.L_max + 1e-12)
                         | (own_py < P.Ly_min - 1e-12) | (own_py > P.Ly_max + 1e-12)))
        print(f"{name:52s} {100 * within:20.2f}% {bad:17d}")


if __name__ == "__main__":
    main()
