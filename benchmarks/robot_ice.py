"""Walking on slippery floors: falls and foot slip on floors of low friction
and across a slippery strip, the same floors and starts for every
controller.

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer for each planner (lutserve/sim/robot/).
The floor's friction wins every contact (lutserve/sim/robot/_floor.py), and
the QP bounds its contact forces by 0.8 of the friction under the feet.
For each floor friction in ``--mu``, and for a strip (``--patch X0,X1,MU``)
laid across the scene's floor, each controller walks ``--seconds`` from
``--seeds`` starts, straight ahead at the table's speed. Prints the falls
(with when), the mean speed, and ``slip_m``: how far each stance foot's
sole point travelled from where it landed, the most over its stance (max
and mean over the stances; on a dry floor it is about 1.5 cm: the soft
contacts creep and the foot rolls).

    .venv/bin/python benchmarks/robot_ice.py --table tables/g1.zarr \\
        [--mu 0.1,0.2,0.3,0.5] [--patch 1,3,0.1] [--seeds 3] [--seconds 20]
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


def _walk(job: tuple[Any, ...]) -> dict[str, Any]:
    robot, table, ctrl, seed, floor, seconds = job
    pol = Policy.open(table)
    r = simulate_robot(load_robot(robot), ctrl, params=pol.params,
                       policy=pol if ctrl == "policy" else None, seconds=seconds, seed=seed,
                       floor=floor)
    return {"ctrl": ctrl, "fell": r.fell, "t_fall": r.t_fall, "speed": r.mean_speed,
            "slip": r.slip()}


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
    args = ap.parse_args()
    try:
        mus = _mus(args.mu)
        floors = [(f"mu {mu:g}", Floor(mu)) for mu in mus]
        if args.patch != "none":
            p = parse_patch(args.patch)
            floors.append((f"strip {p.x0:g}-{p.x1:g} m, mu {p.mu:g}", Floor(None, (p,))))
    except (ValueError, InputError) as exc:
        ap.error(str(exc))
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    if not (math.isfinite(args.seconds) and 1.0 <= args.seconds <= 600.0):
        ap.error("--seconds must be in [1, 600]")
    spec, _, _ = open_robot(args)
    print(describe())
    print(f"{spec.name}, table {args.table}, {args.seconds:g} s walks from {args.seeds} starts")
    jobs = [(args.robot, args.table, c, s, fl, args.seconds)
            for _, fl in floors for c in CONTROLLERS for s in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as ex:
        res = list(ex.map(_walk, jobs))
    print(f"\n{'floor':26s} {'controller':13s} {'falls':>6s}  {'at [s]':18s} {'speed':>6s} "
          f"{'slip max':>9s} {'slip mean':>9s}")
    k = 0
    for name, _ in floors:
        for c in CONTROLLERS:
            mine = res[k:k + args.seeds]
            k += args.seeds
            falls = [r["t_fall"] for r in mine if r["fell"]]
            slips = [r["slip"] for r in mine if r["slip"] is not None]
            smax = max(s["max"] for s in slips) if slips else math.nan
            smean = float(np.mean([s["mean"] for s in slips])) if slips else math.nan
            at = ", ".join(f"{t:.1f}" for t in falls) or "-"
            print(f"{name:26s} {c:13s} {len(falls):>2d} / {args.seeds:<2d} {at:18s} "
                  f"{np.mean([r['speed'] for r in mine]):6.3f} {smax:9.3f} {smean:9.3f}")


if __name__ == "__main__":
    main()
