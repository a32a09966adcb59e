"""A steered table's answers on the states a steered walk reaches, against
an independent brute force.

The states are held out from the table's nodes: every planner input
(the CoM state in the stance frame, the time in the step, the stance and
the commands ``v_d``, ``v_y``, trim included) of the live holistic planner
walking random schedules (benchmarks/robot_steer.py's, seeds from
``--first-seed``) on the robot in MuJoCo. For a sample of them, the policy's
plan is costed with the reference objective of tests/_reference.py (its own
lateral targets, found as the fixed point of two LIP steps) and compared
with that objective's brute-force optimum (a dense (T_s0, T_s1) grid with
both exact footholds, polished by L-BFGS-B), bounded by the time in the
step. Goal (issue 40): 99.9% of the answers within 1% of the exact cost
(plus 1e-9, for states whose optimum costs 0), with at most 8% live; also
printed: within the regret rule the table is built to (1% + 1e-3). A
table without command axes is scored on unsteered walks: the baseline.

    .venv/bin/python benchmarks/steer_accuracy.py --table tables/g1-steer.zarr \\
        [--walks 3] [--samples 3000] [--accel A]
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from _machine import accel_argument, check_accel, describe, robot_parser  # noqa: E402
from robot_steer import random_schedule  # noqa: E402

from lutgen.table._flags import REGRET_ABS, REGRET_REL  # noqa: E402
from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import check_table, load_robot, simulate_robot  # noqa: E402


def _inputs(job: tuple[str, str, int]) -> np.ndarray:
    """Every planner input of a holistic walk: rows (x, xdot, y, ydot,
    t_elapsed, stance (+1 right, -1 left), v_d, v_y)."""
    from lutserve.sim.robot import _gait, _walk

    robot, table, seed, accel = job
    rows: list[tuple[float, ...]] = []

    class Recording(_gait.Planner):
        def __call__(self, x: float, xd: float, y: float, yd: float, t_el: float,
                     stance: str, cmd: Any = None) -> Any:
            c = cmd if cmd is not None else (self.P.v_d, self.P.v_y)
            rows.append((x, xd, y, yd, t_el, 1.0 if stance == "right" else -1.0, *c))
            return super().__call__(x, xd, y, yd, t_el, stance, cmd)

    _walk.Planner = Recording  # type: ignore[misc]
    pol = Policy.open(table)
    # a table without command axes: its own speed, straight (the baseline)
    steered = "v_d" in pol.table.axis_names
    simulate_robot(load_robot(robot), "holistic", params=pol.params, seconds=60.0, seed=seed,
                   commands=random_schedule(seed) if steered else (),
                   accel=accel if steered else None)
    return np.array(rows)


def _score(job: tuple[str, np.ndarray]) -> list[tuple[float, float, int]]:
    """(policy cost, brute-force optimum, source code) of each row."""
    from _reference import brute_holistic_3d, cost_3d

    table, rows = job
    pol = Policy.open(table)
    out = []
    for r in rows:
        stance = "right" if r[5] > 0 else "left"
        q = pol.query(r[0], r[1], r[4], y=r[2], ydot=r[3], stance=stance,
                      commands={"v_d": r[6], "v_y": r[7]})
        P = pol.params.replace(v_d=float(r[6]), v_y=float(r[7]))
        lo0 = max(P.T_min - r[4], 0.0)
        ref = brute_holistic_3d(r[:4], P, lo0, stance=stance)
        J = cost_3d(r[:4], q.T_s0, q.T_s1, q.p_x, q.p_y, P, stance)
        out.append((J, ref, 0 if q.source == "table" else 1))
    return out


def main() -> None:
    ap = robot_parser(__doc__)
    ap.set_defaults(table="tables/g1-steer.zarr")
    ap.add_argument("--walks", type=int, default=3, help="60 s walks (default 3)")
    ap.add_argument("--first-seed", type=int, default=100,
                    help="the first walk's seed (default 100: not the benchmark's 0-4)")
    ap.add_argument("--samples", type=int, default=3000, help="states scored (default 3000)")
    ap.add_argument("--workers", type=int, default=2)
    accel_argument(ap, "the walks' commands")
    args = ap.parse_args()
    check_accel(ap, args)
    for name in ("walks", "samples", "workers"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be at least 1")
    if args.first_seed < 0:
        ap.error("--first-seed must be >= 0")
    spec = load_robot(args.robot)
    pol = Policy.open(args.table)
    check_table(spec, pol.params)
    print(describe())
    with ProcessPoolExecutor(args.workers) as ex:
        walks = list(ex.map(_inputs, [(args.robot, args.table, args.first_seed + k, args.accel)
                                      for k in range(args.walks)]))
        rows = np.vstack(walks)
        rng = np.random.default_rng(0)
        pick = rows[rng.choice(rows.shape[0], min(args.samples, rows.shape[0]), replace=False)]
        parts = np.array_split(pick, 4 * args.workers)
        scored = [s for part in ex.map(_score, [(args.table, p) for p in parts]) for s in part]
    J, ref, live = (np.array(c) for c in zip(*scored, strict=True))
    excess = (J - ref) / np.maximum(ref, 1e-12)
    within = {r: J <= (1 + r) * ref + 1e-9 for r in (0.01, 0.001)}
    regret = J <= (1 + REGRET_REL) * ref + REGRET_ABS  # the table's own rule
    n = len(J)
    print(f"{rows.shape[0]} planner inputs from {args.walks} 60 s walks (holistic, "
          f"seeds {args.first_seed}-{args.first_seed + args.walks - 1}); {n} scored")
    print(f"v_d in [{rows[:, 6].min():.3f}, {rows[:, 6].max():.3f}], v_y in "
          f"[{rows[:, 7].min():.3f}, {rows[:, 7].max():.3f}] m/s")
    table = live == 0
    for name, sel in (("all answers", np.ones(n, bool)), ("table answers", table),
                      ("live answers", ~table)):
        if sel.any():
            e = excess[sel]
            print(f"{name:14s} {sel.sum():5d}: within 1% {np.mean(within[0.01][sel]):.4f}, "
                  f"within 0.1% {np.mean(within[0.001][sel]):.4f}, within the regret rule "
                  f"(1% + {REGRET_ABS:g}) {np.mean(regret[sel]):.4f}, worst {e.max():+.4f}, "
                  f"below the brute force by more than 1e-9 relative: "
                  f"{int((e < -1e-9).sum())}")
    print(f"live share {np.mean(~table):.4f}")


if __name__ == "__main__":
    main()
