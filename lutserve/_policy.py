r"""The online policy: interpolate the table where that is safe, solve live
where it is not.

A query goes live, for the first reason that applies in this order:

1. ``"out_of_domain"``: the state is outside the table's grid;
2. ``"critical_line"``: its cell straddles the critical line
   :math:`x = -T_c \dot x`;
3. ``"foothold_bound"``: its cell's corners differ in which foothold bound
   :math:`|p| = L_{max}` is active (where ``T_s1`` jumps);
4. ``"flagged_cell"``: the generator flagged the cell for another reason
   (its interpolated plan costs too much at the cell centre);
5. ``"elapsed_bound"``: the interpolated ``T_s0`` is below
   :math:`\max(T_{min} - t_{elapsed}, 0)`.

Otherwise the answer is the multilinear interpolation of the cell's corners,
``source = "table"`` and ``reason = ""``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lutgen import (
    InputError,
    LipParams,
    T_s0_lower_bound,
    T_s0_lower_bounds,
    as_finite,
    as_states,
    solve_holistic,
    solve_holistic_batch,
    solve_sequential,
    solve_sequential_batch,
)

from ._interp import OK, OUT_OF_DOMAIN, REASON_CODES, Grid
from ._table import Table, open_table

__all__ = ["LiveMode", "Policy", "PolicyPlan", "PolicyPlans"]

LiveMode = Literal["sequential", "holistic"] | None
_LIVE_MODES = ("sequential", "holistic", None)


class PolicyPlan(NamedTuple):
    """The policy's answer for one state (immutable; a named tuple, which is
    several times cheaper to build than a frozen dataclass in a 1 kHz loop).

    Attributes
    ----------
    T_s0, T_s1 : float
        Remaining duration of the current step and duration of the next [s].
    p : float
        Next foothold relative to the CoM at touchdown [m].
    source : str
        ``"table"`` (interpolated) or ``"live"`` (solved for this query).
    reason : str
        Why it went live (see :mod:`lutserve._policy`); ``""`` for table answers.
    """

    T_s0: float
    T_s1: float
    p: float
    source: str
    reason: str


@dataclass(frozen=True)
class PolicyPlans:
    """The policy's answers for many states; arrays of shape ``(n,)``.

    Attributes
    ----------
    T_s0, T_s1, p : ndarray of float
    source, reason : ndarray of str
    """

    T_s0: NDArray[np.float64]
    T_s1: NDArray[np.float64]
    p: NDArray[np.float64]
    source: NDArray[np.str_]
    reason: NDArray[np.str_]

    def __len__(self) -> int:
        return int(self.T_s0.shape[0])


class Policy:
    """Step-timing policy over a lutgen table.

    Build one with :meth:`open`. A ``Policy`` is read-only after opening and
    safe to share between threads.

    Parameters
    ----------
    table : Table
        A loaded table (see :meth:`open`).
    live : {"sequential", "holistic", None}
        The live solver for states the table cannot answer: ``"sequential"``
        (default, the fast one), ``"holistic"`` (the table's own problem), or
        ``None``: never solve live, plain interpolation everywhere (the
        baseline); out-of-domain queries are then a ``lutgen.InputError``
        (a ``ValueError``).

    Notes
    -----
    Out of domain (compare ``scipy.interpolate.RegularGridInterpolator``'s
    ``bounds_error``): with a live solver, states outside the grid are solved
    live (``reason = "out_of_domain"``); with ``live=None`` they raise
    :class:`lutgen.InputError` naming the rows. There is no extrapolation.
    """

    def __init__(self, table: Table, live: LiveMode = "sequential") -> None:
        _check_live(live)
        self.table = table
        self.live: LiveMode = live
        self.params: LipParams = table.params
        self._grid = Grid(table.axes, table.values, table.flag)
        self._solve = {"sequential": solve_sequential, "holistic": solve_holistic}.get(
            live or "")
        self._solve_batch = {"sequential": solve_sequential_batch,
                             "holistic": solve_holistic_batch}.get(live or "")

    @classmethod
    def open(cls, path: str | Path, live: LiveMode = "sequential") -> Policy:
        """Open a table read-only (it is loaded into memory once).

        Raises
        ------
        lutgen.TableError
            Missing, incomplete, unknown-schema or damaged table.
        lutgen.InputError
            Unknown ``live`` mode.
        """
        _check_live(live)  # before reading the table
        return cls(open_table(path), live=live)

    # -- queries -----------------------------------------------------------

    def query(self, x: float, xdot: float, t_elapsed: float | None = None) -> PolicyPlan:
        """The plan for one state.

        Parameters
        ----------
        x : float
            CoM position relative to the stance foot [m].
        xdot : float
            CoM velocity [m/s].
        t_elapsed : float or None
            Time already spent in the current step [s]; ``None``: the table's
            own bound ``T_s0 >= 0``.
        """
        xf = as_finite("x", x)
        vf = as_finite("xdot", xdot)
        # -1: no bound for the kernel (the table's own bound T_s0 >= 0)
        lo0 = -1.0 if t_elapsed is None else T_s0_lower_bound(self.params, t_elapsed)
        T_s0, T_s1, p, code = self._grid.query_one((xf, vf), lo0)
        if code == OK or self.live is None:
            if code == OUT_OF_DOMAIN:
                raise InputError(f"state ({xf}, {vf}) is outside the table's domain "
                                 f"{self.domain}; open the policy with a live solver to "
                                 "answer it")
            return PolicyPlan(T_s0, T_s1, p, "table", "")
        assert self._solve is not None
        s = self._solve(xf, vf, self.params, t_elapsed=t_elapsed)
        return PolicyPlan(s.T_s0, s.T_s1, s.p, "live", REASON_CODES[code])

    def query_batch(self, states: ArrayLike, t_elapsed: ArrayLike | None = None) -> PolicyPlans:
        """Plans for every row of ``states`` (shape ``(n, 2)``).

        ``t_elapsed`` is ``None``, a scalar, or an array of shape ``(n,)``.
        Row ``i`` equals ``query(*states[i], t_elapsed[i])``.
        """
        arr = as_states(states)
        n = arr.shape[0]
        lo0 = (np.full(n, -1.0) if t_elapsed is None
               else T_s0_lower_bounds(self.params, t_elapsed, n))
        out, reason = self._grid.query(arr, lo0)
        live = reason != OK
        if self.live is None:
            bad = np.flatnonzero(reason == OUT_OF_DOMAIN)
            if bad.size:
                raise InputError(f"rows {bad[:10].tolist()} are outside the table's domain "
                                 f"{self.domain}; open the policy with a live solver to "
                                 "answer them")
            live[:] = False
        elif live.any():
            assert self._solve_batch is not None
            rows = np.flatnonzero(live)
            te = None
            if t_elapsed is not None:
                te = np.broadcast_to(np.asarray(t_elapsed, dtype=np.float64), (n,))[rows]
            s = self._solve_batch(arr[rows], self.params, te)
            out[rows, 0], out[rows, 1], out[rows, 2] = s.T_s0, s.T_s1, s.p
        codes = np.where(live, reason, OK)
        return PolicyPlans(
            T_s0=out[:, 0].copy(), T_s1=out[:, 1].copy(), p=out[:, 2].copy(),
            source=np.where(live, "live", "table"),
            reason=np.asarray(REASON_CODES)[codes],
        )

    # -- description -------------------------------------------------------

    @property
    def domain(self) -> dict[str, tuple[float, float]]:
        """The grid's extent per axis."""
        return {n: (float(a[0]), float(a[-1]))
                for n, a in zip(self.table.axis_names, self.table.axes, strict=True)}

    def describe(self) -> dict[str, Any]:
        """Parameters, grid, schema, provenance and live mode (JSON-ready)."""
        a = self.table.attrs
        return {
            "path": Path(self.table.path).name,
            "live": self.live,
            "schema_version": a["schema_version"],
            "params": a["params"],
            "grid": a["grid"],
            "chunks": a.get("chunks"),
            "config_hash": a.get("config_hash"),
            "table_hash": a.get("table_hash"),
            "flag_rule": a.get("flag_rule"),
            "provenance": a.get("provenance"),
            "lutgen_version": a.get("lutgen_version"),
        }


def _check_live(live: Any) -> None:
    if live not in _LIVE_MODES:
        raise InputError(f"live must be 'sequential', 'holistic' or None, got {live!r}")
