"""Policy benchmark: lutserve.Policy against scipy's RegularGridInterpolator
(and interpn), on a 2-D or a 3-D table.

Run: python benchmarks/bench_policy.py [TABLE] [--batch N] [--scalar M] [--scored K]

On the same table arrays in one run: scalar queries answered from the table
(states drawn from cells the policy interpolates; on a 3-D table half of
them left stances) against scalar RGI calls; query_batch (with its
critical-state checks, and the mirror of left stances) against RGI's batch
call and interpn's (``pip install 'steptiming-lut[bench]'``); and scalar
live queries (sequential and holistic). Prints times and ratios.

The answers are scored against independent references: the table answers
against RGI's interpolation of the same arrays (largest difference, left
stances mirrored), and the plans of each policy and of plain RGI on
--scored uniform states against the brute-force optimum of
tests/_reference.py (share within 1% + 1e-3 of it, and bound violations).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe, timed
from scipy.interpolate import RegularGridInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic, brute_holistic_3d, cost_3d, holistic_cost  # noqa: E402

from lutserve import Policy  # noqa: E402


def _best(fn: Callable[[], Any], repeat: int = 3) -> float:
    return timed(fn, repeat)[1]


def _interpn(pol: Policy, fixed: list[float]) -> Any:
    """interpn's multilinear interpolation of the table's fields: a function
    of the (right-stance) states that makes interpn's inputs (one contiguous
    array per coordinate) and returns a function of the thread count that
    runs the calls, one per field (what is timed: interpn at its fastest,
    its inputs made beforehand and its outputs left as one array per field,
    as the policy's are). None without interpn."""
    try:
        import interpn
    except ImportError:
        return None
    axes = [np.ascontiguousarray(a) for a in pol.table.axes]
    fields = [np.ascontiguousarray(pol.table.values[..., k])
              for k in range(len(pol.walker.fields))]

    def prepare(q: np.ndarray) -> Callable[[int], list[np.ndarray]]:
        n = q.shape[0]
        obs = [np.ascontiguousarray(q[:, d]) for d in range(q.shape[1])]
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
    for name in ("batch", "scalar", "scored"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be at least 1, got {getattr(args, name)}")

    pol = Policy.open(args.table)
    w = pol.walker
    dims = w.state_dims
    plain = Policy(pol.table, live=None)
    axes = pol.table.axes
    # an N-D table is queried without t_elapsed and at its own v_d: RGI then
    # interpolates its full grid at t_elapsed = T_min and v_d = params.v_d
    fixed = [pol.params.T_min if n == "t_elapsed" else pol.params.v_d
             for n in pol.table.axis_names[dims:]]
    full = RegularGridInterpolator(tuple(axes), pol.table.values)

    def rgi(q: np.ndarray) -> np.ndarray:
        if not fixed:
            return full(q)
        return full(np.hstack([q, np.broadcast_to(fixed, (q.shape[0], len(fixed)))]))

    rng = np.random.default_rng(0)
    lo = np.array([a[0] for a in axes[:dims]])
    hi = np.array([a[-1] for a in axes[:dims]])
    right = rng.uniform(lo, hi, (args.batch, dims))  # the table's own (right-stance) frame
    # a 3-D table answers a left stance by the mirror: half the states are
    # left stances, given in their own frame
    left = (rng.random(args.batch) < 0.5) if w.is_3d else np.zeros(args.batch, dtype=bool)
    stance = np.where(left, "left", "right")
    mirror = np.ones(dims)
    mirror[list(w.mirrored)] = -1.0
    st = np.where(left[:, None], right * mirror, right)
    kw: dict[str, Any] = {"stance": stance} if w.is_3d else {}

    def batch_kw(rows: Any) -> dict[str, Any]:
        return {"stance": stance[rows]} if w.is_3d else {}

    head = slice(0, 200_000)
    plans = pol.query_batch(st[head], **batch_kw(head))
    on = np.flatnonzero(plans.source == "table")[: args.scalar]
    live_rows = np.flatnonzero(plans.source == "live")[:2000]

    # a control loop's arguments are Python floats and strings: converted
    # once here, so that the loop times the policy, not numpy's scalars
    def call_args(rows: np.ndarray) -> list[tuple[tuple[float, ...], dict[str, Any]]]:
        if not w.is_3d:
            return [((a, b), {}) for a, b in st[rows].tolist()]
        return [((a, b), {"y": c, "ydot": d, "stance": str(s)})
                for (a, b, c, d), s in zip(st[rows].tolist(), stance[rows], strict=True)]

    calls = call_args(on)
    pol.query(*calls[0][0], **calls[0][1])
    rgi(right[:1])

    def scalar_loop(p: Policy, cs: list[tuple[tuple[float, ...], dict[str, Any]]]) -> None:
        for a, k in cs:
            p.query(*a, **k)

    t_q = _best(lambda: scalar_loop(pol, calls)) / len(calls)
    t_r = _best(lambda: [rgi(right[i][None, :]) for i in on[:2000]], 2) / min(2000, on.size)
    t_bp = _best(lambda: plain.query_batch(st, **kw)) / len(st)
    threads = os.cpu_count() or 1
    plain_1 = Policy(pol.table, live=None, threads=1)
    plain_all = Policy(pol.table, live=None, threads=threads)
    t_bp1 = _best(lambda: plain_1.query_batch(st, **kw)) / len(st)
    t_bpa = _best(lambda: plain_all.query_batch(st, **kw)) / len(st)
    inter = _interpn(pol, fixed)
    ratios: dict[int, list[float]] = {1: [], threads: []}
    if inter is not None:
        run = inter(right)
        run(1)
        t_i1 = _best(lambda: run(1)) / len(st)
        t_ia = _best(lambda: run(threads)) / len(st)
        # this machine's speed moves within minutes: ratios of back-to-back
        # pairs, alternating, say more than two bests taken apart
        for _ in range(5):
            for k, pol_k in ((1, plain_1), (threads, plain_all)):
                t_p = _best(lambda p=pol_k: p.query_batch(st, **kw), 2)
                t_n = _best(lambda k=k: run(k), 2)
                ratios[k].append(t_n / t_p)
    batch, t_bl = timed(lambda: pol.query_batch(st, **kw), 1)
    t_bl /= len(st)
    t_br = _best(lambda: rgi(right)) / len(st)
    share = float(np.mean(batch.source == "live"))
    seq_live = Policy(pol.table, live="sequential")
    hol_live = Policy(pol.table, live="holistic")
    live_calls = call_args(live_rows)
    t_ls = _best(lambda: scalar_loop(seq_live, live_calls), 1) / len(live_calls)
    t_lh = _best(lambda: scalar_loop(hol_live, live_calls), 1) / len(live_calls)

    print(describe())
    print(f"table {args.table}: {' x '.join(str(a.size) for a in axes)} "
          f"({', '.join(pol.table.axis_names)}); batch {len(st)} uniform states"
          f"{' (half left stances)' if w.is_3d else ''}, scalar {on.size} table-answered "
          f"states, {live_rows.size} live states")
    rows = [
        ("Policy.query, table answer", t_q, t_r),
        ("RGI scalar call", t_r, t_r),
        ("Policy.query_batch, live=None (checks, no live)", t_bp, t_br),
        ("  the same, threads=1", t_bp1, t_br),
        (f"  the same, threads={threads}", t_bpa, t_br),
        (f"Policy.query_batch, live=sequential ({100 * share:.1f}% live)", t_bl, t_br),
        ("RGI batch call", t_br, t_br),
        *([(f"interpn, the {len(w.fields)} fields, 1 thread", t_i1, t_br),
           (f"interpn, the {len(w.fields)} fields, {threads} threads", t_ia, t_br)]
          if inter is not None else []),
        ("Policy.query, live sequential", t_ls, t_r),
        ("Policy.query, live holistic", t_lh, t_r),
    ]
    print(f"{'':52s} {'us/query':>9s} {'queries/s':>12s} {'speed-up vs RGI':>16s}")
    for name, t, ref in rows:
        print(f"{name:52s} {t * 1e6:9.3f} {1 / t:12,.0f} {ref / t:15.1f}x")
    if inter is None:
        print("(interpn not installed: pip install 'steptiming-lut[bench]')")
    else:
        print(f"Policy (every check) against interpn: 1 thread {t_i1 / t_bp1:.2f}x, "
              f"{threads} threads {t_ia / t_bpa:.2f}x (above 1: the policy is faster)")
        for k, r in ratios.items():
            print(f"  {k} thread(s), 5 back-to-back pairs: median {np.median(r):.2f}x, "
                  f"range {min(r):.2f}-{max(r):.2f}x")
        inside = rgi(right[:20000])
        print(f"interpn vs RGI on the same arrays: largest difference "
              f"{float(np.nanmax(np.abs(np.column_stack(inter(right[:20000])(1)) - inside))):.3g}")

    # scores against independent references; the answers in the table's
    # frame (p_y of a left stance negated back)
    back = np.ones(len(w.fields))
    back[list(w.mirrored_fields)] = -1.0

    def own_frame(cols: np.ndarray, rows: Any) -> np.ndarray:
        return np.where(left[rows][:, None], cols * back, cols)

    got = own_frame(np.column_stack([getattr(batch, f) for f in w.fields]), slice(None))
    tab = batch.source == "table"
    print(f"table answers vs RGI on the same arrays ({int(tab.sum())} states): largest "
          f"difference {float(np.max(np.abs(got[tab] - rgi(right[tab])))):.3g}")
    P = pol.params
    k = args.scored
    if w.is_3d:
        ref = np.array([brute_holistic_3d(st[i], P, n=301, stance=stance[i]) for i in range(k)])
    else:
        ref = np.array([brute_holistic(a, b, P, 0.0, n=801) for a, b in st[:k]])
    answers = {name: own_frame(np.column_stack([getattr(plan, f) for f in w.fields]),
                               slice(0, k))
               for name, plan in (("Policy live=sequential", seq_live),
                                  ("Policy live=holistic", hol_live),
                                  ("Policy live=None (plain interpolation)", plain))
               for plan in [plan.query_batch(st[:k], **batch_kw(slice(0, k)))]}
    answers["RGI"] = rgi(right[:k])
    print(f"{'plans of ' + str(k) + ' uniform states':52s} {'within 1% of optimum':>21s} "
          f"{'bound violations':>17s}")
    for name, own in answers.items():
        signed = own_frame(own, slice(0, k))  # back to each state's own frame
        if w.is_3d:
            cost = np.array([cost_3d(st[i], *signed[i], P, stance[i]) for i in range(k)])
        else:
            cost = np.array([holistic_cost(a, b, *signed[i], P)
                             for i, (a, b) in enumerate(st[:k])])
        within = float(np.mean(cost <= ref * 1.01 + 1e-3))
        p_lo, p_hi = P.foothold_bounds
        bad = (own[:, 0] < -1e-12) | (own[:, 1] < P.T_min - 1e-12) \
            | (own[:, 2] < p_lo - 1e-12) | (own[:, 2] > p_hi + 1e-12)
        if w.is_3d:
            bad |= (own[:, 3] < P.Ly_min - 1e-12) | (own[:, 3] > P.Ly_max + 1e-12)
        print(f"{name:52s} {100 * within:20.2f}% {int(bad.sum()):17d}")


if __name__ == "__main__":
    main()
