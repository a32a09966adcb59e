"""The table-config schema: validated data classes, no file access.

A bad config raises :class:`ConfigError` naming the key.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import ConfigError, ParameterError
from ..solvers._params import LipParams
from ..solvers._walker import PLANAR, SPATIAL, OfWalker, Walker
from ._axes import AXES, PHASE_AXIS

__all__ = ["ELAPSED_TOL", "STATE_AXES_3D", "TOUCHDOWN_NUM", "ConfigError",
           "GridAxis", "TableConfig", "parse_config"]

_AXES = tuple(a.name for a in AXES)
_REQUIRED = ("x", "xdot")
#: The state axes of a 3-D table, after which the optional axes follow.
STATE_AXES_3D = SPATIAL.state_axes
#: An interpolated ``T_s0`` this close below the interpolated elapsed-time
#: bound is rounding, answered at the bound, on a table with a ``t_elapsed``
#: axis (every node meets its own bound and the bound is linear in
#: ``t_elapsed``) [s]: the policy's rule, also written into exported tables.
ELAPSED_TOL = 1e-9
# Most grid points of a table (memory of the policy that loads it: 24 bytes
# of plan per point).
MAX_POINTS = 50_000_000
#: Points per axis of a 3-D table's touchdown table (``[touchdown] num``)
#: when the config does not say: the end-of-step velocities of the
#: elapsed-bound answers (docs/table.md).
TOUCHDOWN_NUM = (801, 801)
_TOUCHDOWN_MAX = 4001


@dataclass(frozen=True)
class GridAxis:
    """One axis of the table grid: ``num`` points from ``min`` to ``max``."""

    name: str
    min: float
    max: float
    num: int

    def points(self) -> np.ndarray:
        """The grid coordinates, computed the same way everywhere."""
        return np.linspace(self.min, self.max, self.num)

    def to_dict(self) -> dict[str, Any]:
        return {"min": self.min, "max": self.max, "num": self.num}


@dataclass(frozen=True)
class TableConfig(OfWalker):
    """A validated table config.

    Attributes
    ----------
    params : LipParams or LipParams3D
        The problem the table solves (a :class:`LipParams3D` for a 3-D
        table); with a ``v_d`` axis its ``v_d`` is the speed a query without
        one asks for, and each node is solved with its own.
    axes : tuple of GridAxis
        The grid, in array-dimension order: ``x``, ``xdot`` (and ``y``,
        ``ydot`` for a 3-D table), then the optional ``t_elapsed`` and
        ``v_d``.
    chunks : tuple of int
        Chunk shape of the data arrays; one chunk is one unit of work.
    touchdown : tuple of int or None
        Points per axis of the touchdown table, which answers queries at
        their elapsed-time bound (``[touchdown] num``): 3-D tables without
        ``t_elapsed`` and ``v_d`` axes have one (default
        :data:`TOUCHDOWN_NUM`), others None.
    """

    params: LipParams
    axes: tuple[GridAxis, ...]
    chunks: tuple[int, ...]
    touchdown: tuple[int, int] | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid points per axis."""
        return tuple(a.num for a in self.axes)

    @property
    def axis_names(self) -> tuple[str, ...]:
        """The axes' names, in array order."""
        return tuple(a.name for a in self.axes)

    def axis(self, name: str) -> GridAxis | None:
        """The axis ``name``, or None if the grid has none."""
        for a in self.axes:
            if a.name == name:
                return a
        return None

    @property
    def cone(self) -> bool:
        """Whether the plans keep a friction cone: a finite ``params.mu``
        (the mu of a query that gives none, with a ``mu`` axis)."""
        return math.isfinite(self.params.mu)

    @property
    def chunk_counts(self) -> tuple[int, ...]:
        """Chunks per axis (the last chunk of an axis may be partial)."""
        return tuple((n + c - 1) // c for n, c in zip(self.shape, self.chunks, strict=True))

    def to_dict(self) -> dict[str, Any]:
        params = {k: v for k, v in self.params.to_dict().items() if v is not None}
        d: dict[str, Any] = {
            "params": params,
            "grid": {a.name: a.to_dict() for a in self.axes},
            "store": {"chunks": list(self.chunks)},
        }
        if self.touchdown is not None:  # absent otherwise: the hashes of other tables stay
            d["touchdown"] = {"num": list(self.touchdown)}
        return d

    def config_hash(self) -> str:
        """Hash of the whole normalised config (a store is resumed only with
        the config it was made from)."""
        return _hash(self.to_dict())

    def table_hash(self) -> str:
        """Hash of what determines the values: parameters and grid, not the
        chunking (the same values come out whatever the chunking)."""
        d = self.to_dict()
        del d["store"]
        return _hash(d)


def _hash(data: dict[str, Any]) -> str:
    blob = json.dumps(data, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()


def _table(d: Any, key: str) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise ConfigError(f"{key}: must be a table, got {type(d).__name__}")
    return d


def _number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key}: must be finite, got {value!r}")
    return float(value)


def _int(value: Any, key: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: must be an integer, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{key}: must be >= {minimum}, got {value}")
    return value


def _unknown(d: dict[str, Any], allowed: tuple[str, ...], where: str) -> None:
    extra = sorted(set(d) - set(allowed))
    if extra:
        prefix = f"{where}." if where else ""
        raise ConfigError(
            f"{prefix}{extra[0]}: unknown key (allowed here: {', '.join(allowed)})"
        )


def parse_config(data: dict[str, Any]) -> TableConfig:
    """Validate a parsed TOML document against the table-config schema.

    A grid with ``[grid.y]`` and ``[grid.ydot]`` makes a 3-D table, whose
    ``[params]`` take the :class:`LipParams3D` fields.
    """
    _unknown(data, ("params", "grid", "store", "touchdown"), "")
    # the grid says which kind of table, and so which parameters; the
    # parameters are checked before a missing grid is reported
    grid = _table(data.get("grid", {}), "grid")
    _unknown(grid, _AXES, "grid")
    lateral = [n for n in ("y", "ydot") if n in grid]
    if len(lateral) == 1:
        other = "ydot" if lateral[0] == "y" else "y"
        raise ConfigError(f"grid.{other}: missing; a 3-D table needs both [grid.y] and "
                          "[grid.ydot] (or neither, for a 2-D table)")
    walker = SPATIAL if lateral else PLANAR
    params = _parse_params(_table(data.get("params", {}), "params"), walker)
    if "grid" not in data:
        raise ConfigError("grid: missing; need [grid.x] and [grid.xdot] with min, max, num")
    axes = []
    for name in _AXES:
        key = f"grid.{name}"
        if name not in grid:
            if name in _REQUIRED:
                raise ConfigError(f"{key}: missing; need min, max and num")
            continue
        ax = _table(grid[name], key)
        _unknown(ax, ("min", "max", "num"), key)
        for k in ("min", "max", "num"):
            if k not in ax:
                raise ConfigError(f"{key}.{k}: missing")
        lo = _number(ax["min"], f"{key}.min")
        hi = _number(ax["max"], f"{key}.max")
        if not lo < hi:
            raise ConfigError(f"{key}.min: must be < {key}.max, got min={lo} >= max={hi}")
        num = _int(ax["num"], f"{key}.num", 2)
        if num > 100_000:
            raise ConfigError(f"{key}.num: must be <= 100000, got {num}")
        axes.append(GridAxis(name, lo, hi, num))
    _check_axes(axes, params)

    store = _table(data.get("store", {}), "store")
    _unknown(store, ("chunks",), "store")
    # the phase and speed axes are short: whole by default, so that a chunk
    # has no halo along them
    chunks_raw = store.get("chunks", [walker.chunk if a.name in walker.state_axes else a.num
                                      for a in axes])
    if not isinstance(chunks_raw, list) or len(chunks_raw) != len(axes):
        raise ConfigError(f"store.chunks: must be a list of {len(axes)} integers (one per "
                          f"axis: {', '.join(a.name for a in axes)}), got {chunks_raw!r}")
    chunks = tuple(_int(c, "store.chunks", 1) for c in chunks_raw)
    touchdown = _parse_touchdown(data, axes, walker, params)
    return TableConfig(params=params, axes=tuple(axes), chunks=chunks, touchdown=touchdown)


def _parse_touchdown(data: dict[str, Any], axes: list[GridAxis], walker: Walker,
                     params: LipParams) -> tuple[int, int] | None:
    """``[touchdown]``: the touchdown table's size, for 3-D tables on the
    state axes and any command axes (a phase axis answers the bound
    itself). With command axes it holds one per command node, and is built
    only when asked for: a table per node costs as many more solves. A
    table with a friction cone has none: the certificate of its cells
    prices the second step without the cone."""
    cone = math.isfinite(params.mu)  # a mu axis holds params.mu: it is finite
    has = walker.is_3d and all(a.name != PHASE_AXIS for a in axes)
    if "touchdown" not in data:
        return TOUCHDOWN_NUM if has and not cone and len(axes) == walker.state_dims else None
    if has and cone:
        raise ConfigError("touchdown: a table with a friction cone (params.mu or [grid.mu]) "
                          "has no touchdown table (remove [touchdown]); its queries at the "
                          "elapsed-time bound are solved live")
    if not has:
        raise ConfigError("touchdown: only a 3-D table without a t_elapsed axis has a "
                          "touchdown table (remove [touchdown])")
    td = _table(data["touchdown"], "touchdown")
    _unknown(td, ("num",), "touchdown")
    raw = td.get("num", list(TOUCHDOWN_NUM))
    if not isinstance(raw, list) or len(raw) != 2:
        raise ConfigError(f"touchdown.num: must be a list of 2 integers (xdot_1, ydot_1), got "
                          f"{raw!r}")
    num = tuple(_int(n, "touchdown.num", 3) for n in raw)
    if max(num) > _TOUCHDOWN_MAX:
        raise ConfigError(f"touchdown.num: must be <= {_TOUCHDOWN_MAX}, got {list(num)}")
    return num[0], num[1]


def _parse_params(raw: dict[str, Any], walker: Walker) -> LipParams:
    """``[params]`` as the walker's parameters (:class:`LipParams`, or
    :class:`LipParams3D` for a 3-D table)."""
    fields = walker.param_fields
    if not walker.is_3d:
        lateral = sorted(set(raw) & (set(SPATIAL.param_fields) - set(walker.param_fields)))
        if lateral:
            raise ConfigError(f"params.{lateral[0]}: a lateral parameter, only for a 3-D table "
                              "(one with [grid.y] and [grid.ydot])")
    _unknown(raw, fields, "params")
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        if key in ("W1", "W2", "Q", "W1y", "W2y", "Qy"):
            if not isinstance(value, list) or len(value) != 2:
                raise ConfigError(f"params.{key}: must be a list of 2 numbers, got {value!r}")
            kwargs[key] = tuple(_number(v, f"params.{key}") for v in value)
        else:
            kwargs[key] = _number(value, f"params.{key}")
    try:
        return walker.params(**kwargs)
    except ParameterError as exc:
        raise ConfigError(f"params.{exc.field}: {exc}") from None


def _check_axes(axes: list[GridAxis], params: LipParams) -> None:
    """The optional axes within their meaning; the grid within memory."""
    by_name = {a.name: a for a in AXES}
    for ax in axes:
        meta = by_name[ax.name]
        if meta.role == "command" and ax.name not in type(params).FIELDS:
            raise ConfigError(f"grid.{ax.name}: a lateral parameter's axis, only for a 3-D "
                              "table (one with [grid.y] and [grid.ydot])")
        bad = meta.config_error(ax.min, ax.max, params)
        if bad is not None:
            raise ConfigError(f"{bad[0]}: {bad[1]}")
    total = int(np.prod([a.num for a in axes], dtype=np.int64))
    if total > MAX_POINTS:
        raise ConfigError(f"grid: {total} points; at most {MAX_POINTS} (reduce a num)")
