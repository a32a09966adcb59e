"""Opening a lutgen table read-only, into the data class the policy takes."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import LipParams, ParameterError, TableError, read_table

__all__ = ["FIELDS", "Table", "open_table"]

#: The fields the policy interpolates, in the order of ``Table.values``.
FIELDS = ("T_s0", "T_s1", "p")


@dataclass(frozen=True)
class Table:
    """A table loaded into memory.

    Attributes
    ----------
    path : str
        Where it was opened from.
    params : LipParams
        The problem the table solves (and the live solver solves).
    axis_names : tuple of str
        Grid axes in array order.
    axes : list of ndarray
        Their coordinates.
    values : ndarray, shape ``(n_x, n_xdot, 3)``
        ``T_s0``, ``T_s1``, ``p`` on the grid.
    flag : ndarray of uint8
        Per-cell flags (:class:`lutgen.Flag` bits; see docs/table.md).
    attrs : dict
        The store's group attributes.
    face_flag : ndarray of uint8 or None
        With a ``t_elapsed`` axis, the flags of the cells of the face
        ``t_elapsed = t_max`` (the axes but ``t_elapsed``); None otherwise.
    """

    path: str
    params: LipParams
    axis_names: tuple[str, ...]
    axes: list[np.ndarray]
    values: np.ndarray
    flag: np.ndarray
    attrs: dict[str, Any]
    face_flag: np.ndarray | None = None


def open_table(path: str | Path) -> Table:
    """Read a complete table of a known schema; :class:`lutgen.TableError` otherwise."""
    p = Path(path)
    t = read_table(p)
    try:
        names = tuple(t.attrs["grid"])
        params = LipParams.from_dict(t.attrs["params"])
    except (KeyError, TypeError, ParameterError) as exc:
        raise TableError(f"{p}: the table is damaged ({exc})") from None
    axes = [t.arrays[n].astype(np.float64) for n in names]
    values = np.stack([t.arrays[f].astype(np.float64) for f in FIELDS], axis=-1)
    if not np.isfinite(values).all():
        raise TableError(f"{p}: the table has missing values although marked complete")
    return Table(path=str(p), params=params, axis_names=names, axes=axes, values=values,
                 flag=t.arrays["flag"].astype(np.uint8), attrs=t.attrs,
                 face_flag=(t.arrays["face_flag"].astype(np.uint8) if "face_flag" in t.arrays
                            else None))
