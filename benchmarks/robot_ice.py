"""Walking on slippery floors: falls and foot slip on floors of low friction
and across a slippery strip, the same floors and starts for every
controller.

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer for each planner (lutserve/sim/robot/).
The floor's friction wins every contact (lutserve/sim/robot/_floor.py), and
the QP bounds its contact forces by 0.8 of the friction under the feet.
For each floor friction in ``--mu``, and for a strip (``--patch X0,X1,MU``)
laid across the scene's floor, each planner walks ``--seconds`` from
``--seeds`` starts, straight ahead at the table's speed: the policy and the
live holistic plan with the friction cone (``mu`` 0.8 of the floor's under
the stance foot, the QP's share) and without it (``--no-cone``), and fixed
timing, which knows no friction. Prints the falls
(with when), the mean speed, the least CoM x reached [m] (past a strip's
end: every start crossed it), and ``slip_m``: how far each stance foot's
sole point travelled from where it landed, the most over its stance (max
and mean over the stances; on a dry floor it is about 1.5 cm: the soft
contacts creep and the foot rolls).

    .venv/bin/python benchmarks/robot_ice.py --table tables/g1.zarr \\
        [--mu 0.1,0.2,0.3,0.5] [--patch 1,3,0.1] [--seeds 3] [--seconds 20] \\
        [--controllers policy,holistic,fixed-timing]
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

from lutgen import InputError  # noqa: E402
from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import (  # noqa: E402
    CONTROLLERS,
    Floor,
    load_robot,
    parse_patch,
    simulate_robot,
)

#: The planners walked: ``(controller, friction cone)``, and how they are named.
PLANNERS = (("policy", True), ("policy", False), ("holistic", True), ("holistic", False),
            ("fixed-timing", False))


def _name(ctrl: str, cone: bool) -> str:
    return ctrl if cone or ctrl == "fixed-timing" else f"{ctrl}, no cone"


def _walk(job: tuple[Any, ...]) -> dict[str, Any]:
    robot, table, ctrl, cone, seed, floor, seconds = job
    pol = Policy.open(table)
    r = simulate_robot(load_robot(robot), ctrl, params=pol.params,
                       policy=pol if ctrl == "policy" else None, seconds=seconds, seed=seed,
                       floor=floor, cone=cone)
    return {"ctrl": ctrl, "fell": r.fell, "t_fall": r.t_fall, "speed": r.mean_speed,
            "slip": r.slip(), "live": r.live_share, "x_end": float(r.log["com"][-1, 0])}


def _mus(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v)
    except ValueError:
        vals = ()
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise ValueError(f"--mu takes a comma list of frictions > 0, got {text!r}")
    return vals


def main() -> None:
    ap = robot_parser(__doc__)
    ap.add_argument("--mu", default="0.1,0.2,0.3,0.5", help="floor frictions (default "
                    "0.1,0.2,0.3,0.5)")
    ap.add_argument("--patch", default="1,3,0.1", metavar="X0,X1,MU",
                    help="a strip on the scene's floor (default 1,3,0.1; 'none' for none)")
    ap.add_argument("--seeds", type=int, default=3, help="starts per floor (default 3)")
    ap.add_argument("--seconds", type=float, default=20.0, help="each walk (default 20 s)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="which planners, a comma list (default all: the policy and the "
                    "holistic planner each with and without the friction cone, and fixed "
                    "timing)")
    args = ap.parse_args()
    try:
        mus = _mus(args.mu)
        floors = [(f"mu {mu:g}", Floor(mu)) for mu in mus]
        if args.patch != "none":
            p = parse_patch(args.patch)
            floors.append((f"strip {p.x0:g}-{p.x1:g} m, mu {p.mu:g}", Floor(None, (p,))))
    except (ValueError, InputError) as exc:
        ap.error(str(exc))
    args.controllers = args.controllers.split(",")
    if not args.controllers or not set(args.controllers) <= set(CONTROLLERS):
        ap.error(f"--controllers takes a comma list of {', '.join(CONTROLLERS)}")
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    if not (math.isfinite(args.seconds) and 1.0 <= args.seconds <= 600.0):
        ap.error("--seconds must be in [1, 600]")
    spec, _, _ = open_robot(args)
    print(describe())
    print(f"{spec.name}, table {args.table}, {args.seconds:g} s walks from {args.seeds} starts")
    planners = [pl for pl in PLANNERS if pl[0] in args.controllers]
    jobs = [(args.robot, args.table, c, cone, s, fl, args.seconds)
            for _, fl in floors for c, cone in planners for s in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as ex:
        res = list(ex.map(_walk, jobs))
    print(f"\n{'floor':26s} {'planner':18s} {'falls':>6s}  {'at [s]':18s} {'speed':>6s} "
          f"{'slip max':>9s} {'slip mean':>9s} {'live':>5s} {'x end':>6s}")
    k = 0
    for name, _ in floors:
        for c, cone in planners:
            mine = res[k:k + args.seeds]
            k += args.seeds
            falls = [r["t_fall"] for r in mine if r["fell"]]
            slips = [r["slip"] for r in mine if r["slip"] is not None]
            smax = max(s["max"] for s in slips) if slips else math.nan
            smean = float(np.mean([s["mean"] for s in slips])) if slips else math.nan
            at = ", ".join(f"{t:.1f}" for t in falls) or "-"
            live = np.mean([r["live"] for r in mine])
            print(f"{name:26s} {_name(c, cone):18s} {len(falls):>2d} / {args.seeds:<2d} "
                  f"{at:18s} {np.mean([r['speed'] for r in mine]):6.3f} {smax:9.3f} "
                  f"{smean:9.3f} {live:5.2f} {min(r['x_end'] for r in mine):6.2f}")


if __name__ == "__main__":
    main()
