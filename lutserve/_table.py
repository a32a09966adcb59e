"""Opening a lutgen table read-only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from lutgen import LipParams
from lutgen._store import SCHEMA_VERSION, StoreError, array, read_attrs

__all__ = ["KNOWN_SCHEMAS", "Table", "TableError", "open_table"]

KNOWN_SCHEMAS = (SCHEMA_VERSION,)
FIELDS = ("T_s0", "T_s1", "p")


class TableError(ValueError):
    """A table that cannot be served: missing, incomplete, or of an unknown schema."""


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
        Per-cell flags (see docs/table.md).
    attrs : dict
        The store's group attributes.
    """

    path: str
    params: LipParams
    axis_names: tuple[str, ...]
    axes: list[np.ndarray]
    values: np.ndarray
    flag: np.ndarray
    attrs: dict[str, Any]


def open_table(path: str | Path) -> Table:
    """Read a complete table of a known schema; :class:`TableError` otherwise."""
    p = Path(path)
    if not p.exists():
        raise TableError(f"{p}: no such table; build one with 'lutgen generate CONFIG "
                         f"--out {p}'")
    try:
        attrs = read_attrs(p)
    except StoreError as exc:
        raise TableError(str(exc)) from None
    schema = attrs.get("schema_version")
    if schema not in KNOWN_SCHEMAS:
        raise TableError(f"{p}: table schema {schema!r} is not one this lutserve knows "
                         f"({', '.join(map(str, KNOWN_SCHEMAS))}); regenerate it with this "
                         "version's lutgen")
    if attrs.get("complete") is not True:
        raise TableError(f"{p}: the table is incomplete (its generation was interrupted); "
                         "run the same 'lutgen generate' command again to finish it")
    try:
        group = zarr.open_group(store=str(p), mode="r")
        params = LipParams.from_dict(attrs["params"])
        names = tuple(attrs["grid"])
        axes = [np.asarray(array(group, n)[...], dtype=np.float64) for n in names]
        values = np.stack([np.asarray(array(group, f)[...], dtype=np.float64) for f in FIELDS],
                          axis=-1)
        flag = np.asarray(array(group, "flag")[...], dtype=np.uint8)
    except (KeyError, ValueError, StoreError) as exc:
        raise TableError(f"{p}: the table is damaged ({exc})") from None
    if not np.isfinite(values).all():
        raise TableError(f"{p}: the table has missing values although marked complete")
    return Table(path=str(p), params=params, axis_names=names, axes=axes, values=values,
                 flag=flag, attrs=attrs)
