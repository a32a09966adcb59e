"""One unit of table work: the plans on a block of grid points and the
interpolation-safety flags of the cells whose lower corner is in the block.

Pure numerics: no I/O. Works for any number of axes: the state axes ``x``,
``xdot`` (and ``y``, ``ydot`` for a 3-D table), then the optional phase
``t_elapsed`` and command axes (``v_d``; :mod:`lutgen.table._axes`), each
node solved with its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..solvers import _cone
from ..solvers._params import LipParams, LipParams3D
from ._axes import COMMAND_AXES, CONE_COMMAND, PHASE_AXIS, split_commands
from ._flags import (
    CONE_ABS,
    CONE_TOL,
    PROBE_ABS,
    PROBE_AT,
    PROBE_REL,
    REGRET_ABS,
    REGRET_REL,
    Flag,
)
from ._schema import TableConfig
from ._touchdown import elapsed_from_cells, elapsed_from_nodes

__all__ = ["Tile", "chunk_grid", "compute_tile", "solve_nodes"]

# A foothold within this of a bound counts as the bound being active [m].
_BOUND_TOL = 1e-9


@dataclass(frozen=True)
class Tile:
    """Results of one chunk.

    ``index`` is the chunk's block index; ``points`` the slices of the point
    arrays; ``cells`` the slices of the cell arrays (possibly empty);
    ``data`` the plan's fields (:attr:`TableConfig.fields`) and ``cost`` on
    the chunk's points; ``face`` the flags of the ``t_elapsed = t_max`` face
    (see :func:`compute_tile`).
    """

    index: tuple[int, ...]
    points: tuple[slice, ...]
    cells: tuple[slice, ...]
    data: dict[str, np.ndarray]
    flag: np.ndarray
    centre_cost: np.ndarray
    #: with a t_elapsed axis, in the chunk that holds its last node: the
    #: slices, flags and centre optima of the face t_elapsed = t_max
    face: tuple[tuple[slice, ...], np.ndarray, np.ndarray] | None = None
    #: with a touchdown table: the cells' elapsed_from [s] (lutgen.table._touchdown)
    elapsed_from: np.ndarray | None = None


def chunk_grid(cfg: TableConfig) -> list[tuple[int, ...]]:
    """Block indices of all chunks, in row-major order."""
    return [tuple(int(i) for i in idx) for idx in np.ndindex(*cfg.chunk_counts)]


def _node_columns(cfg: TableConfig, mesh: dict[str, np.ndarray]) -> tuple[
        np.ndarray, np.ndarray | None, dict[str, np.ndarray]]:
    """States, the phase (None: no such axis) and the command axes' values
    of the nodes of a mesh."""
    states = np.column_stack([mesh[n].ravel() for n in cfg.walker.state_axes])
    t_el = mesh[PHASE_AXIS].ravel() if PHASE_AXIS in mesh else None
    return states, t_el, {n: mesh[n].ravel() for n in COMMAND_AXES if n in mesh}


def _command_groups(cfg: TableConfig, commands: dict[str, np.ndarray]) -> list[
        tuple[Any, LipParams, float | None]]:
    """``(rows, params, v_d)`` of the nodes of each command value
    (:func:`split_commands`, ``v_d`` grouped too); ``rows`` a slice of all
    of them without command axes."""
    return [(slice(None) if rows is None else rows, params, v_d)
            for rows, params, v_d in split_commands(cfg.params, commands, v_d_per_row=False)]


def solve_nodes(cfg: TableConfig, mesh: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    """The holistic plan (:attr:`TableConfig.fields`, then ``cost``) at every
    node of ``mesh`` (one array of coordinates per axis, all of one shape),
    each node with its own ``t_elapsed`` and ``v_d`` where the grid has those
    axes; a 3-D table's nodes are right-stance states."""
    states, t_el, commands = _node_columns(cfg, mesh)
    out = np.empty((len(cfg.fields) + 1, states.shape[0]))
    solve = cfg.walker.solvers("holistic")[1]
    for rows, params, v in _command_groups(cfg, commands):
        te = None if t_el is None else t_el[rows]
        sol = solve(states[rows], params, te, v_d=v, search="dense")
        out[:, rows] = [getattr(sol, f) for f in (*cfg.fields, "cost")]
    return tuple(a.reshape(mesh["x"].shape) for a in out)


def _plan_costs(cfg: TableConfig, mesh: dict[str, np.ndarray],
                plan: list[np.ndarray]) -> np.ndarray:
    """The holistic objective of given plans at the nodes of ``mesh`` (the
    columns of ``plan`` in the order of :attr:`TableConfig.fields`, one entry
    per node), each node with its own ``v_d``; flat."""
    states, _, commands = _node_columns(cfg, mesh)
    out = np.empty(states.shape[0])
    for rows, params, v in _command_groups(cfg, commands):
        out[rows] = cfg.walker.cost_batch(states[rows], *(a[rows] for a in plan), params,
                                          v_d=v)
    return out


def _reach(cfg: TableConfig, mesh: dict[str, np.ndarray], plan: list[np.ndarray]) -> tuple[
        np.ndarray, np.ndarray]:
    """``(reach, radius)`` of plans at the nodes of ``mesh`` (flat): their
    largest ``|c - p|`` in either plane (:func:`lutgen.plan_cone_excess_batch`
    without the cone) and the node's cone radius ``mu z_c`` [m]."""
    states = np.ascontiguousarray(_node_columns(cfg, mesh)[0])
    n = states.shape[0]
    feet = np.ascontiguousarray(np.column_stack([a.ravel() for a in plan[2:]]))
    reach = np.empty(n)
    _cone.cone_excess_rows(states, np.ascontiguousarray(plan[0].ravel()),
                           np.ascontiguousarray(plan[1].ravel()), feet, cfg.params.T_c,
                           np.zeros(1), reach)
    mu = mesh[CONE_COMMAND].ravel() if CONE_COMMAND in mesh else np.full(n, cfg.params.mu)
    return reach, mu * cfg.params.z_c


def _cone_side(cfg: TableConfig, mesh: dict[str, np.ndarray],
               plans: tuple[np.ndarray, ...]) -> np.ndarray:
    """-1 where a node's plan is inside its cone, 0 on it, 1 outside (the
    state has no plan inside), by :data:`CONE_TOL`."""
    reach, radius = _reach(cfg, mesh, list(plans))
    side = np.where(reach > radius + CONE_TOL, 1, np.where(reach < radius - CONE_TOL, -1, 0))
    return side.astype(np.int8).reshape(mesh["x"].shape)


def _leaves_cone(cfg: TableConfig, mesh: dict[str, np.ndarray],
                 plan: list[np.ndarray]) -> np.ndarray:
    """Whether multilinear plans at the nodes of ``mesh`` leave the node's
    cone by more than :data:`CONE_ABS` (flat)."""
    reach, radius = _reach(cfg, mesh, plan)
    return reach > radius + CONE_ABS


def _bound_side(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """-1 where ``a`` is at its lower bound, 1 at its upper, 0 between."""
    return np.where(a >= hi - _BOUND_TOL, 1, np.where(a <= lo + _BOUND_TOL, -1, 0)).astype(
        np.int8)


def _mesh(names: tuple[str, ...], coords: list[np.ndarray]) -> dict[str, np.ndarray]:
    grids = np.meshgrid(*coords, indexing="ij")
    return dict(zip(names, grids, strict=True))


def _cell_flags(cfg: TableConfig, names: tuple[str, ...], pts: list[np.ndarray],
                lo: list[int], nc: list[int], mesh: dict[str, np.ndarray],
                plans: tuple[np.ndarray, ...],
                fixed: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Flags and centre optima of the cells of a block (the flag rule).

    ``names``, ``pts``, ``lo`` and ``nc`` give the block's axes, their full
    coordinates, the block's first point and its cell counts; ``mesh`` and
    ``plans`` the coordinates and plan fields of its points (halo included);
    ``fixed`` the coordinates of axes the block lies in at one value (the
    ``t_elapsed = T_min`` face).
    """
    P = cfg.params
    flag = np.zeros(nc, dtype=np.uint8)
    centre_cost = np.zeros(flag.shape)
    if not flag.size:
        return flag, centre_cost
    # the 2^N corners of every cell, the first axis' offset varying fastest;
    # visited one at a time, so that memory stays a few times the block's
    dims = len(nc)
    views = [tuple(slice(o, o + k) for o, k in
                   zip(tuple((c >> d) & 1 for d in range(dims)), nc, strict=True))
             for c in range(1 << dims)]

    def spread(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per cell: the corners' minimum and maximum, and whether one is 0."""
        lo, hi = a[views[0]].copy(), a[views[0]].copy()
        zero = a[views[0]] == 0
        for v in views[1:]:
            np.minimum(lo, a[v], out=lo)
            np.maximum(hi, a[v], out=hi)
            zero |= a[v] == 0
        return lo, hi, zero

    def mean(a: np.ndarray) -> np.ndarray:
        # summed in corner order, then divided: what np.stack(...).mean(0) gives
        s = a[views[0]].copy()
        for v in views[1:]:
            s += a[v]
        s /= len(views)
        return s

    # the sagittal critical line. Not the lateral one, y = -T_c ydot: the 3-D
    # plan does not jump there (docs/table.md, benchmarks/jumps_3d.py), and
    # the periodic gait starts every step next to it
    lo_s, hi_s, zero = spread(np.sign(mesh["x"] + P.T_c * mesh["xdot"]))
    straddle = (hi_s > 0) & (lo_s < 0) | zero
    flag |= np.where(straddle, Flag.CRITICAL_LINE, 0).astype(np.uint8)
    # each foothold's bounds: where the active one changes, T_s1 jumps
    bounds = [(plans[2], *P.foothold_bounds)]
    if isinstance(P, LipParams3D):
        bounds.append((plans[3], P.Ly_min, P.Ly_max))
    for foothold, b_lo, b_hi in bounds:
        lo_a, hi_a, _ = spread(_bound_side(foothold, b_lo, b_hi))
        flag |= np.where(lo_a != hi_a, Flag.FOOTHOLD_BOUND, 0).astype(np.uint8)
    if cfg.cone:
        # where the cone starts to bind the plan has a kink; where a state
        # has no plan inside, the least-violating plan takes over
        lo_c, hi_c, _ = spread(_cone_side(cfg, mesh, plans))
        flag |= np.where(lo_c != hi_c, Flag.CONE_EDGE, 0).astype(np.uint8)
    # regret of the multilinear plan at the cell centre, where the centre
    # node has its own t_elapsed and v_d
    centres = [0.5 * (p[a:a + k] + p[a + 1:a + k + 1]) for p, a, k in zip(pts, lo, nc,
                                                                           strict=True)]
    cmesh = _mesh(names, centres)
    for name, value in fixed.items():
        cmesh[name] = np.full(cmesh["x"].shape, value)
    centre_cost = solve_nodes(cfg, cmesh)[-1]
    centre_plan = [mean(a).ravel() for a in plans]
    icost = _plan_costs(cfg, cmesh, centre_plan)
    centre_icost = icost.reshape(centre_cost.shape)
    bad = centre_icost > (1 + REGRET_REL) * centre_cost + REGRET_ABS
    flag |= np.where(bad, Flag.REGRET, 0).astype(np.uint8)
    centre_ok = centre_icost <= (1 + PROBE_REL) * centre_cost + PROBE_ABS
    if cfg.cone:
        # between plans on the cone's two sides of a gap in the durations it
        # allows, the blend is outside: the plan jumps there
        out = _leaves_cone(cfg, cmesh, centre_plan).reshape(centre_cost.shape)
        flag |= np.where(out, Flag.CONE_EDGE, 0).astype(np.uint8)
        centre_ok &= ~out
    if isinstance(P, LipParams3D):
        _probe(cfg, names, pts, lo, flag, views, plans, fixed, centre_ok)
    return flag, centre_cost


def _probe(cfg: TableConfig, names: tuple[str, ...], pts: list[np.ndarray], lo: list[int],
           flag: np.ndarray, views: list[tuple[slice, ...]], plans: tuple[np.ndarray, ...],
           fixed: dict[str, float], centre_ok: np.ndarray) -> None:
    """3-D tables: clear bits 1 and 2, and the cone's edge, (in place) of
    the cells whose multilinear plan is within the probe tolerance of the
    optimum at the centre (``centre_ok``) and at both probes of the main
    diagonal (:data:`PROBE_AT`), and there within :data:`CONE_ABS` of its
    cone."""
    edges = Flag.CRITICAL_LINE | Flag.FOOTHOLD_BOUND | (Flag.CONE_EDGE if cfg.cone else 0)
    lines = (flag & edges) != 0
    cells = np.nonzero(lines & centre_ok)
    ok = np.ones(cells[0].size, dtype=bool)
    if not ok.size:
        return
    for f in PROBE_AT:
        # the probe's coordinates, and the corner weights there (corner c:
        # f on the axes of its set bits, 1 - f on the others)
        pmesh = {}
        for d, name in enumerate(names):
            a = pts[d][lo[d] + cells[d]]
            pmesh[name] = a + f * (pts[d][lo[d] + cells[d] + 1] - a)
        for name, value in fixed.items():
            pmesh[name] = np.full(ok.size, value)
        interp = []
        for a in plans:
            s = np.zeros(ok.size)
            for c, view in enumerate(views):
                k = bin(c).count("1")
                s += f ** k * (1.0 - f) ** (len(names) - k) * a[view][cells]
            interp.append(s)
        cost = solve_nodes(cfg, pmesh)[-1]
        ok &= _plan_costs(cfg, pmesh, interp) <= (1 + PROBE_REL) * cost + PROBE_ABS
        if cfg.cone:
            ok &= ~_leaves_cone(cfg, pmesh, interp)
    keep = np.uint8(~edges & 0xFF)
    sel = tuple(i[ok] for i in cells)
    flag[sel] &= keep


def compute_tile(cfg: TableConfig, index: tuple[int, ...]) -> Tile:
    """Solve one chunk, with a one-point halo for the flags of its cells.

    With a ``t_elapsed`` axis, the chunk that holds its last node also flags
    the cells of that face (``t_elapsed = T_min``, where queries without a
    ``t_elapsed`` or past ``T_min`` are answered) by the same rule in one
    dimension less: the full cells' flags judge the interpolation between
    phase nodes, which such a query, on the face, never does.
    """
    names = cfg.axis_names
    pts = [a.points() for a in cfg.axes]
    n = [p.size for p in pts]
    lo = [i * c for i, c in zip(index, cfg.chunks, strict=True)]
    hi = [min(a + c, m) for a, c, m in zip(lo, cfg.chunks, n, strict=True)]
    # points with the halo; the halo values are recomputed here, bit-identical
    # to the neighbour's, so that each chunk is independent
    halo = [min(b + 1, m) for b, m in zip(hi, n, strict=True)]
    mesh = _mesh(names, [p[a:h] for p, a, h in zip(pts, lo, halo, strict=True)])
    *plans, J = solve_nodes(cfg, mesh)

    # cells whose lower corner is in this chunk
    nc = [max(min(b, m - 1) - a, 0) for a, b, m in zip(lo, hi, n, strict=True)]
    flag, centre_cost = _cell_flags(cfg, names, pts, lo, nc, mesh, tuple(plans), {})
    face = None
    if PHASE_AXIS in names:
        d = names.index(PHASE_AXIS)
        if hi[d] == n[d]:  # the chunk holds the face t_elapsed = t_max
            k = n[d] - 1 - lo[d]
            on = tuple(k if e == d else slice(None) for e in range(len(names)))
            sub = [e for e in range(len(names)) if e != d]
            fmesh = {nm: a[on] for nm, a in mesh.items() if nm != PHASE_AXIS}
            fflag, fcost = _cell_flags(
                cfg, tuple(names[e] for e in sub), [pts[e] for e in sub], [lo[e] for e in sub],
                [nc[e] for e in sub], fmesh, tuple(a[on] for a in plans),
                {PHASE_AXIS: float(pts[d][-1])})
            face = (tuple(slice(lo[e], lo[e] + fflag.shape[i]) for i, e in enumerate(sub)),
                    fflag, fcost)
    elapsed_from = None
    if cfg.touchdown is not None and flag.size:
        assert isinstance(cfg.params, LipParams3D)
        box = tuple((a.min, a.max) for a in cfg.axes)
        states, _, commands = _node_columns(cfg, mesh)
        beta = np.empty(states.shape[0])
        T0, Jf = plans[0].ravel(), J.ravel()
        for rows, params, v in _command_groups(cfg, commands):
            # each command its own second step (the touchdown table's node)
            P = params if v is None else params.replace(v_d=v)
            assert isinstance(P, LipParams3D)
            beta[rows] = elapsed_from_nodes(P, box, states[rows], T0[rows], Jf[rows])
        elapsed_from = elapsed_from_cells(beta.reshape(J.shape), nc)
    own = tuple(slice(0, b - a) for a, b in zip(lo, hi, strict=True))
    data = {f: a[own].copy() for f, a in zip((*cfg.fields, "cost"), (*plans, J), strict=True)}
    return Tile(
        index=tuple(index),
        points=tuple(slice(a, b) for a, b in zip(lo, hi, strict=True)),
        cells=tuple(slice(a, a + k) for a, k in zip(lo, flag.shape, strict=True)),
        data=data, flag=flag, centre_cost=centre_cost, face=face, elapsed_from=elapsed_from,
    )
