"""Random pushes on a robot, the same pushes for every controller: how many
each walks through, with intervals.

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer for each planner (lutserve/sim/robot/).
Push i starts from seed i's joint angles, at a time drawn in [3 s, 3 s +
2 T_sd) (anywhere in a step), in a direction drawn in [0, 360) deg, for
0.1 s, with an impulse of the robot's mass times a velocity drawn in
``--dv`` [m/s] (so that a light and a heavy robot are pushed alike);
survived = standing 3 s after it ends. The draws come from ``--seed``.
``--floor-friction MU`` walks on a laid floor of friction ``MU`` (the plans
with its cone, docs/robot.md). ``--push-model D`` adds the policy and the
holistic plan told of the push while it acts (``lutserve robot
--push-model D``: a push lasting D s from when it is seen) on the same
pushes, as ``policy+push`` and ``holistic+push``.

    .venv/bin/python benchmarks/robot_random_push.py --robot booster_t1 \\
        --table tables/t1.zarr [--pushes 60]

Prints each controller's survivals with a 90% Wilson interval, and
policy / fixed timing and policy / holistic as ratios of survivals with a
90% bootstrap interval over the pushes (the same pushes redrawn for both).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import (  # noqa: E402
    check_push_model,
    describe,
    open_robot,
    push_model_argument,
    robot_parser,
)

from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import (  # noqa: E402
    CONTROLLERS,
    Floor,
    RobotPush,
    load_robot,
    simulate_robot,
)

Job = tuple[str, str, str, int, float, float, float, float, float | None, float | None]


def _one(job: Job) -> tuple[str, int, bool]:
    robot, table, label, seed, onset, duration, fx, fy, friction, push_model = job
    ctrl = label.removesuffix("+push")
    spec = load_robot(robot)
    pol = Policy.open(table)
    r = simulate_robot(spec, ctrl, params=pol.params, policy=pol if ctrl == "policy" else None,
                       seconds=onset + duration + 3.0,
                       pushes=(RobotPush(onset, duration, fx, fy),), seed=seed,
                       floor=None if friction is None else Floor(friction),
                       push_model=push_model if label.endswith("+push") else None)
    return label, seed, not r.fell


def _wilson(k: int, n: int, z: float = 1.645) -> tuple[float, float]:
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return c - h, c + h


def _dv(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"takes LO,HI [m/s], got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi <= 5):
        raise argparse.ArgumentTypeError(f"needs 0 < LO <= HI <= 5 m/s, got {text!r}")
    return lo, hi


def push_arguments(ap: argparse.ArgumentParser, pushes_help: str) -> None:
    """``--pushes``, ``--dv``, ``--workers`` and ``--json``: the random-push
    benchmarks' options (checked by :func:`check_push_arguments`)."""
    ap.add_argument("--pushes", type=int, default=60, help=pushes_help)
    ap.add_argument("--dv", type=_dv, default=(0.2, 0.8), metavar="LO,HI",
                    help="the push's velocity change of the whole robot [m/s] (default "
                    "0.2,0.8)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None, help="write every push and outcome here")


def draw_pushes(args: argparse.Namespace, T_sd: float, mass: float
                ) -> list[tuple[int, float, float, float, float, float]]:
    """The random pushes of ``--pushes``, ``--dv`` and ``--seed``: push i as
    ``(i, onset [s], fx, fy [N], impulse [N s], direction [deg])``, 0.1 s
    long, 3 s into the walk plus a time drawn over two steps of ``T_sd``."""
    rng = np.random.default_rng(args.seed)
    pushes = []
    for i in range(args.pushes):
        onset = 3.0 + float(rng.uniform(0.0, 2.0 * T_sd))
        ang = float(rng.uniform(0.0, 2.0 * math.pi))
        impulse = mass * float(rng.uniform(*args.dv))
        F = impulse / 0.1
        pushes.append((i, onset, F * math.cos(ang), F * math.sin(ang), impulse,
                       math.degrees(ang)))
    return pushes


def check_push_arguments(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    for name in ("pushes", "workers"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be at least 1")


def main() -> None:
    ap = robot_parser(__doc__)
    push_arguments(ap, "how many (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="seeds the draws (default 0)")
    ap.add_argument("--floor-friction", type=float, default=None, metavar="MU",
                    help="lay a floor of this friction (the policy and the holistic plan "
                    "keep its friction cone; default: the scene's own floor)")
    push_model_argument(ap)
    args = ap.parse_args()
    check_push_arguments(ap, args)
    if args.floor_friction is not None and not 0 < args.floor_friction < math.inf:
        ap.error(f"--floor-friction must be > 0 and finite, got {args.floor_friction}")
    check_push_model(ap, args)
    labels = CONTROLLERS + (() if args.push_model is None else ("policy+push", "holistic+push"))
    spec, pol, mass = open_robot(args)
    print(describe())
    pushes = draw_pushes(args, pol.params.T_sd, mass)
    floor = ("" if args.floor_friction is None
             else f", on a floor of friction {args.floor_friction:g}")
    print(f"{spec.name} ({mass:.1f} kg): {args.pushes} pushes of 0.1 s, "
          f"{mass * args.dv[0]:.1f}-{mass * args.dv[1]:.1f} N s, draws seeded {args.seed}{floor}")
    jobs: list[Job] = [(args.robot, args.table, c, i, on, 0.1, fx, fy, args.floor_friction,
                        args.push_model)
                       for c in labels for (i, on, fx, fy, _, _) in pushes]
    ok: dict[tuple[str, int], bool] = {}
    with ProcessPoolExecutor(args.workers) as ex:
        for n, (c, i, survived) in enumerate(ex.map(_one, jobs), 1):
            ok[c, i] = survived
            if n % 20 == 0 or n == len(jobs):
                print(f"[{n}/{len(jobs)}]", flush=True)
    n = args.pushes
    won = {c: np.array([ok[c, i] for i in range(n)]) for c in labels}
    print(f"\n{'controller':13s} {'survived':>9s} {'90% interval':>16s}")
    for c in labels:
        k = int(won[c].sum())
        lo, hi = _wilson(k, n)
        print(f"{c:13s} {k:>4d} / {n:<3d} [{lo:.2f}, {hi:.2f}]")
    boot = np.random.default_rng(1)
    draws = boot.integers(0, n, size=(2000, n))
    pairs = [("policy", "fixed-timing"), ("policy", "holistic"), ("holistic", "fixed-timing")]
    if args.push_model is not None:
        pairs += [("policy+push", "fixed-timing"), ("policy+push", "holistic+push"),
                  ("holistic+push", "fixed-timing"), ("policy+push", "policy")]
    for a, b in pairs:
        ka, kb = won[a].sum(), won[b].sum()
        if kb == 0:
            print(f"{a} / {b}: {b} survived none")
            continue
        ratios = won[a][draws].sum(axis=1) / np.maximum(won[b][draws].sum(axis=1), 1)
        q = np.quantile(ratios, [0.05, 0.95])
        only_a = int((won[a] & ~won[b]).sum())
        only_b = int((won[b] & ~won[a]).sum())
        print(f"{a} / {b}: {ka / kb:.2f} [{q[0]:.2f}, {q[1]:.2f}]  "
              f"(only {a}: {only_a}, only {b}: {only_b})")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "machine": describe(), "robot": spec.name, "mass_kg": mass,
            "push_model": args.push_model,
            "pushes": [{"seed": i, "onset": on, "fx": fx, "fy": fy, "impulse": imp,
                        "direction_deg": deg, **{c: ok[c, i] for c in labels}}
                       for (i, on, fx, fy, imp, deg) in pushes]}, indent=1) + "\n")


if __name__ == "__main__":
    main()
