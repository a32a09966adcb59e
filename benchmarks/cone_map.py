"""Where the friction cone binds: maps over the (x, xdot) plane of the
friction a plan needs (issue 41).

For each state of a grid, two numbers, each a friction coefficient:

- ``mu_free``: the reach of the holistic plan without a cone, ``max |c - p|
  / z_c`` over both steps (lutgen.plan_cone_excess_batch). On a floor of
  friction ``mu >= mu_free`` the cone changes nothing; below it the plan
  changes (it binds).
- ``mu_any``: the least friction at which some plan stays inside (the
  least-violating plan's radius: its cone excess plus the radius of a cone
  of friction 1e-6, over ``z_c``). Below it no plan can keep the CoM inside
  and the state is sliding, whatever the timing.

Drawn for the paper's robot (``LipParams()``, sagittal) and the G1's
sagittal plane (tables/g1.toml's parameters), with the contours of ice
(0.1) to a wet floor (0.5); a dry floor (0.8) binds nowhere on these grids.
Prints the share of the grid above each.

    python benchmarks/cone_map.py [--num 161] [--out docs/figures/cone_map.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import describe  # noqa: E402

from lutgen import LipParams, plan_cone_excess_batch, solve_holistic_batch  # noqa: E402

#: The robots: a name, their LIP and the grid's extent (x [m], xdot [m/s]).
ROBOTS = (
    ("the paper's robot (z_c = 1 m)", LipParams(), (-0.5, 0.5), (-2.0, 2.0)),
    ("the G1, sagittal (z_c = 0.65 m)",
     LipParams(z_c=0.65, T_sd=0.4, v_d=0.3, T_min=0.3, T_max=0.8, L_max=0.3),
     (-0.3, 0.3), (-1.2, 1.5)),
)
LEVELS = (0.1, 0.2, 0.3, 0.5)
_TINY = 1e-6


def friction_maps(P: LipParams, xs: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(mu_free, mu_any)`` on the grid ``xs x vs`` (arrays of shape
    ``(len(vs), len(xs))``)."""
    X, V = np.meshgrid(xs, vs)
    st = np.column_stack([X.ravel(), V.ravel()])
    free = solve_holistic_batch(st, P)
    reach = plan_cone_excess_batch(st, free.T_s0, free.T_s1, free.p, P, mu=1e-300)
    tight = solve_holistic_batch(st, P.replace(mu=_TINY))
    mu_any = (tight.cone_excess + _TINY * P.z_c) / P.z_c
    return (reach / P.z_c).reshape(X.shape), mu_any.reshape(X.shape)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--num", type=int, default=161, help="grid points per axis (default 161)")
    ap.add_argument("--out", default="docs/figures/cone_map.png", help="the figure (PNG)")
    args = ap.parse_args()
    if not 11 <= args.num <= 1001:
        ap.error("--num must be in [11, 1001]")
    if not args.out.endswith(".png"):
        ap.error(f"--out writes a PNG: give OUT.png, got {args.out!r}")
    out = Path(args.out)
    if not out.absolute().parent.is_dir():
        ap.error(f"--out {args.out}: no such folder {out.absolute().parent}; create it first")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    print(describe())
    fig, axes = plt.subplots(len(ROBOTS), 2, figsize=(10, 4.2 * len(ROBOTS)),
                             constrained_layout=True)
    for row, (name, P, xr, vr) in zip(axes, ROBOTS, strict=True):
        xs, vs = np.linspace(*xr, args.num), np.linspace(*vr, args.num)
        maps = friction_maps(P, xs, vs)
        print(f"\n{name}, {args.num} x {args.num} states over x {xr} m, xdot {vr} m/s:")
        for what, mu in zip(("the plan without a cone binds", "no plan stays inside"), maps,
                            strict=True):
            shares = ", ".join(f"{100 * np.mean(mu > lv):.0f}% at mu = {lv:g}" for lv in LEVELS)
            print(f"  {what}: {shares}")
        for ax, mu, title in zip(row, maps, ("mu_free: the cone binds below it",
                                             "mu_any: no plan inside below it"), strict=True):
            im = ax.pcolormesh(xs, vs, np.minimum(mu, 0.8), cmap="viridis", vmin=0.0,
                               vmax=0.8, shading="auto")
            cs = ax.contour(xs, vs, mu, levels=LEVELS, colors="white", linewidths=1.0)
            ax.clabel(cs, fmt="mu=%g", fontsize=8)
            ax.plot(xs, -xs / P.T_c, "r--", lw=0.8, label="critical line x = -T_c xdot")
            ax.set_xlim(*xr)
            ax.set_ylim(*vr)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("xdot [m/s]")
            ax.set_title(f"{name}\n{title}", fontsize=10)
            ax.legend(loc="lower right", fontsize=7)
        fig.colorbar(im, ax=row, label="friction coefficient (0.8 and above: a dry floor)")
    fig.savefig(out, dpi=110)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
