"""How long a robot (the Unitree G1 by default) walks from standing, by
controller, over seeds.

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer for each planner (lutserve/sim/robot/); the
policy reads tables/g1.zarr (build it once with
``lutgen generate tables/g1.toml --out tables/g1.zarr``, 45 s on 2 cores).

    .venv/bin/python benchmarks/robot_walk.py [--seconds 10] [--seeds 5]
    .venv/bin/python benchmarks/robot_walk.py --robot booster_t1 --table tables/t1.zarr

Prints, per controller: falls, time to the fall (median, range), steps,
mean forward speed over the last 5 s (the table's v_d is the end-of-step
velocity; the LIP's own mean speed is 2 x_d / T_sd), landing error against
the plan, the controller's own cost per tick, the real-time factor, and
the share of ticks whose plan the robot's touchdown lead replaced.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import describe, robot_parser  # noqa: E402

from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import CONTROLLERS, check_table, load_robot, simulate_robot  # noqa: E402


def main() -> None:
    ap = robot_parser(__doc__)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if not 0 < args.seconds <= 600:
        ap.error("--seconds must be in (0, 600]")
    spec = load_robot(args.robot)
    pol = Policy.open(args.table)
    check_table(spec, pol.params)
    print(describe())
    print(f"{spec.name} from standing, {args.seconds:g} s, seeds 0..{args.seeds - 1}")
    P = pol.params
    print(f"table: v_d {P.v_d} m/s, T_sd {P.T_sd} s; the LIP's mean speed "
          f"2 x_d / T_sd = {2 * P.x_d[0] / P.T_sd:.3f} m/s")
    print(f"{'controller':13s} {'falls':>6s} {'t_fall median (range) s':>24s} {'steps':>6s} "
          f"{'speed m/s':>10s} {'landing err cm':>15s} {'tick us mean/p99':>17s} {'rtf':>5s} "
          f"{'lead %':>6s}")
    for ctrl in CONTROLLERS:
        runs = [simulate_robot(spec, ctrl, params=pol.params, policy=pol, seconds=args.seconds,
                               seed=s) for s in range(args.seeds)]
        t = np.array([r.t_fall if r.fell else r.seconds for r in runs])
        falls = sum(r.fell for r in runs)
        err = np.concatenate([np.linalg.norm(r.log["touchdowns"][:, 2:] - r.log["planned"],
                                             axis=1) for r in runs])
        print(f"{ctrl:13s} {falls:>3d}/{len(runs):<2d} {np.median(t):>10.2f} "
              f"({t.min():.2f}-{t.max():.2f}) {np.median([r.steps for r in runs]):>6.0f} "
              f"{np.median([r.mean_speed for r in runs]):>10.3f} "
              f"{100 * np.median(err) if err.size else float('nan'):>7.1f} /"
              f"{100 * np.max(err) if err.size else float('nan'):>4.1f} "
              f"{np.mean([r.tick_us['mean'] for r in runs]):>8.0f}/"
              f"{np.mean([r.tick_us['p99'] for r in runs]):<8.0f} "
              f"{np.mean([r.realtime_factor for r in runs]):>5.2f} "
              f"{100 * np.mean([r.lead_share for r in runs]):>6.2f}")


if __name__ == "__main__":
    main()
