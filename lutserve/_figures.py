"""Figures of tables and simulations (matplotlib, the optional ``plot`` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lutgen.plotting import live_map as _live_map
from lutgen.plotting import nominal_slice, pyplot

from ._simulate import SimResult
from ._table import Table

__all__ = ["live_map", "simulation_figures", "recoverability_figure"]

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


def _push_span(ax, r: SimResult) -> None:  # type: ignore[no-untyped-def]
    if r.push is not None:
        ax.axvspan(r.push.onset, r.push.onset + r.push.duration, color="0.85", lw=0,
                   label="push")


def simulation_figures(results: list[SimResult], out_dir: str | Path) -> list[Path]:
    """The paper's push-recovery figures, controllers overlaid; returns the files."""
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    first = results[0]
    files = []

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
    fig.tight_layout()
    files.append(out / "com_and_footholds.png")
    fig.savefig(files[-1])
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), dpi=120, sharex=True)
    for ax, key, label in zip(axes, ("T_s0", "T_s1", "p"),
                              ("T_s0 [s]", "T_s1 [s]", "p [m]"), strict=True):
        _push_span(ax, first)
        for r in results:
            ax.step(r.ticks["t"], r.ticks[key], _STYLES.get(r.controller, "-"), where="post",
                    color=_COLOURS.get(r.controller), lw=1.1, label=r.controller)
        ax.set_ylabel(label)
    axes[0].set_title("Walking parameters re-planned every control tick")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    files.append(out / "walking_parameters.png")
    fig.savefig(files[-1])
    plt.close(fig)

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
    fig.tight_layout()
    files.append(out / "com_velocity.png")
    fig.savefig(files[-1])
    plt.close(fig)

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
    fig.tight_layout()
    files.append(out / "compute_time.png")
    fig.savefig(files[-1])
    plt.close(fig)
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
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return Path(out)
