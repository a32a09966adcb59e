"""State-space maps of a table (matplotlib, the optional ``plot`` extra).

A public module: ``lutserve`` draws its figures with :func:`pyplot` and
:func:`live_map`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import MissingDependencyError
from ._flags import Flag
from ._params import LipParams
from ._solve import solve_sequential_batch

__all__ = ["nominal_slice", "pyplot", "live_map", "table_maps"]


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


def nominal_slice(grid: dict[str, np.ndarray], arrays: dict[str, np.ndarray],
                  params: LipParams) -> tuple[dict[str, np.ndarray], LipParams, str]:
    """The ``(x, xdot)`` slice of an N-D table through the nominal gait.

    ``grid`` maps each axis name to its coordinates, in array order;
    ``arrays`` holds point arrays (``T_s0``, ...) and ``flag`` (and, with a
    ``t_elapsed`` axis, ``face_flag``). The slice is at ``t_elapsed`` =
    its last node (``T_min``: no bound, where queries without one are
    answered, with the face's flags) and at the ``v_d`` node nearest the
    params' ``v_d``. Returns the 2-D arrays (with ``x``, ``xdot``), the params
    of the slice and a label saying where it is (empty for 2-D tables).
    """
    names = list(grid)
    if names == ["x", "xdot"]:
        return {"x": grid["x"], "xdot": grid["xdot"], **arrays}, params, ""
    point_idx: list[Any] = [slice(None), slice(None)]
    cell_idx: list[Any] = [slice(None), slice(None)]
    label = []
    P = params
    for name in names[2:]:
        ax = grid[name]
        if name == "t_elapsed":
            point_idx.append(ax.size - 1)
            label.append(f"t_elapsed = {ax[-1]:g} s")
        else:
            k = int(np.argmin(np.abs(ax - params.v_d)))
            point_idx.append(k)
            cell_idx.append(min(k, ax.size - 2))
            P = dataclasses.replace(params, v_d=float(ax[k]))
            label.append(f"v_d = {ax[k]:g} m/s")
    out = {"x": grid["x"], "xdot": grid["xdot"]}
    for key, a in arrays.items():
        if key not in ("flag", "face_flag"):
            out[key] = a[tuple(point_idx)]
    # the slice t_elapsed = T_min is the face, with its own flags (the cells
    # of the face have no t_elapsed axis: cell_idx has none)
    out["flag"] = arrays["face_flag" if "t_elapsed" in names else "flag"][tuple(cell_idx)]
    return out, P, "slice " + ", ".join(label)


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
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def live_map(x: np.ndarray, v: np.ndarray, flag: np.ndarray, params: LipParams,
             out: str | Path, where: str = "") -> None:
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
    ax.set_title(f"Where the policy solves live ({100 * np.mean(flag != 0):.1f}% of cells)"
                 + (f"\n{where}" if where else ""), fontsize=10)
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


def table_maps(arrays: dict[str, np.ndarray], params: LipParams, out_dir: str | Path,
               where: str = "") -> list[Path]:
    """The paper's state-space figures from a table's arrays; returns the files.

    ``arrays`` holds ``x``, ``xdot``, ``T_s0``, ``T_s1``, ``p``, ``cost``, ``flag``
    on the ``(x, xdot)`` grid (an N-D table's :func:`nominal_slice`, whose
    label ``where`` goes into the titles).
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
        _map(plt, x, v, arrays[name], Tc, _titled(title, where), label, f)
        files.append(f)
    X, V = np.meshgrid(x, v, indexing="ij")
    seq = solve_sequential_batch(np.column_stack([X.ravel(), V.ravel()]), params)
    seq_cost = seq.cost.reshape(X.shape)
    hol = arrays["cost"]
    from matplotlib.colors import LogNorm, SymLogNorm

    for name, z, title in (("cost_holistic", hol, "Holistic cost (the optimum)"),
                           ("cost_sequential", seq_cost, "Sequential cost")):
        f = out / f"map_{name}.png"
        _map(plt, x, v, np.maximum(z, 1e-6), Tc, _titled(title, where), "cost (log scale)", f,
             norm=LogNorm(vmin=1e-4, vmax=max(float(z.max()), 1e-3)))
        files.append(f)
    diff = seq_cost - hol
    f = out / "map_cost_difference.png"
    _map(plt, x, v, diff, Tc, _titled("Sequential minus holistic cost "
         f"(differs on {100 * np.mean(diff > 1e-6 * (1 + hol)):.1f}% of states)", where),
         "cost difference", f, cmap="magma",
         norm=SymLogNorm(linthresh=1e-3, vmin=0, vmax=max(float(diff.max()), 1e-2)))
    files.append(f)
    f = out / "map_live.png"
    live_map(x, v, arrays["flag"], params, f, where)
    files.append(f)
    return files


def _titled(title: str, where: str) -> str:
    return f"{title}\n{where}" if where else title
