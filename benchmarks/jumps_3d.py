"""Where the 3-D plan jumps: the evidence behind the 3-D flag rule.

Run: python benchmarks/jumps_3d.py [--states N] [--table T3.zarr]

1. On each plane's critical line (``x = -T_c xdot``, ``y = -T_c ydot``) and,
   as a control, at random states: the exact 3-D holistic plan 1e-7 on
   either side of the line (half of the states with a random ``t_elapsed``);
   the share where ``T_s0``, ``T_s1``, ``p_x`` or ``p_y`` differs by more
   than 1e-3 (a jump), next to the same for the 2-D problem.
2. With ``--table``: random states, their cell's corners interpolated
   (scipy's RegularGridInterpolator) and scored against the exact optimum,
   grouped by what the cell straddles: how often interpolation is worse than
   1% + 1e-3 in cells that only the lateral critical line crosses, against
   cells with no flag at all, and per flag bit.
3. With ``--table`` and ``--probes SEED``: the evidence for the 3-D probe
   test (docs/table.md). 40,000 random states (``SEED``); the cells that
   straddle ``x = -T_c xdot`` or a change of active foothold bound, found
   from the corners (the structural bits 1 and 2, whatever the table's
   stored flags say); for each probe design, the share of those cells whose
   multilinear plan is within half the regret tolerance at every probe, and
   how often interpolation misses 1% + 1e-3 at the random state inside a
   passed and a failed cell (the exact optimum at every point).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from _machine import describe
from scipy.interpolate import RegularGridInterpolator

from lutgen import (
    Flag,
    LipParams,
    LipParams3D,
    plan_cost_3d_batch,
    read_table,
    solve_holistic_3d_batch,
    solve_holistic_batch,
)
from lutgen.table._flags import PROBE_ABS, PROBE_REL

_LO = np.array([-0.45, -1.8, -0.2, -1.2])
_HI = np.array([0.45, 1.8, 0.45, 1.2])


def _jumps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a - b), axis=1)


def lines(n: int) -> None:
    P3, P2 = LipParams3D(), LipParams()
    rng = np.random.default_rng(0)
    st = rng.uniform(_LO, _HI, (n, 4))
    te = np.where(rng.random(n) < 0.5, P3.T_min, rng.uniform(0, P3.T_min, n))
    print(f"{'':38s} {'states':>7s} {'jump > 1e-3':>12s} {'jump > 0.05':>12s}")
    for name, (pd, vd) in (("3-D, on x = -T_c xdot", (0, 1)), ("3-D, on y = -T_c ydot", (2, 3)),
                           ("3-D, random states (control)", (None, None))):
        s = st.copy()
        if pd is not None:
            s[:, pd] = -P3.T_c * s[:, vd]
            keep = (s[:, pd] >= _LO[pd]) & (s[:, pd] <= _HI[pd])
        else:
            keep = np.ones(n, bool)
            pd = 2
        s, t = s[keep], te[keep]
        a, b = s.copy(), s.copy()
        a[:, pd] -= 1e-7
        b[:, pd] += 1e-7
        A, B = solve_holistic_3d_batch(a, P3, t), solve_holistic_3d_batch(b, P3, t)
        d = _jumps(np.column_stack([A.T_s0, A.T_s1, A.p_x, A.p_y]),
                   np.column_stack([B.T_s0, B.T_s1, B.p_x, B.p_y]))
        print(f"{name:38s} {s.shape[0]:7d} {np.mean(d > 1e-3):11.2%} {np.mean(d > 0.05):11.2%}")
    v = rng.uniform(-1.8, 1.8, n)
    x = -P2.T_c * v
    A = solve_holistic_batch(np.column_stack([x - 1e-7, v]), P2, te)
    B = solve_holistic_batch(np.column_stack([x + 1e-7, v]), P2, te)
    d = _jumps(np.column_stack([A.T_s0, A.T_s1, A.p]), np.column_stack([B.T_s0, B.T_s1, B.p]))
    print(f"{'2-D, on x = -T_c xdot':38s} {n:7d} {np.mean(d > 1e-3):11.2%} "
          f"{np.mean(d > 0.05):11.2%}")


def cells(path: str, n: int) -> None:
    t = read_table(path)
    names = list(t.attrs["grid"])
    if names[:4] != ["x", "xdot", "y", "ydot"]:
        raise SystemExit(f"{path} is not a 3-D table")
    P = LipParams3D.from_dict(t.attrs["params"])
    axes = [t.arrays[k] for k in names]
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(a[0], a[-1], n) for a in axes])
    plan = [RegularGridInterpolator(axes, t.arrays[f])(q) for f in ("T_s0", "T_s1", "p_x", "p_y")]
    te = q[:, 4] if "t_elapsed" in names else None
    opt = solve_holistic_3d_batch(q[:, :4], P, te).cost
    ok = plan_cost_3d_batch(q[:, :4], *plan, P) <= 1.01 * opt + 1e-3
    idx = [np.clip(np.searchsorted(a, q[:, d]) - 1, 0, a.size - 2) for d, a in enumerate(axes)]
    flag = t.arrays["flag"][tuple(idx)]
    signs = []
    for cy, cv in itertools.product((0, 1), repeat=2):
        signs.append(np.sign(axes[2][idx[2] + cy] + P.T_c * axes[3][idx[3] + cv]))
    s = np.array(signs)
    lateral = (s.max(0) > 0) & (s.min(0) < 0)
    print(f"\ntable {path}: {n} random states; interpolation worse than 1% + 1e-3 of the "
          "optimum, by cell")
    print(f"{'cells':52s} {'share':>7s} {'worse':>7s}")
    groups = [("no flag, not crossed by y = -T_c ydot", (flag == 0) & ~lateral),
              ("no flag, crossed by y = -T_c ydot (not flagged)", (flag == 0) & lateral),
              ("critical line x = -T_c xdot (bit 1)", (flag & Flag.CRITICAL_LINE) != 0),
              ("foothold bound change (bit 2)", (flag & Flag.FOOTHOLD_BOUND) != 0),
              ("regret at the centre, alone (bit 4 only)", flag == Flag.REGRET)]
    for name, m in groups:
        print(f"{name:52s} {np.mean(m):6.1%} {np.mean(~ok[m]) if m.any() else 0:6.2%}")


def probes(path: str, seed: int, n: int = 40_000) -> None:
    t = read_table(path)
    names = list(t.attrs["grid"])
    if names != ["x", "xdot", "y", "ydot"]:
        raise SystemExit(f"--probes takes a 3-D table without extra axes, not {names}")
    P = LipParams3D.from_dict(t.attrs["params"])
    axes = [t.arrays[k] for k in names]
    rgi = [RegularGridInterpolator(axes, t.arrays[f]) for f in ("T_s0", "T_s1", "p_x", "p_y")]

    def within(q: np.ndarray, rel: float, ab: float) -> np.ndarray:
        plan = [r(q) for r in rgi]
        opt = solve_holistic_3d_batch(q, P).cost
        return plan_cost_3d_batch(q, *plan, P) <= (1 + rel) * opt + ab

    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(a[0], a[-1], n) for a in axes])
    idx = np.array([np.clip(np.searchsorted(a, q[:, d]) - 1, 0, a.size - 2)
                    for d, a in enumerate(axes)]).T
    ok = within(q, 0.01, 1e-3)
    corners = np.array(list(itertools.product((0, 1), repeat=4)))
    lo = np.array([[a[i] for a, i in zip(axes, row, strict=True)] for row in idx])
    hi = np.array([[a[i + 1] for a, i in zip(axes, row, strict=True)] for row in idx])
    # the structural bits from the corners: the critical line, the active bounds
    cx = np.array([lo[:, 0] + c[0] * (hi[:, 0] - lo[:, 0]) + P.T_c * (lo[:, 1] + c[1] * (
        hi[:, 1] - lo[:, 1])) for c in corners])
    straddle = (cx.max(0) > 0) & (cx.min(0) < 0) | (cx == 0).any(0)
    sides = []
    for f, b_lo, b_hi in (("p_x", -P.L_max, P.L_max), ("p_y", P.Ly_min, P.Ly_max)):
        v = np.array([t.arrays[f][tuple((idx + c).T)] for c in corners])
        sides.append(np.where(v >= b_hi - 1e-9, 1, np.where(v <= b_lo + 1e-9, -1, 0)))
    change = np.zeros(n, dtype=bool)
    for sd in sides:
        change |= sd.min(0) != sd.max(0)
    cube = np.array(list(itertools.product((0.25, 0.75), repeat=4)))
    designs = [("centre", np.full((1, 4), 0.5)),
               ("centre and the two probes", np.vstack([np.full((1, 4), 0.5), cube[[0, 15]]])),
               ("the 16 points at 1/4 and 3/4", cube)]
    print(f"\ntable {path}: {n} random states (seed {seed}); probe test at (1 + {PROBE_REL}) "
          f"* optimum + {PROBE_ABS}")
    print(f"{'cells':48s} {'count':>6s} {'pass':>7s} {'bad|pass':>9s} {'bad|fail':>9s}")
    for label, m in (("bit 1", straddle), ("bit 2 (not 1)", change & ~straddle)):
        sel = np.flatnonzero(m)
        for name, pattern in designs:
            pts = (lo[sel, None, :] + pattern[None] * (hi - lo)[sel, None, :]).reshape(-1, 4)
            passed = within(pts, PROBE_REL, PROBE_ABS).reshape(sel.size, -1).all(axis=1)
            bad_p = np.mean(~ok[sel][passed]) if passed.any() else 0.0
            bad_f = np.mean(~ok[sel][~passed]) if (~passed).any() else 0.0
            print(f"{label + ', ' + name:48s} {sel.size:6d} {np.mean(passed):6.1%} "
                  f"{bad_p:8.2%} {bad_f:8.2%}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--states", type=int, default=20_000)
    ap.add_argument("--table", default=None, help="a 3-D table to score by cell")
    ap.add_argument("--probes", type=int, default=None, metavar="SEED",
                    help="with --table: score the probe designs on 40,000 states drawn with SEED "
                         "(and skip parts 1 and 2)")
    args = ap.parse_args()
    print(describe())
    if args.probes is not None:
        if not args.table:
            ap.error("--probes needs --table")
        probes(args.table, args.probes)
        return
    lines(args.states)
    if args.table:
        cells(args.table, args.states)


if __name__ == "__main__":
    main()
