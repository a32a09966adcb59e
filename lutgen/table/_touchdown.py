r"""Answers at the elapsed-time bound of a 3-D table: the touchdown table and
the certificate of each cell.

Pure numerics: no I/O.

Why a 2-D table answers them
----------------------------
A query ``t_elapsed`` into the step must keep :math:`T_{s0} \ge b`, with
:math:`b = \max(T_{min} - t_{elapsed}, 0)`. Where the table's unbounded
plan has :math:`T_{s0} < b` the bound binds, and for the states of a 3-D
table the bounded optimum then lies on it: :math:`T_{s0} = b`
(``benchmarks/elapsed_bound.py`` measures how often; the certificate below
decides per cell). With :math:`T_{s0} = b` fixed, the end-of-step state
:math:`x_1 = A(b)\, x_0` is known, the first term
:math:`|x_1 - x_d|^2_{W_1}` is fixed, and the second,

.. math::

    V(\dot x_1, \dot y_1) = \min_{T_{s1},\, p_x,\, p_y}
        |x_2 - x_d|^2_{W_2} + |y_2 - y_L|^2_{W_{2y}},

depends on the current step only through the end-of-step velocities
(eq. X2: the next step starts from :math:`(-p, \dot x_1)`). Its minimiser
is the sequential stage 2 with ``Q = W2`` (the clipped least-squares
footholds are exact for a fixed :math:`T_{s1}`), a function of two
variables: the *touchdown table* over :math:`(\dot x_1, \dot y_1)` holds
:math:`T_{s1}, p_x, p_y` and :math:`V`. The answer at the bound is
:math:`(b, T_{s1}, p_x, p_y)` interpolated there.

The certificate
---------------
With :math:`f(T) = |x_1(T) - x_d|^2_{W_1} + |y_1(T) - y_R|^2_{W_{1y}} +
V(\dot x_1(T), \dot y_1(T))` the best cost over :math:`T_{s0} = T`, the
bounded optimum is :math:`\min_{T \ge b} f(T)`, and answering
:math:`T_{s0} = b` costs :math:`f(b)`. A node's *elapsed_from* is the
lowest :math:`b_0` such that every bound :math:`b \in [b_0, T_{min}]` has
:math:`f(b) \le (1 + r) \min_{T \ge b} f(T) + a` (``r, a`` the probe
tolerance, half the regret rule's): checked on a grid of :math:`T` every
:data:`lutgen.ELAPSED_T_STEP` or finer, with :math:`V` interpolated from a
table uniform in :math:`\operatorname{asinh}(v / 1\,\mathrm{m/s})` that reaches
the end-of-step velocities of :math:`T_{s0} = T_{max}` (:data:`lutgen.FAR_NUM`
points per axis; past it the lower bound :math:`V \ge 0`); the node's own
exact optimum tightens the minimum below its :math:`T_{s0}`. A cell's value
is the largest of its corners'; a query whose bound is at least that (and
whose touchdown cell is unflagged) is answered at the bound.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..solvers._kernels import N_SEQ_GRID, stage2_grid
from ..solvers._lip import (
    CACHE,
    QV,
    QX,
    QYV,
    QYX,
    TC,
    W2V,
    W2X,
    W2YV,
    W2YX,
    first_step_cost_3d,
    footholds_3d,
    propagate,
    second_step_cost_3d,
)
from ..solvers._params import LipParams3D
from ..solvers._search import search_T1_stage2_on
from ._flags import (
    ELAPSED_T_STEP,
    FAR_NUM,
    FAR_SCALE,
    PROBE_ABS,
    PROBE_AT,
    PROBE_REL,
    Flag,
)

__all__ = ["Touchdown", "elapsed_from_cells", "elapsed_from_nodes",
           "touchdown_axes", "touchdown_table"]

# The field order of a touchdown table's values.
_T_S1, _P_X, _P_Y, _V = range(4)


@dataclass(frozen=True)
class Touchdown:
    """A touchdown table.

    Attributes
    ----------
    axes : tuple of two ndarray
        The end-of-step velocities :math:`\\dot x_1`, :math:`\\dot y_1` [m/s]
        (right stance), uniform.
    values : ndarray, shape ``(n_x, n_y, 4)``
        ``T_s1`` [s], ``p_x``, ``p_y`` [m] and the second step's cost ``V``
        at every point; ``(n_x, n_y, *n_commands, 4)`` for a table with
        command axes (a touchdown table per command node).
    flag : ndarray of uint8, shape ``(n_x - 1, n_y - 1)`` (and the command
        axes' cells)
        :class:`lutgen.Flag` ``REGRET`` where the bilinear plan of the cell
        costs more than the probe tolerance allows at its centre or at
        either probe of its diagonal.
    """

    axes: tuple[np.ndarray, np.ndarray]
    values: np.ndarray
    flag: np.ndarray


def touchdown_axes(params: LipParams3D, state_box: list[tuple[float, float]],
                   num: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    r"""The touchdown table's axes: every end-of-step velocity a state of the
    box ``[(x_lo, x_hi), (xdot_lo, xdot_hi), (y_lo, ...), (ydot_lo, ...)]``
    reaches after a bound :math:`b \le T_{min}`, symmetric about 0 (per
    plane :math:`|\dot x_1| \le \max|x| S / T_c + \max|\dot x| C` at
    :math:`b = T_{min}`, since both grow with :math:`b`)."""
    ex, ey = _velocity_edges(params, state_box, params.T_min)
    return np.linspace(-ex, ex, num[0]), np.linspace(-ey, ey, num[1])


def _velocity_edges(params: LipParams3D, box: Sequence[tuple[float, float]],
                    T: float) -> tuple[float, float]:
    """Per plane, the largest end-of-step speed a state of the box reaches
    after ``T``: ``max|x| S / T_c + max|xdot| C`` (``C, S`` of ``T / T_c``)."""
    Tc = params.T_c
    S, C = math.sinh(T / Tc), math.cosh(T / Tc)
    edges = [max(abs(box[2 * k][0]), abs(box[2 * k][1])) * S / Tc
             + max(abs(box[2 * k + 1][0]), abs(box[2 * k + 1][1])) * C for k in range(2)]
    return edges[0], edges[1]


def _holistic_stage2(prm: np.ndarray) -> np.ndarray:
    """The parameter row whose sequential stage 2 is the holistic second
    step: foothold weights ``Q = W2`` (and ``Qy = W2y``)."""
    p = prm.copy()
    p[QX], p[QV], p[QYX], p[QYV] = p[W2X], p[W2V], p[W2YX], p[W2YV]
    return p


@njit(cache=CACHE)
def _solve_points(vx: np.ndarray, vy: np.ndarray, prm: np.ndarray, g: np.ndarray,
                  out: np.ndarray) -> None:
    """The second step's optimum from each ``(vx[i], vy[i])``: rows ``T_s1,
    p_x, p_y, V`` of ``out`` (shape ``(n, 4)``); ``prm`` has ``Q = W2``."""
    v = np.empty(2)
    Tc = prm[TC]
    for i in range(vx.shape[0]):
        v[0] = vx[i]
        v[1] = vy[i]
        T1 = search_T1_stage2_on(v, prm, g)
        C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
        px, py = footholds_3d(v[0], v[1], C1, S1, prm, True)
        out[i, 0] = T1
        out[i, 1] = px
        out[i, 2] = py
        out[i, 3] = second_step_cost_3d(v[0], v[1], C1, S1, px, py, prm)


@njit(cache=CACHE)
def _plan_costs(vx: np.ndarray, vy: np.ndarray, plans: np.ndarray, prm: np.ndarray,
                out: np.ndarray) -> None:
    """The second step's cost of the plans ``(T_s1, p_x, p_y)`` (rows of
    ``plans``) from ``(vx[i], vy[i])``."""
    Tc = prm[TC]
    for i in range(vx.shape[0]):
        T1 = plans[i, 0]
        out[i] = second_step_cost_3d(vx[i], vy[i], math.cosh(T1 / Tc), math.sinh(T1 / Tc),
                              plans[i, 1], plans[i, 2], prm)


def touchdown_table(params: LipParams3D, axes: tuple[np.ndarray, np.ndarray],
                    commands: dict[str, np.ndarray] | None = None) -> Touchdown:
    """The second step's optimum on the grid ``axes`` (:func:`touchdown_axes`)
    and the flags of its cells (the probe test of 3-D tables: centre and
    :data:`lutgen.PROBE_AT` along the diagonal).

    With ``commands`` (a table's command axes: name to nodes) one per
    command node: ``values`` of shape ``(n_x, n_y, *n_commands, 4)``, and
    the cells span the command axes too, each probed with the parameters
    of the commands at the probe (a query between command nodes reads the
    multilinear plan)."""
    if commands:
        return _touchdown_commanded(params, axes, commands)
    prm = _holistic_stage2(params.as_array())
    g = stage2_grid(prm, N_SEQ_GRID)
    X, Y = np.meshgrid(axes[0], axes[1], indexing="ij")
    vals = np.empty((X.size, 4))
    _solve_points(X.ravel(), Y.ravel(), prm, g, vals)
    values = vals.reshape(*X.shape, 4)
    nx, ny = X.shape[0] - 1, X.shape[1] - 1
    ok = np.ones((nx, ny), dtype=bool)
    ax, ay = axes
    for f in (0.5, *PROBE_AT):
        px = (ax[:-1] + f * (ax[1:] - ax[:-1]))[:, None] * np.ones((1, ny))
        py = np.ones((nx, 1)) * (ay[:-1] + f * (ay[1:] - ay[:-1]))[None, :]
        # the bilinear plan at the probe: corner weights in the order of the
        # policy's interpolation, (0, 0), (1, 0), (0, 1), (1, 1)
        w = ((1 - f) * (1 - f), f * (1 - f), (1 - f) * f, f * f)
        corners = (values[:-1, :-1], values[1:, :-1], values[:-1, 1:], values[1:, 1:])
        plan = np.zeros((nx, ny, 3))
        for wk, c in zip(w, corners, strict=True):
            plan += wk * c[..., :3]
        exact = np.empty((px.size, 4))
        _solve_points(px.ravel(), py.ravel(), prm, g, exact)
        cost = np.empty(px.size)
        _plan_costs(px.ravel(), py.ravel(), np.ascontiguousarray(plan.reshape(-1, 3)), prm,
                    cost)
        ok &= (cost <= (1 + PROBE_REL) * exact[:, _V] + PROBE_ABS).reshape(nx, ny)
    flag = np.where(ok, 0, int(Flag.REGRET)).astype(np.uint8)
    return Touchdown(axes=(ax.copy(), ay.copy()), values=values, flag=flag)


def _touchdown_commanded(params: LipParams3D, axes: tuple[np.ndarray, np.ndarray],
                         commands: dict[str, np.ndarray]) -> Touchdown:
    names = tuple(commands)
    nodes = [np.asarray(commands[n], dtype=np.float64) for n in names]
    ncmd = tuple(a.size for a in nodes)
    ax, ay = axes
    nx, ny = ax.size, ay.size

    def solved(at: tuple[float, ...], vx: np.ndarray, vy: np.ndarray) -> tuple[
            np.ndarray, np.ndarray]:
        prm = _holistic_stage2(params.replace(**dict(zip(names, at, strict=True))).as_array())
        out = np.empty((vx.size, 4))
        _solve_points(vx, vy, prm, stage2_grid(prm, N_SEQ_GRID), out)
        return out, prm

    values = np.empty((nx, ny, *ncmd, 4))
    cells = (nx - 1, ny - 1, *(k - 1 for k in ncmd))
    dims = len(cells)
    ok = np.ones(cells, dtype=bool)
    for idx in np.ndindex(*ncmd):
        # each node's own table, probed as a table without commands is; a
        # cell it fails flags every cell of the command axes beside the node
        P = params.replace(**{n: float(a[i]) for n, a, i in zip(names, nodes, idx, strict=True)})
        one = touchdown_table(P, axes)
        values[(slice(None), slice(None), *idx)] = one.values
        near = tuple(slice(max(i - 1, 0), min(i, k - 2) + 1)
                     for i, k in zip(idx, ncmd, strict=True))
        ok[(slice(None), slice(None), *near)] &= (one.flag == 0).reshape(
            nx - 1, ny - 1, *(1,) * len(ncmd))
    # and the cells between the nodes: probed with the commands there
    for f in (0.5, *PROBE_AT):
        # the multilinear plan at the probe of every cell: f along each axis
        plan = np.zeros((*cells, 3))
        for c in range(1 << dims):
            w = 1.0
            for d in range(dims):
                w *= f if (c >> d) & 1 else 1.0 - f
            view = tuple(slice((c >> d) & 1, ((c >> d) & 1) + k) for d, k in enumerate(cells))
            plan += w * values[view][..., :3]
        px = (ax[:-1] + f * (ax[1:] - ax[:-1]))[:, None] * np.ones((1, ny - 1))
        py = np.ones((nx - 1, 1)) * (ay[:-1] + f * (ay[1:] - ay[:-1]))[None, :]
        for cidx in np.ndindex(*cells[2:]):
            at = tuple(float(a[i] + f * (a[i + 1] - a[i]))
                       for a, i in zip(nodes, cidx, strict=True))
            exact, prm = solved(at, px.ravel(), py.ravel())
            sel = (slice(None), slice(None), *cidx)
            cost = np.empty(px.size)
            _plan_costs(px.ravel(), py.ravel(),
                        np.ascontiguousarray(plan[sel].reshape(-1, 3)), prm, cost)
            ok[sel] &= (cost <= (1 + PROBE_REL) * exact[:, _V] + PROBE_ABS).reshape(
                nx - 1, ny - 1)
    flag = np.where(ok, 0, int(Flag.REGRET)).astype(np.uint8)
    return Touchdown(axes=(ax.copy(), ay.copy()), values=values, flag=flag)


@njit(cache=CACHE, inline="always")
def _far_V(v1: float, w1: float, scale: np.ndarray, du: np.ndarray, nv: np.ndarray,
           V: np.ndarray) -> float:
    """V at the end-of-step velocities from the far table (bilinear in its
    asinh coordinates), or -1.0 outside it."""
    gx = math.asinh(v1 / scale[0]) / du[0] + 0.5 * (nv[0] - 1)
    gy = math.asinh(w1 / scale[1]) / du[1] + 0.5 * (nv[1] - 1)
    if not (0.0 <= gx <= nv[0] - 1 and 0.0 <= gy <= nv[1] - 1):
        return -1.0
    a = min(int(gx), nv[0] - 2)
    b = min(int(gy), nv[1] - 2)
    tx = gx - a
    ty = gy - b
    return ((1 - tx) * (1 - ty) * V[a, b] + tx * (1 - ty) * V[a + 1, b]
            + (1 - tx) * ty * V[a, b + 1] + tx * ty * V[a + 1, b + 1])


@njit(cache=CACHE)
def _elapsed_from_kernel(states: np.ndarray, T0: np.ndarray, J: np.ndarray, prm: np.ndarray,
                         Tg: np.ndarray, k_min: int, scale: np.ndarray, du: np.ndarray,
                         nv: np.ndarray, V: np.ndarray, rel: float, abs_: float,
                         out: np.ndarray) -> None:
    Tc = prm[TC]
    K = Tg.shape[0]
    c1 = np.empty(K)
    v1s = np.empty(K)
    w1s = np.empty(K)
    Cg = np.empty(K)
    Sg = np.empty(K)
    for k in range(K):
        Cg[k] = math.cosh(Tg[k] / Tc)
        Sg[k] = math.sinh(Tg[k] / Tc)
    for i in range(states.shape[0]):
        x, xd, y, yd = states[i, 0], states[i, 1], states[i, 2], states[i, 3]
        for k in range(K):
            x1, v1 = propagate(x, xd, Cg[k], Sg[k], Tc)
            y1, w1 = propagate(y, yd, Cg[k], Sg[k], Tc)
            c1[k] = first_step_cost_3d(x1, v1, y1, w1, prm)
            v1s[k] = v1
            w1s[k] = w1
        out[i] = np.inf
        Vk = _far_V(v1s[k_min], w1s[k_min], scale, du, nv, V)
        if Vk < 0.0:
            continue
        f_top = c1[k_min] + Vk
        # past T_min only a minimum below f(T_min) can refuse a bound, and
        # f >= c1 there (V >= 0): V is priced only where c1 is below it
        m = f_top
        for k in range(K - 1, k_min, -1):
            if c1[k] < m:
                Vk = _far_V(v1s[k], w1s[k], scale, du, nv, V)
                m = min(m, c1[k] + (Vk if Vk >= 0.0 else 0.0))
        beta = np.inf
        for k in range(k_min, -1, -1):
            if k == k_min:
                f = f_top
            else:
                Vk = _far_V(v1s[k], w1s[k], scale, du, nv, V)
                if Vk < 0.0:
                    break
                f = c1[k] + Vk
            m = min(m, f)
            mk = min(m, J[i]) if Tg[k] <= T0[i] else m
            if f > (1.0 + rel) * mk + abs_:
                break
            beta = Tg[k]
        out[i] = beta


def _T_grid(params: LipParams3D) -> tuple[np.ndarray, int]:
    """The certificate's grid of T_s0 over [0, T_max], T_min on it, steps of
    at most :data:`ELAPSED_T_STEP`; and the index of T_min."""
    m = max(1, math.ceil(params.T_min / ELAPSED_T_STEP - 1e-9))
    h = params.T_min / m
    K = math.ceil(params.T_max / h - 1e-9) + 1
    Tg = np.minimum(np.arange(K) * h, params.T_max)
    Tg[m] = params.T_min
    return Tg, m


@functools.lru_cache(maxsize=128)  # one per command node of a chunk
def _far_table(params: LipParams3D, box: tuple[tuple[float, float], ...]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The second step's optimal cost V on the far grid: ``(scale, du, nv,
    V)`` (the grid of plane k is ``scale[k] * sinh(du[k] * (i - (n - 1) /
    2))``). Computed once per process and parameters (deterministic)."""
    scale = np.full(2, FAR_SCALE)
    axes = []
    for edge in _velocity_edges(params, box, params.T_max):
        U = math.asinh(edge / FAR_SCALE)
        axes.append(FAR_SCALE * np.sinh(np.linspace(-U, U, FAR_NUM)))
    du = np.array([2 * math.asinh(a[-1] / FAR_SCALE) / (FAR_NUM - 1) for a in axes])
    prm = _holistic_stage2(params.as_array())
    X, Y = np.meshgrid(axes[0], axes[1], indexing="ij")
    vals = np.empty((X.size, 4))
    _solve_points(X.ravel(), Y.ravel(), prm, stage2_grid(prm, N_SEQ_GRID), vals)
    return scale, du, np.array([FAR_NUM, FAR_NUM], dtype=np.int64), np.ascontiguousarray(
        vals[:, _V].reshape(X.shape))


def elapsed_from_nodes(params: LipParams3D, box: tuple[tuple[float, float], ...],
                       states: np.ndarray, T_s0: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Each node's elapsed_from [s] (the module docstring): ``states`` ``(n,
    4)`` right stances in the grid's box ``((x_lo, x_hi), ..., (ydot_lo,
    ydot_hi))``, ``T_s0`` and ``cost`` their (unbounded) holistic optima;
    ``inf`` where no bound up to ``T_min`` is certified."""
    Tg, k_min = _T_grid(params)
    scale, du, nv, V = _far_table(params, tuple(tuple(b) for b in box))
    out = np.empty(states.shape[0])
    _elapsed_from_kernel(np.ascontiguousarray(states, dtype=np.float64),
                         np.ascontiguousarray(T_s0, dtype=np.float64),
                         np.ascontiguousarray(cost, dtype=np.float64), params.as_array(),
                         Tg, k_min, scale, du, nv, V, PROBE_REL, PROBE_ABS, out)
    return out


def elapsed_from_cells(node_values: np.ndarray, nc: list[int]) -> np.ndarray:
    """The cells' elapsed_from: the largest of their ``2^N`` corners'
    (``node_values`` on a block of nodes with its halo, ``nc`` the block's
    cell counts)."""
    dims = len(nc)
    out = np.full(nc, -np.inf)
    for c in range(1 << dims):
        view = tuple(slice((c >> d) & 1, ((c >> d) & 1) + k) for d, k in enumerate(nc))
        np.maximum(out, node_values[view], out=out)
    return out
