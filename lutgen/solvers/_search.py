"""The one-dimensional searches over ``T_s1``: the holistic search of
``H(T_s1) = min over (T_s0, p)`` and the sequential stage 2.

Pure numerics: no I/O. The state is an array: ``(x, xdot)`` for the 2-D
problem, ``(x, xdot, y, ydot)`` for the 3-D one; the searches are the same.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._cone import cone_stage2_value, cone_stage2_value_at, cone_T_hi, cone_window_top
from ._inner import inner_any, inner_T0_any
from ._lip import (
    CACHE,
    CONE,
    LMAX,
    LYMAX,
    LYMIN,
    PLO,
    QV,
    QX,
    QYV,
    QYX,
    TC,
    TMAX,
    TMIN,
    VD,
    VYL,
    W2V,
    W2X,
    W2YV,
    W2YX,
    XD,
    YL,
    seq_stage2_any,
    seq_stage2_cs_any,
    seq_stage2_dc_any,
    seq_stage2_grid_any,
)
from ._roots import quartic_roots

# Candidate intervals refined per solve, best first.
N_REFINE = 3
# T_s1 grid of the sequential stage 2 (a cheap objective; Brent refines),
# over [T_min, T_max], or inside a friction cone over its span.
N_SEQ_GRID = 57
_XTOL = 1e-11
# The fast holistic search's T_s1 grid has its points at the fractions
# (e^(G s) - 1) / (e^G - 1), s = 0 .. 1 uniform, of [T_min, T_max]: its
# intervals grow by e^(G / (n - 1)) from T_min on. H has its narrow dips
# beside T_min (short next steps, footholds at their bounds), which a
# uniform grid this coarse misses (benchmarks/validate_global.py checks
# this one against an 801-point grid).
_GEO = 2.0
# The kernels pass some integers as np.int64: numba types a literal int as a
# type of its own and would compile the callee once more for it.
Int = int | np.int64
# A change of the inner optimum T_s0 between neighbouring T_s1 grid points
# larger than this [s] is taken as a jump between basins.
_JUMP = 0.05

_GOLDEN = 0.3819660112501051
# Brent's bounded minimisation, written once and driven by its callers (one
# per objective, so that a sequential solve compiles nothing of the holistic
# inner problem): the state is the tuple (a, b, x, w, v, f(x), f(w), f(v), d,
# e, steps), x the best point so far, the bracket [a, b]; at most 200 steps
# to _XTOL + 1e-10 |x|.


@njit(cache=CACHE, inline="always")
def _brent_init(a: float, b: float, fx: float) -> tuple[float, ...]:
    """The state at the first point ``a + golden (b - a)``, whose value is
    ``fx``."""
    xm = a + _GOLDEN * (b - a)
    return (a, b, xm, xm, xm, fx, fx, fx, 0.0, 0.0, 0.0)


@njit(cache=CACHE, inline="always")
def _brent_next(s: tuple[float, ...]) -> tuple[tuple[float, ...], float]:
    """The state and the next point to evaluate, or NaN when converged (or
    after 200 steps): then ``s[2]`` is the minimiser and ``s[5]`` its value."""
    a, b, xm, w, v, fx, fw, fv, d, e, n = s
    mid = 0.5 * (a + b)
    tol1 = _XTOL + 1e-10 * abs(xm)
    tol2 = 2.0 * tol1
    if n >= 200.0 or abs(xm - mid) <= tol2 - 0.5 * (b - a):
        return s, math.nan
    use_golden = True
    if abs(e) > tol1:
        r = (xm - w) * (fx - fv)
        q = (xm - v) * (fx - fw)
        pp = (xm - v) * q - (xm - w) * r
        q = 2.0 * (q - r)
        if q > 0.0:
            pp = -pp
        q = abs(q)
        etemp = e
        e = d
        if abs(pp) < abs(0.5 * q * etemp) and pp > q * (a - xm) and pp < q * (b - xm):
            d = pp / q
            u = xm + d
            if u - a < tol2 or b - u < tol2:
                d = tol1 if mid >= xm else -tol1
            use_golden = False
    if use_golden:
        e = (a - xm) if xm >= mid else (b - xm)
        d = _GOLDEN * e
    if abs(d) >= tol1:
        u = xm + d
    else:
        u = xm + (tol1 if d > 0 else -tol1)
    return (a, b, xm, w, v, fx, fw, fv, d, e, n + 1.0), u


@njit(cache=CACHE, inline="always")
def _brent_take(s: tuple[float, ...], u: float, fu: float) -> tuple[float, ...]:
    """The state after the value ``fu`` at the point ``u``."""
    a, b, xm, w, v, fx, fw, fv, d, e, n = s
    if fu <= fx:
        if u >= xm:
            a = xm
        else:
            b = xm
        return (a, b, u, xm, w, fu, fx, fw, d, e, n)
    if u < xm:
        a = u
    else:
        b = u
    if fu <= fw or w == xm:
        return (a, b, xm, u, w, fx, fu, fw, d, e, n)
    if fu <= fv or v == xm or v == w:
        return (a, b, xm, w, u, fx, fw, fu, d, e, n)
    return (a, b, xm, w, v, fx, fw, fv, d, e, n)


@njit(cache=CACHE)
def _brent_H(st: np.ndarray, lo0: float, prm: np.ndarray, a: float,
             b: float) -> tuple[float, float]:
    """Bounded Brent minimisation of H(T_s1) on [a, b]; returns (T_s1, H)."""
    s = _brent_init(a, b, inner_T0_any(st, a + _GOLDEN * (b - a), lo0, prm)[0])
    while True:
        s, u = _brent_next(s)
        if u != u:
            return s[2], s[5]
        s = _brent_take(s, u, inner_T0_any(st, u, lo0, prm)[0])


@njit(cache=CACHE)
def _brent_stage2(v1: np.ndarray, prm: np.ndarray, a: float, b: float,
                  cases: Int) -> tuple[float, float]:
    """Bounded Brent minimisation of the sequential stage-2 cost from the
    end-of-step velocities ``v1`` on [a, b], the footholds' cases decided
    (``cases`` -1) or imposed (:func:`lutgen.solvers._lip.seq_stage2_dc_any`);
    returns (T_s1, value)."""
    s = _brent_init(a, b, _stage2_value(v1, a + _GOLDEN * (b - a), prm, cases))
    while True:
        s, u = _brent_next(s)
        if u != u:
            return s[2], s[5]
        s = _brent_take(s, u, _stage2_value(v1, u, prm, cases))


@njit(cache=CACHE, inline="always")
def _stage2_value(v1: np.ndarray, T1: float, prm: np.ndarray, cases: Int) -> float:
    """The stage-2 cost at ``T1``: :func:`seq_stage2_any`, or with the cases imposed."""
    if cases < 0:
        return seq_stage2_any(v1, T1, prm)
    Tc = prm[TC]
    return seq_stage2_dc_any(v1, math.cosh(T1 / Tc), math.sinh(T1 / Tc), prm, cases)[0]


@njit(cache=CACHE)
def stage2_grid(prm: np.ndarray, n_grid: int) -> np.ndarray:
    """The ``T_s1`` grid of the sequential stage 2 over [T_min, T_max] and
    the cosh and sinh of ``T_s1 / T_c`` at its points: rows ``(T_s1, C1,
    S1, T_c S1, S1 / T_c, (S1 / T_c)^2)``, shape ``(6, n_grid)`` (the last
    three for :func:`lutgen.solvers._lip.seq_stage2_grid_any`). They depend
    on ``T_c``, ``T_min`` and ``T_max`` alone, so that a batch of solves
    computes them once."""
    T_min = prm[TMIN]
    T_max = prm[TMAX]
    Tc = prm[TC]
    g = np.empty((6, n_grid))
    for i in range(n_grid):
        T = T_min + (T_max - T_min) * i / (n_grid - 1)
        g[0, i] = T
        g[1, i] = math.cosh(T / Tc)
        g[2, i] = math.sinh(T / Tc)
        g[3, i] = Tc * g[2, i]
        g[4, i] = g[2, i] / Tc
        g[5, i] = g[4, i] * g[4, i]
    return g


@njit(cache=CACHE, inline="always")
def same_stage2_grid(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the parameter rows ``a`` and ``b`` have the same
    :func:`stage2_grid`."""
    return a[TC] == b[TC] and a[TMIN] == b[TMIN] and a[TMAX] == b[TMAX]


@njit(cache=CACHE)
def _best_first(keys: np.ndarray, k: int) -> np.ndarray:
    """The indices of the ``k`` smallest ``keys``, smallest first: the first
    ``k`` of ``np.argsort(keys)`` (NaN last, ties in index order, as numba's
    argsort orders fewer than 16 keys), without compiling a sort."""
    n = keys.shape[0]
    k = min(k, n)
    out = np.empty(k, dtype=np.int64)
    for j in range(k):
        best = -1
        for i in range(n):
            taken = False
            for m in range(j):
                if out[m] == i:
                    taken = True
            if taken:
                continue
            if best < 0:
                best = i
            else:
                a = keys[i]
                b = keys[best]
                if a < b or (np.isnan(b) and not np.isnan(a)):
                    best = i
        out[j] = best
    return out


@njit(cache=CACHE, inline="always")
def _grid_minima(vals: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    """The local minima of the grid values ``vals``, best first:
    ``(candidates, count, order)``. No candidate means every value is NaN:
    a state so far out that the LIP overflows (no finite state whose values
    are finite gets there)."""
    n_grid = vals.shape[0]
    cand = np.empty(n_grid, dtype=np.int64)
    nc = 0
    for i in range(n_grid):
        left = vals[i - 1] if i > 0 else np.inf
        right = vals[i + 1] if i < n_grid - 1 else np.inf
        if vals[i] <= left and vals[i] <= right:
            cand[nc] = i
            nc += 1
    return cand, nc, _best_first(vals[cand[:nc]], N_REFINE)


@njit(cache=CACHE, inline="always")
def _stage2_minima(v1: np.ndarray, prm: np.ndarray,
                   g: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """The stage-2 cost on the grid ``g`` and its local minima, best first:
    ``(values, candidates, count, order)`` (:func:`_grid_minima`)."""
    n_grid = g.shape[1]
    vals = np.empty(n_grid)
    for i in range(n_grid):
        vals[i] = seq_stage2_cs_any(v1, g[1, i], g[2, i], prm)
    cand, nc, order = _grid_minima(vals)
    return vals, cand, nc, order


@njit(cache=CACHE)
def search_T1_stage2_on(v1: np.ndarray, prm: np.ndarray, g: np.ndarray) -> float:
    """The sequential stage 2 over T_s1 in [T_min, T_max] from the
    end-of-step velocities ``v1`` (``(xdot_1,)``, or ``(xdot_1, ydot_1)``):
    the grid ``g`` of :func:`stage2_grid` (its cosh and sinh computed once
    for many solves: the same values as computed here), then Brent on the
    best grid minima; returns the best T_s1 found (the holistic search has
    its own, derivative-based one).

    Stage 2 is unimodal per the paper; ``tests/test_solvers.py`` checks the
    result against a dense 4001-point grid."""
    T_min = prm[TMIN]
    if not prm[TMAX] > T_min:
        return T_min
    n_grid = g.shape[1]
    grid = g[0]
    vals, cand, nc, order = _stage2_minima(v1, prm, g)
    if nc == 0:
        return T_min
    best_T1 = grid[cand[order[0]]]
    best_f = vals[cand[order[0]]]
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        a = grid[max(i - 1, 0)]
        b = grid[min(i + 1, n_grid - 1)]
        T1, f = _brent_stage2(v1, prm, a, b, np.int64(-1))
        if f < best_f:
            best_f = f
            best_T1 = T1
    return best_T1


@njit(cache=CACHE)
def _falsi_stage2(v1: np.ndarray, prm: np.ndarray, a: float, b: float, ga: float,
                  gb: float, cases: Int) -> tuple[float, float]:
    """Root of the stage-2 cost's derivative on [a, b] where it goes from
    negative (``ga``) to positive (``gb``), by Illinois false position to
    :data:`_XTOL`, the footholds' cases decided (``cases`` -1) or imposed
    (the cost of one piece between clip breakpoints, smooth up to its
    ends); returns (T_s1, cost)."""
    Tc = prm[TC]
    side = 0
    t = a
    J = np.inf
    for _ in range(60):
        t = (a * gb - b * ga) / (gb - ga)
        if not a < t < b:
            t = 0.5 * (a + b)
        # cosh and sinh from one exp (t >= T_min > 0: no cancellation to fear)
        u = math.exp(t / Tc)
        iu = 1.0 / u
        J, g, _c = seq_stage2_dc_any(v1, 0.5 * (u + iu), 0.5 * (u - iu), prm, cases)
        if g < 0.0:
            a, ga = t, g
            if side == -1:
                gb *= 0.5
            side = -1
        elif g > 0.0:
            b, gb = t, g
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            break
        if b - a <= _XTOL:
            break
    return t, J


@njit(cache=CACHE, inline="always")
def _own_q(v1: np.ndarray, prm: np.ndarray, plane: int) -> bool:
    """Whether plane 0 (sagittal) or 1 (lateral, 3-D only) weighs its
    foothold by a ``Q`` other than its cost's ``W2``."""
    if plane == 0:
        return prm[QX] != prm[W2X] or prm[QV] != prm[W2V]
    return v1.shape[0] == 2 and (prm[QYX] != prm[W2YX] or prm[QYV] != prm[W2YV])


@njit(cache=CACHE)
def _plane_knots(v1: float, qx: float, qv: float, tx: float, tv: float, lo: float, hi: float,
                 Tc: float, ulo: float, uhi: float, out: np.ndarray, n: Int) -> Int:
    """The ``u = exp(T_s1 / T_c)`` in (ulo, uhi) where one plane's
    least-squares foothold ``N / D`` (:func:`lutgen.solvers._lip.p_ls_to`)
    equals ``lo`` or ``hi``. With ``C = (u + 1/u) / 2``, ``S = (u - 1/u) / 2``,
    ``4 u^2 (N - b D)`` is the quartic ``(al - b k) u^4 - 2 (qx tx + be) u^3
    - 2 b (qx - ga) u^2 + 2 (be - qx tx) u - al - b k`` with ``al = v1 (qx
    T_c + qv / T_c)``, ``be = qv tv / T_c``, ``ga = qv / T_c^2``, ``k = qx +
    ga``."""
    al = v1 * (qx * Tc + qv / Tc)
    be = qv * tv / Tc
    ga = qv / (Tc * Tc)
    k = qx + ga
    for b in (lo, hi):
        n = quartic_roots(al - b * k, -2.0 * (qx * tx + be), -2.0 * b * (qx - ga),
                          2.0 * (be - qx * tx), -al - b * k, ulo, uhi, out, n)
    return n


@njit(cache=CACHE)
def _clip_knots(v1: np.ndarray, prm: np.ndarray, out: np.ndarray) -> Int:
    """The ``T_s1`` in (T_min, T_max) where a plane's foothold meets a bound
    (every plane with ``Q`` other than ``W2``), sorted, in ``out``; returns
    their count (at most 16)."""
    Tc = prm[TC]
    ulo = math.exp(prm[TMIN] / Tc)
    uhi = math.exp(prm[TMAX] / Tc)
    n: Int = np.int64(0)  # not a literal 0: quartic_roots compiles once
    if _own_q(v1, prm, 0):
        n = _plane_knots(v1[0], prm[QX], prm[QV], prm[XD], prm[VD], prm[PLO], prm[LMAX], Tc,
                         ulo, uhi, out, n)
    if _own_q(v1, prm, 1):
        n = _plane_knots(v1[1], prm[QYX], prm[QYV], prm[YL], prm[VYL], prm[LYMIN],
                         prm[LYMAX], Tc, ulo, uhi, out, n)
    for i in range(n):
        out[i] = Tc * math.log(out[i])
    for i in range(1, n):  # insertion sort: a few
        x = out[i]
        j = i - 1
        while j >= 0 and out[j] > x:
            out[j + 1] = out[j]
            j -= 1
        out[j + 1] = x
    return n


@njit(cache=CACHE)
def _search_pieces(v1: np.ndarray, prm: np.ndarray, g: np.ndarray, kn: np.ndarray,
                   nk: Int) -> float:
    """The stage 2 with clip breakpoints ``kn[:nk]`` (sorted, inside the
    grid's span): the grid points and the breakpoints in order, each with
    its cost and the cost's slope from the left and from the right (the
    same but at a breakpoint, where each side takes the cases of the
    footholds on its piece); every interval whose slopes turn from negative
    to positive is refined by false position, one whose Hermite fit dips
    inside by Brent, each with its piece's cases, the best
    :data:`N_REFINE` first; the least cost found wins (a breakpoint
    included: the minimum can sit on a kink)."""
    Tc = prm[TC]
    # np.int64: a literal -1 would compile the callees once more for its type
    auto = np.int64(-1)
    n_grid = g.shape[1]
    m_max = n_grid + nk
    T = np.empty(m_max)
    J = np.empty(m_max)
    gl = np.empty(m_max)
    gr = np.empty(m_max)
    cs = np.empty(m_max, dtype=np.int64)  # the cases of the interval right of each point
    knot = np.zeros(m_max, dtype=np.bool_)
    m = 0
    k = 0
    for i in range(n_grid):
        while k < nk and kn[k] < g[0, i]:
            if m > 0 and kn[k] > T[m - 1]:  # inside the grid's span; twice is once
                T[m] = kn[k]
                knot[m] = True
                m += 1
            k += 1
        while k < nk and kn[k] == g[0, i]:
            k += 1
        J[m], gl[m], cs[m] = seq_stage2_dc_any(v1, g[1, i], g[2, i], prm, auto)
        gr[m] = gl[m]
        T[m] = g[0, i]
        m += 1
    for i in range(1, m - 1):
        if not knot[i]:
            continue
        # each side's cases: its grid neighbour's, or at the middle of the piece
        if knot[i - 1]:
            t = 0.5 * (T[i - 1] + T[i])
            left = seq_stage2_dc_any(v1, math.cosh(t / Tc), math.sinh(t / Tc), prm, auto)[2]
        else:
            left = cs[i - 1]
        if knot[i + 1]:
            t = 0.5 * (T[i] + T[i + 1])
            right = seq_stage2_dc_any(v1, math.cosh(t / Tc), math.sinh(t / Tc), prm, auto)[2]
        else:
            right = cs[i + 1]
        C1 = math.cosh(T[i] / Tc)
        S1 = math.sinh(T[i] / Tc)
        J[i], gl[i], _c = seq_stage2_dc_any(v1, C1, S1, prm, left)
        gr[i] = seq_stage2_dc_any(v1, C1, S1, prm, right)[1]
        cs[i] = right
    best_T1 = T[0]
    best_f = J[0]
    for i in range(1, m):
        if J[i] < best_f:
            best_f = J[i]
            best_T1 = T[i]
    cand = np.empty(m, dtype=np.int64)
    key = np.empty(m)
    nc = 0
    for i in range(m - 1):
        if (gr[i] < 0.0 < gl[i + 1]) or not math.isnan(
                _hermite_min(J[i], J[i + 1], gr[i], gl[i + 1], T[i + 1] - T[i])):
            cand[nc] = i
            key[nc] = min(J[i], J[i + 1])
            nc += 1
    order = _best_first(key[:nc], N_REFINE)
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        if gr[i] < 0.0 < gl[i + 1]:
            T1, f = _falsi_stage2(v1, prm, T[i], T[i + 1], gr[i], gl[i + 1], cs[i])
        else:
            T1, f = _brent_stage2(v1, prm, T[i], T[i + 1], cs[i])
        if f < best_f:
            best_f = f
            best_T1 = T1
    return best_T1


@njit(cache=CACHE)
def search_T1_stage2_fast(v1: np.ndarray, prm: np.ndarray, g: np.ndarray) -> float:
    """The sequential stage 2 of a live solve: :func:`search_T1_stage2_on`'s
    grid and candidates (the values from the grid's stored rows,
    :func:`lutgen.solvers._lip.seq_stage2_grid_any`), each refined by false
    position on the cost's exact derivative
    (:func:`lutgen.solvers._lip.seq_stage2_dc_any`) instead of Brent on its
    values. Near a minimum the values differ by less than their rounding
    once ``|T_s1 - T*|`` is below ~1e-8 s, so Brent ends on golden steps (~40
    evaluations); the derivative is linear there and false position reaches
    1e-11 s in ~6. The grid's derivatives say which side of a grid minimum
    holds the stationary point; a minimum with no sign change beside it (two
    stationary points in one grid interval) falls back to Brent.

    With a foothold weight ``Q`` other than ``W2`` in a plane, the cost has
    kinks where that plane's foothold meets a bound, and between two of them
    a dip narrower than the grid can hold the minimum. Those breakpoints are
    found exactly (:func:`_clip_knots`) and the search is then made piece by
    piece (:func:`_search_pieces`). With ``Q = W2`` the clipped foothold is
    the exact minimiser in the cost's own norm, so the cost is
    continuously differentiable (Danskin) and has no such dips.

    The tables' touchdown arrays keep :func:`search_T1_stage2_on`: their bits
    do not change; the two agree to 1e-9 in cost (tests/test_solvers.py)."""
    T_min = prm[TMIN]
    if not prm[TMAX] > T_min:
        return T_min
    if _own_q(v1, prm, 0) or _own_q(v1, prm, 1):
        kn = np.empty(16)
        nk = _clip_knots(v1, prm, kn)
        if nk:
            return _search_pieces(v1, prm, g, kn, nk)
    auto = np.int64(-1)  # the cases decided (not a literal: see _search_pieces)
    n_grid = g.shape[1]
    grid = g[0]
    vals = np.empty(n_grid)
    for i in range(n_grid):
        vals[i] = seq_stage2_grid_any(v1, g, i, prm)
    cand, nc, order = _grid_minima(vals)
    if nc == 0:
        return T_min
    best_T1 = grid[cand[order[0]]]
    best_f = vals[cand[order[0]]]
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        # the derivative at the grid minimum says on which side of it the
        # stationary point is; only there and at that neighbour is it needed
        di = seq_stage2_dc_any(v1, g[1, i], g[2, i], prm, auto)[1]
        if di == 0.0:
            continue
        k = i + 1 if di < 0.0 else i - 1
        if k < 0 or k >= n_grid:  # rising at T_min or falling at T_max: the bound
            continue
        dk = seq_stage2_dc_any(v1, g[1, k], g[2, k], prm, auto)[1]
        a, b, ga, gb = (i, k, di, dk) if k > i else (k, i, dk, di)
        if ga < 0.0 < gb:
            T1, f = _falsi_stage2(v1, prm, grid[a], grid[b], ga, gb, auto)
        else:  # no sign change beside it: a kink, or two stationary points
            T1, f = _brent_stage2(v1, prm, grid[max(i - 1, 0)], grid[min(i + 1, n_grid - 1)],
                                  auto)
        if f < best_f:
            best_f = f
            best_T1 = T1
    return best_T1


@njit(cache=CACHE)
def _falsi_dH(st: np.ndarray, lo0: float, prm: np.ndarray, a: float, b: float, Ha: float,
              Hb: float, ga: float, gb: float, fast: bool) -> tuple[float, float, float]:
    """Root of dH/dT_s1 on [a, b] where it goes from negative (``ga``) to
    positive (``gb``), ``Ha`` and ``Hb`` the values of H there; returns
    ``(T_s1, H, T_s0)`` at the last point evaluated.

    Not ``fast`` (the tables' search): Illinois false position until the
    bracket is within :data:`_XTOL`. ``fast``: the first point is the
    minimum of the cubic Hermite fit of (H, H') on [a, b]; the end kept
    twice is scaled by Anderson-Bjorck's ``m = 1 - g_new / g_old``, at
    least 0.5 (Illinois' factor: at a kink of H, where ``m`` is near 0, a
    smaller one stalls the steps); and it also stops when the secant's
    estimate of the distance to the root, ``|g| (b - a) / |g_b - g_a|``, is
    within :data:`_XTOL` (the scaled ends only make it larger).
    """
    side = 0
    t = a
    if fast:
        s = _hermite_min(Ha, Hb, ga, gb, b - a)
        t = a + s * (b - a) if s == s else a
    H = np.inf
    T0 = 0.0
    for it in range(60):
        if it > 0 or not fast:
            t = (a * gb - b * ga) / (gb - ga)
        if not a < t < b:
            t = 0.5 * (a + b)
        H, T0, g = inner_T0_any(st, t, lo0, prm)
        if g < 0.0:
            if side == -1:
                gb *= max(1.0 - g / ga, 0.5) if fast else 0.5
            a, ga = t, g
            side = -1
        elif g > 0.0:
            if side == 1:
                ga *= max(1.0 - g / gb, 0.5) if fast else 0.5
            b, gb = t, g
            side = 1
        else:
            break
        if b - a <= _XTOL or (fast and abs(g) * (b - a) <= _XTOL * abs(gb - ga)):
            break
    return t, H, T0


@njit(cache=CACHE)
def _hermite_min(H0: float, H1: float, g0: float, g1: float, h: float) -> float:
    """Where the cubic Hermite interpolant of (H, H') on an interval of
    length h has a local minimum strictly inside it, as a fraction of the
    interval in (0, 1); NaN where it has none (a cubic has at most one)."""
    m0 = g0 * h
    m1 = g1 * h
    A = 6.0 * H0 + 3.0 * m0 - 6.0 * H1 + 3.0 * m1
    B = -6.0 * H0 - 4.0 * m0 + 6.0 * H1 - 2.0 * m1
    C = m0
    if A == 0.0:
        if B > 0.0 and 0.0 < -C / B < 1.0:
            return -C / B
        return math.nan
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return math.nan
    sq = math.sqrt(disc)
    for t in ((-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)):
        if 0.0 < t < 1.0 and 2.0 * A * t + B > 0.0:
            return t
    return math.nan


@njit(cache=CACHE)
def search_T1_holistic(st: np.ndarray, lo0: float, prm: np.ndarray, n_grid: int,
                       fast: bool) -> tuple[float, float]:
    """Global search of H(T_s1) = min over (T_s0, p) on [T_min, T_max];
    returns ``(T_s1, T_s0)``, ``T_s0`` the inner optimum at that ``T_s1``.

    H is evaluated with its exact derivative on ``n_grid`` points; every grid
    interval where dH/dT_s1 turns from negative to positive holds a local
    minimum and is refined by false position (H's kinks, where the inner
    optimum jumps, only ever turn the derivative down, so they cannot hide a
    minimum there). A grid minimum without such a sign change falls back to
    Brent. Not ``fast`` (the tables' search) the grid is uniform; ``fast``
    it is denser towards T_min (:data:`_GEO`) and the false position starts
    from the Hermite fit (:func:`_falsi_dH`).
    """
    T_min = prm[TMIN]
    # the grid's span: up to T_max, or inside a friction cone to the longest
    # next step that can stay inside it (beyond, no plan is)
    T_top = prm[TMAX]
    if prm[CONE] < np.inf:
        T_top = cone_T_hi(st, lo0, prm)
    if not T_top > T_min:
        return T_min, inner_T0_any(st, T_min, lo0, prm)[1]
    ulo = math.exp(lo0 / prm[TC])
    uhi = math.exp(prm[TMAX] / prm[TC])
    grid = np.empty(n_grid)
    H = np.empty(n_grid)
    dH = np.empty(n_grid)
    T0 = np.empty(n_grid)
    # the fast grid's e^(G s) by products of e^(G / (n - 1))
    r = math.exp(_GEO / (n_grid - 1)) if fast else 1.0
    den = math.exp(_GEO) - 1.0
    q = 1.0
    for i in range(n_grid):
        if not fast:
            grid[i] = T_min + (T_top - T_min) * i / (n_grid - 1)
        elif i == n_grid - 1:
            grid[i] = T_top
        else:
            grid[i] = T_min + (T_top - T_min) * (q - 1.0) / den
            q *= r
        H[i], T0[i], dH[i] = inner_any(st, grid[i], lo0, ulo, uhi, prm)
    ib = np.argmin(H)
    best_T1 = grid[ib]
    best_H = H[ib]
    best_T0 = T0[ib]
    # candidate intervals, best first
    cand = np.empty(n_grid, dtype=np.int64)
    key = np.empty(n_grid)
    nc = 0
    for i in range(n_grid - 1):
        # A smooth minimum (derivative sign change), or a descent into an
        # interval where the inner optimum jumps: a kink can hide a minimum
        # just before it.
        # A cubic Hermite fit with an interior minimum flags two stationary
        # points closer than the grid spacing.
        if (dH[i] < 0.0 and (
            dH[i + 1] > 0.0 or H[i] <= H[i + 1] or abs(T0[i + 1] - T0[i]) > _JUMP
        )) or not math.isnan(_hermite_min(H[i], H[i + 1], dH[i], dH[i + 1],
                                          grid[i + 1] - grid[i])):
            cand[nc] = i
            key[nc] = min(H[i], H[i + 1])
            nc += 1
    order = _best_first(key[:nc], N_REFINE)
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        if dH[i] < 0.0 < dH[i + 1]:
            T1, f, t0 = _falsi_dH(st, lo0, prm, grid[i], grid[i + 1], H[i], H[i + 1], dH[i],
                                  dH[i + 1], fast)
        else:
            T1, f = _brent_H(st, lo0, prm, grid[i], grid[i + 1])
            t0 = math.nan  # computed only if it is the best
        if f < best_H:
            best_H = f
            best_T1 = T1
            best_T0 = t0 if t0 == t0 else inner_T0_any(st, T1, lo0, prm)[1]
    return best_T1, best_T0


@njit(cache=CACHE)
def cone_stage2(v1: np.ndarray, m: float, prm: np.ndarray, g: np.ndarray) -> float:
    """The sequential stage 2 inside the cone of radius ``m`` from the end
    velocities ``v1`` (``(xdot_1,)`` or ``(xdot_1, ydot_1)``): ``T_s1`` over
    ``[T_min, T_hi]`` (the ``T_s1`` whose windows hold ``v1``), by a grid and
    bounded Brent around its best local minima. ``g``: the stage-2 grid
    without a cone (:func:`stage2_grid`), whose points and ``cosh``,
    ``sinh`` these are where ``T_hi = T_max``."""
    T_min = prm[TMIN]
    hi = cone_window_top(v1, m, prm)
    if not hi > T_min:
        return T_min
    n = N_SEQ_GRID
    grid = np.empty(n)
    vals = np.empty(n)
    # the whole span (every window holds v1 at T_max, as where the cone
    # binds in stage 1 alone): the grid's points are g's, to the bit, but
    # the last (T_max itself)
    full = hi == prm[TMAX] and g.shape[1] == n
    for i in range(n):
        grid[i] = hi if i == n - 1 else T_min + (hi - T_min) * i / (n - 1)
        if full and i < n - 1:
            vals[i] = cone_stage2_value_at(v1, g[1, i], g[2, i], m, prm)
        else:
            vals[i] = cone_stage2_value(v1, grid[i], m, prm)
    ib = 0
    for i in range(1, n):
        if vals[i] < vals[ib]:
            ib = i
    best_T1 = grid[ib]
    best_f = vals[ib]
    cand, nc, order = _grid_minima(vals)
    for j in range(min(N_REFINE, nc)):
        i = cand[order[j]]
        a = grid[max(i - 1, 0)]
        b = grid[min(i + 1, n - 1)]
        s = _brent_init(a, b, cone_stage2_value(v1, a + _GOLDEN * (b - a), m, prm))
        while True:
            s, t = _brent_next(s)
            if t != t:
                break
            s = _brent_take(s, t, cone_stage2_value(v1, t, m, prm))
        if s[5] < best_f:
            best_f = s[5]
            best_T1 = s[2]
    return best_T1
