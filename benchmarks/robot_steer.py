"""Steered walking on a robot: the commands followed, random schedules, and
pushes while steered, the same for every controller.

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer and speed trim for each planner
(lutserve/sim/robot/). Three parts:

- ``tracking``: a fixed schedule (forward, sideways, backward, turning
  either way, stops), from ``--seeds`` starts. Over 3 s windows from 1.5 s
  after each change: the mean v_x, v_y in the heading frame and the mean
  yaw rate against the command (goal: within max(0.05, 10%)), and after a
  stop how long until the mean speed over two steps is below 0.05 m/s
  (goal: 2 s).
- ``random``: commands drawn from v_x in [-0.2, 0.5], v_y in [-0.2, 0.2],
  w_z in [-0.5, 0.5] m/s and rad/s, each held 2-5 s, for 60 s, from
  ``--seeds`` starts (schedule i from seed i): falls (goal: none).
- ``pushes``: ``--pushes`` random pushes during a turn (0.2 m/s, 0.4 rad/s)
  and as many during a sideways walk (0.15 m/s to the left): push i from
  seed i, 4-4.8 s in, any direction, 0.1 s, the robot's mass times a
  velocity in ``--dv``: survivals with 90% Wilson intervals, and policy /
  fixed timing and policy / holistic with 90% bootstrap intervals (goal:
  >= 1 and >= 0.9).

    .venv/bin/python benchmarks/robot_steer.py --table tables/g1-steer.zarr \\
        [--part tracking,random,pushes] [--seeds 5] [--pushes 60] [--accel A]

Also prints each controller's tick cost (mean, p99) over the tracking walks
(goal: <= 1 ms mean with commands), and with ``--figures DIR`` draws the
tracking walk of seed 0 (DIR/robot_steer_CONTROLLER.png).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import accel_argument, check_accel, describe, open_robot, robot_parser  # noqa: E402
from robot_random_push import _wilson, check_push_arguments, push_arguments  # noqa: E402

from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import (  # noqa: E402
    CONTROLLERS,
    RobotCommand,
    RobotPush,
    load_robot,
    simulate_robot,
)

#: The tracking schedule: (t, v_x, v_y, w_z).
TRACKING = ((0.0, 0.3, 0.0, 0.0), (5.0, 0.0, 0.15, 0.0), (9.5, -0.15, 0.0, 0.0),
            (14.0, 0.2, 0.0, 0.4), (18.5, 0.0, 0.0, 0.0), (22.0, 0.0, -0.15, -0.3),
            (26.5, 0.45, 0.0, 0.0), (31.0, 0.0, 0.0, 0.0))
TRACKING_SECONDS = 34.0
PARTS = ("tracking", "random", "pushes")


def random_schedule(seed: int, seconds: float = 60.0) -> tuple[RobotCommand, ...]:
    """Commands held 2-5 s each, drawn as the module docstring says."""
    rng = np.random.default_rng(seed)
    t, out = 0.0, []
    while t < seconds:
        out.append(RobotCommand(round(t, 3), float(rng.uniform(-0.2, 0.5)),
                                float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.5, 0.5))))
        t += float(rng.uniform(2.0, 5.0))
    return tuple(out)


def _walk(job: tuple[Any, ...]) -> dict[str, Any]:
    robot, table, ctrl, seed, cmds, seconds, pushes, figure, accel = job
    spec = load_robot(robot)
    pol = Policy.open(table)
    r = simulate_robot(spec, ctrl, params=pol.params, policy=pol if ctrl == "policy" else None,
                       seconds=seconds, seed=seed, commands=cmds, accel=accel,
                       pushes=tuple(RobotPush(*p) for p in pushes))
    if figure:
        from lutserve.sim._figures import steer_figure

        steer_figure(r, figure)
    trim = r.log["trim"]
    return {"ctrl": ctrl, "seed": seed, "fell": r.fell, "t_fall": r.t_fall,
            "tracking": r.tracking() if not pushes else None, "tick": r.tick_us,
            "live": r.live_share, "trim": (trim.min(axis=0).tolist(), trim.max(axis=0).tolist()),
            # what the robot is held to: the gait's speeds, the turn limit over a step
            "limit": (*r.speed_limit, r.turn_limit / pol.params.T_sd)}


def _ok(want: float, got: float | None) -> bool:
    return got is not None and abs(got - want) <= max(0.05, 0.1 * abs(want))


def _tracking(args: argparse.Namespace, ex: ProcessPoolExecutor) -> None:
    cmds = tuple(RobotCommand(*c) for c in TRACKING)
    jobs = [(args.robot, args.table, c, s, cmds, TRACKING_SECONDS, (),
             str(Path(args.figures) / f"robot_steer_{c}.png") if args.figures and s == 0
             else None, args.accel) for c in CONTROLLERS for s in range(args.seeds)]
    res = list(ex.map(_walk, jobs))
    print(f"\ntracking: {len(TRACKING)} commands, {args.seeds} starts each; per command the "
          "mean over the starts [min, max]; a * where a start misses the goal")
    head = f"{'command (vx, vy, wz)':24s}"
    for c in CONTROLLERS:
        head += f" | {c + ': vx, vy, wz':38s}"
    print(head)
    limit = res[0]["limit"]
    held = [tuple(min(max(v, -lim), lim) for v, lim in zip(cm[1:], limit, strict=True))
            for cm in TRACKING]
    if any(h != tuple(cm[1:]) for h, cm in zip(held, TRACKING, strict=True)):
        print(f"(held to |vx| <= {limit[0]:.3f}, |vy| <= {limit[1]:.3f} m/s, |wz| <= "
              f"{limit[2]:.3f} rad/s: a clamped command is judged against its clamp)")
    misses = {c: 0 for c in CONTROLLERS}
    for k, cm in enumerate(TRACKING):
        line = f"{cm[0]:5.1f} s {cm[1]:5.2f} {cm[2]:5.2f} {cm[3]:5.2f}  "
        for c in CONTROLLERS:
            rows = [r["tracking"][k] for r in res if r["ctrl"] == c and not r["fell"]]
            got = [(*row["v"], row["wz"]) for row in rows if row["v"] is not None]
            cell = ""
            if got:
                a = np.array(got)
                bad = any(not all(_ok(w, g) for w, g in zip(held[k], row, strict=True))
                          for row in got)
                misses[c] += int(bad)
                cell = " ".join(f"{m:+.3f}" for m in a.mean(axis=0)) + (" *" if bad else "")
            stops = [row.get("stop_s") for row in rows if "stop_s" in row]
            if stops:
                worst = None if None in stops else max(stops)
                cell += f" stop {'never' if worst is None else f'{worst:.1f} s'}"
            line += f" | {cell:38s}"
        print(line)
    falls = {c: sum(r["fell"] for r in res if r["ctrl"] == c) for c in CONTROLLERS}
    print("falls:", ", ".join(f"{c} {falls[c]}/{args.seeds}" for c in CONTROLLERS))
    print("commands missed (any start):", ", ".join(f"{c} {misses[c]}" for c in CONTROLLERS))
    for c in CONTROLLERS:
        ticks = [r["tick"] for r in res if r["ctrl"] == c]
        live = np.mean([r["live"] for r in res if r["ctrl"] == c])
        print(f"tick {c:13s} mean {np.mean([t['mean'] for t in ticks]):6.0f} us, p99 "
              f"{np.mean([t['p99'] for t in ticks]):6.0f} us; live share {live:.3f}")


def _random(args: argparse.Namespace, ex: ProcessPoolExecutor) -> None:
    jobs = [(args.robot, args.table, c, s, random_schedule(s), 60.0, (), None, args.accel)
            for c in CONTROLLERS for s in range(args.seeds)]
    res = list(ex.map(_walk, jobs))
    print(f"\nrandom schedules: 60 s each, {args.seeds} starts")
    for c in CONTROLLERS:
        mine = [r for r in res if r["ctrl"] == c]
        fell = [(r["seed"], r["t_fall"]) for r in mine if r["fell"]]
        lo = np.min([r["trim"][0] for r in mine], axis=0)
        hi = np.max([r["trim"][1] for r in mine], axis=0)
        print(f"{c:13s} falls {len(fell)}/{args.seeds}, speed trim v_x [{lo[0]:+.2f}, "
              f"{hi[0]:+.2f}], v_y [{lo[1]:+.2f}, {hi[1]:+.2f}] m/s"
              + (f"; falls (seed, t): {fell}" if fell else ""))


def _pushes(args: argparse.Namespace, ex: ProcessPoolExecutor, mass: float,
            T_sd: float) -> dict[str, Any]:
    rng = np.random.default_rng(args.push_seed)
    out: dict[str, Any] = {}
    for name, cmd in (("turn", (0.0, 0.2, 0.0, 0.4)), ("sideways", (0.0, 0.0, 0.15, 0.0))):
        cmds = (RobotCommand(*cmd),)
        pushes = []
        for _ in range(args.pushes):
            onset = 4.0 + float(rng.uniform(0.0, 2.0 * T_sd))
            ang = float(rng.uniform(0.0, 2.0 * math.pi))
            F = mass * float(rng.uniform(*args.dv)) / 0.1
            pushes.append((onset, 0.1, F * math.cos(ang), F * math.sin(ang)))
        jobs = [(args.robot, args.table, c, i, cmds, p[0] + 0.1 + 3.0, (p,), None, args.accel)
                for c in CONTROLLERS for i, p in enumerate(pushes)]
        res = list(ex.map(_walk, jobs))
        won = {c: np.array([not r["fell"] for r in res if r["ctrl"] == c]) for c in CONTROLLERS}
        n = args.pushes
        print(f"\npushes during a {name} walk {cmd[1:]}: {n} pushes of 0.1 s, "
              f"{mass * args.dv[0]:.1f}-{mass * args.dv[1]:.1f} N s")
        for c in CONTROLLERS:
            k = int(won[c].sum())
            lo, hi = _wilson(k, n)
            print(f"{c:13s} {k:>4d} / {n:<3d} [{lo:.2f}, {hi:.2f}]")
        draws = np.random.default_rng(1).integers(0, n, size=(2000, n))
        for a, b in (("policy", "fixed-timing"), ("policy", "holistic")):
            kb = won[b].sum()
            if kb == 0:
                print(f"{a} / {b}: {b} survived none")
                continue
            ratios = won[a][draws].sum(axis=1) / np.maximum(won[b][draws].sum(axis=1), 1)
            q = np.quantile(ratios, [0.05, 0.95])
            print(f"{a} / {b}: {won[a].sum() / kb:.2f} [{q[0]:.2f}, {q[1]:.2f}]")
        out[name] = {"command": cmd, "pushes": pushes,
                     **{c: won[c].tolist() for c in CONTROLLERS}}
    return out


def _parts(text: str) -> tuple[str, ...]:
    parts = tuple(p for p in text.split(",") if p)
    bad = [p for p in parts if p not in PARTS]
    if bad or not parts:
        raise argparse.ArgumentTypeError(f"takes a comma list of {', '.join(PARTS)}, got "
                                         f"{text!r}")
    return parts


def main() -> None:
    ap = robot_parser(__doc__)
    ap.set_defaults(table="tables/g1-steer.zarr")
    ap.add_argument("--part", type=_parts, default=PARTS, metavar="P[,P...]",
                    help=f"which parts ({', '.join(PARTS)}; default all)")
    ap.add_argument("--seeds", type=int, default=5, help="starts per walk (default 5)")
    push_arguments(ap, "pushes per steered walk (default 60)")
    ap.add_argument("--push-seed", type=int, default=0, help="seeds the pushes (default 0)")
    ap.add_argument("--figures", default=None, metavar="DIR")
    accel_argument(ap, "every command")
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    check_accel(ap, args)
    check_push_arguments(ap, args)
    spec, pol, mass = open_robot(args)
    print(describe())
    print(f"{spec.name} ({mass:.1f} kg), table {args.table} (axes "
          f"{', '.join(pol.table.axis_names)})")
    with ProcessPoolExecutor(args.workers) as ex:
        if "tracking" in args.part:
            _tracking(args, ex)
        if "random" in args.part:
            _random(args, ex)
        if "pushes" in args.part:
            res = _pushes(args, ex, mass, pol.params.T_sd)
            if args.json:
                Path(args.json).write_text(json.dumps({"machine": describe(),
                                                       "robot": spec.name, **res},
                                                      indent=1) + "\n")


if __name__ == "__main__":
    main()
