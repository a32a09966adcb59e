"""One unit of table work: the plans on a block of grid points and the
interpolation-safety flags of the cells whose lower corner is in the block.

Pure numerics: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._flags import REGRET_ABS, REGRET_REL, Flag
from ._schema import TableConfig
from ._solve import plan_cost_batch, solve_holistic_batch

__all__ = ["Tile", "compute_tile", "chunk_grid"]

# |p| within this of L_max counts as the bound being active [m].
_BOUND_TOL = 1e-9


@dataclass(frozen=True)
class Tile:
    """Results of one chunk.

    ``index`` is the chunk's block index; ``points`` the slices of the point
    arrays; ``cells`` the slices of the cell arrays (possibly empty).
    """

    index: tuple[int, int]
    points: tuple[slice, slice]
    cells: tuple[slice, slice]
    T_s0: np.ndarray
    T_s1: np.ndarray
    p: np.ndarray
    cost: np.ndarray
    flag: np.ndarray
    centre_cost: np.ndarray


def chunk_grid(cfg: TableConfig) -> list[tuple[int, int]]:
    """Block indices of all chunks, in row-major order."""
    ni, nj = cfg.chunk_counts
    return [(i, j) for i in range(ni) for j in range(nj)]


def compute_tile(cfg: TableConfig, index: tuple[int, int]) -> Tile:
    """Solve one chunk, with a one-point halo for the flags of its cells."""
    P = cfg.params
    xs = cfg.axes[0].points()
    vs = cfg.axes[1].points()
    nx, nv = xs.size, vs.size
    cx, cv = cfg.chunks
    i0, j0 = index[0] * cx, index[1] * cv
    i1, j1 = min(i0 + cx, nx), min(j0 + cv, nv)
    # points with the halo; the halo values are recomputed here, bit-identical
    # to the neighbour's, so that each chunk is independent
    hi, hj = min(i1 + 1, nx), min(j1 + 1, nv)
    X, V = np.meshgrid(xs[i0:hi], vs[j0:hj], indexing="ij")
    sol = solve_holistic_batch(np.column_stack([X.ravel(), V.ravel()]), P)
    shape = X.shape
    T0, T1 = sol.T_s0.reshape(shape), sol.T_s1.reshape(shape)
    pp, J = sol.p.reshape(shape), sol.cost.reshape(shape)

    # cells whose lower corner is in this chunk
    ci1, cj1 = min(i1, nx - 1), min(j1, nv - 1)
    nci, ncj = ci1 - i0, cj1 - j0
    flag = np.zeros((max(nci, 0), max(ncj, 0)), dtype=np.uint8)
    centre_cost = np.zeros(flag.shape)
    if flag.size:
        def corners(a: np.ndarray) -> np.ndarray:
            return np.stack([a[:nci, :ncj], a[1:nci + 1, :ncj], a[:nci, 1:ncj + 1],
                             a[1:nci + 1, 1:ncj + 1]])

        side = np.sign(corners(X + P.T_c * V))
        straddle = (side.max(0) > 0) & (side.min(0) < 0) | (side == 0).any(0)
        flag |= np.where(straddle, Flag.CRITICAL_LINE, 0).astype(np.uint8)
        active = np.where(pp >= P.L_max - _BOUND_TOL, 1, np.where(pp <= -P.L_max + _BOUND_TOL,
                                                                  -1, 0))
        ac = corners(active)
        flag |= np.where(ac.min(0) != ac.max(0), Flag.FOOTHOLD_BOUND, 0).astype(np.uint8)
        # regret of the bilinear plan at the cell centre
        xc = 0.5 * (xs[i0:ci1] + xs[i0 + 1:ci1 + 1])
        vc = 0.5 * (vs[j0:cj1] + vs[j0 + 1:cj1 + 1])
        XC, VC = np.meshgrid(xc, vc, indexing="ij")
        opt = solve_holistic_batch(np.column_stack([XC.ravel(), VC.ravel()]), P)
        centre_cost = opt.cost.reshape(XC.shape)
        iT0, iT1, ip = (corners(a).mean(0).ravel() for a in (T0, T1, pp))
        icost = plan_cost_batch(np.column_stack([XC.ravel(), VC.ravel()]), iT0, iT1, ip,
                                P).reshape(XC.shape)
        bad = icost > (1 + REGRET_REL) * centre_cost + REGRET_ABS
        flag |= np.where(bad, Flag.REGRET, 0).astype(np.uint8)
    n_i, n_j = i1 - i0, j1 - j0
    return Tile(
        index=index,
        points=(slice(i0, i1), slice(j0, j1)),
        cells=(slice(i0, i0 + flag.shape[0]), slice(j0, j0 + flag.shape[1])),
        T_s0=T0[:n_i, :n_j].copy(), T_s1=T1[:n_i, :n_j].copy(), p=pp[:n_i, :n_j].copy(),
        cost=J[:n_i, :n_j].copy(), flag=flag, centre_cost=centre_cost,
    )
