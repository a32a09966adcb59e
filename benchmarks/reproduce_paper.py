"""The paper's Tables I and II from lutgen's solvers, and the weights that
reproduce Table II.

Run: python benchmarks/reproduce_paper.py [--w-max 100]

The paper (Hu et al. 2018) prints its Table II plans but not the weights
W1 = W2 it used. This scans W = diag(w, 1) for w = 1, 2, ..., --w-max and
prints, for the holistic and the sequential row, the values of w whose plan
rounds to every number the paper prints (to the paper's two decimals; the
sequential row's last velocity within 0.01 of the printed -0.66, which a
rounding of -0.655 explains). docs/paper.md quotes the output.
"""

from __future__ import annotations

import argparse

from lutgen import LipParams, solve_holistic, solve_sequential

# state (0.35, -1.90); numbers as printed: T_s0, T_s1, p, x_1, xdot_1, x_2, xdot_2
TABLE_II = {
    "holistic": (0.17, 2.00, -0.50, 0.06, -1.56, 0.29, 0.91),
    "sequential": (0.08, 0.60, -0.50, 0.21, -1.69, -0.05, -0.66),
}
TABLE_I = [((0.03, -0.12), (0.309, 2.000, -0.025)), ((0.04, -0.12), (1.891, 0.795, 0.266))]


def _numbers(plan) -> tuple[float, ...]:  # type: ignore[no-untyped-def]
    return (plan.T_s0, plan.T_s1, plan.p, *plan.x_end, *plan.x_next)


def _matches(got: tuple[float, ...], printed: tuple[float, ...], last_tol: float) -> bool:
    ok = all(abs(g - p) <= 0.005 + 1e-9 for g, p in zip(got[:-1], printed[:-1], strict=True))
    return ok and abs(got[-1] - printed[-1]) <= last_tol


def _ranges(ws: list[int]) -> str:
    if not ws:
        return "none"
    out, start, prev = [], ws[0], ws[0]
    for w in [*ws[1:], None]:
        if w is not None and w == prev + 1:
            prev = w
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if w is not None:
            start = prev = w
    return ", ".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--w-max", type=int, default=100)
    args = ap.parse_args()

    P = LipParams()
    print(f"paper setup: T_c = {P.T_c:.4f} s, x_d = ({P.x_d[0]:.4f} m, {P.x_d[1]:.1f} m/s)")
    print("Table I (W1 = W2 = I, holistic): state -> T_s0, T_s1, p (paper)")
    for (x, xd), printed in TABLE_I:
        s = solve_holistic(x, xd, P)
        print(f"  ({x}, {xd}) -> {s.T_s0:.3f}, {s.T_s1:.3f}, {s.p:+.3f}   ({printed})")

    solvers = {"holistic": solve_holistic, "sequential": solve_sequential}
    print(f"Table II, state (0.35, -1.90), W1 = W2 = diag(w, 1), w = 1..{args.w_max}:")
    for name, printed in TABLE_II.items():
        ws = []
        for w in range(1, args.w_max + 1):
            s = solvers[name](0.35, -1.90, LipParams(W1=(w, 1.0), W2=(w, 1.0)))
            if _matches(_numbers(s), printed, 0.005 if name == "holistic" else 0.01):
                ws.append(w)
        print(f"  {name}: the printed plan is reproduced for w in {_ranges(ws)}")
    for name, w in (("holistic", 10.0), ("sequential", 58.0)):
        s = solvers[name](0.35, -1.90, LipParams(W1=(w, 1.0), W2=(w, 1.0)))
        nums = ", ".join(f"{v:+.3f}" for v in _numbers(s))
        print(f"  {name} with w = {w:g}: {nums}; J = {s.cost:.4f}")
        print(f"    paper: {', '.join(f'{v:+.2f}' for v in TABLE_II[name])}")


if __name__ == "__main__":
    main()
