"""Figures of tables and simulations (matplotlib, the optional ``plot`` extra)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lutgen.plotting import live_map as _live_map
from lutgen.plotting import nominal_slice, pyplot

from ..policy._table import Table
from ._simulate import SimResult
from ._simulate3d import SimResult3D
from .robot import RobotRun

__all__ = ["live_map", "recoverability_figure", "recoverability_figure_3d", "robot_figure",
           "simulation_figures", "simulation_figures_3d", "steer_figure"]

_COLOURS = {"policy": "#2ca02c", "holistic": "#d62728", "sequential": "#1f77b4"}
_STYLES = {"policy": "-", "holistic": "-", "sequential": "--"}


def live_map(table: Table, out: str | Path) -> list[Path]:
    """Where the policy goes live over (x, xdot), from the table's flags (an
    N-D table on its slice through the nominal gait); a 3-D table's lateral
    plane too, into ``<out>_lateral.png``. Returns the files."""
    flags = {"flag": table.flag}
    if table.face_flag is not None:
        flags["face_flag"] = table.face_flag
    grid = dict(zip(table.axis_names, table.axes, strict=True))
    files = [Path(out)]
    if table.is_3d:
        files.append(Path(out).with_name(Path(out).stem + "_lateral.png"))
    for plane, f in zip((("x", "xdot"), ("y", "ydot")), files, strict=False):
        arrays, P, where = nominal_slice(grid, flags, table.params, plane)
        _live_map(arrays[plane[0]], arrays[plane[1]], arrays["flag"], P, f, where, plane)
    return files


def _begin(out_dir: str | Path) -> tuple[Any, Path]:
    """pyplot, and the figures' folder, made."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return pyplot(), out


def _save(plt, fig, path: Path) -> Path:  # type: ignore[no-untyped-def]
    """Lay out, write and close a figure; returns its path."""
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _compute_time_figure(plt, results: list[SimResult] | list[SimResult3D],  # type: ignore[no-untyped-def]
                         out: Path) -> Path:
    """The compute time of every plan of each controller, against time."""
    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=120)
    for r in results:
        us = r.ticks["compute_us"]
        ax.semilogy(r.ticks["t"], np.maximum(us, 0.1), ".", ms=2,
                    color=_COLOURS.get(r.controller),
                    label=f"{r.controller}: mean {us.mean():.1f} us")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("compute time per plan [us]")
    ax.set_title("Computation time per control cycle")
    ax.legend(fontsize=7)
    return _save(plt, fig, out / "compute_time.png")


def _parameters_figure(plt, results: list[SimResult] | list[SimResult3D],  # type: ignore[no-untyped-def]
                       fields: tuple[tuple[str, str], ...], out: Path) -> Path:
    """Each plan field (name, unit) against time, one panel each."""
    fig, axes = plt.subplots(len(fields), 1, figsize=(8, 2.1 * len(fields) + 0.2), dpi=120,
                             sharex=True)
    for ax, (key, unit) in zip(axes, fields, strict=True):
        _push_span(ax, results[0])
        for r in results:
            ax.step(r.ticks["t"], r.ticks[key], _STYLES.get(r.controller, "-"), where="post",
                    color=_COLOURS.get(r.controller), lw=1.1, label=r.controller)
        ax.set_ylabel(f"{key} [{unit}]")
    axes[0].set_title("Walking parameters re-planned every control tick")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    return _save(plt, fig, out / "walking_parameters.png")


def _push_span(ax, r: SimResult | SimResult3D) -> None:  # type: ignore[no-untyped-def]
    if r.push is not None:
        ax.axvspan(r.push.onset, r.push.onset + r.push.duration, color="0.85", lw=0,
                   label="push")


def simulation_figures(results: list[SimResult], out_dir: str | Path) -> list[Path]:
    """The paper's push-recovery figures, controllers overlaid; returns the files."""
    plt, out = _begin(out_dir)
    first = results[0]
    files: list[Path] = []

    fig, ax = plt.subplots(figsize=(8, 3.8), dpi=120)
    _push_span(ax, first)
    for r in results:
        c = _COLOURS.get(r.controller, None)
        ax.plot(r.t, r.com, _STYLES.get(r.controller, "-"), color=c, lw=1.2,
                label=f"CoM ({r.controller})")
        ax.plot([s["t"] for s in r.steps], [s["foot"] for s in r.steps], "o", color=c, ms=4,
                mfc="none", label=f"footholds ({r.controller})")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("CoM and foothold positions")
    ax.legend(fontsize=7, loc="upper left")
    files.append(_save(plt, fig, out / "com_and_footholds.png"))

    files.append(_parameters_figure(plt, results, (("T_s0", "s"), ("T_s1", "s"), ("p", "m")),
                                    out))

    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=120)
    _push_span(ax, first)
    for r in results:
        ax.plot(r.t, r.com_v, _STYLES.get(r.controller, "-"), color=_COLOURS.get(r.controller),
                lw=1.1, label=r.controller)
    ax.step(first.ticks["t"], first.ticks["v_d"], "k:", where="post", lw=0.8,
            label="v_d (command)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("CoM velocity [m/s]")
    ax.set_title("CoM velocity")
    ax.legend(fontsize=7)
    files.append(_save(plt, fig, out / "com_velocity.png"))

    files.append(_compute_time_figure(plt, results, out))
    return files


def recoverability_figure(phases: np.ndarray, table: dict[str, dict[str, np.ndarray]],
                          duration: float, out: str | Path) -> Path:
    """Largest survivable push against onset phase, per controller and direction."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4), dpi=120)
    for ctl, by_dir in table.items():
        c = _COLOURS.get(ctl)
        ax.plot(phases, by_dir["forward"], "-o", color=c, ms=3, label=f"{ctl}, forward")
        ax.plot(phases, -by_dir["backward"], "--s", color=c, ms=3, label=f"{ctl}, backward")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("push onset, fraction of the nominal step")
    ax.set_ylabel("largest survivable push [m/s^2]\n(backward negative)")
    ax.set_title(f"Recoverability: pushes of {duration:g} s")
    ax.legend(fontsize=7, ncol=3)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    return _save(plt, fig, Path(out))


def simulation_figures_3d(results: list[SimResult3D], out_dir: str | Path) -> list[Path]:
    """Figures of 3-D walks, controllers overlaid: the footsteps seen from
    above, both planes' CoM and footholds against time, the re-planned
    walking parameters, the CoM velocity and the compute time."""
    plt, out = _begin(out_dir)
    first = results[0]
    files: list[Path] = []

    fig, ax = plt.subplots(figsize=(10.5, 3.8), dpi=120)
    ax.plot([first.foot[0, 0]], [first.foot[0, 1]], "ks", ms=5, mfc="none",
            label="first stance (right) foot")
    for r in results:
        c = _COLOURS.get(r.controller)
        ax.plot(r.com[:, 0], r.com[:, 1], _STYLES.get(r.controller, "-"), color=c, lw=1.1,
                label=f"CoM ({r.controller})")
        for stance, marker in (("right", "s"), ("left", "o")):
            # a step that ended in a right stance put down the left foot
            feet = [(s["foot_x"], s["foot_y"]) for s in r.steps if s["stance"] != stance]
            if feet:
                fx, fy = zip(*feet, strict=True)
                ax.plot(fx, fy, marker, color=c, ms=5, mfc="none",
                        label=f"{stance} footholds ({r.controller})")
    if first.push is not None:
        i = int(np.searchsorted(first.t, first.push.onset))
        i = min(i, first.com.shape[0] - 1)
        scale = 0.05
        ax.annotate("", xy=(first.com[i, 0] + scale * first.push.ax,
                            first.com[i, 1] + scale * first.push.ay),
                    xytext=(first.com[i, 0], first.com[i, 1]),
                    arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
        ax.plot([], [], "k-", label="push (direction)")
    ax.set_xlabel("x (forward) [m]")
    ax.set_ylabel("y (left) [m]")
    ax.set_title("Footsteps seen from above")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    files.append(_save(plt, fig, out / "footsteps_top_view.png"))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), dpi=120, sharex=True)
    for d, (ax, name) in enumerate(zip(axes, ("sagittal x", "lateral y"), strict=True)):
        _push_span(ax, first)
        key = "foot_x" if d == 0 else "foot_y"
        for r in results:
            c = _COLOURS.get(r.controller)
            ax.plot(r.t, r.com[:, d], _STYLES.get(r.controller, "-"), color=c, lw=1.1,
                    label=f"CoM ({r.controller})")
            ax.plot([s["t"] for s in r.steps], [s[key] for s in r.steps], "o", color=c, ms=3,
                    mfc="none", label=f"footholds ({r.controller})")
        ax.set_ylabel(f"{name} [m]")
    axes[0].set_title("CoM and foothold positions, both planes")
    axes[0].legend(fontsize=6, loc="upper left")
    axes[-1].set_xlabel("time [s]")
    files.append(_save(plt, fig, out / "com_and_footholds.png"))

    files.append(_parameters_figure(plt, results, (("T_s0", "s"), ("T_s1", "s"), ("p_x", "m"),
                                                   ("p_y", "m")), out))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=120, sharex=True)
    for d, (ax, name) in enumerate(zip(axes, ("xdot", "ydot"), strict=True)):
        _push_span(ax, first)
        for r in results:
            ax.plot(r.t, r.com_v[:, d], _STYLES.get(r.controller, "-"),
                    color=_COLOURS.get(r.controller), lw=1.0, label=r.controller)
        ax.set_ylabel(f"{name} [m/s]")
    axes[0].axhline(first.params.v_d, color="k", ls=":", lw=0.8, label="v_d")
    axes[0].set_title("CoM velocity, both planes")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time [s]")
    files.append(_save(plt, fig, out / "com_velocity.png"))

    files.append(_compute_time_figure(plt, results, out))
    return files


def recoverability_figure_3d(phases: np.ndarray, table: dict[str, dict[str, np.ndarray]],
                             duration: float, out: str | Path) -> Path:
    """Largest survivable push against onset phase, per controller (colour)
    and direction (one panel each)."""
    plt = pyplot()
    directions = list(next(iter(table.values())))
    fig, axes = plt.subplots(1, len(directions), figsize=(3 * len(directions), 3.4), dpi=120,
                             sharey=True)
    for ax, direction in zip(np.atleast_1d(axes), directions, strict=True):
        for ctl, by_dir in table.items():
            ax.plot(phases, by_dir[direction], _STYLES.get(ctl, "-") + "o",
                    color=_COLOURS.get(ctl), ms=3, label=ctl)
        ax.set_title(direction, fontsize=9)
        ax.set_xlabel("onset, fraction of step")
    np.atleast_1d(axes)[0].set_ylabel("largest survivable push [m/s^2]")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(f"Recoverability in 3-D: pushes of {duration:g} s in a left-stance step "
                 "(outward: to the right, away from the stance foot)", fontsize=9)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    return _save(plt, fig, Path(out))


def _save_made(plt: Any, fig: Any, out: str | Path) -> Path:
    """:func:`_save` at 110 dpi, making the folder first (a robot walk's
    figure goes where the user asks)."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def robot_figure(run: RobotRun, out: str | Path, title: str = "") -> Path:
    """A robot walk (:func:`lutserve.sim.robot.simulate_robot`) in one PNG: the
    CoM path and the footholds from above, planned (the plan just before
    each touchdown) against landed; the CoM velocity; and the plan's
    remaining step time ``T_s0`` with the touchdowns."""
    plt = pyplot()
    L = run.log
    td, planned = L["touchdowns"], L["planned"]
    fig, axes = plt.subplots(3, 1, figsize=(11, 9), height_ratios=[1.3, 1, 1])
    ax = axes[0]
    ax.plot(L["com"][:, 0], L["com"][:, 1], color="k", lw=1, label="CoM")
    for side, colour in ((0.0, "#1f77b4"), (1.0, "#d62728")):
        sel = td[:, 1] == side
        name = "right" if side == 0 else "left"
        ax.plot(td[sel, 2], td[sel, 3], "s", color=colour, ms=7, mfc="none",
                label=f"{name} foot landed")
        ax.plot(planned[sel, 0], planned[sel, 1], "x", color=colour, ms=6,
                label=f"{name} foot planned")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    # beside the path, not over it: the footholds fill the whole box
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    outcome = f"fell at {run.t_fall:.2f} s" if run.fell else f"walked {run.seconds:.1f} s"
    ax.set_title(title or f"{outcome}: {run.steps} steps, {run.mean_speed:.2f} m/s")
    t = L["t"]
    axes[1].plot(t, L["com_vel"][:, 0], label="forward")
    axes[1].plot(t, L["com_vel"][:, 1], label="lateral")
    axes[1].set_ylabel("CoM velocity [m/s]")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, L["T_s0"], color="#2ca02c", label="planned T_s0 (remaining)")
    axes[2].plot(t, L["T_s1"], color="#9467bd", lw=0.8, label="planned T_s1")
    for x in td[:, 0]:
        axes[2].axvline(x, color="0.6", lw=0.6)
    axes[2].set_ylabel("step time [s]")
    axes[2].set_xlabel("t [s] (grey: touchdowns)")
    axes[2].legend(fontsize=8)
    return _save_made(plt, fig, out)


def steer_figure(run: RobotRun, out: str | Path, title: str = "") -> Path:
    """A steered walk (``commands=``) in one PNG: the CoM path and the
    landed feet from above, each foot drawn at its heading; and the
    commanded against the measured velocity in the heading frame and yaw
    rate, the measured ones averaged over two steps (which takes out the
    lateral sway)."""
    plt = pyplot()
    L = run.log
    td, t = L["touchdowns"], L["t"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 12), height_ratios=[2.2, 1, 1, 1])
    ax = axes[0]
    ax.plot(L["com"][:, 0], L["com"][:, 1], color="k", lw=1, label="CoM")
    yw, vh = run.heading_frame()
    heading = np.interp(td[:, 0], t, yw) if len(td) else np.zeros(0)
    for side, colour in ((0.0, "#1f77b4"), (1.0, "#d62728")):
        sel = td[:, 1] == side
        ax.quiver(td[sel, 2], td[sel, 3], np.cos(heading[sel]), np.sin(heading[sel]),
                  color=colour, angles="xy", scale=40, width=0.004,
                  label=f"{'right' if side == 0 else 'left'} foot landed (pelvis heading)")
    for c in run.commands:  # where each command began
        k = int(np.searchsorted(t, c.t))
        if k < len(t):
            ax.plot(*L["com"][k, :2], "o", color="#2ca02c", ms=5)
            ax.annotate(f"{c.t:g} s: {c.vx:g}, {c.vy:g} m/s, {c.wz:g} rad/s",
                        L["com"][k, :2], fontsize=7, xytext=(4, 4),
                        textcoords="offset points")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="best")
    outcome = f"fell at {run.t_fall:.2f} s" if run.fell else f"walked {run.seconds:.1f} s"
    ax.set_title(title or f"{run.controller}: {outcome}, {run.steps} steps (green: a command)")
    k = run.two_steps()
    kernel = np.ones(k) / k
    for i, (name, unit) in enumerate((("v_x", "m/s"), ("v_y", "m/s"))):
        a = axes[1 + i]
        a.plot(t, L["cmd"][:, i], color="#2ca02c", lw=2, label="command")
        a.plot(t, np.convolve(vh[:, i], kernel, mode="same"), color="k", lw=1,
               label="measured (mean over 2 steps)")
        a.set_ylabel(f"{name} [{unit}]")
        a.legend(fontsize=7, loc="best")
    rate = np.gradient(yw, t) if len(t) > 1 else np.zeros_like(t)
    axes[3].plot(t, L["cmd"][:, 2], color="#2ca02c", lw=2, label="command")
    axes[3].plot(t, np.convolve(rate, kernel, mode="same"), color="k", lw=1,
                 label="measured (mean over 2 steps)")
    axes[3].set_ylabel("w_z [rad/s]")
    axes[3].set_xlabel("t [s]")
    axes[3].legend(fontsize=7, loc="best")
    return _save_made(plt, fig, out)
