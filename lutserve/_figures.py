"""Figures of a table (matplotlib, the optional ``plot`` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._table import Table

__all__ = ["live_map"]


def _plt():  # type: ignore[no-untyped-def]
    try:
        import matplotlib
    except ImportError:
        raise RuntimeError("figures need matplotlib: pip install 'steptiming-lut[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def live_map(table: Table, out: str | Path) -> None:
    """Where the policy goes live, by reason, over (x, xdot), with the
    critical line x = -T_c xdot drawn."""
    plt = _plt()
    x, v = table.axes
    flag = table.flag
    code = np.zeros(flag.shape)
    code[flag != 0] = 3  # flagged (regret)
    code[(flag & 2) != 0] = 2
    code[(flag & 1) != 0] = 1
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#f4f4f4", "#d62728", "#1f77b4", "#ff7f0e"])
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    ax.pcolormesh(v, x, code, cmap=cmap, vmin=-0.5, vmax=3.5, shading="flat")
    Tc = table.params.T_c
    vv = np.linspace(v[0], v[-1], 50)
    ax.plot(vv, -Tc * vv, "k--", lw=1, label="critical line x = -T_c xdot")
    ax.set_xlim(v[0], v[-1])
    ax.set_ylim(x[0], x[-1])
    ax.set_xlabel("CoM velocity xdot [m/s]")
    ax.set_ylabel("CoM position x [m]")
    share = 100 * np.mean(flag != 0)
    ax.set_title(f"Where the policy solves live ({share:.1f}% of cells)")
    from matplotlib.patches import Patch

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
