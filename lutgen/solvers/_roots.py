"""Root isolation and the minimisers of ``P u^2 + Q/u^2 + R u + S/u`` that
the exact ``T_s0`` solves (2-D and 3-D) rest on.

Pure numerics: no I/O.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._lip import CACHE


@njit(cache=CACHE, inline="always")
def _poly(c4: float, c3: float, c2: float, c1: float, c0: float, u: float) -> float:
    return (((c4 * u + c3) * u + c2) * u + c1) * u + c0


@njit(cache=CACHE)
def _root_monotone(
    c4: float, c3: float, c2: float, c1: float, c0: float, lo: float, hi: float,
    flo: float, fhi: float,
) -> float:
    """Root of a polynomial that is monotone on [lo, hi] and changes sign there.

    Newton steps safeguarded by bisection, started from the secant point.
    """
    sign = -1.0 if flo > 0.0 else 1.0
    a = lo
    b = hi
    fa = sign * flo
    fb = sign * fhi
    u = a - fa * (b - a) / (fb - fa)
    if not a < u < b:
        u = 0.5 * (a + b)
    d4 = 4.0 * c4
    d3 = 3.0 * c3
    d2 = 2.0 * c2
    for _ in range(100):
        f = sign * _poly(c4, c3, c2, c1, c0, u)
        if f < 0.0:
            a = u
        elif f > 0.0:
            b = u
        else:
            return u
        df = sign * (((d4 * u + d3) * u + d2) * u + c1)
        un = u - f / df if df != 0.0 else 0.5 * (a + b)
        if not a < un < b:
            un = 0.5 * (a + b)
        if abs(un - u) <= 1e-13 * un:
            return un
        u = un
    return u


@njit(cache=CACHE)
def _quartic_minima(
    P: float, Q: float, R: float, S: float, ulo: float, uhi: float
) -> tuple[int, float, float]:
    """Interior local minimisers of ``P u^2 + Q/u^2 + R u + S/u`` on (ulo, uhi).

    Returns ``(count, u_a, u_b)``; there are at most two.
    """
    if not uhi > ulo:
        return 0, 0.0, 0.0
    # f = u^3 dJ/du = 2P u^4 + R u^3 - S u - 2Q ; f' = 8P u^3 + 3R u^2 - S ;
    # f'' = 24P u^2 + 6R u vanishes at u = -R / (4P): f' is monotone on either side.
    uc = uhi
    if P > 0.0:
        uc = -R / (4.0 * P)
        if not ulo < uc < uhi:
            uc = uhi
    # Roots of f' (at most one on each monotone piece) split [ulo, uhi] into
    # pieces on which f is monotone.
    b1 = uhi
    b2 = uhi
    ga = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo)
    gc = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc)
    if (ga < 0.0 < gc) or (gc < 0.0 < ga):
        b1 = _root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, ulo, uc, ga, gc)
    if uc < uhi:
        gb = _poly(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uhi)
        if (gc < 0.0 < gb) or (gb < 0.0 < gc):
            r = _root_monotone(0.0, 8.0 * P, 3.0 * R, 0.0, -S, uc, uhi, gc, gb)
            if b1 < uhi:
                b2 = r
            else:
                b1 = r
    k = 0
    ua = 0.0
    ub = 0.0
    lo = ulo
    flo = _poly(2.0 * P, R, 0.0, -S, -2.0 * Q, lo)
    for j in range(3):
        hi = b1 if j == 0 else (b2 if j == 1 else uhi)
        if hi <= lo:
            continue
        fhi = _poly(2.0 * P, R, 0.0, -S, -2.0 * Q, hi)
        if flo < 0.0 < fhi:
            r = _root_monotone(2.0 * P, R, 0.0, -S, -2.0 * Q, lo, hi, flo, fhi)
            if k == 0:
                ua = r
            else:
                ub = r
            k += 1
        lo = hi
        flo = fhi
        if lo >= uhi:
            break
    return k, ua, ub


@njit(cache=CACHE)
def quartic_roots(c4: float, c3: float, c2: float, c1: float, c0: float, lo: float, hi: float,
                  out: np.ndarray, n: int | np.int64) -> int | np.int64:
    """The roots of ``c4 u^4 + c3 u^3 + c2 u^2 + c1 u + c0`` strictly inside
    (lo, hi), in increasing order, written to ``out[n:]``; returns ``n`` plus
    their count (at most 4). Isolated as in :func:`_quartic_minima`: the
    roots of the second derivative (a quadratic, in closed form) split the
    interval where the first derivative is monotone, its roots where the
    polynomial is, each piece holding at most one root (bracketed Newton)."""
    # f'' / 2 = 6 c4 u^2 + 3 c3 u + c2
    A = 6.0 * c4
    B = 3.0 * c3
    s1 = hi
    s2 = hi
    if A != 0.0:
        disc = B * B - 4.0 * A * c2
        if disc > 0.0:
            q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
            r1 = q / A
            r2 = c2 / q if q != 0.0 else r1
            s1 = min(r1, r2)
            s2 = max(r1, r2)
    elif B != 0.0:
        s1 = -c2 / B
    # the pieces where f' is monotone: [lo, s1], [s1, s2], [s2, hi], clipped
    m = np.empty(4)
    nm = 0
    a = lo
    fa = _poly(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, a)
    for j in range(3):
        b = s1 if j == 0 else (s2 if j == 1 else hi)
        b = min(max(b, lo), hi)
        if b <= a:
            continue
        fb = _poly(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, b)
        if (fa < 0.0 < fb) or (fb < 0.0 < fa):
            m[nm] = _root_monotone(0.0, 4.0 * c4, 3.0 * c3, 2.0 * c2, c1, a, b, fa, fb)
            nm += 1
        a = b
        fa = fb
    # the pieces where f is monotone, split at the roots of f'
    a = lo
    fa = _poly(c4, c3, c2, c1, c0, a)
    for j in range(nm + 1):
        b = m[j] if j < nm else hi
        if b <= a:
            continue
        fb = _poly(c4, c3, c2, c1, c0, b)
        if (fa < 0.0 < fb) or (fb < 0.0 < fa):
            out[n] = _root_monotone(c4, c3, c2, c1, c0, a, b, fa, fb)
            n += 1
        a = b
        fa = fb
    return n
