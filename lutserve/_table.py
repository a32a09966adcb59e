"""Opening a lutgen table read-only, into the data class the policy takes."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import LipParams, LipParams3D, ParameterError, TableError, read_table

__all__ = ["FIELDS", "FIELDS_3D", "Table", "open_table"]

#: The fields the policy interpolates, in the order of ``Table.values``: of a
#: 2-D table, and of a 3-D one.
FIELDS = ("T_s0", "T_s1", "p")
FIELDS_3D = ("T_s0", "T_s1", "p_x", "p_y")


@dataclass(frozen=True)
class Table:
    """A table loaded into memory.

    Attributes
    ----------
    path : str
        Where it was opened from.
    params : LipParams or LipParams3D
        The problem the table solves (and the live solver solves); a
        :class:`lutgen.LipParams3D` for a 3-D table.
    axis_names : tuple of str
        Grid axes in array order.
    axes : list of ndarray
        Their coordinates.
    values : ndarray, shape ``(*grid, F)``
        The plan fields on the grid: ``T_s0``, ``T_s1``, ``p`` (``F = 3``),
        or for a 3-D table ``T_s0``, ``T_s1``, ``p_x``, ``p_y`` (right stance).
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

    @property
    def is_3d(self) -> bool:
        """Whether the table has both planes (axes ``y``, ``ydot``)."""
        return "y" in self.axis_names

    @property
    def fields(self) -> tuple[str, ...]:
        """The names of ``values``' last axis."""
        return FIELDS_3D if self.is_3d else FIELDS


def open_table(path: str | Path) -> Table:
    """Read a complete table of a known schema; :class:`lutgen.TableError` otherwise."""
    p = Path(path)
    t = read_table(p)
    try:
        names = tuple(t.attrs["grid"])
        params = (LipParams3D if "y" in names else LipParams).from_dict(t.attrs["params"])
    except (KeyError, TypeError, ParameterError) as exc:
        raise TableError(f"{p}: the table is damaged ({exc})") from None
    axes = [t.arrays[n].astype(np.float64) for n in names]
    fields = FIELDS_3D if "y" in names else FIELDS
    values = np.stack([t.arrays[f].astype(np.float64) for f in fields], axis=-1)
    if not np.isfinite(values).all():
        raise TableError(f"{p}: the table has missing values although marked complete")
    return Table(path=str(p), params=params, axis_names=names, axes=axes, values=values,
                 flag=t.arrays["flag"].astype(np.uint8), attrs=t.attrs,
                 face_flag=(t.arrays["face_flag"].astype(np.uint8) if "face_flag" in t.arrays
                            else None))
