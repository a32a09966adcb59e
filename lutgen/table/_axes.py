"""The registry of table axes: every axis a table may have, declared once.

Pure data and rules, no I/O. The config reader, the generator, the store,
the policy, the HTTP layer, the web page, the evaluation and the plots take
an axis' name, units, meaning and role from here, and act by its role:

- ``"state"``: a coordinate of the CoM state relative to the stance foot
  (``x``, ``xdot``; ``y``, ``ydot`` in 3-D). Every query gives it.
- ``"phase"``: ``t_elapsed``, the time already spent in the step. A node is
  solved with the bound :math:`T_{s0} \\ge \\max(T_{min} - t_{elapsed}, 0)`;
  a query past ``T_min``, or without one, is answered at ``T_min``, where
  the bound is 0.
- ``"command"``: a scalar field of :class:`lutgen.LipParams` varied over the
  grid (``v_d``, the speed command; ``v_y``, the lateral one, of 3-D
  tables). A table holds right stances: a left stance reads it at ``-v_y``
  (:meth:`lutgen.LipParams3D.mirrored`). A node is solved with its own value;
  a query without one is answered at the table's own (``params.<name>``);
  one off the axis, or unlike the single value of a table without the
  axis, is solved live with that value (``reason = "out_of_domain"``).
  ``mu``, the friction cone's coefficient, is a command too; a table
  without a cone (``params.mu`` infinite, no ``[grid.mu]``) answers a
  query's ``mu`` from its own plan where that plan stays inside the cone,
  since it is then the cone's optimum too, and live where it does not
  (``reason = "friction_cone"``).

A new command axis is one :class:`Axis` in :data:`AXES` (its name a scalar
parameter); ``docs/architecture.md`` has the recipe.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..solvers._params import LipParams, LipParams3D

__all__ = ["AXES", "AXIS_META", "COMMAND_AXES", "CONE_COMMAND", "PHASE_AXIS", "Axis", "AxisRole",
           "axis", "split_commands"]

AxisRole = Literal["state", "phase", "command"]


@dataclass(frozen=True)
class Axis:
    """One table axis.

    Attributes
    ----------
    name : str
        The axis' name: a config's ``[grid.<name>]``, the store's dimension
        name, the query's argument.
    units : str
        Its units (stored with the coordinates).
    meaning : str
        What it is, in a few words (stored with the coordinates, and the
        HTTP field's description).
    role : {"state", "phase", "command"}
        How a table and a query treat it (see the module docstring).
    positive : bool
        Whether a query's value must be > 0 (a command that is a physical
        magnitude, as ``mu``).
    """

    name: str
    units: str
    meaning: str
    role: AxisRole
    positive: bool = False

    def absent(self, params: Any) -> float:
        """The coordinate of a query that gives no value for this (phase or
        command) axis: ``T_min`` for the phase, the table's own value of a
        command."""
        if self.role == "phase":
            return float(params.T_min)
        if self.role == "command":
            return float(getattr(params, self.name))
        raise ValueError(f"a state axis ({self.name}) has no absent value")

    def config_error(self, lo: float, hi: float, params: Any) -> tuple[str, str] | None:
        """``(key, message)`` when a grid axis ``[lo, hi]`` breaks this axis'
        rule with ``params``, else None."""
        if self.role == "phase":
            if lo < 0:
                return (f"grid.{self.name}.min", f"must be >= 0 ({self.meaning}), got {lo}")
            if hi > params.T_min:
                return (f"grid.{self.name}.max",
                        f"must be <= params.T_min = {params.T_min} (from T_min on, the bound "
                        f"on T_s0 is 0, as at T_min), got {hi}")
        if self.role == "command":
            own = getattr(params, self.name)
            if self.positive and lo <= 0:
                return (f"grid.{self.name}.min", f"must be > 0 ({self.meaning}), got {lo}")
            if not lo <= own <= hi:
                return (f"params.{self.name}",
                        f"must lie on the {self.name} axis [{lo}, {hi}] (it is the "
                        f"{self.name} of a query that gives none), got {own}")
        return None


#: Every axis a table may have, in array order: the state axes, then the
#: phase, then the commands.
AXES: tuple[Axis, ...] = (
    Axis("x", "m", "CoM position relative to the stance foot", "state"),
    Axis("xdot", "m/s", "CoM velocity", "state"),
    Axis("y", "m", "lateral CoM position relative to the stance foot (positive to the left)",
         "state"),
    Axis("ydot", "m/s", "lateral CoM velocity", "state"),
    Axis("t_elapsed", "s", "time already spent in the current step", "phase"),
    Axis("v_d", "m/s", "desired end-of-step velocity (speed command)", "command"),
    Axis("v_y", "m/s", "desired lateral speed, positive to the left (3-D tables)", "command"),
    Axis("mu", "1", "floor friction coefficient: the plan keeps the CoM within mu z_c of the "
         "stance foot (the friction cone)", "command", positive=True),
)
_BY_NAME = {a.name: a for a in AXES}
#: ``name -> (units, meaning)`` of every axis.
AXIS_META: dict[str, tuple[str, str]] = {a.name: (a.units, a.meaning) for a in AXES}
#: The phase axis' name.
PHASE_AXIS = next(a.name for a in AXES if a.role == "phase")
#: The command that is the friction cone's coefficient (the module docstring).
CONE_COMMAND = "mu"
#: The command axes' names, in array order.
COMMAND_AXES: tuple[str, ...] = tuple(a.name for a in AXES if a.role == "command")

_SCALARS = {f for f in LipParams3D.FIELDS if f not in LipParams3D._WEIGHTS}
for _name in COMMAND_AXES:  # a command is a parameter the solvers take per node
    if _name not in _SCALARS:
        raise TypeError(f"command axis {_name} is not a scalar field of LipParams3D")


def axis(name: str) -> Axis:
    """The registered axis ``name`` (KeyError if there is none)."""
    return _BY_NAME[name]


def split_commands(params: LipParams, commands: Mapping[str, NDArray[np.float64]], *,
                   v_d_per_row: bool = True) -> list[tuple[Any, LipParams, Any]]:
    """A batch's rows grouped by their commands, one solve per group:
    ``(rows, params, v_d)`` with the positions of the rows (None: all of
    them), ``params`` with the group's commands, and ``v_d`` for the
    solvers' own argument (None if not given).

    ``commands`` holds an array of one value per row for each command given.
    With ``v_d_per_row`` (a live batch) ``v_d`` is left out of the grouping
    and comes back as the rows' array (the solvers take it per row);
    without (a table's nodes, a few speeds for many nodes) it is grouped as
    well and comes back as one number, so that a group has one parameter
    row.
    """
    v_d = commands.get("v_d")
    other = {k: a for k, a in commands.items() if k != "v_d" or not v_d_per_row}
    if not other:
        return [(None, params, v_d)]
    if all(a.shape == (1,) for a in other.values()):
        # one row (a query's live solve): its group without the arrays'
        # stacking and comparing, most of the call
        values = {k: float(a[0]) for k, a in other.items()}
        one_v_d = v_d if v_d_per_row else values.pop("v_d", None)
        return [(None, _replaced(params, tuple(values.items())) if values else params,
                 one_v_d)]
    cols = np.column_stack(list(other.values()))
    # one command for every row (a control loop's query): one group, without
    # np.unique's sort (a hundred microseconds)
    uniform = bool((cols == cols[0]).all())
    groups: list[tuple[Any, LipParams, Any]] = []
    for value in (cols[:1] if uniform else np.unique(cols, axis=0)):
        rows = None if uniform else np.flatnonzero(np.all(cols == value, axis=1))
        values = dict(zip(other, (float(v) for v in value), strict=True))
        if v_d_per_row:
            group_v_d: Any = None if v_d is None else v_d if rows is None else v_d[rows]
        else:
            group_v_d = values.pop("v_d", None)
        groups.append((rows, _replaced(params, tuple(values.items())) if values else params,
                       group_v_d))
    return groups


@functools.lru_cache(maxsize=256)
def _replaced(params: Any, values: tuple[tuple[str, float], ...]) -> Any:
    """``params`` with the commands ``values`` (a command changes at most
    once a step: the checks of a new parameter set are not paid per query)."""
    return params.replace(**dict(values))
