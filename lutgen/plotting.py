"""State-space maps of a table (matplotlib, the optional ``plot`` extra).

A public module: ``lutserve`` draws its figures with :func:`pyplot` and
:func:`live_map`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._errors import MissingDependencyError
from ._flags import Flag
from ._params import LipParams
from ._solve import solve_sequential_batch

__all__ = ["pyplot", "live_map", "table_maps"]


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend, or :class:`MissingDependencyError`."""
    try:
        import matplotlib
    except ImportError:
        raise MissingDependencyError(
            "figures need matplotlib: pip install 'steptiming-lut[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _critical_line(ax: Any, v: np.ndarray, Tc: float) -> None:
    vv = np.linspace(v[0], v[-1], 50)
    ax.plot(vv, -Tc * vv, "k--", lw=0.8, label="critical line x = -T_c xdot")
    ax.set_xlim(v[0], v[-1])


def _map(plt: Any, x: np.ndarray, v: np.ndarray, z: np.ndarray, Tc: float, title: str,
         label: str, out: Path, cmap: str = "viridis", **kw: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    m = ax.pcolormesh(v, x, z, shading="nearest", cmap=cmap, **kw)
    fig.colorbar(m, ax=ax, label=label)
    _critical_line(ax, v, Tc)
    ax.set_ylim(x[0], x[-1])
    ax.set_xlabel("CoM velocity xdot [m/s]")
    ax.set_ylabel("CoM position x [m]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def live_map(x: np.ndarray, v: np.ndarray, flag: np.ndarray, params: LipParams,
             out: str | Path) -> None:
    """Where the policy goes live, by reason, over (x, xdot)."""
    plt = pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    # one colour per reason, in the policy's order of precedence
    code = np.zeros(flag.shape)
    code[flag != 0] = 3
    code[(flag & Flag.FOOTHOLD_BOUND) != 0] = 2
    code[(flag & Flag.CRITICAL_LINE) != 0] = 1
    cmap = ListedColormap(["#f4f4f4", "#d62728", "#1f77b4", "#ff7f0e"])
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    ax.pcolormesh(v, x, code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="flat")
    _critical_line(ax, v, params.T_c)
    ax.set_ylim(x[0], x[-1])
    ax.set_xlabel("CoM velocity xdot [m/s]")
    ax.set_ylabel("CoM position x [m]")
    ax.set_title(f"Where the policy solves live ({100 * np.mean(flag != 0):.1f}% of cells)")
    handles = [Patch(color="#d62728", label="critical line"),
               Patch(color="#1f77b4", label="foothold bound"),
               Patch(color="#ff7f0e", label="flagged (interpolation regret)"),
               Patch(color="#f4f4f4", label="table")]
    line_handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=[*handles, *line_handles], loc="upper right", fontsize=8)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def table_maps(arrays: dict[str, np.ndarray], params: LipParams, out_dir: str | Path) -> list[Path]:
    """The paper's state-space figures from a table's arrays; returns the files.

    ``arrays`` holds ``x``, ``xdot``, ``T_s0``, ``T_s1``, ``p``, ``cost``, ``flag``.
    """
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x, v = arrays["x"], arrays["xdot"]
    Tc = params.T_c
    files = []
    for name, label, title in (
        ("T_s0", "T_s0 [s]", "Optimal remaining duration of the current step T_s0"),
        ("T_s1", "T_s1 [s]", "Optimal duration of the next step T_s1"),
        ("p", "p [m]", "Optimal next foothold p (relative to the CoM)"),
    ):
        f = out / f"map_{name}.png"
        _map(plt, x, v, arrays[name], Tc, title, label, f)
        files.append(f)
    X, V = np.meshgrid(x, v, indexing="ij")
    seq = solve_sequential_batch(np.column_stack([X.ravel(), V.ravel()]), params)
    seq_cost = seq.cost.reshape(X.shape)
    hol = arrays["cost"]
    from matplotlib.colors import LogNorm, SymLogNorm

    for name, z, title in (("cost_holistic", hol, "Holistic cost (the optimum)"),
                           ("cost_sequential", seq_cost, "Sequential cost")):
        f = out / f"map_{name}.png"
        _map(plt, x, v, np.maximum(z, 1e-6), Tc, title, "cost (log scale)", f,
             norm=LogNorm(vmin=1e-4, vmax=max(float(z.max()), 1e-3)))
        files.append(f)
    diff = seq_cost - hol
    f = out / "map_cost_difference.png"
    _map(plt, x, v, diff, Tc, "Sequential minus holistic cost "
         f"(differs on {100 * np.mean(diff > 1e-6 * (1 + hol)):.1f}% of states)",
         "cost difference", f, cmap="magma",
         norm=SymLogNorm(linthresh=1e-3, vmin=0, vmax=max(float(diff.max()), 1e-2)))
    files.append(f)
    f = out / "map_live.png"
    live_map(x, v, arrays["flag"], params, f)
    files.append(f)
    return files
