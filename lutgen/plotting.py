"""State-space maps of a table (matplotlib, the optional ``plot`` extra).

A public module: ``lutserve`` draws its figures with :func:`pyplot` and
:func:`live_map`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._errors import MissingDependencyError
from .solvers._params import LipParams, LipParams3D
from .solvers._solve import solve_sequential_batch
from .solvers._solve3d import solve_sequential_3d_batch
from .table._axes import axis
from .table._flags import Flag

__all__ = ["nominal_slice", "nominal_state", "pyplot", "live_map", "table_maps"]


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


_LABELS = {"x": "CoM position x [m]", "xdot": "CoM velocity xdot [m/s]",
           "y": "lateral CoM position y [m]", "ydot": "lateral CoM velocity ydot [m/s]"}


def nominal_state(params: LipParams) -> dict[str, float]:
    """The periodic gait's state at the start of a (right-stance) step: the
    state axes' values a slice through the nominal gait is taken at."""
    out = {"x": -params.x_d[0], "xdot": params.x_d[1]}
    if isinstance(params, LipParams3D):
        out.update({"y": params.y_R[0], "ydot": -params.y_R[1]})
    return out


def nominal_slice(grid: dict[str, np.ndarray], arrays: dict[str, np.ndarray],
                  params: LipParams, plane: tuple[str, str] = ("x", "xdot")) -> tuple[
                      dict[str, np.ndarray], LipParams, str]:
    """The 2-D slice of an N-D table through the nominal gait, over ``plane``.

    ``grid`` maps each axis name to its coordinates, in array order;
    ``arrays`` holds point arrays (``T_s0``, ...) and ``flag`` (and, with a
    ``t_elapsed`` axis, ``face_flag``). ``plane`` is ``("x", "xdot")`` or,
    for a 3-D table, ``("y", "ydot")``. The other state axes are at the grid
    nodes nearest the start of a right-stance step of the periodic gait
    (:func:`nominal_state`); ``t_elapsed`` at its last node (``T_min``: no
    bound, where queries without one are answered, with the face's flags);
    ``v_d`` at the node nearest the params' ``v_d``. Returns the 2-D arrays
    (with the plane's coordinates under their names, and ``states``: the
    slice's CoM states, shape ``(n_u, n_v, 2 or 4)``), the params of the
    slice and a label saying where it is (empty for 2-D tables).
    """
    names = list(grid)
    if names == ["x", "xdot"]:
        X, V = np.meshgrid(grid["x"], grid["xdot"], indexing="ij")
        return ({"x": grid["x"], "xdot": grid["xdot"], **arrays,
                 "states": np.stack([X, V], axis=-1)}, params, "")
    if plane not in (("x", "xdot"), ("y", "ydot")) or plane[0] not in names:
        raise ValueError(f"plane must be ('x', 'xdot') or, on a 3-D table, ('y', 'ydot'); "
                         f"got {plane}")
    nominal = nominal_state(params)
    point_idx: list[Any] = []
    cell_idx: list[Any] = []
    label = []
    P = params
    fixed: dict[str, float] = {}
    for name in names:
        ax = grid[name]
        if name in plane:
            point_idx.append(slice(None))
            cell_idx.append(slice(None))
        elif axis(name).role == "phase":
            point_idx.append(ax.size - 1)
            label.append(f"{name} = {ax[-1]:g} {axis(name).units}")
        else:
            command = axis(name).role == "command"
            target = axis(name).absent(params) if command else nominal[name]
            k = int(np.argmin(np.abs(ax - target)))
            point_idx.append(k)
            cell_idx.append(min(k, ax.size - 2))
            if command:
                P = P.replace(**{name: float(ax[k])})
                label.append(f"{name} = {ax[k]:g} {axis(name).units}")
            else:
                fixed[name] = float(ax[k])
                label.append(f"{name} = {ax[k]:.3g}")
    out = {plane[0]: grid[plane[0]], plane[1]: grid[plane[1]]}
    for key, a in arrays.items():
        if key not in ("flag", "face_flag"):
            out[key] = a[tuple(point_idx)]
    # the slice t_elapsed = T_min is the face, with its own flags (the cells
    # of the face have no t_elapsed axis: cell_idx has none)
    has_phase = any(axis(n).role == "phase" for n in names)
    out["flag"] = arrays["face_flag" if has_phase else "flag"][tuple(cell_idx)]
    U, V = np.meshgrid(grid[plane[0]], grid[plane[1]], indexing="ij")
    cols = []
    for name in ("x", "xdot", "y", "ydot"):
        if name in plane:
            cols.append(U if name == plane[0] else V)
        elif name in grid:
            cols.append(np.full(U.shape, fixed[name]))
    out["states"] = np.stack(cols, axis=-1)
    return out, P, "slice " + ", ".join(label)


def _critical_line(ax: Any, v: np.ndarray, Tc: float, plane: tuple[str, str]) -> None:
    vv = np.linspace(v[0], v[-1], 50)
    ax.plot(vv, -Tc * vv, "k--", lw=0.8,
            label=f"critical line {plane[0]} = -T_c {plane[1]}")
    ax.set_xlim(v[0], v[-1])


def _map(plt: Any, x: np.ndarray, v: np.ndarray, z: np.ndarray, Tc: float, title: str,
         label: str, out: Path, cmap: str = "viridis", plane: tuple[str, str] = ("x", "xdot"),
         **kw: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    m = ax.pcolormesh(v, x, z, shading="nearest", cmap=cmap, **kw)
    fig.colorbar(m, ax=ax, label=label)
    _critical_line(ax, v, Tc, plane)
    ax.set_ylim(x[0], x[-1])
    ax.set_xlabel(_LABELS[plane[1]])
    ax.set_ylabel(_LABELS[plane[0]])
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def live_map(x: np.ndarray, v: np.ndarray, flag: np.ndarray, params: LipParams,
             out: str | Path, where: str = "", plane: tuple[str, str] = ("x", "xdot")) -> None:
    """Where the policy goes live, by reason, over a plane (``x`` against
    ``xdot``, or ``y`` against ``ydot``)."""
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
    _critical_line(ax, v, params.T_c, plane)
    ax.set_ylim(x[0], x[-1])
    ax.set_xlabel(_LABELS[plane[1]])
    ax.set_ylabel(_LABELS[plane[0]])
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
               where: str = "", plane: tuple[str, str] = ("x", "xdot"),
               prefix: str = "") -> list[Path]:
    """The paper's state-space figures from a table's arrays; returns the files.

    ``arrays`` is a :func:`nominal_slice` over ``plane`` (its label ``where``
    goes into the titles): the plane's coordinates, ``states``, the plan
    fields (``T_s0``, ``T_s1``, ``p``, or ``p_x``, ``p_y``), ``cost`` and
    ``flag``. Files are named ``{prefix}map_{name}.png``.
    """
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x, v = arrays[plane[0]], arrays[plane[1]]
    Tc = params.T_c
    files = []
    fields = [("T_s0", "T_s0 [s]", "Optimal remaining duration of the current step T_s0"),
              ("T_s1", "T_s1 [s]", "Optimal duration of the next step T_s1")]
    if "p_x" in arrays:
        fields += [("p_x", "p_x [m]", "Optimal next sagittal foothold p_x (relative to the CoM)"),
                   ("p_y", "p_y [m]", "Optimal next lateral foothold p_y (relative to the CoM)")]
    else:
        fields.append(("p", "p [m]", "Optimal next foothold p (relative to the CoM)"))
    for name, label, title in fields:
        f = out / f"{prefix}map_{name}.png"
        _map(plt, x, v, arrays[name], Tc, _titled(title, where), label, f, plane=plane)
        files.append(f)
    states = arrays["states"]
    flat = states.reshape(-1, states.shape[-1])
    if isinstance(params, LipParams3D):
        seq_flat = solve_sequential_3d_batch(flat, params).cost
    else:
        seq_flat = solve_sequential_batch(flat, params).cost
    seq_cost = seq_flat.reshape(states.shape[:-1])
    hol = arrays["cost"]
    from matplotlib.colors import LogNorm, SymLogNorm

    for name, z, title in (("cost_holistic", hol, "Holistic cost (the optimum)"),
                           ("cost_sequential", seq_cost, "Sequential cost")):
        f = out / f"{prefix}map_{name}.png"
        _map(plt, x, v, np.maximum(z, 1e-6), Tc, _titled(title, where), "cost (log scale)", f,
             norm=LogNorm(vmin=1e-4, vmax=max(float(z.max()), 1e-3)), plane=plane)
        files.append(f)
    diff = seq_cost - hol
    f = out / f"{prefix}map_cost_difference.png"
    _map(plt, x, v, diff, Tc, _titled("Sequential minus holistic cost "
         f"(differs on {100 * np.mean(diff > 1e-6 * (1 + hol)):.1f}% of states)", where),
         "cost difference", f, cmap="magma",
         norm=SymLogNorm(linthresh=1e-3, vmin=0, vmax=max(float(diff.max()), 1e-2)),
         plane=plane)
    files.append(f)
    f = out / f"{prefix}map_live.png"
    live_map(x, v, arrays["flag"], params, f, where, plane)
    files.append(f)
    return files


def _titled(title: str, where: str) -> str:
    return f"{title}\n{where}" if where else title
