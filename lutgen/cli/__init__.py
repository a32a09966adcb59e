"""The ``lutgen`` command: solve a state, generate a policy table, inspect one.

Also the helpers that the ``lutserve`` command shares (:func:`run`,
:func:`positive_int`).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from .._errors import InputError
from ..solvers._params import LipParams
from ..solvers._solve import solve_holistic, solve_sequential
from ._args import finite as _finite
from ._args import positive as _positive
from ._args import positive_int, run

__all__ = ["build_parser", "main", "positive_int", "run"]

_DESCRIPTION = """\
Step timing and foot placement for dynamic walking (Linear Inverted Pendulum).

  lutgen solve X XDOT            optimal plan for one CoM state
  lutgen generate CONFIG --out T build a policy table (a zarr store)
  lutgen info TABLE              parameters, grid, status and provenance
  lutgen plot TABLE --out DIR    state-space maps of a table
  lutgen export TABLE --out DIR  a C99 library over a table (embedded controllers)

Run 'lutgen COMMAND --help' for the options of each command.
"""


def _cmd_solve(args: argparse.Namespace) -> int:
    params = LipParams()
    if args.config is not None:
        from ..table._config import load_config

        params = load_config(args.config).params
    if args.mu is not None:
        params = params.replace(mu=args.mu)
    if (args.y is None) != (args.ydot is None):
        raise InputError("give both --y and --ydot for a 3-D solve, or neither")
    if args.y is not None:
        return _solve_3d(args, params)
    if args.stance is not None:
        raise InputError("--stance needs --y and --ydot (a 3-D solve)")
    solver = solve_holistic if args.approach == "holistic" else solve_sequential
    plan = solver(args.x, args.xdot, params, t_elapsed=args.t_elapsed)
    if args.json:
        print(json.dumps({
            "approach": args.approach, "x": args.x, "xdot": args.xdot,
            "t_elapsed": args.t_elapsed, "T_s0": plan.T_s0, "T_s1": plan.T_s1, "p": plan.p,
            "cost": plan.cost, "x_end": list(plan.x_end), "x_next": list(plan.x_next),
            "mu": args.mu, "cone_excess": plan.cone_excess, "cone_reason": plan.cone_reason,
        }))
    else:
        print(f"{args.approach} plan for x = {args.x:g} m, xdot = {args.xdot:g} m/s"
              + ("" if args.t_elapsed is None else f", t_elapsed = {args.t_elapsed:g} s"))
        print(f"  T_s0 = {plan.T_s0:.4f} s   (remaining duration of the current step)")
        print(f"  T_s1 = {plan.T_s1:.4f} s   (duration of the next step)")
        print(f"  p    = {plan.p:+.4f} m   (next foothold relative to the CoM)")
        print(f"  cost = {plan.cost:.6g}")
        for label, (xe, ve) in (("current", plan.x_end), ("next", plan.x_next)):
            print(f"  end of {label + ' step:':14s} x = {xe:+.4f} m, xdot = {ve:+.4f} m/s")
        _print_cone(args, plan)
    return 0


def _print_cone(args: argparse.Namespace, plan: Any) -> None:
    if args.mu is None:
        return
    print(f"  friction cone mu = {args.mu:g}: "
          + ("inside" if plan.cone_excess == 0.0 else
             f"{plan.cone_excess:.4f} m outside ({plan.cone_reason})"))


def _solve_3d(args: argparse.Namespace, params: LipParams) -> int:
    from ..solvers._params import LipParams3D
    from ..solvers._solve3d import solve_holistic_3d, solve_sequential_3d

    P = LipParams3D.from_dict(params.to_dict())  # the lateral plane's defaults
    stance = args.stance or "right"
    solver = solve_holistic_3d if args.approach == "holistic" else solve_sequential_3d
    plan = solver(args.x, args.xdot, args.y, args.ydot, P, t_elapsed=args.t_elapsed,
                  stance=stance)
    if args.json:
        print(json.dumps({
            "approach": args.approach, "x": args.x, "xdot": args.xdot, "y": args.y,
            "ydot": args.ydot, "stance": stance, "t_elapsed": args.t_elapsed,
            "T_s0": plan.T_s0, "T_s1": plan.T_s1, "p_x": plan.p_x, "p_y": plan.p_y,
            "cost": plan.cost, "x_end": list(plan.x_end), "x_next": list(plan.x_next),
            "y_end": list(plan.y_end), "y_next": list(plan.y_next), "mu": args.mu,
            "cone_excess": plan.cone_excess, "cone_reason": plan.cone_reason}))
        return 0
    print(f"{args.approach} 3-D plan for x = {args.x:g} m, xdot = {args.xdot:g} m/s, "
          f"y = {args.y:g} m, ydot = {args.ydot:g} m/s, {stance} stance"
          + ("" if args.t_elapsed is None else f", t_elapsed = {args.t_elapsed:g} s"))
    print(f"  T_s0 = {plan.T_s0:.4f} s   (remaining duration of the current step)")
    print(f"  T_s1 = {plan.T_s1:.4f} s   (duration of the next step)")
    print(f"  p_x  = {plan.p_x:+.4f} m   (next foothold relative to the CoM, forward)")
    print(f"  p_y  = {plan.p_y:+.4f} m   (next foothold relative to the CoM, to the left)")
    print(f"  cost = {plan.cost:.6g}")
    _print_cone(args, plan)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lutgen", description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser(
        "solve", help="optimal plan for one CoM state",
        description="Solve the step-timing problem for one CoM state and print the plan. "
        "Parameters are the paper's unless --config names a table config.",
    )
    p.add_argument("x", type=_finite, help="CoM position relative to the stance foot [m]")
    p.add_argument("xdot", type=_finite, help="CoM velocity [m/s]")
    p.add_argument("--approach", choices=["holistic", "sequential"], default="holistic",
                   help="holistic (global optimum, default) or the paper's sequential approach")
    p.add_argument("--t-elapsed", type=_finite, default=None, metavar="SECONDS",
                   help="time already spent in the current step [s]; bounds T_s0 below by "
                   "max(T_min - t_elapsed, 0). Default: the paper's scan bound T_s0 >= 0")
    p.add_argument("--config", default=None, metavar="CONFIG.toml",
                   help="take the [params] of a table config instead of the paper's")
    p.add_argument("--y", type=_finite, default=None, metavar="Y",
                   help="lateral CoM position relative to the stance foot, positive to the "
                   "left [m]: solve the 3-D problem (both planes, one timing; the lateral "
                   "defaults of LipParams3D) with --ydot")
    p.add_argument("--ydot", type=_finite, default=None, metavar="YDOT",
                   help="lateral CoM velocity [m/s] (with --y)")
    p.add_argument("--stance", choices=["right", "left"], default=None,
                   help="the current stance foot of a 3-D solve (default right)")
    p.add_argument("--mu", type=_positive, default=None, metavar="MU",
                   help="the floor's friction: keep the CoM within MU * z_c of the stance "
                   "foot over both steps (the friction cone; ice is about 0.1). Default: no "
                   "cone")
    p.add_argument("--json", action="store_true", help="print the plan as one JSON object")
    p.set_defaults(func=_cmd_solve)

    from ._table import add_commands

    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return run(build_parser(), argv)
