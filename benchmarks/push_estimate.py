"""How well the robot's controller sees a push (lutserve robot --push-model):
the delay from the push's start to the estimate's onset, the estimate's
error against the force actually applied (divided by the robot's mass), and
the ticks it tells the plan of a push where there is none; and the
controller's time on the ticks told of a push (where the policy solves the
during-push plan live) against the others (run with ``--workers 1`` for
those figures: two walks on two cores share the caches).

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT), the policy told
of the push (``simulate_robot(push_model=)``). The pushes are drawn as
benchmarks/robot_random_push.py draws them (the same ``--seed`` gives the
same pushes): push i from seed i's start, 3 s into the walk plus a time
drawn over two steps, any direction, 0.1 s. Unpushed walks of ``--walks``
starts count the false onsets.

    .venv/bin/python benchmarks/push_estimate.py --table tables/g1.zarr \\
        [--pushes 60 --dv 0.36,0.96]
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import describe, open_robot, robot_parser  # noqa: E402
from robot_random_push import check_push_arguments, draw_pushes, push_arguments  # noqa: E402

from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import RobotPush, load_robot, simulate_robot  # noqa: E402

DURATION = 0.1


Job = tuple[str, str, int, float, float, float, float]


def _one(job: Job) -> dict[str, Any]:
    """One walk: ``(robot, table, seed, onset, a_x, a_y, prior)``, the push
    as its force per unit mass [m/s^2] (onset NaN: no push)."""
    robot, table, seed, onset, ax, ay, prior = job
    spec = load_robot(robot)
    pol = Policy.open(table)
    mass = _mass(spec)
    pushes = () if math.isnan(onset) else (RobotPush(onset, DURATION, ax * mass, ay * mass),)
    seconds = 10.0 if not pushes else onset + DURATION + 1.0
    r = simulate_robot(spec, "policy", params=pol.params, policy=pol, seconds=seconds,
                       pushes=pushes, seed=seed, push_model=prior)
    t, est = r.log["t"], r.log["push"]
    walking = t >= 1.0
    # seen, and still acting by the prior (a push past its prior is planned
    # as none)
    seen = np.isfinite(est[:, 2]) & walking
    acting = seen & (est[:, 2] > 0.0)
    out: dict[str, Any] = {"fell": float(r.fell), "false": float(acting.sum()),
                           "delay": math.nan, "err": math.nan, "bias": math.nan,
                           "told_us": r.log["tick_us"][seen],
                           "untold_us": r.log["tick_us"][walking & ~seen]}
    if pushes:
        inside = seen & (t >= onset) & (t < onset + DURATION + 0.02)
        out["false"] = float((acting & ~inside).sum())
        during = inside & (t < onset + DURATION)
        if during.any():
            out["delay"] = float(t[inside][0] - onset)
            e = est[during]
            out["err"] = float(np.max(np.hypot(e[:, 0] - ax, e[:, 1] - ay)))
            out["bias"] = float(np.mean(np.hypot(e[:, 0], e[:, 1])) - math.hypot(ax, ay))
    return out


def _mass(spec: object) -> float:
    from lutserve.sim.robot._model import model_of

    m = model_of(spec)  # type: ignore[arg-type]
    return float(m.body_subtreemass[m.jnt_bodyid[0]])


def main() -> None:
    ap = robot_parser(__doc__)
    push_arguments(ap, "how many (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="seeds the draws (default 0)")
    ap.add_argument("--walks", type=int, default=5, help="unpushed walks of 10 s (default 5)")
    ap.add_argument("--prior", type=float, default=0.1,
                    help="the push model's duration [s] (default 0.1)")
    args = ap.parse_args()
    check_push_arguments(ap, args)
    if args.walks < 0:
        ap.error("--walks must be at least 0")
    if not 0 < args.prior <= 1.0:
        ap.error(f"--prior must be in (0, 1] s, got {args.prior}")
    spec, pol, mass = open_robot(args)
    print(describe())
    jobs = [(args.robot, args.table, i, onset, fx / mass, fy / mass, args.prior)
            for i, onset, fx, fy, _, _ in draw_pushes(args, pol.params.T_sd, mass)]
    jobs += [(args.robot, args.table, 1000 + k, math.nan, 0.0, 0.0, args.prior)
             for k in range(args.walks)]
    print(f"{spec.name} ({mass:.1f} kg): {args.pushes} pushes of {DURATION} s, "
          f"{mass * args.dv[0]:.1f}-{mass * args.dv[1]:.1f} N s; {args.walks} unpushed "
          f"walks of 10 s; prior {args.prior} s")
    with ProcessPoolExecutor(args.workers) as ex:
        res = list(ex.map(_one, jobs))
    pushed, walks = res[:args.pushes], res[args.pushes:]
    delay = np.array([r["delay"] for r in pushed]) * 1e3
    err = np.array([r["err"] for r in pushed])
    bias = np.array([r["bias"] for r in pushed])
    missed = int(np.isnan(delay).sum())
    ok = ~np.isnan(delay)
    print(f"seen: {int(ok.sum())} of {args.pushes} pushes")
    if ok.any():
        print(f"delay from the push's start: median {np.median(delay[ok]):.0f} ms, "
              f"max {np.max(delay[ok]):.0f} ms")
        good = ~np.isnan(err)
        print(f"estimate - applied force per kg over the push: largest "
              f"{np.median(err[good]):.2f} m/s^2 (median over pushes), "
              f"{np.max(err[good]):.2f} (max); mean |estimate| - |applied|: "
              f"{np.median(bias[good]):+.2f} m/s^2 (median)")
    stood = [r for r in pushed if not r["fell"]]
    print(f"missed: {missed}; ticks told of a push outside one: "
          f"{int(sum(r['false'] for r in pushed))} in the pushed walks "
          f"({int(sum(r['false'] for r in stood))} in the {len(stood)} that stood 1 s after), "
          f"{int(sum(r['false'] for r in walks))} in {args.walks} unpushed walks "
          f"({sum(r['fell'] for r in walks):.0f} fell)")
    told = np.concatenate([r["told_us"] for r in res])
    untold = np.concatenate([r["untold_us"] for r in res])
    if len(told):
        print(f"the controller's tick [us] (--workers {args.workers}: run with 1 for "
              f"figures):\n"
              f"  told of a push: mean {told.mean():.0f}, p99 {np.percentile(told, 99):.0f}, "
              f"max {told.max():.0f} ({len(told)} ticks)\n"
              f"  not told:       mean {untold.mean():.0f}, "
              f"p99 {np.percentile(untold, 99):.0f}, max {untold.max():.0f} "
              f"({len(untold)} ticks); told / not told {told.mean() / untold.mean():.2f}x")


if __name__ == "__main__":
    main()
