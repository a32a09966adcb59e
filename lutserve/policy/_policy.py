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
   :math:`\max(T_{min} - t_{elapsed}, 0)`;
6. ``"friction_cone"``: the table's plan leaves the friction cone of the
   query's ``mu`` (or, on a table with a cone, of its own),
   :math:`|c - p| > \mu z_c` somewhere over the two steps
   (:func:`lutgen.plan_cone_excess`): by any amount on a table without a
   cone, whose plan is the cone's optimum only while inside; by more than
   :data:`lutgen.CONE_ABS` on a table with one (a ``mu`` axis, or one
   ``params.mu``), whose interpolated plan is its optimum's blend. A cell
   with the cone's edge alone (flag bit 8) goes live for it too. The live
   solve has the cone.

Otherwise the answer is the multilinear interpolation of the cell's corners,
``source = "table"`` and ``reason = ""``. Every live solve has the query's
commands, ``mu`` included.

Before that, with ``time_shift`` (the default on tables with a ``t_elapsed``
axis and on 3-D tables), a query with an elapsed-time bound
:math:`\tau = \max(T_{min} - t_{elapsed}, 0) > 0` is looked up at the state
:math:`\tau` later on the same foot, without a bound; where the table
answers that state with :math:`\tau + T_{s0}' \le T_{max}`, the plan is
:math:`(\tau + T_{s0}', T_{s1}', p')`, the same optimum (docs/policy.md).
After that, a 3-D table with a touchdown table answers a query that would go
live for ``"elapsed_bound"`` at its bound, :math:`T_{s0} = \tau` and the rest
from the touchdown table at its end-of-step velocities, where its cell
certifies that (``elapsed_from``, docs/policy.md).

A 3-D table (axes ``x, xdot, y, ydot``) holds right stances only; a left
stance is answered from it by the mirror symmetry: ``y``, ``ydot`` negated
for the lookup, ``p_y`` negated in the answer.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lutgen import (
    COMMAND_AXES,
    CONE_ABS,
    CONE_COMMAND,
    ELAPSED_TOL,
    InputError,
    LipParams,
    LipParams3D,
    Push,
    Stances,
    T_s0_lower_bound,
    T_s0_lower_bounds,
    as_finite,
    as_per_row,
    as_push,
    as_stances,
    as_states,
    axis,
    plan_cone_excess,
    plan_cone_excess_batch,
    plan_cost,
    plan_cost_3d,
    solve_during_push,
    solve_during_push_3d,
    split_commands,
)

from ._interp import (
    ELAPSED_BOUND,
    FRICTION_CONE,
    OK,
    OUT_OF_DOMAIN,
    REASON_CODES,
    SOURCE_CODES,
    Answers,
    Grid,
    bound_rows,
    for_slices,
    per_row,
    shift_point,
    shift_rows,
)
from ._table import Table, open_table

__all__ = ["REASON_CODES", "SOURCE_CODES", "LiveMode", "Policy", "PolicyPlan", "PolicyPlan3D",
           "PolicyPlans", "PolicyPlans3D", "precompile"]

# Rounds of every call in Policy.warm.
_WARM_ROUNDS = 10

LiveMode = Literal["sequential", "holistic"] | None
_LIVE_MODES = ("sequential", "holistic", None)


_new_tuple = tuple.__new__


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
        Why it went live (see :mod:`lutserve.policy._policy`); ``""`` for table answers.
    """

    T_s0: float
    T_s1: float
    p: float
    source: str
    reason: str


class PolicyPlan3D(NamedTuple):
    """The policy's answer for one state of a 3-D table.

    Attributes
    ----------
    T_s0, T_s1 : float
        Remaining duration of the current step and duration of the next [s].
    p_x, p_y : float
        Next foothold relative to the CoM at touchdown, sagittal and lateral
        (positive to the left, whatever the stance) [m].
    source, reason : str
        As in :class:`PolicyPlan`.
    """

    T_s0: float
    T_s1: float
    p_x: float
    p_y: float
    source: str
    reason: str


class _Codes:
    """The string views of a batch's ``source_code`` and ``reason_code``,
    built on first use: the table path allocates only the numeric arrays."""

    source_code: NDArray[np.uint8]
    reason_code: NDArray[np.uint8]

    @cached_property
    def source(self) -> NDArray[np.str_]:
        """``"table"`` or ``"live"`` per state (from ``source_code``)."""
        return np.asarray(SOURCE_CODES)[self.source_code]

    @cached_property
    def reason(self) -> NDArray[np.str_]:
        """Why each state went live, ``""`` for table answers (from ``reason_code``)."""
        return np.asarray(REASON_CODES)[self.reason_code]

    def __len__(self) -> int:
        return int(self.source_code.shape[0])


@dataclass(frozen=True)
class PolicyPlans3D(_Codes):
    """The policy's answers for many states of a 3-D table; arrays of shape ``(n,)``.

    Attributes
    ----------
    T_s0, T_s1, p_x, p_y : ndarray of float
    source_code, reason_code, source, reason
        As in :class:`PolicyPlans`.
    """

    T_s0: NDArray[np.float64]
    T_s1: NDArray[np.float64]
    p_x: NDArray[np.float64]
    p_y: NDArray[np.float64]
    source_code: NDArray[np.uint8]
    reason_code: NDArray[np.uint8]


@dataclass(frozen=True)
class PolicyPlans(_Codes):
    """The policy's answers for many states; arrays of shape ``(n,)``.

    Attributes
    ----------
    T_s0, T_s1, p : ndarray of float
    source_code : ndarray of uint8
        0 table, 1 live (:data:`SOURCE_CODES`).
    reason_code : ndarray of uint8
        0 none, 1 out_of_domain, 2 critical_line, 3 foothold_bound,
        4 flagged_cell, 5 elapsed_bound, 6 friction_cone
        (:data:`REASON_CODES`): the reasons in their order of precedence.
    source, reason : ndarray of str
        The same as strings, built when first asked for.
    """

    T_s0: NDArray[np.float64]
    T_s1: NDArray[np.float64]
    p: NDArray[np.float64]
    source_code: NDArray[np.uint8]
    reason_code: NDArray[np.uint8]


class Policy:
    r"""Step-timing policy over a lutgen table, 2-D or 3-D.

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
        (a ``ValueError``). A 3-D table's live solves are the 3-D solvers.
    threads : int or None
        Threads of :meth:`query_batch` (see :meth:`open`).
    warm : bool
        Call every kernel once before returning (:meth:`warm`).
    time_shift : bool or None
        Answer a query with a bound :math:`\tau = \max(T_{min} -
        t_{elapsed}, 0) > 0` from the table's plan for the state :math:`\tau`
        later without a bound, when the table answers that state and
        :math:`\tau + T_{s0}' \le T_{max}`: the same optimum (the objective
        depends on ``T_s0`` only through the state at touchdown;
        docs/policy.md), so neither the phase axis nor a live solve is
        needed for it. Otherwise the query is answered as without the
        shift. ``None`` (default): on for tables with a ``t_elapsed`` axis
        and for 3-D tables, off for 2-D tables without one, whose answers
        stay those of earlier versions bit for bit. Not used with
        ``live=None``.

    Attributes
    ----------
    walker : lutgen.Walker
        The table's walker model (:data:`lutgen.PLANAR` or :data:`lutgen.SPATIAL`).
    is_3d : bool
        Whether the table has both planes: queries then take ``y``, ``ydot``
        and ``stance`` and answer ``p_x``, ``p_y``.
    state_dims : int
        2 (``x, xdot``) or 4 (``x, xdot, y, ydot``): the columns of a batch.
    time_shift : bool
        Whether queries with an elapsed-time bound try the shifted state first.

    Notes
    -----
    Out of domain (compare ``scipy.interpolate.RegularGridInterpolator``'s
    ``bounds_error``): with a live solver, states outside the grid are solved
    live (``reason = "out_of_domain"``); with ``live=None`` they raise
    :class:`lutgen.InputError` naming the rows. There is no extrapolation.
    """

    def __init__(self, table: Table, live: LiveMode = "sequential", *,
                 threads: int | None = None, warm: bool = True,
                 time_shift: bool | None = None) -> None:
        _check_live(live)
        if not isinstance(warm, bool):
            raise InputError(f"warm must be True or False, got {warm!r}")
        _check_time_shift(time_shift)
        self.threads = _check_threads(threads)
        # batches split over this many threads (the kernels release the
        # GIL); shared by every caller: ThreadPoolExecutor is thread-safe
        self._pool = (ThreadPoolExecutor(self.threads, thread_name_prefix="lutserve-batch")
                      if self.threads > 1 else None)
        self.table = table
        self.live: LiveMode = live
        self.params: LipParams = table.params
        names = table.axis_names
        self.walker = table.walker
        self.is_3d = self.walker.is_3d
        self.state_dims = self.walker.state_dims
        self._kind = self.walker.description
        self._has_t = any(axis(n).role == "phase" for n in names)
        # the table's command axes and the coordinate of a query without one
        self._commands = tuple((n, axis(n).absent(self.params)) for n in names
                               if axis(n).role == "command")
        self._command_names = frozenset(n for n, _ in self._commands)
        # a table with a cone checks each of its answers against the cone of
        # the query's mu, or of its own (None: a table without one)
        own_mu = float(self.params.mu)
        self._own_mu = own_mu if math.isfinite(own_mu) else None
        # how far an answer may leave the cone: a plan of a table without one
        # is the cone's optimum only while inside; one of a table with a cone
        # is its optimum interpolated, kept within lutgen.CONE_ABS
        self._cone_tol = 0.0 if self._own_mu is None else CONE_ABS
        # a left stance reads a 3-D table at -v_y (_mirrored)
        self._own_v_y = self.is_3d and float(getattr(self.params, "v_y", 0.0)) != 0.0
        self._extra = len(names) - self.state_dims
        # off by default on (x, xdot) tables only: their answers stay those
        # of the versions before the shift, bit for bit
        self.time_shift: bool = (self._has_t or self.is_3d) if time_shift is None else time_shift
        self._T_c = float(self.params.T_c)
        self._T_max = float(self.params.T_max)
        self._grid = Grid(table.axes, table.values, table.flag,
                          elapsed_tol=ELAPSED_TOL if self._has_t else 0.0)
        # queries at t_elapsed >= T_min (or none) lie on the face t = T_min:
        # answered from it, with its own flags, when the axis ends there
        self._face: Grid | None = None
        if table.has_face and table.face_flag is not None:
            d = next(i for i, n in enumerate(names) if axis(n).role == "phase")
            self._face = Grid([a for e, a in enumerate(table.axes) if e != d],
                              np.take(table.values, -1, axis=d), table.face_flag)
            self._t_axis = d
        # a 3-D table's answers at the elapsed-time bound (docs/policy.md)
        self._td: Grid | None = None
        if table.touchdown is not None and table.elapsed_from is not None:
            td = table.touchdown
            # with command axes: a touchdown table per command node, on axes
            # (xdot_1, ydot_1, commands...) (lutgen.table._touchdown)
            cmd_axes = [a for n, a in zip(names, table.axes, strict=True)
                        if axis(n).role == "command"]
            self._td = Grid([*td.axes, *cmd_axes], td.values[..., :3], td.flag)
            self._beta = np.ascontiguousarray(table.elapsed_from.reshape(-1))
            self._beta.flags.writeable = False
        self._solve: Any = None
        self._solve_batch: Any = None
        if live is not None:
            self._solve, self._solve_batch = self.walker.solvers(live)
        if warm:
            self.warm()

    def warm(self) -> None:
        """Call every compiled kernel this policy may use once: numba loads a
        kernel on its first call (about 0.3 s for the live solves), which a
        1 kHz loop cannot wait for. :meth:`open` does it unless ``warm=False``;
        once a process has loaded the kernels it takes microseconds."""
        from lutgen import announce_compile, compile_elsewhere, live_kernels, uncached

        live = live_kernels(self.is_3d, self.live) if self.live else []
        table_kernels = [self._grid.point_kernel, self._grid.batch_kernel]
        if self._td is not None:
            table_kernels.append(bound_rows)
        announce_compile("the policy's kernels", [*table_kernels, *live])
        if self.live and uncached(live) and uncached(table_kernels):
            # both to compile: the table's kernels in another process (a
            # policy without a live solver warms them), the live solver's
            # here, at once on two cores; this process then loads the former.
            # The sequential solver's stage 1 goes to the other process
            # first: the table's kernels alone take it less time than the
            # live solver takes this one
            seq = self.live == "sequential"
            first = (f"from lutgen import WALKERS; next(w for w in WALKERS if w.name == "
                     f"{self.walker.name!r}).compile_sequential_stage(1); ") if seq else ""
            # a stand-in of this table's structure: the kernels depend on the
            # kind and the axes, not on the values, which it would take the
            # other process seconds to read on a large table
            shape = _Structure.of(self.table)
            other = compile_elsewhere(
                f"{first}from lutserve.policy._policy import _Structure; "
                f"_Structure{tuple(shape)!r}.compile(time_shift={self.time_shift!r})")
            if seq and other is not None:
                # stage 2 before the solvers that call stage 1: by then the
                # other process has it in the cache
                self.walker.compile_sequential_stage(2)
            self.walker.compile_solvers((self.live,), cost=False)
            if other is not None:
                other.wait()
        axes = self.table.axes
        # the centre of a cell the table answers (the table path), and a
        # state outside the grid (the live path)
        clear = np.flatnonzero(self.table.flag.ravel() == 0)
        cell = np.unravel_index(int(clear[0]) if clear.size else 0, self.table.flag.shape)
        inside = [0.5 * (float(a[i]) + float(a[i + 1]))
                  for a, i in zip(axes[:self.state_dims], cell, strict=False)]
        outside = [float(a[-1]) + 1.0 for a in axes[:self.state_dims]]
        stances = ("right", "left") if self.is_3d else ("right",)
        rows = [inside] if self.live is None else [inside, outside]
        # each call a few times: the interpreter specialises a function's
        # code after a few calls, which the first real query should not pay
        for _ in range(_WARM_ROUNDS):
            if self._td is not None:
                # the answers at the elapsed-time bound, whichever rows reach them
                self._warm_bound(inside)
            for t_el in (None, 0.5 * self.params.T_min):  # the face and the full grid
                for st in rows:
                    for stance in stances:
                        kw: dict[str, Any] = {}
                        if self.is_3d:
                            kw = {"y": st[2], "ydot": st[3], "stance": stance}
                        self.query(st[0], st[1], t_el, **kw)
                self.query_batch(np.array(rows), t_el, stance=stances[-1])

    def _warm_bound(self, state: list[float]) -> None:
        """Call the kernel of the answers at the bound, as the rule calls it."""
        g = self._td
        assert g is not None
        tau = 0.5 * self.params.T_min
        block = np.empty((4, 2))  # field-major with a spare column, as query_batch's
        if self._commands:
            self._commanded_bound_rows(np.array([state]), np.zeros(1, dtype=np.int64),
                                       np.full(1, tau), np.ones(1), None, block[:, :1],
                                       np.zeros(1, dtype=np.uint8), np.zeros(1, dtype=np.uint8))
            return
        bound_rows(np.array([state]), np.zeros(1, dtype=np.int64), np.full(1, tau),
                   np.ones(1), self._grid.fmeta, self._grid.imeta, self._beta, self._T_c,
                   g.fmeta, g.imeta, g.values, g.flags, block[:, :1],
                   np.zeros(1, dtype=np.uint8), np.zeros(1, dtype=np.uint8))

    @classmethod
    def open(cls, path: str | Path, live: LiveMode = "sequential", *,
             threads: int | None = None, warm: bool = True,
             time_shift: bool | None = None) -> Policy:
        """Open a table, 2-D or 3-D, read-only (it is loaded into memory once).

        ``threads`` is how many threads :meth:`query_batch` uses, for the
        table path and for the live solves in a batch (default: the
        machine's cores; 1: none). The answers do not depend on it.
        ``warm`` (default True) calls every kernel the policy may use before
        returning (:meth:`warm`), so that the first query is as fast as the
        next ones. ``time_shift``: see :class:`Policy`.

        Raises
        ------
        lutgen.TableError
            Missing, incomplete, unknown-schema or damaged table.
        lutgen.InputError
            Unknown ``live`` mode, or ``threads`` not an integer >= 1.
        """
        _check_live(live)  # before reading the table
        _check_threads(threads)
        _check_time_shift(time_shift)
        return cls(open_table(path), live=live, threads=threads, warm=warm,
                   time_shift=time_shift)

    # -- queries -----------------------------------------------------------

    def query(self, x: float, xdot: float, t_elapsed: float | None = None, *,
              y: float | None = None, ydot: float | None = None, stance: str = "right",
              v_d: float | None = None, commands: Mapping[str, float] | None = None,
              push: Push | None = None) -> Any:
        """The plan for one state.

        Parameters
        ----------
        x : float
            CoM position relative to the stance foot [m].
        xdot : float
            CoM velocity [m/s].
        t_elapsed : float or None
            Time already spent in the current step [s]; ``None``: no bound
            beyond ``T_s0 >= 0``. A table with a ``t_elapsed`` axis
            interpolates along it, answering ``t_elapsed >= T_min`` (and
            ``None``) at ``T_min``, where the bound is 0.
        y, ydot : float
            Lateral CoM position relative to the stance foot (positive to the
            left) [m] and velocity [m/s]: required by a 3-D table, refused by
            a 2-D one.
        stance : {"right", "left"}
            The current stance foot (3-D tables; a 2-D table takes only the
            default). A left stance is answered by the mirror symmetry.
        v_d : float or None
            Speed command, the desired end-of-step velocity [m/s]; ``None``:
            the table's own (``params.v_d``). A table with a ``v_d`` axis
            interpolates along it; a ``v_d`` off the axis, or different from
            the single ``v_d`` of a table without one, is solved live
            (``reason = "out_of_domain"``) for that ``v_d``.
        commands : mapping of str to float, optional
            Values of other command axes (:data:`lutgen.COMMAND_AXES`), by
            name, treated as ``v_d`` is; ``v_d`` may be given here instead.
        push : lutgen.Push or None
            A force that still acts (in the frame of the state): the plan
            that lands after it is the query of the state it leaves when it
            ends, with ``t_elapsed`` advanced by its duration; where landing
            during it costs less, that plan is solved live (``reason =
            "push"``); ``T_s0`` counts from now (docs/policy.md, "A push that
            still acts"). None: the paper's plan.

        Returns
        -------
        PolicyPlan or PolicyPlan3D
            ``(T_s0, T_s1, p, source, reason)`` for a 2-D table,
            ``(T_s0, T_s1, p_x, p_y, source, reason)`` for a 3-D one.

        Raises
        ------
        lutgen.InputError
            Non-finite input, a negative ``t_elapsed``, ``y``/``ydot`` on a
            2-D table or missing on a 3-D one (the message says which table
            it is), an unknown stance; out of domain with ``live=None``.
        """
        xf = as_finite("x", x)
        vf = as_finite("xdot", xdot)
        if push is not None:
            return self._pushed(xf, vf, t_elapsed, y, ydot, stance, v_d, commands, push)
        # -1: no bound for the kernel (the table's own bound T_s0 >= 0)
        lo0 = -1.0 if t_elapsed is None else T_s0_lower_bound(self.params, t_elapsed)
        cmd = None if v_d is None and commands is None else self._commands_of(v_d, commands)
        mu = self._own_mu if cmd is None else cmd.get(CONE_COMMAND, self._own_mu)
        sign = 1.0
        if self.is_3d:
            if y is None or ydot is None:
                raise InputError(f"this is {self._kind}: give y and ydot as well "
                                 f"(missing: {'y' if y is None else 'ydot'})")
            sign = _stance_sign(stance)
            yf = as_finite("y", y)
            wf = as_finite("ydot", ydot)
            state: tuple[float, ...] = (xf, vf, sign * yf, sign * wf)
            if sign < 0.0 and (self._own_v_y or (cmd is not None and "v_y" in cmd)):
                cmd = self._mirrored(cmd, sign)
        else:
            if y is not None or ydot is not None or stance != "right":
                given = [n for n, v in (("y", y), ("ydot", ydot)) if v is not None]
                raise InputError(f"this is {self._kind}: it takes no "
                                 f"{' or '.join(given) or 'stance'}; y, ydot and stance are "
                                 "for 3-D tables")
            state = (xf, vf)
        # steps 1-3 of the rule (_resolve) for one state, without its arrays:
        # most queries end here; steps 4 and 5 are the rule's own
        code = OUT_OF_DOMAIN  # step 1: a command the table has no axis for
        if cmd is None or not self._off_table(cmd):
            if self._extra == 0 and not (self.time_shift and lo0 > 0.0):
                # (x, xdot) tables: the 1 kHz path, kept short
                f0, f1, f2, f3, code = self._grid.query_one(state, lo0)
            else:
                if self.time_shift and lo0 > 0.0 and self.live is not None:
                    # step 2: the plan tau = lo0 later without a bound
                    f0, f1, f2, f3, code = self._lookup(
                        shift_point(state, lo0, self._T_c), None, -1.0, cmd)
                    f0 = lo0 + f0
                    if f0 > self._T_max:
                        code = -1
                if code != OK:  # step 3
                    f0, f1, f2, f3, code = self._lookup(state, t_elapsed, lo0, cmd)
            if mu is not None and code == OK and self.live is not None and plan_cone_excess(
                    state, f0, f1, (f2, f3) if self.is_3d else f2, self.params,
                    mu=mu) > self._cone_tol:
                code = FRICTION_CONE
            elif code == OK or (self.live is None and code != OUT_OF_DOMAIN):
                # tuple.__new__: the named tuple's own __new__ is a Python
                # function, a fifth of a table answer
                if self.is_3d:
                    return _new_tuple(PolicyPlan3D, (f0, f1, f2, sign * f3, "table", ""))
                return _new_tuple(PolicyPlan, (f0, f1, f2, "table", ""))
        if self.live is None:
            raise InputError(f"state {state} is outside the table's domain {self.domain}; "
                             "open the policy with a live solver to answer it")
        # the state as given (the rule mirrors left stances itself); the block
        # has a spare column, as Grid.query's, for the kernels' layout
        row = np.array([(xf, vf, yf, wf) if self.is_3d else state])
        out = np.empty((self._grid.nfields, 2))[:, :1]
        reason = np.array([code], dtype=np.uint8)
        source = np.ones(1, dtype=np.uint8)
        self._past_table(row, None if t_elapsed is None else np.array([float(t_elapsed)]),
                         np.array([lo0]), np.array([sign]),
                         None if cmd is None else {k: np.array([v]) for k, v in cmd.items()},
                         out, reason, source)
        src, why = SOURCE_CODES[source[0]], REASON_CODES[reason[0]]
        if self.is_3d:
            return PolicyPlan3D(float(out[0, 0]), float(out[1, 0]), float(out[2, 0]),
                                float(out[3, 0]), src, why)
        return PolicyPlan(float(out[0, 0]), float(out[1, 0]), float(out[2, 0]), src, why)

    def _pushed(self, x: float, xdot: float, t_elapsed: float | None, y: Any, ydot: Any,
                stance: str, v_d: float | None, commands: Mapping[str, float] | None,
                push: Any) -> Any:
        """:meth:`query` with a push: the table's plan from the push's end
        (the query of that state, ``t_elapsed`` advanced by the push), or,
        if it costs less, the live plan that lands during the push
        (:func:`lutgen.solve_during_push_3d`; ``source = "live"``, ``reason
        = "push"``)."""
        if self.live is None:
            raise InputError("a push needs a live solver for the plans that land while it "
                             "acts; open the policy with live='holistic' or 'sequential'")
        P = self.params
        cmd = {} if v_d is None and commands is None else self._commands_of(v_d, commands)
        Pc = P.replace(**cmd) if cmd else P
        pu = as_push(push, Pc, 3 if self.is_3d else 2)
        if t_elapsed is not None:
            T_s0_lower_bound(P, t_elapsed)  # its checks, before it moves
        tau = pu.duration
        if tau == 0.0:  # it has ended: the paper's plan
            return self.query(x, xdot, t_elapsed, y=y, ydot=ydot, stance=stance, v_d=v_d,
                              commands=commands)
        if not self.is_3d:
            # the query of the push's end refuses y, ydot or a stance itself
            x1, v1 = pu.start((x, xdot), self._T_c)
            after = self.query(x1, v1, pu.elapsed(t_elapsed), y=y, ydot=ydot, stance=stance,
                               v_d=v_d, commands=commands)
            during = solve_during_push(x, xdot, pu, Pc, t_elapsed)
            if during is None or not during.cost < plan_cost(x1, v1, after.T_s0, after.T_s1,
                                                             after.p, Pc):
                return after._replace(T_s0=after.T_s0 + tau)
            return PolicyPlan(during.T_s0, during.T_s1, during.p, "live", "push")
        if y is None or ydot is None:
            raise InputError(f"this is {self._kind}: give y and ydot as well "
                             f"(missing: {'y' if y is None else 'ydot'})")
        st0 = (x, xdot, as_finite("y", y), as_finite("ydot", ydot))
        x1, v1, y1, w1 = pu.start(st0, self._T_c)
        after3 = self.query(x1, v1, pu.elapsed(t_elapsed), y=y1, ydot=w1, stance=stance,
                            v_d=v_d, commands=commands)
        P3 = cast(LipParams3D, Pc)
        during3 = solve_during_push_3d(*st0, pu, P3, t_elapsed, stance)
        if during3 is None or not during3.cost < plan_cost_3d(
                x1, v1, y1, w1, after3.T_s0, after3.T_s1, after3.p_x, after3.p_y, P3, stance):
            return after3._replace(T_s0=after3.T_s0 + tau)
        return PolicyPlan3D(during3.T_s0, during3.T_s1, during3.p_x, during3.p_y, "live",
                            "push")

    def _lookup(self, state: tuple[float, ...], t_elapsed: float | None, lo0: float,
                cmd: dict[str, float] | None) -> tuple[float, float, float, float, int]:
        """The table's answer for one (mirrored) state: the fields and the
        reason code (on the ``t_elapsed = T_min`` face for no bound)."""
        if self._extra == 0:
            return self._grid.query_one(state, lo0)
        if self._face is not None and (t_elapsed is None or lo0 == 0.0):
            pt = state if not self._commands else (*state, *self._command_point(cmd))
            return self._face.query_one(pt, lo0)
        return self._grid.query_one(self._point(state, t_elapsed, cmd), lo0)

    def _point(self, state: tuple[float, ...], t_elapsed: float | None,
               cmd: dict[str, float] | None) -> tuple[float, ...]:
        """The query's coordinates on the table's axes: the phase past
        ``T_min`` (or none) at ``T_min``, a command not given at the table's own."""
        pt = list(state)
        if self._has_t:
            T_min = self.params.T_min
            pt.append(T_min if t_elapsed is None else min(float(t_elapsed), T_min))
        pt += self._command_point(cmd)
        return tuple(pt)

    def _commands_of(self, v_d: Any, commands: Any, n: int | None = None) -> dict[str, Any]:
        """The checked commands of a query (``n`` None) or a batch of ``n``."""
        cmd = _command_values(v_d, commands, n)
        for name in cmd:
            if name not in type(self.params).FIELDS:
                raise InputError(f"this is {self._kind}: it takes no command {name} (a "
                                 "parameter of 3-D tables)")
        if CONE_COMMAND in cmd and self.live is None and self._own_mu is None:
            raise InputError(f"{CONE_COMMAND} (the friction cone) needs a live solver for the "
                             "plans of the table that leave the cone; open the policy with "
                             "live='sequential' or 'holistic' (or use a table with a mu axis)")
        return cmd

    def _leave_cone(self, states: NDArray[np.float64], out: NDArray[np.float64],
                    mu: Any) -> NDArray[np.bool_]:
        """Which of the plans ``out`` (field-major) of ``states`` (in one
        frame) leave the friction cone of ``mu`` (one value or one per row)
        by more than the table allows (:attr:`_cone_tol`)."""
        feet = out[2:4].T if self.is_3d else out[2]
        return plan_cone_excess_batch(states, out[0], out[1], feet, self.params,
                                      mu=mu) > self._cone_tol

    def _query_mu(self, cmds: dict[str, NDArray[np.float64]] | None) -> Any:
        """The friction of a batch's rows for the cone check: the query's,
        else the table's own; None for neither, or without a live solver."""
        if self.live is None:
            return None
        if cmds is not None and CONE_COMMAND in cmds:
            return cmds[CONE_COMMAND]
        return self._own_mu

    def _mirrored(self, cmd: dict[str, Any] | None, sign: Any,
                  n: int | None = None) -> dict[str, Any]:
        """The commands of left stances (``sign`` -1) in their mirror frame:
        ``v_y`` negated, the table's own where none is given (a table holds
        right stances; a left one at ``-v_y`` is the same plan mirrored)."""
        out = {} if cmd is None else dict(cmd)
        v_y = out.get("v_y", getattr(self.params, "v_y", 0.0))
        if n is None:
            out["v_y"] = sign * v_y
        else:
            out["v_y"] = np.broadcast_to(np.asarray(v_y, dtype=np.float64) * sign, (n,)).copy()
        return out

    def _command_point(self, cmd: dict[str, float] | None) -> list[float]:
        """The coordinates of the table's command axes for the commands ``cmd``."""
        if cmd is None:
            return [own for _, own in self._commands]
        return [cmd.get(name, own) for name, own in self._commands]

    def _off_table(self, cmd: dict[str, float]) -> bool:
        """Whether a command is one the table has no axis for, and unlike its
        own; the friction cone's ``mu`` on a table without a cone apart, whose
        answers are kept where their plans stay inside (:meth:`_past_table`)."""
        return any(name not in self._command_names and value != getattr(self.params, name)
                   and (name != CONE_COMMAND or self._own_mu is not None)
                   for name, value in cmd.items())

    def query_batch(self, states: ArrayLike, t_elapsed: ArrayLike | None = None, *,
                    stance: Stances = "right", v_d: ArrayLike | None = None,
                    commands: Mapping[str, ArrayLike] | None = None) -> Any:
        """Plans for every row of ``states``.

        ``states`` has shape ``(n, 2)`` (``x, xdot``) for a 2-D table and
        ``(n, 4)`` (``x, xdot, y, ydot``) for a 3-D one; ``t_elapsed``,
        ``v_d`` and each of ``commands`` are ``None``, a scalar, or an array
        of shape ``(n,)``; ``stance`` (3-D tables) one string or one per
        state. Row ``i`` equals
        the :meth:`query` of that row. Returns :class:`PolicyPlans` or
        :class:`PolicyPlans3D`.
        """
        dims = self.state_dims
        shape = np.shape(states)
        if len(shape) == 2 and shape[1] in (2, 4) and shape[1] != dims:
            raise InputError(f"this is {self._kind}: states must have shape (n, {dims}), "
                             f"got {shape}")
        # finiteness is checked by the kernel as it reads the rows (one pass)
        arr = as_states(states, dims=dims, finite=False)
        n = arr.shape[0]
        if self.is_3d:
            # the kernel mirrors left stances (y, ydot and p_y negated)
            sign = as_stances(stance, 1 if isinstance(stance, str) else n)
        elif not (isinstance(stance, str) and stance == "right"):
            raise InputError(f"this is {self._kind}: it takes no stance; stance is for "
                             "3-D tables")
        else:
            sign = np.ones(1)
        lo0 = (np.full(1, -1.0) if t_elapsed is None
               else T_s0_lower_bounds(self.params, t_elapsed, n))
        cmds = (None if v_d is None and commands is None
                else self._commands_of(v_d, commands, n))
        if self.is_3d and (self._own_v_y or (cmds is not None and "v_y" in cmds)) \
                and bool((sign < 0.0).any()):
            cmds = self._mirrored(cmds, sign, n)
        t_arr = None if t_elapsed is None else np.asarray(t_elapsed, dtype=np.float64)
        out, reason, source, outside = self._resolve(arr, t_arr, lo0, sign, cmds)
        if outside is not None:
            raise InputError(f"rows {outside[:10].tolist()} are outside the table's domain "
                             f"{self.domain}; open the policy with a live solver to "
                             "answer them")
        # the rows of the field-major block are the answers, without copies
        if self.is_3d:
            return PolicyPlans3D(T_s0=out[0], T_s1=out[1], p_x=out[2], p_y=out[3],
                                 source_code=source, reason_code=reason)
        return PolicyPlans(T_s0=out[0], T_s1=out[1], p=out[2], source_code=source,
                           reason_code=reason)

    def _resolve(self, arr: NDArray[np.float64], t_elapsed: NDArray[np.float64] | None,
                 lo0: NDArray[np.float64], sign: NDArray[np.float64],
                 cmds: dict[str, NDArray[np.float64]] | None) -> tuple[
                     NDArray[np.float64], NDArray[np.uint8], NDArray[np.uint8], Any]:
        """The resolution rule: the plans of the rows ``arr`` (as given, left
        stances not mirrored). A row's answer is the first of

        1. none from the table, if a command is one the table has no axis
           for and unlike its own (``"out_of_domain"``);
        2. the table's answer ``tau = lo0`` later without a bound (the time
           shift, where it applies and the table answers it within ``T_max``);
        3. the table's answer;
        4. the touchdown table's answer at the bound, for ``"elapsed_bound"``;
        5. with a ``mu``, none from the table where its plan leaves the
           friction cone (``"friction_cone"``);
        6. a live solve, for the reason of step 1, 3 or 5 (without a live
           solver: the rows out of the domain, as ``outside``).

        :meth:`query_batch` is this rule; :meth:`query` does steps 1-3 for
        its one state without arrays (the same kernels, the same bits), and
        step 5 for its table answer, and hands what is left to steps 4-6,
        :meth:`_past_table`, as a batch of one.

        ``lo0`` is the per-row bound (``-1``: none; shape ``(1,)`` or
        ``(n,)``), ``sign`` the stance (``+1`` right, ``-1`` left), ``cmds`` the
        per-row commands. Returns the field-major answers, the reason and
        source codes, and the rows out of the domain when there is no live
        solver to answer them (else None).
        """
        n = arr.shape[0]
        plain = self.live is None
        ans = self._table_answers(arr, t_elapsed, lo0, sign, cmds, plain)  # step 3
        if ans.non_finite:
            as_states(arr, dims=self.state_dims)  # raises, naming the rows
        out, reason, source = ans.out, ans.reason, ans.source
        any_live = ans.live > 0
        if self.time_shift and not plain and t_elapsed is not None:
            # step 2, over step 3's answers
            any_live = self._shifted_answers(arr, lo0, sign, cmds, out, reason, source)
        off = None if cmds is None else self._off_rows(cmds, n)
        if off is not None:
            # step 1, over the others: nothing to interpolate
            out[:, off] = np.nan
            if not plain:
                reason[off] = OUT_OF_DOMAIN
                source[off] = 1
        if plain:
            if ans.out_of_domain or off is not None:
                # the plain pass wrote no codes: the rows from a pass that does
                codes = self._table_answers(arr, t_elapsed, lo0, sign, cmds, False).reason
                if off is not None:
                    codes[off] = OUT_OF_DOMAIN
                return out, reason, source, np.flatnonzero(codes == OUT_OF_DOMAIN)
        elif any_live or off is not None or self._query_mu(cmds) is not None:
            self._past_table(arr, t_elapsed, lo0, sign, cmds, out, reason, source)
        return out, reason, source, None

    def _past_table(self, arr: NDArray[np.float64], t_elapsed: NDArray[np.float64] | None,
                    lo0: NDArray[np.float64], sign: NDArray[np.float64],
                    cmds: dict[str, NDArray[np.float64]] | None, out: NDArray[np.float64],
                    reason: NDArray[np.uint8], source: NDArray[np.uint8]) -> None:
        """Steps 4-6 of the rule (:meth:`_resolve`), for the rows that steps
        1-3 left live (``source`` 1, ``reason`` why): the touchdown table's
        answers at the bound, then the friction cone over every table
        answer, then the live solves, into ``out``."""
        if self._td is not None and t_elapsed is not None:
            rows = (reason == ELAPSED_BOUND).nonzero()[0]
            if rows.size:
                g = self._td
                if self._commands:
                    self._commanded_bound_rows(arr, rows, lo0, sign, cmds, out, reason, source)
                else:
                    bound_rows(arr, rows, lo0, sign, self._grid.fmeta, self._grid.imeta,
                               self._beta, self._T_c, g.fmeta, g.imeta, g.values, g.flags,
                               out, reason, source)
        mu = self._query_mu(cmds)
        if mu is not None:
            rows = (source == 0).nonzero()[0]
            if rows.size:
                # the rows as given and their answers, p_y mirrored back: one frame
                bad = rows[self._leave_cone(arr[rows], out[:, rows],
                                            mu if np.ndim(mu) == 0 else mu[rows])]
                reason[bad] = FRICTION_CONE
                source[bad] = 1
        if source.any():
            self._live_answers(arr, t_elapsed, sign, cmds, out, source)

    def _commanded_bound_rows(self, arr: NDArray[np.float64], rows: NDArray[np.intp],
                              lo0: NDArray[np.float64], sign: NDArray[np.float64],
                              cmds: dict[str, NDArray[np.float64]] | None,
                              out: NDArray[np.float64], reason: NDArray[np.uint8],
                              source: NDArray[np.uint8]) -> None:
        """:func:`bound_rows` for a table with command axes: the rows whose
        cell (over every axis, the commands' too) certifies their bound get
        ``(lo0, T_s1, p_x, p_y)`` from the touchdown tables of the command
        nodes, interpolated at the end-of-step velocities and the commands
        (``cmds`` already in the mirror frame, as the table's)."""
        assert self._td is not None
        sg = per_row(sign, rows)
        st = arr[rows].copy()
        st[:, 2:] *= sg[:, None]
        b = np.ascontiguousarray(np.broadcast_to(per_row(lo0, rows), (rows.size,)))
        cols = [cmds[name][rows] if cmds is not None and name in cmds
                else np.full(rows.size, own) for name, own in self._commands]
        q = np.column_stack([st, *cols])
        ok = np.ones(rows.size, dtype=bool)
        flat = np.zeros(rows.size, dtype=np.int64)
        for d, coords in enumerate(self.table.axes):  # uniform axes: each row's cell
            k = coords.size - 1
            i = np.floor((q[:, d] - coords[0]) * (k / (coords[-1] - coords[0])))
            ok &= (q[:, d] >= coords[0]) & (q[:, d] <= coords[-1])
            flat = flat * k + np.clip(i, 0, k - 1).astype(np.int64)
        ok &= b >= self._beta[flat]
        C, S = np.cosh(b / self._T_c), np.sinh(b / self._T_c)
        v1 = S * st[:, 0] / self._T_c + C * st[:, 1]
        w1 = S * st[:, 2] / self._T_c + C * st[:, 3]
        td = self._td.query(np.ascontiguousarray(np.column_stack([v1, w1, *cols])),
                            np.full(1, -1.0), np.ones(1), self._pool, 1, False)
        good = ok & (td.reason == OK)
        r = rows[good]
        out[0, r] = b[good]
        out[1, r] = td.out[0, good]
        out[2, r] = td.out[1, good]
        out[3, r] = td.out[2, good] * sg[good]
        reason[r] = OK
        source[r] = 0

    def _live_answers(self, arr: NDArray[np.float64], t_elapsed: NDArray[np.float64] | None,
                      sign: NDArray[np.float64], cmds: dict[str, NDArray[np.float64]] | None,
                      out: NDArray[np.float64], source: NDArray[np.uint8]) -> None:
        """Solve the rows with ``source`` live into ``out``, a batch per
        command value, split over the threads."""
        assert self._solve_batch is not None
        rows = source.nonzero()[0]
        st = arr[rows]
        if self.is_3d:
            # the mirrored rows as right stances: the same plans as solving
            # the left stances themselves (negation is exact)
            st[:, 2:] *= per_row(sign, rows)[:, None]
        te_rows = (None if t_elapsed is None else t_elapsed[rows] if t_elapsed.ndim
                   else np.full(rows.size, float(t_elapsed)))
        live_cmds = {} if cmds is None else {k: a[rows] for k, a in cmds.items()}
        if rows.size == 1:
            # one row (a query's): the scalar solver, the same plan at a
            # third of the batch solver's cost for one row
            (_, P, v_rows), = split_commands(self.params, live_cmds)
            te = None if te_rows is None else float(te_rows[0])
            vq = None if v_rows is None else float(v_rows[0])
            r = rows[0]
            if self.is_3d:
                s3 = self._solve(*st[0].tolist(), P, te, v_d=vq)
                out[:, r] = s3.T_s0, s3.T_s1, s3.p_x, s3.p_y * per_row(sign, rows)[0]
            else:
                s = self._solve(st[0, 0], st[0, 1], P, te, v_d=vq)
                out[:, r] = s.T_s0, s.T_s1, s.p
            return
        solve = self._solve_batch
        for group, P, v_rows in split_commands(self.params, live_cmds):

            def solve_rows(sl: slice, group: Any = group, P: LipParams = P,
                           v_rows: Any = v_rows) -> None:
                k = sl if group is None else group[sl]  # into rows
                r = rows[k]
                s = solve(st[k], P, None if te_rows is None else te_rows[k],
                          v_d=None if v_rows is None else v_rows[sl])
                out[0, r], out[1, r] = s.T_s0, s.T_s1
                if self.is_3d:
                    out[2, r], out[3, r] = s.p_x, s.p_y * per_row(sign, r)
                else:
                    out[2, r] = s.p

            # a live solve costs a hundred table answers: split them finer
            size = rows.size if group is None else group.size
            for_slices(solve_rows, size, self._pool, self.threads, min_rows=64)

    def _off_rows(self, cmds: dict[str, NDArray[np.float64]], n: int) -> Any:
        """The rows with a command the table has no axis for, unlike its own
        (a boolean mask), or None if there are none."""
        off = np.zeros(n, dtype=bool)
        for name, values in cmds.items():
            if name not in self._command_names and (name != CONE_COMMAND
                                                    or self._own_mu is not None):
                off |= values != getattr(self.params, name)
        return off if off.any() else None

    def _shifted_answers(self, arr: NDArray[np.float64], lo0: NDArray[np.float64],
                         sign: NDArray[np.float64],
                         cmds: dict[str, NDArray[np.float64]] | None,
                         out: NDArray[np.float64], reason: NDArray[np.uint8],
                         source: NDArray[np.uint8]) -> bool:
        """Overwrite the answers of the rows with a bound ``tau = lo0 > 0``
        that the table answers ``tau`` later without one (docs/policy.md:
        the same plan, ``T_s0`` longer by ``tau``). Whether any row is live."""
        rows = np.flatnonzero(np.broadcast_to(lo0 > 0.0, (arr.shape[0],)))
        if rows.size:
            tau = per_row(lo0, rows)
            a = self._table_answers(shift_rows(arr[rows], tau, self._T_c), None,
                                    np.full(1, -1.0), per_row(sign, rows),
                                    None if cmds is None else
                                    {k: a[rows] for k, a in cmds.items()}, False)
            T_s0 = tau + a.out[0]
            ok = (a.reason == OK) & (T_s0 <= self._T_max)
            take = rows[ok]
            out[:, take] = a.out[:, ok]
            out[0, take] = T_s0[ok]
            reason[take] = OK
            source[take] = 0
        return bool(source.any())

    def _table_answers(self, arr: NDArray[np.float64], t_elapsed: ArrayLike | None,
                       lo0: NDArray[np.float64], sign: NDArray[np.float64],
                       cmds: dict[str, NDArray[np.float64]] | None, plain: bool) -> Answers:
        """The kernel's answers for the states ``arr`` on the table's axes (and
        on the ``t_elapsed = T_min`` face for the rows without a bound)."""
        n = arr.shape[0]

        def on(grid: Grid, p: NDArray[np.float64], lo: NDArray[np.float64],
               sg: NDArray[np.float64]) -> Answers:
            return grid.query(p, lo, sg, self._pool, self.threads, plain)

        if self._extra == 0:
            return on(self._grid, arr, lo0, sign)
        cols = [arr]
        if self._has_t:
            T_min = self.params.T_min
            te = (np.full(n, T_min) if t_elapsed is None
                  else np.minimum(np.broadcast_to(np.asarray(t_elapsed, dtype=np.float64),
                                                  (n,)), T_min))
            cols.append(te[:, None])
        for name, own in self._commands:
            cols.append((np.full(n, own) if cmds is None or name not in cmds
                         else cmds[name])[:, None])
        pts = np.ascontiguousarray(np.hstack(cols))
        if self._face is None:
            return on(self._grid, pts, lo0, sign)
        if t_elapsed is None:  # every row on the face
            return on(self._face, np.ascontiguousarray(np.delete(pts, self._t_axis, axis=1)),
                      lo0, sign)
        on_face = lo0 <= 0.0  # a t_elapsed >= T_min
        out = np.empty((self._grid.nfields, n))  # field-major: a row per field
        reason = np.empty(n, dtype=np.uint8)
        source = np.empty(n, dtype=np.uint8)
        counts = [0, 0, 0]
        for sel, grid, p_sel in ((on_face, self._face, np.delete(pts, self._t_axis, axis=1)),
                                 (~on_face, self._grid, pts)):
            if sel.any():
                a = on(grid, np.ascontiguousarray(p_sel[sel]), lo0[sel], per_row(sign, sel))
                out[:, sel], reason[sel], source[sel] = a.out, a.reason, a.source
                counts = [c + k for c, k in zip(counts, a[3:], strict=True)]
        return Answers(out, reason, source, *counts)

    # -- description -------------------------------------------------------

    @property
    def domain(self) -> dict[str, tuple[float, float]]:
        """The grid's extent per axis."""
        return {n: (float(a[0]), float(a[-1]))
                for n, a in zip(self.table.axis_names, self.table.axes, strict=True)}

    def describe(self) -> dict[str, Any]:
        """Parameters, grid, kind, schema, provenance and live mode (JSON-ready)."""
        a = self.table.attrs
        return {
            "path": Path(self.table.path).name,
            "kind": "3d" if self.is_3d else "2d",
            "fields": list(self.table.fields),
            "live": self.live,
            "time_shift": self.time_shift,
            "schema_version": a["schema_version"],
            "params": a["params"],
            "grid": a["grid"],
            "axes": [{"name": n, "min": float(ax[0]), "max": float(ax[-1]),
                      "num": int(ax.size), "units": axis(n).units, "role": axis(n).role}
                     for n, ax in zip(self.table.axis_names, self.table.axes, strict=True)],
            # every command a query of this kind may give (a table has an
            # axis for some; a 2-D table's LIP has no v_y)
            "commands": [{"name": n, "units": axis(n).units, "meaning": axis(n).meaning}
                         for n in COMMAND_AXES if n in type(self.params).FIELDS],
            "chunks": a.get("chunks"),
            "config_hash": a.get("config_hash"),
            "table_hash": a.get("table_hash"),
            "flag_rule": a.get("flag_rule"),
            # a 3-D table's touchdown table (answers at the elapsed-time bound), or None
            "touchdown": a.get("touchdown"),
            "provenance": a.get("provenance"),
            "lutgen_version": a.get("lutgen_version"),
        }


def precompile(kinds: Sequence[str] = ("2d", "3d"),
               live: Sequence[str] = ("sequential",)) -> None:
    """Compile into numba's on-disk cache what a :class:`Policy` over a table
    of each of ``kinds`` (``"2d"``, ``"3d"``) on its state axes needs: the
    live solvers of ``live`` (:func:`lutgen.precompile`) and the table's
    interpolation kernels, through a stand-in table of that kind (the
    kernels depend on the kind, not on the values). Opening such a table
    then compiles nothing, but for a 3-D table's answers at the
    elapsed-time bound and a phase or speed axis's kernels (a few seconds
    more). Needs neither zarr nor a table: scripts/run calls it while the
    rest installs.

    Raises
    ------
    ValueError
        An unknown kind or live approach (before anything is compiled).
    """
    from lutgen import WALKERS
    from lutgen import precompile as precompile_solvers

    precompile_solvers(kinds, live)  # checks both
    by_name = {w.name: w for w in WALKERS}
    for kind in kinds:
        _Structure(by_name[kind].state_axes, False, False).compile()


class _Structure(NamedTuple):
    """What a table's kernels depend on: its axes' names, whether it has a
    face at ``t_elapsed = T_min`` with its own flags, and whether it has a
    touchdown table; not its values or its size."""

    axis_names: tuple[str, ...]
    face: bool
    touchdown: bool

    @classmethod
    def of(cls, table: Table) -> _Structure:
        return cls(tuple(table.axis_names), table.has_face,
                   table.touchdown is not None and table.elapsed_from is not None)

    def stand_in(self) -> Table:
        """A table of 3 nodes per axis with this structure (the arrays of the
        dtypes and layouts a stored table has): a :class:`Policy` over it
        compiles what one over the real table would."""
        from lutgen import LoadedTable, Touchdown, walker_for

        w = walker_for(self.axis_names)
        P = w.params()
        n = len(self.axis_names)
        axes = [np.linspace(0.0, P.T_min, 3) if axis(a).role == "phase"
                else np.linspace(-1.0, 1.0, 3) for a in self.axis_names]
        values = np.zeros((3,) * n + (len(w.fields),))
        values[..., :2] = P.T_sd  # T_s0, T_s1; the footholds 0
        cells = (2,) * n
        td = None
        if self.touchdown:
            nc = sum(axis(a).role == "command" for a in self.axis_names)
            td = Touchdown((np.linspace(-1.0, 1.0, 3),) * 2, np.zeros((3,) * (2 + nc) + (4,)),
                           np.zeros((2,) * (2 + nc), dtype=np.uint8))
        return LoadedTable(path="", params=P, axis_names=self.axis_names, axes=axes,
                           values=values, flag=np.zeros(cells, dtype=np.uint8), attrs={},
                           face_flag=np.zeros(cells[1:], dtype=np.uint8) if self.face else None,
                           touchdown=td, elapsed_from=np.zeros(cells) if self.touchdown else None)

    def compile(self, time_shift: bool | None = None) -> None:
        """Compile (or load) the table kernels of a policy over such a table."""
        Policy(self.stand_in(), live=None, time_shift=time_shift)


def _command_values(v_d: Any, commands: Any, n: int | None = None) -> dict[str, Any]:
    """``v_d`` and ``commands`` as one dict of checked values: floats for a
    query (``n`` None), arrays of ``n`` values for a batch."""
    def checked(name: str, value: Any) -> Any:
        return as_finite(name, value) if n is None else as_per_row(name, value, n)

    out: dict[str, Any] = {}
    if commands is not None:
        if not isinstance(commands, Mapping):
            raise InputError(f"commands must be a mapping of a command axis' name to its "
                             f"value, got {type(commands).__name__}")
        for name, value in commands.items():
            if name not in COMMAND_AXES:
                raise InputError(f"unknown command {name!r}; the command axes are "
                                 f"{', '.join(COMMAND_AXES)}")
            out[name] = checked(name, value)
            if axis(name).positive and not (out[name] > 0.0 if n is None
                                            else bool((out[name] > 0.0).all())):
                raise InputError(f"{name} must be > 0 ({axis(name).meaning}), got {value!r}")
    if v_d is not None:
        if "v_d" in out:
            raise InputError("v_d is given twice, as v_d= and in commands=; give it once")
        out["v_d"] = checked("v_d", v_d)
    return out


def _check_threads(threads: Any) -> int:
    """``threads`` as an integer >= 1 (None: the machine's cores)."""
    if threads is None:
        return os.cpu_count() or 1
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InputError(f"threads must be an integer >= 1 or None (the machine's cores), "
                         f"got {threads!r}")
    return threads


def _stance_sign(stance: Any) -> float:
    if type(stance) is not str and isinstance(stance, str):
        stance = str(stance)  # numpy's str_ compares through numpy: 0.6 us
    if stance == "right":
        return 1.0
    if stance == "left":
        return -1.0
    raise InputError(f"stance must be 'right' or 'left', got {stance!r}")


#: The command line's and the environment's words for ``Policy(time_shift=...)``.
TIME_SHIFT_CHOICES: dict[str, bool | None] = {"default": None, "on": True, "off": False}


def _check_time_shift(time_shift: Any) -> None:
    if time_shift is not None and not isinstance(time_shift, bool):
        raise InputError(f"time_shift must be True, False or None (the table's default), "
                         f"got {time_shift!r}")


def _check_live(live: Any) -> None:
    if live not in _LIVE_MODES:
        raise InputError(f"live must be 'sequential', 'holistic' or None, got {live!r}")
