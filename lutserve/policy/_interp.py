"""Multilinear interpolation on a regular N-D grid that never crosses an
unsafe cell.

Pure numerics: no I/O. The grid has ``N`` axes, each uniformly spaced (the
generator's ``numpy.linspace``); values sit on grid points and a flag on
every cell (the box between points ``i`` and ``i + 1`` on each axis). A query
is answered from the ``2**N`` corners of its cell only, and only when the
cell's flag is clear.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit

from lutgen import REASON_CODES, SOURCE_CODES, Flag, InputError

__all__ = ["MIN_ROWS_PER_THREAD", "REASON_CODES", "SOURCE_CODES", "Answers", "Grid",
           "bound_rows", "compiled_for", "for_slices", "interp_batch2",
           "interp_batch4", "interp_batch_n", "interp_point2", "interp_point4",
           "interp_point_n", "kernels_for", "per_row", "shift_point", "shift_rows"]

# the codes of REASON_CODES, as the kernels use them
(OK, OUT_OF_DOMAIN, CRITICAL_LINE, FOOTHOLD_BOUND, FLAGGED_CELL, ELAPSED_BOUND,
 FRICTION_CONE) = range(7)
# plain ints: the compiled kernel takes module globals as constants
_BIT_CRITICAL_LINE = int(Flag.CRITICAL_LINE)
_BIT_FOOTHOLD_BOUND = int(Flag.FOOTHOLD_BOUND)
_BIT_CONE_EDGE = int(Flag.CONE_EDGE)
# Largest deviation of a coordinate from its uniform position, in steps, for
# which the kernel's guess of the cell (then one correction) is exact.
_UNIFORM_TOL = 1e-6
# an index the kernels know is >= 0: unsigned, numba adds no negative-index fix
_U = np.uint64


class Grid:
    """A regular grid with values on points and flags on cells.

    Parameters
    ----------
    axes : sequence of 1-D arrays
        Coordinates of each axis: at least 2, increasing and uniformly spaced
        (as ``numpy.linspace`` makes them: each within ``1e-6`` of a step of
        its uniform position).
    values : ndarray, shape ``(n_1, ..., n_N, F)``
        The fields at each grid point: 3 (``T_s0``, ``T_s1``, ``p``) or 4
        (``T_s0``, ``T_s1``, ``p_x``, ``p_y``).
    cell_flags : ndarray of uint8, shape ``(n_1 - 1, ..., n_N - 1)``
        :class:`lutgen.Flag` bits per cell (any other bit counts as flagged).
    elapsed_tol : float
        An interpolated ``T_s0`` at most this far below a query's lower bound
        is answered at the bound instead of going live [s]. On a grid with a
        ``t_elapsed`` axis every node meets its own bound and the bound is
        linear in ``t_elapsed``, so the interpolation meets it up to rounding:
        1e-9 s there, 0 (exact) otherwise.

    Raises
    ------
    lutgen.InputError
        Shapes that do not match, or an axis that is not uniform.
    """

    def __init__(self, axes: list[np.ndarray], values: np.ndarray,
                 cell_flags: np.ndarray, elapsed_tol: float = 0.0) -> None:
        self.ndim = len(axes)
        shape = tuple(a.size for a in axes)
        if values.shape[:-1] != shape:
            raise InputError(f"values shape {values.shape} does not match the axes {shape}")
        if cell_flags.shape != tuple(n - 1 for n in shape):
            raise InputError(f"cell flags shape {cell_flags.shape} does not match the axes")
        for d, a in enumerate(axes):
            if a.size < 2 or not np.all(np.diff(a) > 0):
                raise InputError(f"axis {d}: needs at least 2 increasing points")
            step = (a[-1] - a[0]) / (a.size - 1)
            dev = float(np.max(np.abs(a - (a[0] + step * np.arange(a.size))))) / step
            if not dev <= _UNIFORM_TOL:
                raise InputError(f"axis {d}: not uniformly spaced (a point is {dev:.3g} steps "
                                 "from its uniform position); Grid needs uniform axes")
        self.axes = [np.ascontiguousarray(a, dtype=np.float64) for a in axes]
        shape_c = tuple(n - 1 for n in shape)
        step = [(a[-1] - a[0]) / (a.size - 1) for a in axes]
        # Packed so that a compiled call takes few arguments (numba's
        # per-argument dispatch dominates a single query):
        # fmeta = steps, their reciprocals, then every axis's coordinates,
        # then elapsed_tol;
        # imeta = sizes, coordinate offsets, point strides, cell strides, then
        # the 2^N corner offsets of a cell from its first point.
        if not (isinstance(elapsed_tol, (int, float)) and 0.0 <= elapsed_tol < 1e-3):
            raise InputError(f"elapsed_tol must be in [0, 1e-3) s, got {elapsed_tol!r}")
        inv = [1.0 / h for h in step]
        self.fmeta = np.ascontiguousarray(np.concatenate([step, inv, *self.axes,
                                                          [float(elapsed_tol)]]))
        offsets = 2 * self.ndim + np.concatenate([[0], np.cumsum(shape)[:-1]])
        strides = _c_strides(shape)
        # corner c of a cell (bit d: the far side on axis d) from its first point
        corners = np.array([sum(int(strides[d]) for d in range(self.ndim) if c >> d & 1)
                            for c in range(1 << self.ndim)], dtype=np.int64)
        self.imeta = np.ascontiguousarray(np.concatenate(
            [shape, offsets, strides, _c_strides(shape_c), corners]).astype(np.int64))
        if values.shape[-1] not in (3, 4):
            raise InputError("the policy grid holds 3 fields (T_s0, T_s1, p) or 4 (T_s0, "
                             f"T_s1, p_x, p_y), got {values.shape[-1]}")
        self.nfields = int(values.shape[-1])
        self.values = np.ascontiguousarray(values.reshape(-1, self.nfields), dtype=np.float64)
        self.flags = np.ascontiguousarray(cell_flags.reshape(-1), dtype=np.uint8)
        for arr in (self.fmeta, self.imeta, self.values, self.flags):
            arr.flags.writeable = False  # shared between threads, never written
        self.point_kernel, self.batch_kernel = kernels_for(self.ndim, self.nfields)
        self._one: Callable[..., Any] | None = None  # point_kernel for this grid's types

    def query_one(self, q: tuple[float, ...], lo0: float) -> tuple[float, float, float,
                                                                  float, int]:
        """One point ``q``, a tuple of ``ndim`` floats: the 3 or 4 fields (a
        fourth 0 for 3), then the reason code; see :meth:`query`."""
        fn = self._one
        if fn is None:
            # for a tuple of floats and a float: a call converts numbers to
            # those (never the reverse, which would truncate)
            fn = self._one = compiled_for(self.point_kernel, (0.0,) * self.ndim, -1.0, self.fmeta,
                                          self.imeta, self.values, self.flags)
        return fn(q, lo0, self.fmeta, self.imeta, self.values, self.flags)

    def query(self, pts: np.ndarray, lo0: np.ndarray, sign: np.ndarray | None = None,
              pool: ThreadPoolExecutor | None = None, threads: int = 1,
              plain: bool = False) -> Answers:
        """Interpolated fields and codes for the rows of ``pts`` (shape ``(n,
        N)``, any float64 layout), in one pass of the compiled kernel.

        ``lo0`` is each row's lower bound on field 0 (``T_s0``), a negative
        number for none; ``sign`` each row's stance sign (-1 mirrors ``y,
        ydot`` and ``p_y`` of a 4-field grid). Both have ``n`` entries or one
        for all. ``plain``: every code 0. Rows whose reason is not 0 have
        their fields set to the (unsafe) plain interpolation where the point
        is in the domain and to NaN where it is not.
        """
        n = pts.shape[0]
        if sign is None:
            sign = np.ones(1)  # every row a right stance
        # one column more than needed: every slice handed to the kernel is
        # then a non-contiguous view, whatever the split over threads, so
        # that one compiled specialisation (the one Policy.warm loads) serves
        block = np.empty((self.nfields, n + 1))
        out = block[:, :n]
        reason = np.empty(n, dtype=np.uint8)
        source = np.empty(n, dtype=np.uint8)
        counts = np.zeros(3, dtype=np.int64)
        lock = threading.Lock()

        def rows(sl: slice) -> None:
            got = self.batch_kernel(pts[sl], per_row(lo0, sl), per_row(sign, sl), self.fmeta,
                               self.imeta, self.values, self.flags, out[:, sl], reason[sl],
                               source[sl], plain)
            with lock:
                counts[:] += got

        for_slices(rows, n, pool, threads)
        return Answers(out, reason, source, int(counts[0]), int(counts[1]), int(counts[2]))


class Answers(NamedTuple):
    """:meth:`Grid.query`'s answers: ``out`` field-major (shape ``(F, n)``,
    each field one row), ``reason`` and ``source`` codes (uint8), and the
    counts of rows that are ``live`` (reason not 0), ``out_of_domain`` and
    ``non_finite`` (any coordinate)."""

    out: np.ndarray
    reason: np.ndarray
    source: np.ndarray
    live: int
    out_of_domain: int
    non_finite: int


def kernels_for(ndim: int, nfields: int) -> tuple[Any, Any]:
    """The compiled ``(point, batch)`` kernels of a grid of ``ndim`` axes and
    ``nfields`` fields: the unrolled planar (2, 3) and 3-D (4, 4) ones, or
    the general one (the same bits; tests/test_policy.py)."""
    if (ndim, nfields) == (2, 3):
        return interp_point2, interp_batch2
    if (ndim, nfields) == (4, 4):
        return interp_point4, interp_batch4
    return interp_point_n, interp_batch_n


def compiled_for(kernel: Any, *args: Any) -> Callable[..., Any]:
    """The compiled function of the numba ``kernel`` for the types of
    ``args`` (compiled or loaded by calling it with them), called without
    numba's dispatch: a call then skips typing every argument, half of a
    scalar query's microsecond. A call converts its arguments to those
    types (a float from any number; a tuple of another length, or an array
    of another dtype or layout, is refused), so callers pass the same
    arrays and numbers only. The kernel itself where numba keeps its
    compiled functions otherwise."""
    kernel(*args)
    try:
        return kernel.overloads[tuple(numba.typeof(a) for a in args)].entry_point
    except (AttributeError, KeyError):
        return kernel


def per_row(a: np.ndarray, rows: slice | np.ndarray) -> np.ndarray:
    """The entries of ``a`` for ``rows`` (a slice, indices or a mask) when
    ``a`` has one entry per row; ``a`` itself when it has one for every row
    (the kernel's convention for ``lo0`` and ``sign``)."""
    return a[rows] if a.shape[0] > 1 else a


# Fewest rows a thread takes: below it, the thread hop costs more than it saves.
MIN_ROWS_PER_THREAD = 8192


def for_slices(fn: Callable[[slice], None], n: int, pool: ThreadPoolExecutor | None,
               threads: int, min_rows: int = MIN_ROWS_PER_THREAD) -> None:
    """``fn`` on contiguous slices covering ``range(n)``: up to ``threads``
    of them on ``pool`` (at least ``min_rows`` rows each), or one slice
    without a pool. Each row is computed alone, so the result does not
    depend on the split."""
    k = 1 if pool is None else min(threads, n // min_rows)
    if k <= 1:
        fn(slice(0, n))
        return
    edges = np.linspace(0, n, k + 1).astype(int)
    assert pool is not None
    futures = [pool.submit(fn, slice(int(a), int(b)))
               for a, b in zip(edges[:-1], edges[1:], strict=True)]
    for f in futures:
        f.result()


def _c_strides(shape: tuple[int, ...]) -> np.ndarray:
    strides = np.ones(len(shape), dtype=np.int64)
    for d in range(len(shape) - 2, -1, -1):
        strides[d] = strides[d + 1] * shape[d + 1]
    return strides


@njit(cache=True, inline="always")
def _axis_at(qd, first, last, n2, off, step, inv, fmeta):  # type: ignore[no-untyped-def]
    """The cell index along one axis and the position in it (``-1`` out of
    domain): the axis's coordinates from ``fmeta[off]``, its first and last
    ``first, last``, its last cell ``n2`` (points - 2), ``step`` and ``inv =
    1 / step`` (arguments, so that a batch loop loads them once). The
    uniform guess can be one off by rounding; the stored coordinates
    decide."""
    if not (first <= qd <= last):
        return -1, 0.0
    # >= 0 (qd >= first, and subtraction, multiplication and division round
    # monotonically): truncation is the floor, and cheaper. The guess by a
    # multiplication by 1 / step (a division costs more than the rest of the
    # search); within 1e-3 of a node by the division (the guess of this
    # kernel's first version), so that a query on a node, which both
    # neighbours contain, keeps the cell it had: elsewhere a guess one off
    # ends in the same cell (steptiming.c's axis_cell, the same rule).
    g = (qd - first) * inv
    i = int(g)
    if g - i < 1e-3 or g - i > 1.0 - 1e-3:
        i = int((qd - first) / step)
    if i > n2:
        i = n2
    # unsigned indices (they are >= 0): numba skips its negative-index fix
    if qd < fmeta[_U(off + i)] and i > 0:
        i -= 1
    elif qd > fmeta[_U(off + i + 1)] and i < n2:
        i += 1
    a = fmeta[_U(off + i)]
    return i, (qd - a) / (fmeta[_U(off + i + 1)] - a)


@njit(cache=True, inline="always")
def _axis(qd, nd, off, step, inv, fmeta):  # type: ignore[no-untyped-def]
    """:func:`_axis_at` of the axis with ``nd`` points from ``fmeta[off]``."""
    return _axis_at(qd, fmeta[off], fmeta[off + nd - 1], nd - 2, off, step, inv, fmeta)


@njit(cache=True, inline="always")
def _cell_code(f):  # type: ignore[no-untyped-def]
    """The reason code of a cell's flag bits, in the order of precedence."""
    if f & _BIT_CRITICAL_LINE:
        return CRITICAL_LINE
    if f & _BIT_FOOTHOLD_BOUND:
        return FOOTHOLD_BOUND
    if f == _BIT_CONE_EDGE:  # the cone's edge alone; with the regret bit, flagged_cell
        return FRICTION_CONE
    if f != 0:
        return FLAGGED_CELL
    return OK


@njit(cache=True, inline="always")
def _elapsed(r0, code, lo0, tol):  # type: ignore[no-untyped-def]
    """The elapsed-time bound on an interpolated ``T_s0``: ``(T_s0, code)``."""
    if code == OK and lo0 >= 0.0 and r0 < lo0:
        if r0 >= lo0 - tol:
            return lo0, code  # rounding of an interpolated bound
        return r0, ELAPSED_BOUND
    return r0, code


@njit(cache=True, inline="always")
def _corners(q, fmeta, imeta, wk):  # type: ignore[no-untyped-def]
    """The cell of ``q``: its first point's and its flag's flat indices (-1, -1
    out of domain), and the ``2**N`` corner weights in ``wk``."""
    N = len(q)
    base = 0
    cbase = 0
    wk[0] = 1.0
    for d in range(N):
        i, t = _axis(q[d], imeta[d], imeta[N + d], fmeta[d], fmeta[N + d], fmeta)
        if i < 0:
            return -1, -1
        base += i * imeta[2 * N + d]
        cbase += i * imeta[3 * N + d]
        # corner c's weight is the product over d, in axis order, of t_d
        # (bit d of c set) or 1 - t_d: built by doubling, 2^N products
        # instead of N 2^N, each the same product in the same order
        h = 1 << d
        u = 1.0 - t
        for j in range(h):
            wj = wk[j]
            wk[j + h] = wj * t
            wk[j] = wj * u
    return base, cbase


@njit(cache=True, inline="always")
def _sums(N, base, cbase, lo0, fmeta, imeta, values, flags, wk):  # type: ignore[no-untyped-def]
    """The fields at a cell in the domain from its corner weights ``wk``:
    ``(f0, f1, f2, f3, code)`` (``f3 = 0`` for 3 fields)."""
    four = values.shape[1] == 4
    code = _cell_code(flags[cbase])
    coff = 4 * N  # corner c's offset from the cell's first point: imeta[coff + c]
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r3 = 0.0
    for c in range(1 << N):
        w = wk[c]
        if w != 0.0:  # a face's far corners: half the loads on a t_elapsed face
            flat = base + imeta[coff + c]
            r0 += w * values[flat, 0]
            r1 += w * values[flat, 1]
            r2 += w * values[flat, 2]
            if four:
                r3 += w * values[flat, 3]
    r0, code = _elapsed(r0, code, lo0, fmeta[fmeta.shape[0] - 1])
    return r0, r1, r2, r3, code


@njit(cache=True, inline="always")
def _interp(q, lo0, fmeta, imeta, values, flags, wk):  # type: ignore[no-untyped-def]
    """Interpolate the 3 or 4 fields of ``values`` at ``q``: ``(f0, f1, f2,
    f3, code)`` (``f3 = 0`` for 3 fields); scalars, so that a 1 kHz query
    allocates only the scratch ``wk`` (the ``2**N`` corner weights)."""
    base, cbase = _corners(q, fmeta, imeta, wk)
    if base < 0:
        return np.nan, np.nan, np.nan, np.nan if values.shape[1] == 4 else 0.0, OUT_OF_DOMAIN
    return _sums(len(q), base, cbase, lo0, fmeta, imeta, values, flags, wk)


@njit(cache=True, inline="always")
def _weights2(t0, t1):  # type: ignore[no-untyped-def]
    """The weights of the corners (0, 0), (1, 0), (0, 1), (1, 1) of the
    first two axes at positions ``t0, t1``: the doubling's products of
    :func:`_corners` (its first ``1.0 * u0`` is ``u0``)."""
    u0 = 1.0 - t0
    u1 = 1.0 - t1
    return u0 * u1, t0 * u1, u0 * t1, t0 * t1


@njit(cache=True, inline="always")
def _sums2_at(i, j, t0, t1, lo0, s0, s1, c0, c1, tol, values,  # type: ignore[no-untyped-def]
              flags):
    """:func:`_sums` for 2 axes and 3 fields, unrolled: the same products in
    the same order, so the same bits (the sums start at 0.0 as there, and a
    zero weight adds ``+-0`` to a sum that is never ``-0``: the values are
    finite), in a third of the time (the 1 kHz path and the 2-D batches).
    Written out rather than as a loop over a tuple of corners, which numba
    compiles three times slower. The point strides ``s0, s1``, the cell
    strides ``c0, c1`` and ``elapsed_tol`` as arguments (a batch loop loads
    them once). ``(f0, f1, f2, code)``."""
    a = _U(i * s0 + j * s1)
    b = a + _U(s0)
    c = a + _U(s1)
    d = b + _U(s1)
    code = _cell_code(flags[_U(i * c0 + j * c1)])
    # corners in the order of _sums: (0, 0), (1, 0), (0, 1), (1, 1)
    w00, w10, w01, w11 = _weights2(t0, t1)
    r0 = 0.0 + w00 * values[a, 0] + w10 * values[b, 0] + w01 * values[c, 0] + w11 * values[d, 0]
    r1 = 0.0 + w00 * values[a, 1] + w10 * values[b, 1] + w01 * values[c, 1] + w11 * values[d, 1]
    r2 = 0.0 + w00 * values[a, 2] + w10 * values[b, 2] + w01 * values[c, 2] + w11 * values[d, 2]
    r0, code = _elapsed(r0, code, lo0, tol)
    return r0, r1, r2, code


@njit(cache=True, inline="always")
def _sums2(i, j, t0, t1, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """:func:`_sums2_at` with the strides from ``imeta``."""
    return _sums2_at(i, j, t0, t1, lo0, imeta[4], imeta[5], imeta[6], imeta[7],
                     fmeta[fmeta.shape[0] - 1], values, flags)


@njit(cache=True, inline="always")
def _interp2(x, v, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """:func:`_interp` for 2 axes and 3 fields (:func:`_sums2`)."""
    i, t0 = _axis(x, imeta[0], imeta[2], fmeta[0], fmeta[2], fmeta)
    j, t1 = _axis(v, imeta[1], imeta[3], fmeta[1], fmeta[3], fmeta)
    if i < 0 or j < 0:
        return np.nan, np.nan, np.nan, 0.0, OUT_OF_DOMAIN
    r0, r1, r2, code = _sums2(i, j, t0, t1, lo0, fmeta, imeta, values, flags)
    return r0, r1, r2, 0.0, code


@njit(cache=True, inline="always")
def _axis4(qd, nd, off, inv, fmeta):  # type: ignore[no-untyped-def]
    """:func:`_axis` for a 3-D grid on its four state axes (:func:`_interp4`):
    the cell guessed by a multiplication by ``inv`` (1 / step), corrected
    once against the stored coordinates (which decide: a query on a node,
    in both neighbours, gets the cell of the guess), and the position in it
    by the same multiplication: steptiming.c's ``cell4``, where the
    divisions were a tenth of its 1 kHz answer."""
    first = fmeta[off]
    if not (first <= qd <= fmeta[off + nd - 1]):
        return -1, 0.0
    i = int((qd - first) * inv)  # >= 0: truncation is the floor
    if i > nd - 2:
        i = nd - 2
    if qd < fmeta[_U(off + i)]:
        i -= 1
    elif qd > fmeta[_U(off + i + 1)]:
        i += 1
    return i, (qd - fmeta[_U(off + i)]) * inv


@njit(cache=True, inline="always")
def _pair4(values, flat, wl, wh):  # type: ignore[no-untyped-def]
    """The 4 fields of the points ``flat`` and ``flat + 1`` (corners ``c``
    and ``c + 8`` of a cell, which differ in the last axis), weighted and
    added."""
    f = _U(flat)
    g = f + _U(1)
    return (wl * values[f, 0] + wh * values[g, 0],
            wl * values[f, 1] + wh * values[g, 1],
            wl * values[f, 2] + wh * values[g, 2],
            wl * values[f, 3] + wh * values[g, 3])


@njit(cache=True, inline="always")
def _cells4(q0, q1, q2, q3, fmeta, imeta):  # type: ignore[no-untyped-def]
    """The cell of a point of a 3-D grid on its four state axes: the indices
    ``(i0, i1, i2, i3)`` (``i0 = -1`` out of domain) and the positions."""
    i0, t0 = _axis4(q0, imeta[0], imeta[4], fmeta[4], fmeta)
    i1, t1 = _axis4(q1, imeta[1], imeta[5], fmeta[5], fmeta)
    i2, t2 = _axis4(q2, imeta[2], imeta[6], fmeta[6], fmeta)
    i3, t3 = _axis4(q3, imeta[3], imeta[7], fmeta[7], fmeta)
    if i0 < 0 or i1 < 0 or i2 < 0 or i3 < 0:
        return -1, -1, -1, -1, t0, t1, t2, t3
    return i0, i1, i2, i3, t0, t1, t2, t3


@njit(cache=True, inline="always")
def _sums4(i0, i1, i2, i3, t0, t1, t2, t3, lo0, fmeta, imeta, values,  # type: ignore[no-untyped-def]
           flags):
    """:func:`_sums` for a 3-D grid on its four state axes (4 fields) at the
    cell of :func:`_cells4`: the corner weights of :func:`_corners`, and the
    16 weighted corners summed pairwise, ``(c, c + 8)`` for ``c = 0..7``,
    then ``((0 + 1) + (2 + 3)) + ((4 + 5) + (6 + 7))``: four additions deep
    rather than 16, the order of steptiming.c's ``interp4`` (so the same
    bits). ``(f0, f1, f2, f3, code)``."""
    base = i0 * imeta[8] + i1 * imeta[9] + i2 * imeta[10] + i3
    code = _cell_code(flags[_U(i0 * imeta[12] + i1 * imeta[13] + i2 * imeta[14] + i3)])
    u2 = 1.0 - t2
    u3 = 1.0 - t3
    w0, w1, w2, w3 = _weights2(t0, t1)
    # corner c + 8 is corner c's next point on the last axis (stride 1)
    a0, a1, a2, a3 = _pair4(values, base, w0 * u2 * u3, w0 * u2 * t3)
    b0, b1, b2, b3 = _pair4(values, base + imeta[17], w1 * u2 * u3, w1 * u2 * t3)
    a0, a1, a2, a3 = a0 + b0, a1 + b1, a2 + b2, a3 + b3
    b0, b1, b2, b3 = _pair4(values, base + imeta[18], w2 * u2 * u3, w2 * u2 * t3)
    c0, c1, c2, c3 = _pair4(values, base + imeta[19], w3 * u2 * u3, w3 * u2 * t3)
    a0, a1, a2, a3 = a0 + (b0 + c0), a1 + (b1 + c1), a2 + (b2 + c2), a3 + (b3 + c3)
    b0, b1, b2, b3 = _pair4(values, base + imeta[20], w0 * t2 * u3, w0 * t2 * t3)
    c0, c1, c2, c3 = _pair4(values, base + imeta[21], w1 * t2 * u3, w1 * t2 * t3)
    b0, b1, b2, b3 = b0 + c0, b1 + c1, b2 + c2, b3 + c3
    c0, c1, c2, c3 = _pair4(values, base + imeta[22], w2 * t2 * u3, w2 * t2 * t3)
    d0, d1, d2, d3 = _pair4(values, base + imeta[23], w3 * t2 * u3, w3 * t2 * t3)
    b0, b1, b2, b3 = b0 + (c0 + d0), b1 + (c1 + d1), b2 + (c2 + d2), b3 + (c3 + d3)
    r0, code = _elapsed(a0 + b0, code, lo0, fmeta[fmeta.shape[0] - 1])
    return r0, a1 + b1, a2 + b2, a3 + b3, code


@njit(cache=True, inline="always")
def _interp4(q0, q1, q2, q3, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """:func:`_interp` for a 3-D grid on its four state axes (4 fields):
    :func:`_cells4` then :func:`_sums4`."""
    i0, i1, i2, i3, t0, t1, t2, t3 = _cells4(q0, q1, q2, q3, fmeta, imeta)
    if i0 < 0:
        return np.nan, np.nan, np.nan, np.nan, OUT_OF_DOMAIN
    return _sums4(i0, i1, i2, i3, t0, t1, t2, t3, lo0, fmeta, imeta, values, flags)


# One kernel per table kind (the 2-axis planar grid, the 4-axis 3-D grid,
# any other): a table compiles only its own (kernels_for).
@njit(cache=True)
def interp_point2(q, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """One query point (a tuple of 2 coordinates) of a 2-axis grid of 3
    fields: ``(T_s0, T_s1, p, 0, code)``."""
    return _interp2(q[0], q[1], lo0, fmeta, imeta, values, flags)


@njit(cache=True)
def interp_point4(q, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """One query point (a tuple of 4) of a 4-axis grid of 4 fields:
    ``(T_s0, T_s1, p_x, p_y, code)``."""
    return _interp4(q[0], q[1], q[2], q[3], lo0, fmeta, imeta, values, flags)


@njit(cache=True)
def interp_point_n(q, lo0, fmeta, imeta, values, flags):  # type: ignore[no-untyped-def]
    """One query point (a tuple of N coordinates) of any grid:
    ``(f0, f1, f2, f3, code)``, the fields ``T_s0, T_s1, p`` (``f3 = 0``)
    or ``T_s0, T_s1, p_x, p_y``."""
    return _interp(q, lo0, fmeta, imeta, values, flags, np.empty(1 << len(q)))


@njit(cache=True, inline="always")
def _row_outside(out, reason, source, r, plain):  # type: ignore[no-untyped-def]
    """Row ``r`` of a batch kernel out of the domain: NaN fields, its
    codes (0 when ``plain``)."""
    for k in range(out.shape[0]):
        out[k, r] = np.nan
    reason[r] = OK if plain else OUT_OF_DOMAIN
    source[r] = not plain


@njit(cache=True, inline="always")
def _row_codes(reason, source, r, code, plain):  # type: ignore[no-untyped-def]
    """Row ``r``'s codes from its reason ``code`` (0 when ``plain``); 1 if it
    goes live, else 0 (counted when ``plain`` too)."""
    live = code != OK
    if plain:
        code = OK
    reason[r] = code
    source[r] = code != OK
    return 1 if live else 0


# nogil: the policy splits a large batch over threads; error_model numpy: no
# test for a zero divisor (steps and cell widths are > 0), which numba's
# default raises on, in the loop
@njit(cache=True, nogil=True, error_model="numpy")
def interp_batch2(  # type: ignore[no-untyped-def]
        pts, lo0, sign, fmeta, imeta, values, flags, out, reason, source, plain):
    """Rows of ``pts`` (shape ``(n, 2)``) of a 2-axis grid of 3 fields into
    ``out`` (field-major, ``(3, n)``), ``reason`` and ``source`` (1 where
    the reason is not 0), in one pass: ``(live, out_of_domain,
    non_finite)`` row counts.

    ``lo0`` and ``sign`` (unused: a planar grid has no lateral columns)
    have ``n`` entries or one for every row. ``plain``: every code written
    0 (the counts are still the kernel's)."""
    n = pts.shape[0]
    ls = 1 if lo0.shape[0] > 1 else 0
    n_live = 0
    n_out = 0
    n_bad = 0
    # the grid's constants loaded once: the loop stores to out, which
    # LLVM cannot tell apart from fmeta and imeta, and would reload them
    off0 = imeta[2]
    off1 = imeta[3]
    first0 = fmeta[off0]
    last0 = fmeta[off0 + imeta[0] - 1]
    first1 = fmeta[off1]
    last1 = fmeta[off1 + imeta[1] - 1]
    n20 = imeta[0] - 2
    n21 = imeta[1] - 2
    step0 = fmeta[0]
    step1 = fmeta[1]
    inv0 = fmeta[2]
    inv1 = fmeta[3]
    s0 = imeta[4]
    s1 = imeta[5]
    c0 = imeta[6]
    c1 = imeta[7]
    tol = fmeta[fmeta.shape[0] - 1]
    # the domain test in the loop itself: an out-of-domain return from
    # an inlined call makes numba's loop three times slower
    for r in range(n):
        x = pts[r, 0]
        v = pts[r, 1]
        i, t0 = _axis_at(x, first0, last0, n20, off0, step0, inv0, fmeta)
        j, t1 = _axis_at(v, first1, last1, n21, off1, step1, inv1, fmeta)
        if i < 0 or j < 0:
            if not (math.isfinite(x) and math.isfinite(v)):
                n_bad += 1
            n_live += 1
            n_out += 1
            _row_outside(out, reason, source, r, plain)
            continue
        a, b, c, code = _sums2_at(i, j, t0, t1, lo0[r * ls], s0, s1, c0, c1, tol, values,
                                  flags)
        out[0, r] = a
        out[1, r] = b
        out[2, r] = c
        n_live += _row_codes(reason, source, r, code, plain)
    return n_live, n_out, n_bad


@njit(cache=True, nogil=True, error_model="numpy")
def interp_batch4(  # type: ignore[no-untyped-def]
        pts, lo0, sign, fmeta, imeta, values, flags, out, reason, source, plain):
    """:func:`interp_batch2` for rows of 4 coordinates of a 4-axis grid of 4
    fields. ``sign`` (-1: a left stance) mirrors the columns ``y, ydot`` and
    the ``p_y`` answered (negation is exact)."""
    n = pts.shape[0]
    ls = 1 if lo0.shape[0] > 1 else 0
    n_live = 0
    n_out = 0
    n_bad = 0
    ss = 1 if sign.shape[0] > 1 else 0
    for r in range(n):
        s = sign[r * ss]
        q0 = pts[r, 0]
        q1 = pts[r, 1]
        q2 = pts[r, 2] * s
        q3 = pts[r, 3] * s
        i0, i1, i2, i3, t0, t1, t2, t3 = _cells4(q0, q1, q2, q3, fmeta, imeta)
        if i0 < 0:
            if not (math.isfinite(q0) and math.isfinite(q1) and math.isfinite(q2)
                    and math.isfinite(q3)):
                n_bad += 1
            n_live += 1
            n_out += 1
            _row_outside(out, reason, source, r, plain)
            continue
        a, b, c, d, code = _sums4(i0, i1, i2, i3, t0, t1, t2, t3, lo0[r * ls], fmeta,
                                  imeta, values, flags)
        out[0, r] = a
        out[1, r] = b
        out[2, r] = c
        out[3, r] = d * s
        n_live += _row_codes(reason, source, r, code, plain)
    return n_live, n_out, n_bad


@njit(cache=True, nogil=True, error_model="numpy")
def interp_batch_n(  # type: ignore[no-untyped-def]
        pts, lo0, sign, fmeta, imeta, values, flags, out, reason, source, plain):
    """:func:`interp_batch4` for any grid (3 or 4 fields, ``N`` axes)."""
    n = pts.shape[0]
    ls = 1 if lo0.shape[0] > 1 else 0
    n_live = 0
    n_out = 0
    n_bad = 0
    N = pts.shape[1]
    four = values.shape[1] == 4
    ss = 1 if sign.shape[0] > 1 else 0
    wk = np.empty(1 << N)
    qk = np.empty(N)
    for r in range(n):
        s = sign[r * ss]
        for k in range(N):
            qk[k] = pts[r, k]
        if four:
            qk[2] *= s
            qk[3] *= s
        base, cbase = _corners(qk, fmeta, imeta, wk)
        if base < 0:
            for k in range(N):
                if not math.isfinite(qk[k]):
                    n_bad += 1
                    break
            n_live += 1
            n_out += 1
            _row_outside(out, reason, source, r, plain)
            continue
        a, b, c, d, code = _sums(N, base, cbase, lo0[r * ls], fmeta, imeta, values, flags,
                                 wk)
        out[0, r] = a
        out[1, r] = b
        out[2, r] = c
        if four:
            out[3, r] = d * s
        n_live += _row_codes(reason, source, r, code, plain)
    return n_live, n_out, n_bad


@njit(cache=True)
def _at_bound(q0, q1, q2, q3, lo0, fmeta, imeta, beta, T_c,  # type: ignore[no-untyped-def]
              gf, gi, gv, gflags):
    """A 3-D query's plan at its elapsed-time bound ``lo0`` (lutgen.table._touchdown):
    ``(T_s1, p_x, p_y, ok)`` from the touchdown grid (``gf, gi, gv,
    gflags``) at the end-of-step velocities, where its cell (in the domain)
    certifies the bound (``lo0 >= beta[cell]``) and the touchdown cell is
    clear. The end of the step as :func:`shift_point` computes it."""
    i0, i1, i2, i3, _, _, _, _ = _cells4(q0, q1, q2, q3, fmeta, imeta)  # _interp4's cell
    if i0 < 0:
        return np.nan, np.nan, np.nan, False
    cbase = i0 * imeta[12] + i1 * imeta[13] + i2 * imeta[14] + i3
    if not lo0 >= beta[cbase]:
        return np.nan, np.nan, np.nan, False
    C = math.cosh(lo0 / T_c)
    S = math.sinh(lo0 / T_c)
    a, b, c, _, code = _interp2(S * q0 / T_c + C * q1, S * q2 / T_c + C * q3, -1.0, gf, gi,
                                gv, gflags)
    return a, b, c, code == OK


@njit(cache=True, nogil=True)
def bound_rows(pts, rows, lo0, sign, fmeta, imeta, beta, T_c,  # type: ignore[no-untyped-def]
               gf, gi, gv, gflags, out, reason, source):
    """:func:`_at_bound` of the rows ``rows`` of ``pts`` (shape ``(n, 4)``,
    ``sign`` -1 for a left stance): the rows it answers get the plan
    ``(lo0, T_s1, p_x, sign * p_y)`` in ``out`` (field-major) and codes 0."""
    ls = 1 if lo0.shape[0] > 1 else 0
    ss = 1 if sign.shape[0] > 1 else 0
    for k in range(rows.shape[0]):
        r = rows[k]
        s = sign[r * ss]
        b = lo0[r * ls]
        a, c, d, ok = _at_bound(pts[r, 0], pts[r, 1], s * pts[r, 2], s * pts[r, 3], b, fmeta,
                                imeta, beta, T_c, gf, gi, gv, gflags)
        if ok:
            out[0, r] = b
            out[1, r] = a
            out[2, r] = c
            out[3, r] = d * s
            reason[r] = OK
            source[r] = 0


def shift_point(state: tuple[float, ...], tau: float, T_c: float) -> tuple[float, ...]:
    r"""The state ``tau`` seconds later on the same stance foot: each plane's
    ``(x, xdot)`` propagated by the LIP, :math:`x' = C x + T_c S \dot x`,
    :math:`\dot x' = S x / T_c + C \dot x` with :math:`C = \cosh(\tau/T_c)`,
    :math:`S = \sinh(\tau/T_c)` (the same operations as :func:`shift_rows`
    and the C export, so the same bits)."""
    C = math.cosh(tau / T_c)
    S = math.sinh(tau / T_c)
    out: list[float] = []
    for k in range(0, len(state), 2):
        x, v = state[k], state[k + 1]
        out += [C * x + T_c * S * v, S * x / T_c + C * v]
    return tuple(out)


@njit(cache=True)
def shift_rows(pts, tau, T_c):  # type: ignore[no-untyped-def]
    """:func:`shift_point` of every row of ``pts`` (shape ``(n, 2)`` or ``(n,
    4)``), row ``r`` by ``tau[r]`` (or ``tau[0]`` for all): a new array."""
    n = pts.shape[0]
    out = np.empty((n, pts.shape[1]))
    ts = 1 if tau.shape[0] > 1 else 0
    for r in range(n):
        t = tau[r * ts]
        C = math.cosh(t / T_c)
        S = math.sinh(t / T_c)
        for k in range(0, pts.shape[1], 2):
            x = pts[r, k]
            v = pts[r, k + 1]
            out[r, k] = C * x + T_c * S * v
            out[r, k + 1] = S * x / T_c + C * v
    return out
