"""The one-dimensional searches over ``T_s1``: the holistic search of
``H(T_s1) = min over (T_s0, p)`` and the sequential stage 2.

Pure numerics: no I/O. The state is an array: ``(x, xdot)`` for the 2-D
problem, ``(x, xdot, y, ydot)`` for the 3-D one; the searches are the same.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._inner import inner_any, inner_T0_any
from ._lip import (
    CACHE,
    TC,
    TMAX,
    TMIN,
    seq_stage2_any,
    seq_stage2_cs_any,
    seq_stage2_d_cs_any,
)

# Candidate intervals refined per solve, best first.
N_REFINE = 3
_XTOL = 1e-11
# The fast holistic search's T_s1 grid has its points at the fractions
# (e^(G s) - 1) / (e^G - 1), s = 0 .. 1 uniform, of [T_min, T_max]: its
# intervals grow by e^(G / (n - 1)) from T_min on. H has its narrow dips
# beside T_min (short next steps, footholds at their bounds), where uniform
# 13- to 21-point grids miss some that this one finds
# (benchmarks/validate_global.py).
_GEO = 2.0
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
def _brent_stage2(v1: np.ndarray, prm: np.ndarray, a: float, b: float) -> tuple[float, float]:
    """Bounded Brent minimisation of the sequential stage-2 cost from the
    end-of-step velocities ``v1`` on [a, b]; returns (T_s1, value)."""
    s = _brent_init(a, b, seq_stage2_any(v1, a + _GOLDEN * (b - a), prm))
    while True:
        s, u = _brent_next(s)
        if u != u:
            return s[2], s[5]
        s = _brent_take(s, u, seq_stage2_any(v1, u, prm))


@njit(cache=CACHE)
def stage2_grid(prm: np.ndarray, n_grid: int) -> np.ndarray:
    """The ``T_s1`` grid of the sequential stage 2 over [T_min, T_max] and
    the cosh and sinh of ``T_s1 / T_c`` at its points: rows ``(T_s1, C1,
    S1)``, shape ``(3, n_grid)``. They depend on ``T_c``, ``T_min`` and
    ``T_max`` alone, so that a batch of solves computes them once."""
    T_min = prm[TMIN]
    T_max = prm[TMAX]
    Tc = prm[TC]
    g = np.empty((3, n_grid))
    for i in range(n_grid):
        T = T_min + (T_max - T_min) * i / (n_grid - 1)
        g[0, i] = T
        g[1, i] = math.cosh(T / Tc)
        g[2, i] = math.sinh(T / Tc)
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
def _stage2_minima(v1: np.ndarray, prm: np.ndarray,
                   g: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """The stage-2 cost on the grid ``g`` and its local minima, best first:
    ``(values, candidates, count, order)``. No candidate means every value
    is NaN: a state so far out that the LIP overflows (no finite state whose
    values are finite gets there)."""
    n_grid = g.shape[1]
    vals = np.empty(n_grid)
    for i in range(n_grid):
        vals[i] = seq_stage2_cs_any(v1, g[1, i], g[2, i], prm)
    cand = np.empty(n_grid, dtype=np.int64)
    nc = 0
    for i in range(n_grid):
        left = vals[i - 1] if i > 0 else np.inf
        right = vals[i + 1] if i < n_grid - 1 else np.inf
        if vals[i] <= left and vals[i] <= right:
            cand[nc] = i
            nc += 1
    return vals, cand, nc, _best_first(vals[cand[:nc]], N_REFINE)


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
        T1, f = _brent_stage2(v1, prm, a, b)
        if f < best_f:
            best_f = f
            best_T1 = T1
    return best_T1


@njit(cache=CACHE)
def _falsi_stage2(v1: np.ndarray, prm: np.ndarray, a: float, b: float, ga: float,
                  gb: float) -> tuple[float, float]:
    """Root of the stage-2 cost's derivative on [a, b] where it goes from
    negative (``ga``) to positive (``gb``), by Illinois false position to
    :data:`_XTOL`; returns (T_s1, cost)."""
    Tc = prm[TC]
    side = 0
    t = a
    J = np.inf
    for _ in range(60):
        t = (a * gb - b * ga) / (gb - ga)
        if not a < t < b:
            t = 0.5 * (a + b)
        J, g = seq_stage2_d_cs_any(v1, math.cosh(t / Tc), math.sinh(t / Tc), prm)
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


# not inlined: called a few times a solve, it would otherwise be compiled
# into each call site, both planes' derivative at each
@njit(cache=CACHE)
def _stage2_slope(v1: np.ndarray, C1: float, S1: float, prm: np.ndarray) -> float:
    """The stage-2 cost's derivative in ``T_s1`` (:func:`seq_stage2_d_cs_any`)."""
    return seq_stage2_d_cs_any(v1, C1, S1, prm)[1]


@njit(cache=CACHE)
def search_T1_stage2_fast(v1: np.ndarray, prm: np.ndarray, g: np.ndarray) -> float:
    """The sequential stage 2 of a live solve: :func:`search_T1_stage2_on`'s
    grid and candidates, each refined by false position on the cost's exact
    derivative (:func:`lutgen.solvers._lip.seq_stage2_d_cs_any`) instead of Brent on
    its values. Near a minimum the values differ by less than their rounding
    once ``|T_s1 - T*|`` is below ~1e-8 s, so Brent ends on golden steps (~40
    evaluations); the derivative is linear there and false position reaches
    1e-11 s in ~6. The grid's derivatives say which side of a grid minimum
    holds the stationary point; a minimum with no sign change beside it (two
    stationary points in one grid interval) falls back to Brent.

    The tables' touchdown arrays keep :func:`search_T1_stage2_on`: their bits
    do not change; the two agree to 1e-9 in cost (tests/test_solvers.py)."""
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
        # the derivative at the grid minimum says on which side of it the
        # stationary point is; only there and at that neighbour is it needed
        di = _stage2_slope(v1, g[1, i], g[2, i], prm)
        if di == 0.0:
            continue
        k = i + 1 if di < 0.0 else i - 1
        if k < 0 or k >= n_grid:  # rising at T_min or falling at T_max: the bound
            continue
        dk = _stage2_slope(v1, g[1, k], g[2, k], prm)
        a, b, ga, gb = (i, k, di, dk) if k > i else (k, i, dk, di)
        if ga < 0.0 < gb:
            T1, f = _falsi_stage2(v1, prm, grid[a], grid[b], ga, gb)
        else:  # no sign change beside it: a kink, or two stationary points
            T1, f = _brent_stage2(v1, prm, grid[max(i - 1, 0)], grid[min(i + 1, n_grid - 1)])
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
    within :data:`_XTOL` (the scaled ends only make it larger). About 4
    evaluations instead of 8.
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
    T_max = prm[TMAX]
    if not T_max > T_min:
        return T_min, inner_T0_any(st, T_min, lo0, prm)[1]
    ulo = math.exp(lo0 / prm[TC])
    uhi = math.exp(T_max / prm[TC])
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
            grid[i] = T_min + (T_max - T_min) * i / (n_grid - 1)
        elif i == n_grid - 1:
            grid[i] = T_max
        else:
            grid[i] = T_min + (T_max - T_min) * (q - 1.0) / den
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
