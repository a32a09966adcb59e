"""Policy benchmark: lutserve.Policy against scipy's RegularGridInterpolator.

Run: python benchmarks/bench_policy.py [TABLE] [--batch N] [--scalar M]

On the same table arrays in one run: scalar queries answered from the table
(states drawn from cells the policy interpolates) against scalar RGI calls;
query_batch (with its critical-state checks) against RGI's batch call; and
scalar live queries (sequential and holistic). Prints times and ratios.

The answers are scored against independent references: the table answers
against RGI's interpolation of the same arrays (largest difference), and
the plans of each policy and of plain RGI on --scored uniform states
against the brute-force optimum of tests/_reference.py (share within 1% +
1e-3 of it, and bound violations).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe
from scipy.interpolate import RegularGridInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic, holistic_cost  # noqa: E402

from lutserve import Policy  # noqa: E402


def _best(fn, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best



def _interpn(pol: Policy, fixed: list[float]):  # type: ignore[no-untyped-def]
    """interpn's multilinear interpolation of the table's fields: a function
    of the states that makes interpn's inputs (one contiguous array per
    coordinate) and returns a function of the thread count that runs the
    three calls, one per field (what is timed: interpn at its fastest, its
    inputs made beforehand and its outputs left as three arrays, as the
    policy's are). None without interpn."""
    try:
        import interpn
    except ImportError:
        return None
    axes = [np.ascontiguousarray(a) for a in pol.table.axes]
    fields = [np.ascontiguousarray(pol.table.values[..., k]) for k in range(3)]

    def prepare(q: np.ndarray):  # type: ignore[no-untyped-def]
        n = q.shape[0]
        obs = [np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1])]
        obs += [np.full(n, f) for f in fixed]
        return lambda threads: [interpn.interpn(obs, axes, v, grid_kind="regular",
                                                max_threads=threads) for v in fields]

    return prepare


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="tables/paper.zarr")
    ap.add_argument("--batch", type=int, default=1_000_000)
    ap.add_argument("--scalar", type=int, default=20_000)
    ap.add_argument("--scored", type=int, default=200,
                    help="uniform states scored against the brute force (default 200)")
    args = ap.parse_args()

    pol = Policy.open(args.table)
    plain = Policy(pol.table, live=None)
    x, v = pol.table.axes[:2]
    # an N-D table is queried without t_elapsed and at its own v_d: RGI then
    # interpolates its full grid at t_elapsed = T_min and v_d = params.v_d
    fixed = [pol.params.T_min if n == "t_elapsed" else pol.params.v_d
             for n in pol.table.axis_names[2:]]
    full = RegularGridInterpolator(tuple(pol.table.axes), pol.table.values)

    def rgi(q: np.ndarray) -> np.ndarray:
        if not fixed:
            return full(q)
        return full(np.hstack([q, np.broadcast_to(fixed, (q.shape[0], len(fixed)))]))

    rng = np.random.default_rng(0)
    st = np.column_stack([rng.uniform(x[0], x[-1], args.batch), rng.uniform(v[0], v[-1],
                                                                           args.batch)])
    plans = pol.query_batch(st[:200_000])
    safe = st[:200_000][plans.source == "table"][: args.scalar]
    live_st = st[:200_000][plans.source == "live"][:2000]
    pol.query(*safe[0])
    rgi(safe[:1])

    # a control loop's arguments are Python floats: converted once here, so
    # that the loop times the policy, not numpy's scalars
    calls = safe.tolist()

    def scalar_policy() -> None:
        for a, b in calls:
            pol.query(a, b)

    t_q = _best(scalar_policy) / len(safe)
    t_r = _best(lambda: [rgi(row[None, :]) for row in safe[:2000]], 2) / 2000
    t_bp = _best(lambda: plain.query_batch(st)) / len(st)
    threads = os.cpu_count() or 1
    plain_1 = Policy(pol.table, live=None, threads=1)
    plain_all = Policy(pol.table, live=None, threads=threads)
    t_bp1 = _best(lambda: plain_1.query_batch(st)) / len(st)
    t_bpa = _best(lambda: plain_all.query_batch(st)) / len(st)
    inter = _interpn(pol, fixed)
    ratios: dict[int, list[float]] = {1: [], threads: []}
    if inter is not None:
        run = inter(st)
        run(1)
        t_i1 = _best(lambda: run(1)) / len(st)
        t_ia = _best(lambda: run(threads)) / len(st)
        # this machine's speed moves within minutes: ratios of back-to-back
        # pairs, alternating, say more than two bests taken apart
        for _ in range(5):
            for k, pol_k in ((1, plain_1), (threads, plain_all)):
                t_p = _best(lambda p=pol_k: p.query_batch(st), 2)
                t_n = _best(lambda k=k: run(k), 2)
                ratios[k].append(t_n / t_p)
    t_bl = _best(lambda: pol.query_batch(st), 1) / len(st)
    t_br = _best(lambda: rgi(st)) / len(st)
    seq_live = Policy(pol.table, live="sequential")
    hol_live = Policy(pol.table, live="holistic")
    t_ls = _best(lambda: [seq_live.query(a, b) for a, b in live_st], 1) / len(live_st)
    t_lh = _best(lambda: [hol_live.query(a, b) for a, b in live_st], 1) / len(live_st)

    print(describe())
    print(f"table {args.table}: {' x '.join(str(a.size) for a in pol.table.axes)} "
          f"({', '.join(pol.table.axis_names)}); batch {len(st)} uniform states, "
          f"scalar {len(safe)} table-answered states, {len(live_st)} live states")
    rows = [
        ("Policy.query, table answer", t_q, t_r),
        ("RGI scalar call", t_r, t_r),
        ("Policy.query_batch, live=None (checks, no live)", t_bp, t_br),
        ("  the same, threads=1", t_bp1, t_br),
        (f"  the same, threads={threads}", t_bpa, t_br),
        ("Policy.query_batch, live=sequential (4% live)", t_bl, t_br),
        ("RGI batch call", t_br, t_br),
        *([("interpn, the 3 fields, 1 thread", t_i1, t_br),
           (f"interpn, the 3 fields, {threads} threads", t_ia, t_br)] if inter is not None
          else []),
        ("Policy.query, live sequential", t_ls, t_r),
        ("Policy.query, live holistic", t_lh, t_r),
    ]
    print(f"{'':50s} {'us/query':>9s} {'queries/s':>12s} {'speed-up vs RGI':>16s}")
    for name, t, ref in rows:
        print(f"{name:50s} {t * 1e6:9.3f} {1 / t:12,.0f} {ref / t:15.1f}x")
    if inter is None:
        print("(interpn not installed: pip install 'steptiming-lut[bench]')")
    else:
        print(f"Policy (every check) against interpn: 1 thread {t_i1 / t_bp1:.2f}x, "
              f"{threads} threads {t_ia / t_bpa:.2f}x (above 1: the policy is faster)")
        for k, r in ratios.items():
            print(f"  {k} thread(s), 5 back-to-back pairs: median {np.median(r):.2f}x, "
                  f"range {min(r):.2f}-{max(r):.2f}x")
        inside = rgi(st[:20000])
        print(f"interpn vs RGI on the same arrays: largest difference "
              f"{float(np.nanmax(np.abs(np.column_stack(inter(st[:20000])(1)) - inside))):.3g}")

    # scores against independent references
    got = np.array([pol.query(a, b)[:3] for a, b in safe])
    print(f"table answers vs RGI on the same arrays: largest difference "
          f"{float(np.max(np.abs(got - rgi(safe)))):.3g}")
    P = pol.params
    k = args.scored
    sample = st[:k]
    ref = np.array([brute_holistic(a, b, P, 0.0, n=801) for a, b in sample])
    answers = {"Policy live=sequential": seq_live.query_batch(sample),
               "Policy live=holistic": hol_live.query_batch(sample),
               "Policy live=None (plain interpolation)": plain.query_batch(sample)}
    rgi_plans = rgi(sample)
    print(f"{'plans of ' + str(k) + ' uniform states':50s} {'within 1% of optimum':>21s} "
          f"{'bound violations':>17s}")
    for name, plan in [*answers.items(), ("RGI", None)]:
        T0, T1, p = ((plan.T_s0, plan.T_s1, plan.p) if plan is not None
                     else rgi_plans.T)
        cost = np.array([holistic_cost(a, b, *v, P) for (a, b), *v in
                         zip(sample, T0, T1, p, strict=True)])
        within = float(np.mean(cost <= ref * 1.01 + 1e-3))
        bad = int(np.sum((T0 < -1e-12) | (T1 < P.T_min - 1e-12) | (np.abs(p) > P.L_max + 1e-12)))
        print(f"{name:50s} {100 * within:20.2f}% {bad:17d}")


if __name__ == "__main__":
    main()
