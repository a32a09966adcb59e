"""One unit of table work: the plans on a block of grid points and the
interpolation-safety flags of the cells whose lower corner is in the block.

Pure numerics: no I/O. Works for any number of axes: ``x``, ``xdot``, then
the optional ``t_elapsed`` and ``v_d`` (each node solved with its own).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._flags import REGRET_ABS, REGRET_REL, Flag
from ._schema import TableConfig
from ._solve import plan_cost_batch, solve_holistic_batch

__all__ = ["Tile", "chunk_grid", "compute_tile", "solve_nodes"]

# |p| within this of L_max counts as the bound being active [m].
_BOUND_TOL = 1e-9


@dataclass(frozen=True)
class Tile:
    """Results of one chunk.

    ``index`` is the chunk's block index; ``points`` the slices of the point
    arrays; ``cells`` the slices of the cell arrays (possibly empty).
    """

    index: tuple[int, ...]
    points: tuple[slice, ...]
    cells: tuple[slice, ...]
    T_s0: np.ndarray
    T_s1: np.ndarray
    p: np.ndarray
    cost: np.ndarray
    flag: np.ndarray
    centre_cost: np.ndarray


def chunk_grid(cfg: TableConfig) -> list[tuple[int, ...]]:
    """Block indices of all chunks, in row-major order."""
    return [tuple(int(i) for i in idx) for idx in np.ndindex(*cfg.chunk_counts)]


def _node_columns(cfg: TableConfig, mesh: dict[str, np.ndarray]) -> tuple[
        np.ndarray, np.ndarray | None, np.ndarray | None]:
    """States, t_elapsed and v_d of the nodes of a mesh (None: no such axis)."""
    states = np.column_stack([mesh["x"].ravel(), mesh["xdot"].ravel()])
    t_el = mesh["t_elapsed"].ravel() if "t_elapsed" in mesh else None
    v_d = mesh["v_d"].ravel() if "v_d" in mesh else None
    return states, t_el, v_d


def solve_nodes(cfg: TableConfig, mesh: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    """The holistic plan ``(T_s0, T_s1, p, cost)`` at every node of ``mesh``
    (one array of coordinates per axis, all of one shape), each node with
    its own ``t_elapsed`` and ``v_d`` where the grid has those axes."""
    states, t_el, v_d = _node_columns(cfg, mesh)
    sol = solve_holistic_batch(states, cfg.params, t_el, v_d=v_d)
    shape = mesh["x"].shape
    return tuple(a.reshape(shape) for a in (sol.T_s0, sol.T_s1, sol.p, sol.cost))


def _mesh(cfg: TableConfig, coords: list[np.ndarray]) -> dict[str, np.ndarray]:
    grids = np.meshgrid(*coords, indexing="ij")
    return dict(zip(cfg.axis_names, grids, strict=True))


def compute_tile(cfg: TableConfig, index: tuple[int, ...]) -> Tile:
    """Solve one chunk, with a one-point halo for the flags of its cells."""
    P = cfg.params
    pts = [a.points() for a in cfg.axes]
    n = [p.size for p in pts]
    lo = [i * c for i, c in zip(index, cfg.chunks, strict=True)]
    hi = [min(a + c, m) for a, c, m in zip(lo, cfg.chunks, n, strict=True)]
    # points with the halo; the halo values are recomputed here, bit-identical
    # to the neighbour's, so that each chunk is independent
    halo = [min(b + 1, m) for b, m in zip(hi, n, strict=True)]
    mesh = _mesh(cfg, [p[a:h] for p, a, h in zip(pts, lo, halo, strict=True)])
    T0, T1, pp, J = solve_nodes(cfg, mesh)

    # cells whose lower corner is in this chunk
    nc = [max(min(b, m - 1) - a, 0) for a, b, m in zip(lo, hi, n, strict=True)]
    flag = np.zeros(nc, dtype=np.uint8)
    centre_cost = np.zeros(flag.shape)
    if flag.size:
        # the 2^N corners of every cell, the first axis' offset varying fastest
        offsets = [tuple((c >> d) & 1 for d in range(len(n))) for c in range(1 << len(n))]

        def corners(a: np.ndarray) -> np.ndarray:
            return np.stack([a[tuple(slice(o, o + k) for o, k in zip(off, nc, strict=True))]
                             for off in offsets])

        side = np.sign(corners(mesh["x"] + P.T_c * mesh["xdot"]))
        straddle = (side.max(0) > 0) & (side.min(0) < 0) | (side == 0).any(0)
        flag |= np.where(straddle, Flag.CRITICAL_LINE, 0).astype(np.uint8)
        active = np.where(pp >= P.L_max - _BOUND_TOL, 1, np.where(pp <= -P.L_max + _BOUND_TOL,
                                                                  -1, 0))
        ac = corners(active)
        flag |= np.where(ac.min(0) != ac.max(0), Flag.FOOTHOLD_BOUND, 0).astype(np.uint8)
        # regret of the multilinear plan at the cell centre, where the centre
        # node has its own t_elapsed and v_d
        centres = [0.5 * (p[a:a + k] + p[a + 1:a + k + 1]) for p, a, k in zip(pts, lo, nc,
                                                                               strict=True)]
        cmesh = _mesh(cfg, centres)
        centre_cost = solve_nodes(cfg, cmesh)[3]
        iT0, iT1, ip = (corners(a).mean(0).ravel() for a in (T0, T1, pp))
        states, _, v_d = _node_columns(cfg, cmesh)
        icost = plan_cost_batch(states, iT0, iT1, ip, P, v_d=v_d).reshape(centre_cost.shape)
        bad = icost > (1 + REGRET_REL) * centre_cost + REGRET_ABS
        flag |= np.where(bad, Flag.REGRET, 0).astype(np.uint8)
    own = tuple(slice(0, b - a) for a, b in zip(lo, hi, strict=True))
    return Tile(
        index=tuple(index),
        points=tuple(slice(a, b) for a, b in zip(lo, hi, strict=True)),
        cells=tuple(slice(a, a + k) for a, k in zip(lo, flag.shape, strict=True)),
        T_s0=T0[own].copy(), T_s1=T1[own].copy(), p=pp[own].copy(), cost=J[own].copy(),
        flag=flag, centre_cost=centre_cost,
    )
