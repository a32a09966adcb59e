"""The binary form of ``/v1/query/batch``: NumPy's ``.npy`` format
(``application/x-npy``), read without pickle and validated as strictly as
the JSON form.

A request body is one ``.npy`` array, either

- float64 of shape ``(n, 2)`` (``x, xdot``) or ``(n, 4)`` (``x, xdot, y,
  ydot``): the states alone; or
- a structured array of shape ``(n,)`` whose fields are ``x``, ``xdot``
  (and ``y``, ``ydot`` for a 3-D table), each float64, and optionally
  ``t_elapsed`` and each command axis (``v_d``; float64, one per state) and
  ``stance`` (uint8, 0 right, 1 left; 3-D tables).

The answer (``Accept: application/x-npy``, or whenever the request was
binary) is a structured ``.npy`` array of shape ``(n,)`` with float64
fields ``T_s0, T_s1, p`` (3-D: ``T_s0, T_s1, p_x, p_y``) and uint8
``source_code``, ``reason_code`` (``lutserve.SOURCE_CODES``,
``lutserve.REASON_CODES``).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from lutgen import COMMAND_AXES

__all__ = ["NPY", "NpyBatch", "NpyError", "decode_batch", "encode_plans"]

NPY = "application/x-npy"
_STATE = ("x", "xdot", "y", "ydot")
_OPTIONAL = {"t_elapsed": np.dtype("<f8"), **{n: np.dtype("<f8") for n in COMMAND_AXES},
             "stance": np.dtype("u1")}
# The largest .npy header we read (NumPy writes 128 bytes or a few more).
_MAX_HEADER = 4096


class NpyError(ValueError):
    """A binary batch that is not valid; the message says what to send."""


@dataclass(frozen=True)
class NpyBatch:
    """A decoded binary batch: states ``(n, dims)`` and the optional columns."""

    states: np.ndarray
    t_elapsed: np.ndarray | None
    commands: dict[str, np.ndarray]
    stance: np.ndarray | None


def _read_npy(body: bytes, max_batch: int) -> np.ndarray:
    """The array of a ``.npy`` body, a view of it (no copy).

    The header alone is parsed first (NumPy's safe parser, no pickle), and the
    dtype, the shape's size and the body's length are checked against it
    before anything is allocated: a header that declares a huge shape costs
    nothing.
    """
    if not body.startswith(b"\x93NUMPY"):
        raise NpyError("the body is not a .npy array (numpy.save writes one)")
    buf = io.BytesIO(body)
    try:
        major, minor = np.lib.format.read_magic(buf)
        if (major, minor) not in ((1, 0), (2, 0), (3, 0)):
            raise ValueError(f"unknown .npy version {major}.{minor}")
        read_header = (np.lib.format.read_array_header_1_0 if major == 1
                       else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read_header(buf, max_header_size=_MAX_HEADER)
    except (ValueError, OSError, EOFError, SyntaxError) as exc:
        raise NpyError(f"the body is not a readable .npy array: {exc}") from None
    if dtype.hasobject:
        raise NpyError("the array holds Python objects (a pickle), which are never read; "
                       "send float64 numbers")
    if dtype.itemsize == 0:
        raise NpyError(f"a dtype of zero size ({dtype}) holds no numbers")
    if not all(isinstance(d, int) and d >= 0 for d in shape) or len(shape) > 2:
        raise NpyError(f"the header's shape {shape} is not that of a batch: (n, 2), (n, 4) "
                       "or (n,)")
    count = 1
    for d in shape:
        count *= d
    # the first axis is the batch: refuse an oversized one before it is read
    rows = shape[0] if shape else 1
    if rows > max_batch or count > 4 * max_batch:
        raise NpyError(f"a batch holds 1 to {max_batch} states, the header declares "
                       f"shape {shape}")
    offset = buf.tell()
    want = offset + count * dtype.itemsize
    if len(body) != want:
        raise NpyError(f"the header declares {count} items of {dtype.itemsize} bytes "
                       f"({want} bytes with the header), the body has {len(body)} bytes")
    flat = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
    return flat.reshape(shape[::-1]).T if fortran else flat.reshape(shape)


def decode_batch(body: bytes, dims: int, max_batch: int) -> NpyBatch:
    """Read and check a binary batch for a table of ``dims`` state columns.

    Raises
    ------
    NpyError
        Not an ``.npy`` array, a pickled one, a dtype or shape other than the
        documented ones, the other table kind's columns, more than
        ``max_batch`` states, or non-finite numbers.
    """
    kind = "a 3-D table (x, xdot, y, ydot)" if dims == 4 else "a 2-D table (x, xdot)"
    arr = _read_npy(body, max_batch)
    if arr.dtype.names is None:
        if arr.dtype != np.dtype("<f8") or arr.ndim != 2 or arr.shape[1] not in (2, 4):
            raise NpyError(f"a plain array must be float64 of shape (n, 2) or (n, 4), got "
                           f"{arr.dtype} {arr.shape}")
        if arr.shape[1] != dims:
            raise NpyError(f"this is {kind}: states must have {dims} columns, got "
                           f"{arr.shape[1]}")
        states, extra = arr, {}
    else:
        if arr.ndim != 1:
            raise NpyError(f"a structured array must have shape (n,), got {arr.shape}")
        names = set(arr.dtype.names)
        need = set(_STATE[:dims])
        allowed = need | set(_OPTIONAL) - ({"stance"} if dims == 2 else set())
        if not need <= names:
            raise NpyError(f"this is {kind}: the fields must include "
                           f"{', '.join(_STATE[:dims])}; missing "
                           f"{', '.join(sorted(need - names))}")
        if names - allowed:
            raise NpyError(f"unknown fields {sorted(names - allowed)} for {kind}; allowed: "
                           f"{', '.join(sorted(allowed))}")
        for name in names:
            want = _OPTIONAL.get(name, np.dtype("<f8"))
            if arr.dtype[name] != want:
                raise NpyError(f"field {name} must be {want}, got {arr.dtype[name]}")
        states = np.column_stack([arr[n] for n in _STATE[:dims]]) if arr.size else \
            np.empty((0, dims))
        extra = {n: np.ascontiguousarray(arr[n]) for n in _OPTIONAL if n in names}
    n = states.shape[0]
    if not 1 <= n <= max_batch:
        raise NpyError(f"a batch holds 1 to {max_batch} states, got {n}")
    for name in ("states", "t_elapsed", *COMMAND_AXES):
        col = states if name == "states" else extra.get(name)
        if col is not None and not np.isfinite(col).all():
            rows = np.flatnonzero(~np.isfinite(col).reshape(n, -1).all(axis=1))[:10]
            raise NpyError(f"{name} must be finite; bad rows: {rows.tolist()}")
    te = extra.get("t_elapsed")
    if te is not None and (te < 0).any():
        raise NpyError(f"t_elapsed must be >= 0; bad rows: {np.flatnonzero(te < 0)[:10].tolist()}")
    stance = extra.get("stance")
    if stance is not None and (stance > 1).any():
        raise NpyError("stance must be 0 (right) or 1 (left); bad rows: "
                       f"{np.flatnonzero(stance > 1)[:10].tolist()}")
    return NpyBatch(states=np.ascontiguousarray(states, dtype=np.float64), t_elapsed=te,
                    commands={n: extra[n] for n in COMMAND_AXES if n in extra}, stance=stance)


def encode_plans(plans: Any, fields: tuple[str, ...]) -> bytes:
    """The plans of a batch as a structured ``.npy`` array (module docstring)."""
    n = len(plans)
    dtype = np.dtype([(f, "<f8") for f in fields] + [("source_code", "u1"),
                                                      ("reason_code", "u1")])
    out = np.empty(n, dtype=dtype)
    for f in fields:
        out[f] = getattr(plans, f)
    out["source_code"] = plans.source_code
    out["reason_code"] = plans.reason_code
    buf = io.BytesIO()
    np.save(buf, out, allow_pickle=False)
    return buf.getvalue()
