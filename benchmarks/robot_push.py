"""The largest push each controller walks through on a robot (the Unitree G1
by default, ``--robot booster_t1 --table tables/t1.zarr`` the T1), by
direction and by when in the step it comes (bisection on the impulse).

Real MuJoCo physics on the Menagerie model (MENAGERIE_ROOT for a local
copy), the same whole-body layer for each planner (lutserve/sim/robot/); the
policy reads tables/g1.zarr (``lutgen generate tables/g1.toml --out
tables/g1.zarr``). 0.1 s pushes on the pelvis in the first left-stance step
after 3 s of walking, at 20%, 50% and 80% of it; survived = standing 3 s
after the push. The bisection stops at 1 N s.

The walk is chaotic: one seed's answer in a cell can jump by 20 N s with
the start's joint angles (``--seed`` of ``lutserve robot``: within 0.01
rad of the posture), so each cell is bisected from ``--seeds`` starts and
the ratios are of means over onsets and seeds.

    .venv/bin/python benchmarks/robot_push.py [--seeds 3] [--push-model 0.1] \
        [--figure docs/figures/robot/push_polar.png]

Prints the impulse [N s] per controller, direction, onset and seed, then
per direction the goal ratios of issue 27 (policy / fixed-timing, policy /
holistic) and the live optimiser's own (holistic / fixed-timing). With
``--push-model D`` the policy and the holistic plan are also walked told of
the push (``policy+push``, ``holistic+push``: lutserve robot --push-model),
with the ratios of issue 42 (told policy / fixed timing, told policy / told
holistic, told / untold policy).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import check_push_model, describe, push_model_argument, robot_parser  # noqa: E402

from lutserve import Policy  # noqa: E402
from lutserve.sim.robot import (  # noqa: E402
    CONTROLLERS,
    PUSH_DIRECTIONS,
    check_table,
    load_robot,
    push_survival,
)

PHASES = (0.2, 0.5, 0.8)


Job = tuple[str, str, str, str, float, int, float | None]

#: The ratios printed per direction: the untold planners' (issue 27), and
#: with ``--push-model`` the told ones' (issue 42).
RATIOS = (("policy", "fixed-timing"), ("policy", "holistic"), ("holistic", "fixed-timing"))
TOLD_RATIOS = (("policy+push", "fixed-timing"), ("policy+push", "holistic+push"),
               ("policy+push", "policy"))


def _one(job: Job) -> tuple[str, str, float, int, float, float]:
    robot, table, label, direction, phase, seed, push_model = job
    ctrl = label.removesuffix("+push")
    spec = load_robot(robot)
    pol = Policy.open(table)
    imp, onset = push_survival(spec, ctrl, params=pol.params,
                               policy=pol if ctrl == "policy" else None,
                               direction=PUSH_DIRECTIONS[direction], phase=phase, seed=seed,
                               push_model=push_model if label.endswith("+push") else None)
    return label, direction, phase, seed, imp, onset


def _labels(keys: Iterable[tuple[Any, ...]]) -> tuple[str, ...]:
    """The planners of a run's cells (keys led by the planner), in the order
    they are printed and drawn."""
    have = {k[0] for k in keys}
    return tuple(c for c in CONTROLLERS + ("policy+push", "holistic+push") if c in have)


def _seeds(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 20:
        raise argparse.ArgumentTypeError(f"must be an integer in [1, 20], got {text!r}")
    return n


def main() -> None:
    ap = robot_parser(__doc__)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=_seeds, default=3,
                    help="starts per cell (default 3): seeds K..K+N-1, K the --first-seed")
    ap.add_argument("--first-seed", type=int, default=0, metavar="K",
                    help="the first start's seed (default 0)")
    ap.add_argument("--figure", default=None, help="write the polar plot here (needs matplotlib)")
    ap.add_argument("--json", default=None, help="write the impulses here")
    ap.add_argument("--replot", default=None, metavar="JSON",
                    help="only redraw --figure from a --json of an earlier run")
    push_model_argument(ap)
    args = ap.parse_args()
    check_push_model(ap, args)
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    if args.first_seed < 0:
        ap.error("--first-seed must be >= 0")
    if args.replot:
        rows = json.loads(Path(args.replot).read_text())["impulse_Ns"]
        res = {(r["controller"], r["direction"], r["phase"], r.get("seed", 0)): r["impulse"]
               for r in rows}
        _report(res)
        if args.figure:
            robot = json.loads(Path(args.replot).read_text()).get("robot", args.robot)
            _polar(_means(res), args.figure, Path(robot).stem)
        return
    spec = load_robot(args.robot)
    check_table(spec, Policy.open(args.table).params)
    print(describe())
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    labels = CONTROLLERS + (() if args.push_model is None else ("policy+push", "holistic+push"))
    jobs = [(args.robot, args.table, c, d, p, s, args.push_model)
            for c in labels for d in PUSH_DIRECTIONS for p in PHASES for s in seeds]
    res: dict[tuple[str, str, float, int], float] = {}
    with ProcessPoolExecutor(args.workers) as ex:
        for n, (c, d, p, s, imp, onset) in enumerate(ex.map(_one, jobs), 1):
            res[c, d, p, s] = imp
            print(f"[{n}/{len(jobs)}] {c:13s} {d:16s} at {p:.0%} of the step, seed {s} "
                  f"(t = {onset:.3f} s): {imp:5.1f} N s", flush=True)
    _report(res)
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": describe(), "robot": spec.name,
                                               "push_model": args.push_model,
                                               "impulse_Ns": [
            {"controller": c, "direction": d, "phase": p, "seed": s, "impulse": v}
            for (c, d, p, s), v in res.items()]}, indent=1) + "\n")
    if args.figure:
        _polar(_means(res), args.figure, spec.name)
        print(f"figure: {args.figure}")


def _report(res: dict[tuple[str, str, float, int], float]) -> None:
    """Print each cell's mean over the seeds, the goal ratios with a 90%
    bootstrap interval over the seeds, and every seed's cells."""
    seeds = sorted({k[3] for k in res})
    labels = _labels(res)
    pairs = RATIOS + (TOLD_RATIOS if "policy+push" in labels else ())
    mean = _means(res)
    print(f"\nlargest impulse survived [N s], 0.1 s push; onsets 20% / 50% / 80% of the "
          f"step, each the mean over {len(seeds)} seed(s)")
    print(f"{'direction':16s} " + " ".join(f"{c:>18s}" for c in labels))
    for d in PUSH_DIRECTIONS:
        cells = [" / ".join(f"{mean[c, d, p]:4.1f}" for p in PHASES) for c in labels]
        print(f"{d:16s} " + " ".join(f"{x:>18s}" for x in cells))
    print("\nratios of the means over the three onsets and the seeds")
    names = [f"{a.replace('fixed-timing', 'fixed')}/{b.replace('fixed-timing', 'fixed')}"
             for a, b in pairs]
    print(f"{'direction':16s} " + " ".join(f"{x:>26s}" for x in names))
    rng = np.random.default_rng(0)
    for d in PUSH_DIRECTIONS:
        # each start's mean over the three onsets, per controller
        by_seed = {c: np.array([np.mean([res[c, d, p, s] for p in PHASES]) for s in seeds])
                   for c in labels}
        ratios = [_ratio(by_seed[a], by_seed[b], rng) for a, b in pairs]
        print(f"{d:16s} " + " ".join(
            f"{f'{r:.2f} [{lo:.2f}, {hi:.2f}]':>26s}" for r, lo, hi in ratios))
    lead = "policy+push" if "policy+push" in labels else "policy"
    print(f"\nby cell, {'the told policy' if lead == 'policy+push' else 'policy'} / fixed "
          "timing (mean over the seeds)")
    print(f"{'direction':16s} " + " ".join(f"{f'at {p:.0%}':>8s}" for p in PHASES))
    for d in PUSH_DIRECTIONS:
        print(f"{d:16s} " + " ".join(
            f"{mean[lead, d, p] / mean['fixed-timing', d, p]:8.2f}"
            if mean["fixed-timing", d, p] else f"{'inf':>8s}" for p in PHASES))
    if len(seeds) > 1:
        print("\n[a, b]: 90% of the ratios when each controller's starts are redrawn "
              "(bootstrap, 2,000 draws)")
        print("\nby seed (onsets 20% / 50% / 80%)")
        for d in PUSH_DIRECTIONS:
            for c in labels:
                print(f"{d:16s} {c:13s} " + "   ".join(
                    " / ".join(f"{res[c, d, p, s]:4.1f}" for p in PHASES) for s in seeds))


def _ratio(num: np.ndarray, den: np.ndarray,
           rng: np.random.Generator) -> tuple[float, float, float]:
    """``mean(num) / mean(den)`` and the 5th and 95th percentiles of the same
    ratio over bootstrap draws of each side's starts (drawn independently:
    the same seed starts each controller's walk, but the walks part within
    a step)."""
    ratio = float(num.mean() / den.mean()) if den.mean() else math.inf
    if len(num) < 2:
        return ratio, ratio, ratio
    i = rng.integers(0, len(num), (2000, len(num)))
    j = rng.integers(0, len(den), (2000, len(den)))
    with np.errstate(divide="ignore"):
        draws = num[i].mean(axis=1) / den[j].mean(axis=1)
    lo, hi = np.percentile(draws, [5, 95])
    return ratio, float(lo), float(hi)


def _means(res: dict[tuple[str, str, float, int], float]) -> dict[tuple[str, str, float], float]:
    """Each cell's mean over its seeds."""
    cells: dict[tuple[str, str, float], list[float]] = {}
    for (c, d, p, _), v in res.items():
        cells.setdefault((c, d, p), []).append(v)
    return {k: float(np.mean(v)) for k, v in cells.items()}


def _polar(res: dict[tuple[str, str, float], float], path: str, robot: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PHASES), subplot_kw={"projection": "polar"},
                             figsize=(4.0 * len(PHASES), 4.6))
    names = list(PUSH_DIRECTIONS)
    # drawn from above, forward up, the stance (left) foot's side to the left
    ang = np.mod(np.radians([PUSH_DIRECTIONS[d] for d in names]), 2 * np.pi)
    order = np.argsort(ang)
    top = max(res.values()) * 1.1 or 1.0
    labels = _labels(res)
    for ax, p in zip(axes, PHASES, strict=True):
        ax.set_theta_zero_location("N")
        for c, style in zip(labels, ("-o", "--s", ":^", "-.D", "-.v"), strict=False):
            r = np.array([res[c, d, p] for d in names])[order]
            a = ang[order]
            ax.plot(np.append(a, a[0]), np.append(r, r[0]), style, label=c, ms=4)
        ax.set_xticks(ang)
        ax.set_xticklabels([n.replace("-", "-\n") for n in names], fontsize=7)
        ax.set_thetalim(0.0, 2 * np.pi)
        ax.set_ylim(0, top)
        ax.tick_params(axis="y", labelsize=7)
        ax.set_title(f"at {p:.0%} of a left stance", fontsize=9, pad=14)
    handles, shown = axes[0].get_legend_handles_labels()
    fig.legend(handles, shown, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"{robot}: largest 0.1 s push on the pelvis walked through [N s], "
                 "mean over seeds",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
