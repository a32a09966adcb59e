r"""Compiled kernels of the holistic and sequential solvers.

Pure numerics: no I/O. Every kernel takes the packed parameter vector of
:meth:`lutgen.LipParams.as_array`.

Why the holistic solve is global
--------------------------------
With the durations fixed, the objective is a convex quadratic in ``p``, so
the clipped least-squares foothold is the exact minimiser and ``p`` can be
eliminated. With ``T_s1`` fixed as well as the foothold case (``p`` free,
``p = L_max``, ``p = -L_max``), every residual is of the form
``alpha * u + beta / u + gamma`` in ``u = exp(T_s0 / T_c)`` (eq. X1), so the
objective is ``P u^2 + Q u^-2 + R u + S u^-1 + K`` and its stationary points
are the positive roots of the quartic ``2P u^4 + R u^3 - S u - 2Q``. Those
roots are isolated exactly: the quartic's second derivative has the closed
form root ``-R / 4P``, which splits the interval into pieces where the cubic
derivative is monotone, whose roots split it into pieces where the quartic
is monotone. Every local minimiser of the inner problem in ``(T_s0, p)`` is
among the candidates of the three cases, so the minimum over the candidates
(each evaluated with the exact clipped foothold) is the exact inner minimum
``H(T_s1)``; when the ``p``-free relaxation's minimiser already has a
feasible foothold, it is that minimum and the bound cases are skipped. What
is left is a one-dimensional search over ``T_s1``: a grid of ``H`` and its
envelope derivative, and false-position (or Brent) refinement of the
intervals that can hold a minimum (:func:`search_T1_holistic`).

The 3-D problem (sagittal and lateral planes, one timing) is solved the same
way: with the timing fixed each foothold is a clipped least squares in its
own plane, and with ``T_s1`` and both planes' foothold cases fixed the
objective is again ``P u^2 + Q/u^2 + R u + S/u + K``; 9 case pairs instead
of 3.

The kernels are split by role: :mod:`lutgen.solvers._roots` (root isolation),
:mod:`lutgen.solvers._lip` (the model: propagation, costs, footholds,
coefficients), :mod:`lutgen.solvers._inner` (the exact ``T_s0`` for a fixed
``T_s1``, and the sequential stage 1), :mod:`lutgen.solvers._search` (the searches
over ``T_s1``), and this module (the solves, scalar and batch). The 2-D and
3-D solves share all of them; the state is an array of 2 or 4 numbers.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from ._cone import CONE_NO_PLAN, cone_foothold, cone_stage1, finish_cone, least_radius
from ._inner import inner_T0, inner_T0_any, stage1_T0, stage1_T0_3d
from ._lip import (
    CACHE,
    CONE,
    N_PARAMS_3D,
    TC,
    TMAX,
    TMIN,
    VD,
    XD,
    _eval_T,
    _seq_stage2,
    end_states,
    end_states_3d,
    footholds_3d,
    plan_cost,
    plan_cost_3d,
    plan_cost_batch_kernel,
    propagate,
)
from ._search import (
    N_SEQ_GRID,
    cone_stage2,
    same_stage2_grid,
    search_T1_holistic,
    search_T1_stage2_fast,
    stage2_grid,
)

__all__ = ["CONE", "N_PARAMS_3D", "N_SEQ_GRID", "N_T1_FAST", "N_T1_GRID", "TC", "VD", "XD",
           "end_states", "end_states_3d", "footholds_3d", "inner_T0", "inner_T0_any", "plan_cost",
           "plan_cost_3d", "plan_cost_3d_batch_kernel", "plan_cost_batch_kernel",
           "search_T1_holistic", "solve_holistic_3d_one_kernel", "solve_sequential_3d_one_kernel",
           "solve_holistic_batch_kernel", "solve_sequential_batch_kernel",
           "solve_holistic_3d_batch_kernel", "solve_sequential_3d_batch_kernel",
           "solve_holistic_3d_kernel", "solve_holistic_kernel", "solve_sequential_3d_kernel",
           "solve_sequential_kernel", "stage1_T0", "stage2_grid", "stage2_grid_of",
           "solve_holistic_cone_kernel", "solve_sequential_cone_kernel",
           "solve_holistic_cone_batch_kernel", "solve_sequential_cone_batch_kernel",
           "solve_3d_cone_one_kernel"]

# Outer T_s1 grid of the holistic solve: uniform with 29 points for the
# tables (built once, offline: the denser grid's margin is cheap there), 13
# points denser towards T_min for every other solve (search="fast"); an
# 801-point grid finds no better optimum on either's validation states
# (benchmarks/validate_global.py).
N_T1_GRID = 29
N_T1_FAST = 13


@functools.lru_cache(maxsize=64)
def _stage2_grid(T_c: float, T_min: float, T_max: float) -> np.ndarray:
    prm = np.zeros(N_PARAMS_3D)
    prm[TC], prm[TMIN], prm[TMAX] = T_c, T_min, T_max
    g = stage2_grid(prm, N_SEQ_GRID)
    # writable as the batch kernel's own grid, so the scalar and batch
    # solves share one compiled signature (the solves never write it)
    return g


def stage2_grid_of(prm: np.ndarray) -> np.ndarray:
    """:func:`stage2_grid` of a parameter row, computed once per ``(T_c,
    T_min, T_max)``: a scalar sequential solve then skips its 57 cosh and
    sinh (the same values, so the same plans)."""
    return _stage2_grid(float(prm[TC]), float(prm[TMIN]), float(prm[TMAX]))


@njit(cache=CACHE, inline="always")
def _search(st: np.ndarray, lo0: float, prm: np.ndarray, fast: bool) -> tuple[float, float]:
    """``(T_s1, T_s0)`` of the holistic search: the fast one, or the tables'."""
    return search_T1_holistic(st, lo0, prm, N_T1_FAST if fast else N_T1_GRID, fast)


@njit(cache=CACHE)
def solve_holistic_kernel(x: float, xd: float, lo0: float, prm: np.ndarray, fast: bool,
                          out: np.ndarray) -> None:
    """Global holistic plan, by the fast search or the tables' (``fast``
    False); writes (T_s0, T_s1, p, cost) to out[0:4]."""
    st = np.empty(2)
    st[0] = x
    st[1] = xd
    T1, T0 = _search(st, lo0, prm, fast)
    J, p = _eval_T(x, xd, T0, T1, prm)
    out[0] = T0
    out[1] = T1
    out[2] = p
    out[3] = J


@njit(cache=CACHE)
def solve_sequential_kernel(x: float, xd: float, lo0: float, prm: np.ndarray, g: np.ndarray,
                            out: np.ndarray) -> None:
    """Sequential plan (paper Alg. 1) with the stage-2 grid ``g``
    (:func:`stage2_grid` of ``prm``, or :func:`stage2_grid_of`); writes
    (T_s0, T_s1, p, cost) to out[0:4]."""
    Tc = prm[TC]
    T0 = stage1_T0(x, xd, lo0, prm)
    v1 = propagate(x, xd, math.cosh(T0 / Tc), math.sinh(T0 / Tc), Tc)[1]
    v = np.empty(1)
    v[0] = v1
    T1 = search_T1_stage2_fast(v, prm, g)
    _, p = _seq_stage2(v1, T1, prm)
    out[0] = T0
    out[1] = T1
    out[2] = p
    out[3] = plan_cost(x, xd, T0, T1, p, prm)


# nogil: a batch split over threads (lutserve's Policy) runs in parallel.
# One batch kernel per approach: a policy that solves sequentially live
# compiles nothing of the holistic search (a minute of numba's time).
@njit(cache=CACHE, nogil=True)
def solve_holistic_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                fast: bool, out: np.ndarray) -> None:
    """Holistic plans of every row of ``states`` (the search as
    :func:`solve_holistic_kernel`); ``out`` has shape (n, 4); ``prms`` has
    one parameter row for all (shape ``(1, N_PARAMS_2D)``) or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        solve_holistic_kernel(states[i, 0], states[i, 1], lo0[i], prm, fast, out[i])


@njit(cache=CACHE, nogil=True)
def solve_sequential_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                  out: np.ndarray) -> None:
    """Sequential plans of every row of ``states`` (as
    :func:`solve_holistic_batch_kernel`)."""
    one = prms.shape[0] == 1
    # the stage-2 grid, computed again only when a row's T_c, T_min or
    # T_max differ from the ones it was computed for
    g = stage2_grid(prms[0], N_SEQ_GRID)
    g_row = 0
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        if not same_stage2_grid(prm, prms[g_row]):
            g = stage2_grid(prm, N_SEQ_GRID)
            g_row = i
        solve_sequential_kernel(states[i, 0], states[i, 1], lo0[i], prm, g, out[i])


# --- the friction cone: lutgen.solvers._cone -----------------------------------

# the stage-2 grid argument of a holistic solve, which has none
_NO_GRID = np.empty((6, 0))


@njit(cache=CACHE, inline="always")
def _radius(st: np.ndarray, lo0: float, prm: np.ndarray) -> np.ndarray:
    """``prm``, or a copy with the least radius that has a plan in place of
    ``prm[CONE]`` when none stays inside the cone (the least-violating
    plan's)."""
    r = least_radius(st, lo0, prm)
    if r == prm[CONE]:
        return prm
    out = prm.copy()
    out[CONE] = r
    return out


@njit(cache=CACHE, inline="always")
def _within(x: float, m: float) -> bool:
    return abs(x) <= m


@njit(cache=CACHE)
def _inside(st: np.ndarray, out: np.ndarray, feet: np.ndarray, prm: np.ndarray) -> bool:
    """Whether the plan ``out[0:2]``, ``feet`` of ``st`` ends both steps
    within the cone of radius ``prm[CONE]`` (the state's own is a given)."""
    Tc = prm[TC]
    m = prm[CONE]
    C0, S0 = math.cosh(out[0] / Tc), math.sinh(out[0] / Tc)
    C1, S1 = math.cosh(out[1] / Tc), math.sinh(out[1] / Tc)
    inside = True
    for j in range(feet.shape[0]):
        x1, v1 = propagate(st[2 * j], st[2 * j + 1], C0, S0, Tc)
        x2 = propagate(-feet[j], v1, C1, S1, Tc)[0]
        inside = inside and _within(x1, m) and _within(feet[j], m) and _within(x2, m)
    return inside


@njit(cache=CACHE)
def _free_plan_inside(st: np.ndarray, lo0: float, prm: np.ndarray, holistic: bool,
                      fast: bool, g: np.ndarray, out: np.ndarray, feet: np.ndarray) -> bool:
    """The plan without the cone (holistic with ``fast``, or sequential with
    the stage-2 grid ``g``) into ``out`` and its footholds into ``feet``;
    whether it stays inside the cone of ``prm`` (its excess and reason then
    written too). Where it does it is the optimum inside, of the plan or of
    each sequential stage (stage 1's ``T_s0`` can be followed inside: by
    this plan's next step)."""
    free = prm.copy()
    free[CONE] = np.inf
    if holistic and st.shape[0] == 2:
        solve_holistic_kernel(st[0], st[1], lo0, free, fast, out)
    elif holistic:
        solve_holistic_3d_kernel(st, lo0, free, fast, out)
    elif st.shape[0] == 2:
        solve_sequential_kernel(st[0], st[1], lo0, free, g, out)
    else:
        solve_sequential_3d_kernel(st, lo0, free, g, out)
    k = 4 if st.shape[0] == 2 else 5
    for j in range(feet.shape[0]):
        feet[j] = out[2 + j]
    if _inside(st, out, feet, prm):
        out[k], out[k + 1] = finish_cone(st, out[0], out[1], feet, 0, prm)
        return True
    return False


@njit(cache=CACHE)
def _cone_holistic(st: np.ndarray, lo0: float, prm: np.ndarray, fast: bool,
                   out: np.ndarray) -> None:
    """The global holistic plan inside the cone of radius ``prm[CONE]`` of a
    state ``(x, xdot)`` or ``(x, xdot, y, ydot)`` (the least-violating plan
    when none is inside): ``out[0:k]`` as the solve without a cone writes
    it (``k`` 4 or 5), then the cone excess and its reason."""
    planes = st.shape[0] // 2
    Tc = prm[TC]
    feet = np.empty(planes)
    # The least radius first: where no plan is inside (that radius is past
    # prm's), the optimum without the cone is not either, and its solve would
    # be thrown away.
    P = _radius(st, lo0, prm)
    # The optimum without the cone, if it stays inside, is the optimum inside
    # (most states of a floor whose cone does not bind): its bits, its speed.
    if P[CONE] == prm[CONE] and _free_plan_inside(st, lo0, prm, True, fast, _NO_GRID, out,
                                                  feet):
        return
    T1, T0 = _search(st, lo0, P, fast)
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
    for j in range(planes):
        v1 = propagate(st[2 * j], st[2 * j + 1], C0, S0, Tc)[1]
        feet[j] = cone_foothold(v1, C1, S1, P[CONE], prm, j, False)
    _write_cone_plan(st, T0, T1, feet, P[CONE], prm, out)


@njit(cache=CACHE)
def _write_cone_plan(st: np.ndarray, T0: float, T1: float, feet: np.ndarray, m: float,
                     prm: np.ndarray, out: np.ndarray) -> None:
    """A plan solved inside the cone of radius ``m`` into ``out`` as the
    solves without a cone write it (its cost under ``prm``), then its cone
    excess and reason (no plan inside where ``m`` is past ``prm``'s)."""
    planes = st.shape[0] // 2
    k = 4 if planes == 1 else 5
    out[0] = T0
    out[1] = T1
    for j in range(planes):
        out[2 + j] = feet[j]
    if planes == 1:
        out[3] = plan_cost(st[0], st[1], T0, T1, feet[0], prm)
    else:
        out[4] = plan_cost_3d(st, T0, T1, feet[0], feet[1], prm)
    out[k], out[k + 1] = finish_cone(st, T0, T1, feet, CONE_NO_PLAN if m != prm[CONE] else 0,
                                     prm)


@njit(cache=CACHE)
def _cone_sequential(st: np.ndarray, lo0: float, prm: np.ndarray, g: np.ndarray,
                     out: np.ndarray) -> None:
    """The sequential plan (paper Alg. 1) inside the cone of radius
    ``prm[CONE]``: stage 1 over the ``T_s0`` a next step can follow inside
    the cone, stage 2 over the ``T_s1`` that stay inside from its end
    velocities, each foothold the ``Q``-weighted least squares within the
    cone's bounds; the least-violating plan when none is inside. ``g``: the
    stage-2 grid of the solve without a cone. Writes as
    :func:`_cone_holistic`."""
    planes = st.shape[0] // 2
    Tc = prm[TC]
    feet = np.empty(planes)
    # A state whose capture point is outside the cone in a plane mostly has
    # no plan inside (half the states of the paper's robot at mu = 0.2): its
    # least radius first. Past prm's, the plan without the cone cannot be
    # inside either (a plan inside is one with T_min's widest windows too)
    # and its solve is skipped; the same plan as after it, as the radius is
    # the same (a margin above rounding keeps any doubt on the long path).
    far = False
    for j in range(planes):
        far = far or abs(st[2 * j] + Tc * st[2 * j + 1]) > prm[CONE]
    P = _radius(st, lo0, prm) if far else prm
    if not far or P[CONE] <= prm[CONE] * (1.0 + 1e-9):
        if _free_plan_inside(st, lo0, prm, False, False, g, out, feet):
            return
        if not far:
            P = _radius(st, lo0, prm)
    m = P[CONE]
    T0 = cone_stage1(st, lo0, m, prm)
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    v = np.empty(planes)
    for j in range(planes):
        v[j] = propagate(st[2 * j], st[2 * j + 1], C0, S0, Tc)[1]
    T1 = cone_stage2(v, m, prm, g)
    C1, S1 = math.cosh(T1 / Tc), math.sinh(T1 / Tc)
    for j in range(planes):
        feet[j] = cone_foothold(v[j], C1, S1, m, prm, j, True)
    _write_cone_plan(st, T0, T1, feet, m, prm, out)


@njit(cache=CACHE)
def solve_holistic_cone_kernel(x: float, xd: float, lo0: float, prm: np.ndarray, fast: bool,
                               out: np.ndarray) -> None:
    """The planar :func:`_cone_holistic`: writes ``(T_s0, T_s1, p, cost,
    cone excess, reason)`` to ``out[0:6]``."""
    st = np.empty(2)
    st[0] = x
    st[1] = xd
    _cone_holistic(st, lo0, prm, fast, out)


@njit(cache=CACHE)
def solve_sequential_cone_kernel(x: float, xd: float, lo0: float, prm: np.ndarray,
                                 g: np.ndarray, out: np.ndarray) -> None:
    """The planar :func:`_cone_sequential` (``g`` as
    :func:`solve_sequential_kernel`'s), written as
    :func:`solve_holistic_cone_kernel`."""
    st = np.empty(2)
    st[0] = x
    st[1] = xd
    _cone_sequential(st, lo0, prm, g, out)


# One batch kernel per approach, as above: rows without a cone (an inf
# radius) take the solves without one, bit for bit. The 2-D and 3-D ones
# share them: out has 6 or 7 columns.
@njit(cache=CACHE, nogil=True)
def solve_holistic_cone_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                     fast: bool, out: np.ndarray) -> None:
    """Holistic plans of every row of ``states`` (2 or 4 columns), each
    inside its row's cone (:func:`_cone_holistic`) or, with an inf radius,
    as the batch kernels without a cone solve it (excess and reason 0);
    ``out`` has shape (n, 6) or (n, 7)."""
    one = prms.shape[0] == 1
    three_d = states.shape[1] == 4
    k = 5 if three_d else 4
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        if prm[CONE] < np.inf:
            _cone_holistic(states[i], lo0[i], prm, fast, out[i])
            continue
        if three_d:
            solve_holistic_3d_kernel(states[i], lo0[i], prm, fast, out[i])
        else:
            solve_holistic_kernel(states[i, 0], states[i, 1], lo0[i], prm, fast, out[i])
        out[i, k] = 0.0
        out[i, k + 1] = 0.0


@njit(cache=CACHE, nogil=True)
def solve_sequential_cone_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                       out: np.ndarray) -> None:
    """:func:`solve_holistic_cone_batch_kernel` for the sequential plans."""
    one = prms.shape[0] == 1
    three_d = states.shape[1] == 4
    k = 5 if three_d else 4
    g = stage2_grid(prms[0], N_SEQ_GRID)
    g_row = 0
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        if not same_stage2_grid(prm, prms[g_row]):
            g = stage2_grid(prm, N_SEQ_GRID)
            g_row = i
        if prm[CONE] < np.inf:
            _cone_sequential(states[i], lo0[i], prm, g, out[i])
            continue
        if three_d:
            solve_sequential_3d_kernel(states[i], lo0[i], prm, g, out[i])
        else:
            solve_sequential_kernel(states[i, 0], states[i, 1], lo0[i], prm, g, out[i])
        out[i, k] = 0.0
        out[i, k + 1] = 0.0


@njit(cache=CACHE)
def cone_footholds_3d(v1x: float, v1y: float, C1: float, S1: float,
                      prm: np.ndarray) -> tuple[float, float]:
    """:func:`footholds_3d` (holistic, ``W2``-weighted) inside the cone of
    radius ``prm[CONE]``: each plane's foothold also within ``|p| <= m`` and
    ``|x_2| <= m`` (the nearest bound where those leave no foothold)."""
    m = prm[CONE]
    return (cone_foothold(v1x, C1, S1, m, prm, 0, False),
            cone_foothold(v1y, C1, S1, m, prm, 1, False))


@njit(cache=CACHE)
def solve_3d_cone_one_kernel(st: np.ndarray, lo0: float, prm: np.ndarray, holistic: bool,
                             fast: bool, g: np.ndarray, out: np.ndarray) -> None:
    """One 3-D plan inside the cone and its end states in one compiled call:
    out[0:7] as :func:`_cone_holistic` (or :func:`_cone_sequential`, ``g``
    its stage-2 grid), out[7:15] the ends of both steps in both planes."""
    if holistic:
        _cone_holistic(st, lo0, prm, fast, out)
    else:
        _cone_sequential(st, lo0, prm, g, out)
    ends = end_states_3d(st, out[0], out[1], out[2], out[3], prm)
    for i in range(8):
        out[7 + i] = ends[i]


# --- 3-D: both planes, one step timing ----------------------------------------

@njit(cache=CACHE)
def solve_holistic_3d_kernel(st: np.ndarray, lo0: float, prm: np.ndarray, fast: bool,
                             out: np.ndarray) -> None:
    """Global 3-D holistic plan of a right-stance state ``(x, xdot, y, ydot)``
    (the search as :func:`solve_holistic_kernel`); writes (T_s0, T_s1, p_x,
    p_y, cost) to out[0:5]."""
    T1, T0 = _search(st, lo0, prm, fast)
    Tc = prm[TC]
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    v1 = propagate(st[0], st[1], C0, S0, Tc)[1]
    w1 = propagate(st[2], st[3], C0, S0, Tc)[1]
    px, py = footholds_3d(v1, w1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm, False)
    out[0] = T0
    out[1] = T1
    out[2] = px
    out[3] = py
    out[4] = plan_cost_3d(st, T0, T1, px, py, prm)


@njit(cache=CACHE)
def solve_sequential_3d_kernel(st: np.ndarray, lo0: float, prm: np.ndarray, g: np.ndarray,
                               out: np.ndarray) -> None:
    """3-D sequential plan: stage 1 ``T_s0`` for both planes' first-step
    error, stage 2 ``T_s1`` for both second-step errors with each foothold the
    Q / Qy-weighted clipped least squares, with the stage-2 grid ``g`` (as
    :func:`solve_sequential_kernel`); writes (T_s0, T_s1, p_x, p_y, cost) to
    out[0:5]."""
    Tc = prm[TC]
    T0 = stage1_T0_3d(st, lo0, prm)
    C0, S0 = math.cosh(T0 / Tc), math.sinh(T0 / Tc)
    v = np.empty(2)
    v[0] = propagate(st[0], st[1], C0, S0, Tc)[1]
    v[1] = propagate(st[2], st[3], C0, S0, Tc)[1]
    T1 = search_T1_stage2_fast(v, prm, g)
    px, py = footholds_3d(v[0], v[1], math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm, True)
    out[0] = T0
    out[1] = T1
    out[2] = px
    out[3] = py
    out[4] = plan_cost_3d(st, T0, T1, px, py, prm)


@njit(cache=CACHE, nogil=True)
def solve_holistic_3d_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                   fast: bool, out: np.ndarray) -> None:
    """Holistic plans of every (right-stance) row of ``states`` (shape
    (n, 4); the search as :func:`solve_holistic_kernel`); ``out`` has shape
    (n, 5); ``prms`` one parameter row for all or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        solve_holistic_3d_kernel(states[i], lo0[i], prm, fast, out[i])


@njit(cache=CACHE, nogil=True)
def solve_sequential_3d_batch_kernel(states: np.ndarray, lo0: np.ndarray, prms: np.ndarray,
                                     out: np.ndarray) -> None:
    """Sequential plans of every (right-stance) row of ``states`` (as
    :func:`solve_holistic_3d_batch_kernel`)."""
    one = prms.shape[0] == 1
    g = stage2_grid(prms[0], N_SEQ_GRID)  # as in solve_sequential_batch_kernel
    g_row = 0
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        if not same_stage2_grid(prm, prms[g_row]):
            g = stage2_grid(prm, N_SEQ_GRID)
            g_row = i
        solve_sequential_3d_kernel(states[i], lo0[i], prm, g, out[i])


@njit(cache=CACHE)
def plan_cost_3d_batch_kernel(states: np.ndarray, plans: np.ndarray, prms: np.ndarray,
                              out: np.ndarray) -> None:
    """:func:`plan_cost_3d` of every row; ``plans`` has columns
    (T_s0, T_s1, p_x, p_y); ``prms`` one parameter row or one per state."""
    one = prms.shape[0] == 1
    for i in range(states.shape[0]):
        prm = prms[0] if one else prms[i]
        out[i] = plan_cost_3d(states[i], plans[i, 0], plans[i, 1], plans[i, 2], plans[i, 3],
                              prm)


@njit(cache=CACHE, inline="always")
def _with_ends_3d(st: np.ndarray, prm: np.ndarray, out: np.ndarray) -> None:
    ends = end_states_3d(st, out[0], out[1], out[2], out[3], prm)
    for i in range(8):
        out[5 + i] = ends[i]


@njit(cache=CACHE)
def solve_holistic_3d_one_kernel(st: np.ndarray, lo0: float, prm: np.ndarray, fast: bool,
                                 out: np.ndarray) -> None:
    """One 3-D holistic plan and its end states in one compiled call (a
    scalar solve pays numba's dispatch once): out[0:5] as the solve kernels,
    out[5:13] the ends of both steps in both planes (:func:`end_states_3d`)."""
    solve_holistic_3d_kernel(st, lo0, prm, fast, out)
    _with_ends_3d(st, prm, out)


@njit(cache=CACHE)
def solve_sequential_3d_one_kernel(st: np.ndarray, lo0: float, prm: np.ndarray, g: np.ndarray,
                                   out: np.ndarray) -> None:
    """:func:`solve_holistic_3d_one_kernel` for the sequential plan, with the
    stage-2 grid ``g`` (:func:`stage2_grid_of`)."""
    solve_sequential_3d_kernel(st, lo0, prm, g, out)
    _with_ends_3d(st, prm, out)
