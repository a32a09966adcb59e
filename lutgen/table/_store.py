"""The table's zarr v3 store: layout, metadata, chunk writes and status.

Layout (a zarr v3 group, readable by plain zarr and ``xarray.open_zarr``),
for the axes ``x``, ``xdot`` (and ``y``, ``ydot`` for a 3-D table) and the
optional ``t_elapsed``, ``v_d``:

- one 1-D coordinate array per axis, named after it, with its units.
- ``T_s0``, ``T_s1``, ``p``, ``cost`` (3-D: ``T_s0``, ``T_s1``, ``p_x``,
  ``p_y``, ``cost``, right stance): float64 on the grid points,
  ``dimension_names`` the axes' names (``("x", "xdot", "t_elapsed", "v_d")``).
- ``flag``: uint8 bits per grid cell (the box between points ``i, i+1`` on
  every axis), ``dimension_names = ("x_cell", "xdot_cell", ...)``;
  ``centre_cost`` the holistic optimum at each cell centre.
- with a ``t_elapsed`` axis, ``face_flag`` and ``face_centre_cost``: the
  same for the cells of the face ``t_elapsed = t_max`` (dims without
  ``t_elapsed_cell``), where queries without a ``t_elapsed`` are answered.
- 3-D tables on the state axes alone: ``elapsed_from`` (f8 per cell, the
  lowest elapsed-time bound the cell answers at the bound) and the
  touchdown table ``touchdown_xdot``, ``touchdown_ydot`` (its axes),
  ``touchdown_T_s1``, ``touchdown_p_x``, ``touchdown_p_y``,
  ``touchdown_cost`` (on its points), ``touchdown_flag`` (its cells) and
  ``touchdown_done`` (written after them); docs/table.md.
- ``done``: one uint8 per chunk, written after the chunk's data; the
  resume marker.
- group attributes: ``schema_version`` (1 for ``(x, xdot)`` tables, 2 with
  a phase or speed axis, 3 for 3-D tables), ``lutgen_version``, ``params``,
  ``grid``, ``chunks``, ``config_hash``, ``table_hash``, ``flag_rule``,
  ``touchdown`` (its ``num``, where it has one), ``complete``, ``provenance``.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shutil
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import ParameterError, StoreError, TableError
from ..solvers._params import LipParams
from ..solvers._walker import PLANAR, SPATIAL, OfWalker, walker_for
from ._axes import AXIS_META, PHASE_AXIS, axis
from ._flags import flag_rule
from ._schema import TableConfig
from ._tile import Tile
from ._touchdown import Touchdown

# zarr is imported where a store is opened: ``import lutgen``, and the
# solvers alone (scripts/run compiles them while the rest installs), need
# only numpy and numba
if TYPE_CHECKING:
    import zarr

__all__ = ["FIELDS", "FIELDS_3D", "KNOWN_SCHEMAS", "SCHEMA_VERSION", "TOUCHDOWN_ARRAYS",
           "LoadedTable", "StoredTable", "load_table", "array", "create_or_resume",
           "touchdown_written", "write_touchdown",
           "data_names", "grid_arrays", "recover_root",
           "done_chunks", "mark_complete", "read_attrs", "read_table", "write_tile"]

#: The newest layout version: 2 adds the optional axes ``t_elapsed`` and
#: ``v_d``, 3 the 3-D tables (axes ``y``, ``ydot``; fields ``p_x``, ``p_y``).
#: Each table is written as the oldest version that describes it (a table on
#: ``(x, xdot)`` alone as version 1), so that older readers keep reading it.
SCHEMA_VERSION = 3
#: The layout versions :func:`read_table` reads.
KNOWN_SCHEMAS = (1, 2, 3)


def schema_version(cfg: TableConfig) -> int:
    """The layout version of the table of ``cfg``."""
    if cfg.is_3d:
        return 3
    return 1 if cfg.axis_names == ("x", "xdot") else 2

_DATA = {
    "T_s0": ("s", "remaining duration of the current step"),
    "T_s1": ("s", "duration of the next step"),
    "p": ("m", "next foothold relative to the CoM at touchdown (foot minus CoM)"),
    "p_x": ("m", "next sagittal foothold relative to the CoM at touchdown"),
    "p_y": ("m", "next lateral foothold relative to the CoM at touchdown (right stance: "
            "positive to the left)"),
    "cost": ("1", "holistic objective of the plan (docs/solvers.md)"),
}


def data_names(axis_names: Sequence[str]) -> tuple[str, ...]:
    """The point arrays of a table with these axes: its plan fields, then ``cost``."""
    return (*walker_for(tuple(axis_names)).fields, "cost")


def grid_arrays(axis_names: Sequence[str]) -> tuple[str, ...]:
    """The arrays of a table's grid: its coordinates, point arrays, ``flag``
    and, with a ``t_elapsed`` axis, ``face_flag`` (not the touchdown table)."""
    names = tuple(axis_names)
    return (*names, *data_names(names), "flag",
            *(("face_flag",) if PHASE_AXIS in names else ()))


def read_attrs(path: str | Path) -> dict[str, Any]:
    """Group attributes of a store; :class:`TableError` if it is not a table."""
    import zarr
    if not Path(path).exists():
        raise TableError(f"{path}: no such table; build one with 'lutgen generate CONFIG "
                         f"--out {path}'")
    try:
        group = zarr.open_group(store=str(path), mode="r")
    except (FileNotFoundError, zarr.errors.GroupNotFoundError, ValueError) as exc:
        raise TableError(f"{path}: not a zarr group ({exc.__class__.__name__})") from None
    attrs = dict(group.attrs)
    if "schema_version" not in attrs:
        raise TableError(f"{path}: a zarr group, but not a lutgen table (no schema_version)")
    return attrs


@dataclass(frozen=True)
class StoredTable:
    """What :func:`read_table` read.

    Attributes
    ----------
    path : str
        Where it was read from.
    attrs : dict
        The group attributes (``params``, ``grid``, ``flag_rule``, ...).
    arrays : dict of str to ndarray
        The arrays asked for, loaded into memory.
    """

    path: str
    attrs: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def complete(self) -> bool:
        """Whether every chunk was written (the last write of a run)."""
        return self.attrs.get("complete") is True


def read_table(path: str | Path, arrays: Sequence[str] | None = None, *,
               complete: bool = True) -> StoredTable:
    """Read a table's attributes and the named arrays.

    Parameters
    ----------
    path : path
        The zarr store.
    arrays : sequence of str
        Arrays to load (the coordinates, named after their axes; data
        ``T_s0``, ``T_s1``, ``p`` (3-D: ``p_x``, ``p_y``), ``cost``; cells
        ``flag``, ``centre_cost``;
        ``done``). The default (None) is what a reader of a finished table
        needs: every axis's coordinates, the data, ``flag`` and, with a
        ``t_elapsed`` axis, ``face_flag``.
    complete : bool
        Refuse a table whose generation has not finished (the default); with
        False an unfinished table is read as it is (``lutgen info``).

    Raises
    ------
    TableError
        Missing, not a table, of a schema this version does not know,
        incomplete (with ``complete``), or damaged.
    """
    import zarr
    p = Path(path)
    attrs = read_attrs(p)
    schema = attrs.get("schema_version")
    if schema not in KNOWN_SCHEMAS:
        raise TableError(f"{p}: table schema {schema!r} is not one this lutgen knows "
                         f"({', '.join(map(str, KNOWN_SCHEMAS))}); regenerate it with this "
                         "version's lutgen")
    if complete and attrs.get("complete") is not True:
        raise TableError(f"{p}: the table is incomplete (its generation was interrupted); "
                         "run the same 'lutgen generate' command again to finish it")
    try:
        if arrays is None:
            grid = list(attrs["grid"])
            arrays = (*grid_arrays(grid),
                      *(("elapsed_from", *TOUCHDOWN_ARRAYS) if "touchdown" in attrs else ()))
        group = zarr.open_group(store=str(p), mode="r")
        loaded = {name: np.asarray(array(group, name)[...]) for name in arrays}
    except (KeyError, ValueError, TableError) as exc:
        raise TableError(f"{p}: the table is damaged ({exc})") from None
    return StoredTable(path=str(p), attrs=attrs, arrays=loaded)


def _classify(p: Path) -> str:
    """``"missing"``, ``"empty"`` (an empty folder, or a group whose creation
    was cut before its attributes: only ``zarr.json``), ``"table"`` or
    ``"foreign"`` (anything else, which is never deleted)."""
    if not p.exists():
        return "missing"
    if not p.is_dir():
        return "foreign"
    try:
        read_attrs(p)
        return "table"
    except TableError:
        pass
    names = {c.name for c in p.iterdir()}
    return "empty" if names <= {"zarr.json"} else "foreign"


def _rule(cfg: TableConfig) -> dict[str, Any]:
    """The flag rule a table of ``cfg`` is built by."""
    return flag_rule(cfg.is_3d, cfg.touchdown is not None, cfg.cone)


def create_or_resume(path: str | Path, cfg: TableConfig, *, overwrite: bool,
                     version: str) -> tuple[zarr.Group, bool]:
    """Open the store for writing; returns ``(group, resumed)``.

    A table made from another config is refused unless ``overwrite``; a path
    that is not a lutgen table is refused always (and left alone).
    """
    import zarr
    p = Path(path)
    recover_root(p)
    kind = _classify(p)
    if kind == "foreign":
        raise StoreError(
            f"{p} exists and is not a lutgen table; choose another --out (it is left alone, "
            "--overwrite only replaces lutgen tables)")
    if kind == "table" and not overwrite:
        attrs = read_attrs(p)
        if attrs.get("config_hash") != cfg.config_hash():
            raise StoreError(
                f"{p} was made from a different config (config_hash "
                f"{str(attrs.get('config_hash'))[:12]}... != {cfg.config_hash()[:12]}...); "
                "pass --overwrite to replace it, or choose another --out")
        if attrs.get("flag_rule") != _rule(cfg):
            # the flags of its finished chunks were set by another rule
            raise StoreError(
                f"{p} was started by a lutgen with another flag rule; pass --overwrite to "
                "rebuild it, or choose another --out")
        group = zarr.open_group(store=str(p), mode="r+")
        _ensure_arrays(group, cfg)
        return group, True
    if kind != "missing":
        shutil.rmtree(p)
    group = zarr.open_group(store=str(p), mode="w")
    # metadata first, marked incomplete, so a crash leaves a store that says so
    group.attrs.update({
        "schema_version": schema_version(cfg),
        "lutgen_version": version,
        "params": cfg.params.to_dict(),
        "grid": {a.name: a.to_dict() for a in cfg.axes},
        "chunks": list(cfg.chunks),
        "config_hash": cfg.config_hash(),
        "table_hash": cfg.table_hash(),
        "flag_rule": _rule(cfg),
        **({"touchdown": {"num": list(cfg.touchdown)}} if cfg.touchdown is not None else {}),
        "complete": False,
        "provenance": {
            "generator": f"lutgen {version}",
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "zarr": zarr.__version__,
        },
    })
    _ensure_arrays(group, cfg)
    return group, False


def _ensure_arrays(group: zarr.Group, cfg: TableConfig) -> None:
    shape = cfg.shape
    dims = cfg.axis_names
    cells = tuple(n - 1 for n in shape)
    cell_dims = tuple(f"{d}_cell" for d in dims)
    existing = set(group.array_keys())
    for ax in cfg.axes:
        if ax.name not in existing:
            units, meaning = AXIS_META[ax.name]
            a = group.create_array(ax.name, shape=(ax.num,), chunks=(ax.num,), dtype="f8",
                                   dimension_names=(ax.name,),
                                   attributes={"units": units, "long_name": meaning})
            a[:] = ax.points()
    for name in data_names(cfg.axis_names):
        units, meaning = _DATA[name]
        if name not in existing:
            group.create_array(name, shape=shape, chunks=cfg.chunks, dtype="f8",
                               fill_value=np.nan, dimension_names=dims,
                               attributes={"units": units, "long_name": meaning})
    # a chunk's cells are those whose lower corner is in it: the same chunking
    if "flag" not in existing:
        group.create_array("flag", shape=cells, chunks=cfg.chunks, dtype="u1",
                           fill_value=0, dimension_names=cell_dims,
                           attributes={"long_name": "interpolation-safety bits per cell",
                                       "flag_rule": _rule(cfg)})
    if "centre_cost" not in existing:
        group.create_array("centre_cost", shape=cells, chunks=cfg.chunks,
                           dtype="f8", fill_value=np.nan, dimension_names=cell_dims,
                           attributes={"long_name": "holistic optimum at the cell centre"})
    if PHASE_AXIS in dims:
        # the face t_elapsed = t_max: its cells, flagged in one dimension less
        d = dims.index(PHASE_AXIS)
        fshape = tuple(c for e, c in enumerate(cells) if e != d)
        fdims = tuple(c for e, c in enumerate(cell_dims) if e != d)
        fchunks = tuple(c for e, c in enumerate(cfg.chunks) if e != d)
        if "face_flag" not in existing:
            group.create_array("face_flag", shape=fshape, chunks=fchunks, dtype="u1",
                               fill_value=0, dimension_names=fdims,
                               attributes={"long_name": "interpolation-safety bits per cell "
                                           "of the face t_elapsed = t_max",
                                           "flag_rule": _rule(cfg)})
        if "face_centre_cost" not in existing:
            group.create_array("face_centre_cost", shape=fshape, chunks=fchunks, dtype="f8",
                               fill_value=np.nan, dimension_names=fdims,
                               attributes={"long_name": "holistic optimum at the centre of "
                                           "each face cell"})
    if cfg.touchdown is not None:
        _ensure_touchdown(group, cfg, cells, cell_dims, existing)
    if "done" not in existing:
        group.create_array("done", shape=cfg.chunk_counts, chunks=(1,) * len(shape), dtype="u1",
                           fill_value=0, compressors=None,
                           dimension_names=tuple(f"chunk_{d}" for d in dims),
                           attributes={"long_name": "1 once the chunk's data is written"})


#: The touchdown table's arrays (docs/table.md): its two axes, its plan and
#: cost on their points, its cell flags, and the marker written after them.
TOUCHDOWN_ARRAYS = ("touchdown_xdot", "touchdown_ydot", "touchdown_T_s1", "touchdown_p_x",
                    "touchdown_p_y", "touchdown_cost", "touchdown_flag")
_TD_META = {
    "touchdown_xdot": ("m/s", "sagittal CoM velocity at the end of the current step"),
    "touchdown_ydot": ("m/s", "lateral CoM velocity at the end of the current step"),
    "touchdown_T_s1": ("s", "duration of the next step, optimal from that touchdown"),
    "touchdown_p_x": ("m", "next sagittal foothold, optimal from that touchdown"),
    "touchdown_p_y": ("m", "next lateral foothold, optimal from that touchdown"),
    "touchdown_cost": ("1", "the next step's optimal cost V from that touchdown"),
}


def _ensure_touchdown(group: zarr.Group, cfg: TableConfig, cells: tuple[int, ...],
                      cell_dims: tuple[str, ...], existing: set[str]) -> None:
    assert cfg.touchdown is not None
    if "elapsed_from" not in existing:
        group.create_array("elapsed_from", shape=cells, chunks=cfg.chunks, dtype="f8",
                           fill_value=np.nan, dimension_names=cell_dims,
                           attributes={"units": "s", "long_name": "lowest elapsed-time bound "
                                       "the cell answers at the bound (inf: none)"})
    nx, ny = cfg.touchdown
    # with command axes, a touchdown table per command node, on the table's
    # own command coordinates
    cmd = [a for a in cfg.axes if axis(a.name).role == "command"]
    cshape = tuple(a.num for a in cmd)
    cdims = tuple(a.name for a in cmd)
    for name, shape, dims in (("touchdown_xdot", (nx,), ("touchdown_xdot",)),
                              ("touchdown_ydot", (ny,), ("touchdown_ydot",)),
                              *((f, (nx, ny, *cshape), ("touchdown_xdot", "touchdown_ydot",
                                                         *cdims))
                                for f in TOUCHDOWN_ARRAYS[2:6])):
        if name not in existing:
            units, meaning = _TD_META[name]
            group.create_array(name, shape=shape, chunks=shape, dtype="f8", fill_value=np.nan,
                               dimension_names=dims,
                               attributes={"units": units, "long_name": meaning})
    if "touchdown_flag" not in existing:
        fshape = (nx - 1, ny - 1, *(k - 1 for k in cshape))
        group.create_array("touchdown_flag", shape=fshape, chunks=fshape,
                           dtype="u1", fill_value=0,
                           dimension_names=("touchdown_xdot_cell", "touchdown_ydot_cell",
                                            *(f"{d}_cell" for d in cdims)),
                           attributes={"long_name": "interpolation-safety bits per touchdown "
                                       "cell"})
    if "touchdown_done" not in existing:
        # named like every array, so that xarray.open_zarr reads the table
        group.create_array("touchdown_done", shape=(1,), chunks=(1,), dtype="u1", fill_value=0,
                           compressors=None, dimension_names=("touchdown_marker",),
                           attributes={"long_name": "1 once the touchdown table is written"})


def touchdown_written(group: zarr.Group) -> bool:
    """Whether the touchdown table of the store is whole (its marker)."""
    try:
        return bool(np.asarray(array(group, "touchdown_done")[...])[0] == 1)
    except Exception:  # a marker torn by a kill counts as not written
        return False


def write_touchdown(group: zarr.Group, td: Touchdown) -> None:
    """Write the touchdown table, then its marker."""
    array(group, "touchdown_xdot")[...] = td.axes[0]
    array(group, "touchdown_ydot")[...] = td.axes[1]
    for k, name in enumerate(TOUCHDOWN_ARRAYS[2:6]):
        array(group, name)[...] = td.values[..., k]
    array(group, "touchdown_flag")[...] = td.flag
    array(group, "touchdown_done")[...] = 1


def array(group: zarr.Group, name: str) -> zarr.Array:
    """The array ``name`` of a table group (a typed ``group[name]``)."""
    import zarr
    node = group[name]
    if not isinstance(node, zarr.Array):
        raise TableError(f"{name} in the store is a group, not an array")
    return node


def write_tile(path: str | Path, tile: Tile) -> None:
    """Write one chunk's results, then its done marker (the resume point)."""
    import zarr
    group = zarr.open_group(store=str(path), mode="r+")
    for name, values in tile.data.items():
        array(group, name)[tile.points] = values
    if tile.flag.size:
        array(group, "flag")[tile.cells] = tile.flag
        array(group, "centre_cost")[tile.cells] = tile.centre_cost
    if tile.elapsed_from is not None:
        array(group, "elapsed_from")[tile.cells] = tile.elapsed_from
    if tile.face is not None and tile.face[1].size:
        cells, fflag, fcost = tile.face
        array(group, "face_flag")[cells] = fflag
        array(group, "face_centre_cost")[cells] = fcost
    array(group, "done")[tile.index] = 1


def done_chunks(group: zarr.Group) -> np.ndarray:
    """Boolean array of finished chunks; an unreadable marker counts as not done."""
    done = array(group, "done")
    try:
        return np.asarray(done[...]) == 1
    except Exception:  # a marker torn by a kill: read them one by one
        out = np.zeros(done.shape, dtype=bool)
        for idx in np.ndindex(*done.shape):
            try:
                out[idx] = done[idx] == 1
            except Exception:
                out[idx] = False
        return out


# A copy of the root metadata, taken before the last writes of a run rewrite
# it: a run killed while the root zarr.json is being rewritten leaves this,
# and the next run puts it back (the table then says incomplete, every
# chunk done, and is completed again).
_ROOT_BACKUP = "zarr.json.incomplete"


def mark_complete(group: zarr.Group, path: str | Path) -> None:
    """Flag the table complete (the last write of a run) and consolidate its
    metadata so that readers open it with one request; recoverable if killed
    while the root ``zarr.json`` is rewritten (see :func:`recover_root`)."""
    import zarr
    root = Path(path) / "zarr.json"
    backup = Path(path) / _ROOT_BACKUP
    tmp = backup.with_suffix(".tmp")
    tmp.write_bytes(root.read_bytes())
    os.replace(tmp, backup)  # atomic: the backup is whole or absent
    group.attrs["complete"] = True
    with warnings.catch_warnings():
        # zarr notes that consolidated metadata is an extension of v3; readers
        # that do not know it read the plain metadata
        warnings.simplefilter("ignore", UserWarning)
        zarr.consolidate_metadata(group.store)
    backup.unlink()


def recover_root(path: str | Path) -> bool:
    """Put back the root metadata a run killed during :func:`mark_complete`
    left torn; returns whether it did. A root ``zarr.json`` that reads as a
    table is left as it is (the backup is then stale and removed)."""
    p = Path(path)
    backup = p / _ROOT_BACKUP
    if not backup.is_file():
        return False
    try:
        read_attrs(p)
        backup.unlink()
        return False
    except TableError:
        os.replace(backup, p / "zarr.json")
        return True


#: The fields the policy interpolates, in the order of ``Table.values``: of a
#: 2-D table, and of a 3-D one.
FIELDS = PLANAR.fields
FIELDS_3D = SPATIAL.fields


@dataclass(frozen=True)
class LoadedTable(OfWalker):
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
    touchdown : Touchdown or None
        A 3-D table's touchdown table (plan and cost), which
        answers queries at their elapsed-time bound; None for other tables.
    elapsed_from : ndarray or None
        With ``touchdown``: per cell, the lowest bound it answers that way [s].
    """

    path: str
    params: LipParams
    axis_names: tuple[str, ...]
    axes: list[np.ndarray]
    values: np.ndarray
    flag: np.ndarray
    attrs: dict[str, Any]
    face_flag: np.ndarray | None = None
    touchdown: Touchdown | None = None
    elapsed_from: np.ndarray | None = None

    @property
    def has_face(self) -> bool:
        """Whether queries without a ``t_elapsed`` (or one past ``T_min``) are
        answered from the face ``t_elapsed = T_min`` with its own flags: a
        ``t_elapsed`` axis that ends at ``T_min``, and its face flags."""
        if PHASE_AXIS not in self.axis_names or self.face_flag is None:
            return False
        return bool(self.axes[self.axis_names.index(PHASE_AXIS)][-1] == self.params.T_min)


def load_table(path: str | Path) -> LoadedTable:
    """A complete table of a known schema loaded into memory (the arrays a
    policy answers from); :class:`TableError` otherwise."""
    p = Path(path)
    attrs = read_table(p, ()).attrs  # a complete table of a known schema, nothing read yet
    try:
        names = tuple(attrs["grid"])
        walker = walker_for(names)
        params = walker.params.from_dict(attrs["params"])
    except (KeyError, TypeError, ParameterError) as exc:
        raise TableError(f"{p}: the table is damaged ({exc})") from None
    # only what a policy answers from: not the costs, a fifth of a 3-D table
    t = read_table(p, (*names, *walker.fields, "flag",
                       *(("face_flag",) if PHASE_AXIS in names else ()),
                       *(("elapsed_from", *TOUCHDOWN_ARRAYS) if "touchdown" in attrs else ())))
    axes = [t.arrays[n].astype(np.float64) for n in names]
    values = np.stack([np.asarray(t.arrays[f], dtype=np.float64) for f in walker.fields],
                      axis=-1)
    if not np.isfinite(values).all():
        raise TableError(f"{p}: the table has missing values although marked complete")
    td = None
    beta = None
    if "elapsed_from" in t.arrays:
        a = t.arrays
        td = Touchdown(axes=(a["touchdown_xdot"].astype(np.float64),
                             a["touchdown_ydot"].astype(np.float64)),
                       values=np.stack([a[f].astype(np.float64)
                                        for f in TOUCHDOWN_ARRAYS[2:6]], axis=-1),
                       flag=a["touchdown_flag"].astype(np.uint8))
        beta = np.asarray(a["elapsed_from"], dtype=np.float64)
        if not (np.isfinite(td.values).all() and not np.isnan(beta).any()):
            raise TableError(f"{p}: the table's touchdown data are missing although marked "
                             "complete")
    return LoadedTable(path=str(p), params=params, axis_names=names, axes=axes, values=values,
                       flag=np.asarray(t.arrays["flag"], dtype=np.uint8), attrs=t.attrs,
                       face_flag=(t.arrays["face_flag"].astype(np.uint8)
                                  if "face_flag" in t.arrays else None),
                       touchdown=td, elapsed_from=beta)
