r"""Public solvers: the holistic (global) and the sequential approach.

Pure numerics: no I/O.

The plan ``v = (T_s0, T_s1, p)`` of the paper minimises (holistic) or
approximates (sequential) the objective

.. math::

    J = \lVert x_1 - x_d \rVert^2_{W_1} + \lVert x_2 - x_d \rVert^2_{W_2},

    x_1 = \begin{bmatrix} C_0 & T_c S_0 \\ S_0/T_c & C_0 \end{bmatrix} x_0,
    \qquad
    x_2 = \begin{bmatrix} -C_1 \\ -S_1/T_c \end{bmatrix} p
        + \begin{bmatrix} T_c S_1 \\ C_1 \end{bmatrix} \dot x_1,

with :math:`C_i = \cosh(T_{si}/T_c)`, :math:`S_i = \sinh(T_{si}/T_c)`, over
the box :math:`\max(T_{min} - T_{elap}, 0) \le T_{s0} \le T_{max}`,
:math:`T_{min} \le T_{s1} \le T_{max}`, :math:`|p| \le L_{max}`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._errors import InputError
from . import _cone, _kernels
from ._during import solve_during_kernel
from ._params import LipParams
from ._push import Push, as_push

__all__ = [
    "CONE_REASONS",
    "as_per_row",
    "as_v_d",
    "param_rows",
    "as_finite",
    "as_states",
    "Plan",
    "PlanBatch",
    "solve_holistic",
    "solve_sequential",
    "solve_holistic_batch",
    "solve_sequential_batch",
    "plan_cone_excess",
    "plan_cone_excess_batch",
    "plan_cost",
    "plan_cost_batch",
    "T_s0_lower_bound",
    "T_s0_lower_bounds",
    "Search",
    "no_cone",
    "as_search",
]

#: :attr:`Plan.cone_reason`'s values; :attr:`PlanBatch.cone_reason` holds their indices.
CONE_REASONS = ("", "the state is outside the friction cone",
                "no plan stays inside the friction cone: the least-violating plan")

def no_cone(batch: Any) -> None:
    """A batch's cone fields where its solve had none: excess and reason 0."""
    n = batch.T_s0.shape[0]
    if batch.cone_excess is None:
        object.__setattr__(batch, "cone_excess", np.zeros(n))
    if batch.cone_reason is None:
        object.__setattr__(batch, "cone_reason", np.zeros(n, dtype=np.int8))


#: The holistic solvers' search over ``T_s1``: ``"fast"`` (13 grid points
#: denser towards ``T_min``) or ``"dense"`` (29 uniform points: the tables').
Search = Literal["fast", "dense"]


def as_search(search: Any) -> bool:
    """Whether ``search`` asks for the fast search (:data:`Search`);
    :class:`InputError` for anything else."""
    if search not in ("fast", "dense"):
        raise InputError(f"search must be 'fast' or 'dense', got {search!r}")
    return bool(search == "fast")


@dataclass(frozen=True)
class Plan:
    """One step-timing plan.

    Attributes
    ----------
    T_s0 : float
        Remaining duration of the current step [s].
    T_s1 : float
        Duration of the next step [s].
    p : float
        Next foothold relative to the CoM at touchdown (foot minus CoM) [m].
    cost : float
        Holistic objective :math:`|x_1 - x_d|^2_{W1} + |x_2 - x_d|^2_{W2}` of
        this plan, for either solver, so that plans compare directly.
    x_end : tuple of float
        ``(x, xdot)`` at the end of the current step, current stance frame
        [m, m/s].
    x_next : tuple of float
        ``(x, xdot)`` at the end of the next step, next stance frame [m, m/s].
    cone_excess : float
        How far the plan's CoM strays outside the friction cone [m]: the
        largest ``|c - p| - mu z_c`` over the rest of this step and the next
        (``LipParams.mu``), 0 inside it and always 0 without a cone.
    cone_reason : str
        Why ``cone_excess`` is not 0 (one of :data:`CONE_REASONS`): ``""``
        inside the cone; the state itself is outside it (the plan keeps the
        rest inside); or no plan stays inside, and this one is the
        least-violating (the least radius that has a plan).
    """

    T_s0: float
    T_s1: float
    p: float
    cost: float
    x_end: tuple[float, float]
    x_next: tuple[float, float]
    cone_excess: float = 0.0
    cone_reason: str = ""


@dataclass(frozen=True)
class PlanBatch:
    """Plans for many states; every attribute is an array of shape ``(n,)``.

    Attributes
    ----------
    T_s0, T_s1, p, cost, cone_excess : ndarray
        As in :class:`Plan` (``cone_excess`` all 0 without a cone).
    cone_reason : ndarray of int8
        :attr:`Plan.cone_reason` as its index in :data:`CONE_REASONS`.
    """

    T_s0: NDArray[np.float64]
    T_s1: NDArray[np.float64]
    p: NDArray[np.float64]
    cost: NDArray[np.float64]
    cone_excess: NDArray[np.float64] = None  # type: ignore[assignment]
    cone_reason: NDArray[np.int8] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        no_cone(self)

    def __len__(self) -> int:
        return int(self.T_s0.shape[0])


def as_finite(name: str, value: Any) -> float:
    """``float(value)``, or an :class:`InputError` naming ``name`` if it is
    not a finite number (booleans are refused)."""
    if isinstance(value, float) and math.isfinite(value):  # the common case, fast
        return float(value)
    if isinstance(value, bool):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(out):
        raise InputError(f"{name} must be finite, got {out}")
    return out


def T_s0_lower_bound(params: LipParams, t_elapsed: float | None) -> float:
    """Lower bound of ``T_s0``: 0 for ``t_elapsed=None`` (the paper's scans),
    else ``max(T_min - t_elapsed, 0)`` (paper eq. first_stage)."""
    if t_elapsed is None:
        return 0.0
    t = as_finite("t_elapsed", t_elapsed)
    if t < 0:
        raise InputError(f"t_elapsed must be >= 0, got {t}")
    return max(params.T_min - t, 0.0)


def as_states(states: ArrayLike, dims: int = 2, *, finite: bool = True) -> NDArray[np.float64]:
    """``states`` as a C-contiguous float64 array of shape ``(n, dims)``, or an
    :class:`InputError` that names the shape or the first non-finite rows.

    ``finite=False`` leaves the finiteness check to the caller (a compiled
    pass that checks the rows as it reads them), who calls this again with
    the default to raise the message."""
    if not isinstance(finite, bool):
        raise InputError(f"finite must be True or False, got {finite!r}")
    try:
        arr = np.asarray(states, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"states must be an array of numbers of shape (n, {dims})") from None
    if arr.ndim != 2 or arr.shape[1] != dims:
        raise InputError(f"states must have shape (n, {dims}), got {arr.shape}")
    if finite and not np.isfinite(arr).all():
        bad = ~np.isfinite(arr).all(axis=1)
        rows = np.flatnonzero(bad)[:10].tolist()
        raise InputError(f"states must be finite; non-finite rows: {rows}")
    return np.ascontiguousarray(arr)


def T_s0_lower_bounds(params: LipParams, t_elapsed: ArrayLike | None,
                      n: int) -> NDArray[np.float64]:
    """Per-row :func:`T_s0_lower_bound` of a batch of ``n`` states.

    ``t_elapsed`` is ``None`` (every bound 0), a number, or an array of shape
    ``(n,)``; non-finite or negative entries are an :class:`InputError`
    naming the rows.
    """
    if t_elapsed is None:
        return np.zeros(n)
    t = as_per_row("t_elapsed", t_elapsed, n)
    if (t < 0).any():
        rows = np.flatnonzero(t < 0)[:10].tolist()
        raise InputError(f"t_elapsed must be >= 0; negative rows: {rows}")
    return np.ascontiguousarray(np.maximum(params.T_min - t, 0.0))


def as_per_row(name: str, value: ArrayLike, n: int) -> NDArray[np.float64]:
    """A number or an array of shape ``(n,)`` as ``n`` finite float64 values,
    or an :class:`InputError` naming ``name`` and the first bad rows (a
    batch's ``t_elapsed``, ``v_d`` or other command; booleans are refused)."""
    if isinstance(value, (bool, np.bool_)) or getattr(value, "dtype", None) == np.bool_:
        raise InputError(f"{name} must be None, a number or an array of shape (n,) of "
                         f"numbers, got {value!r}")
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be None, a number or an array of shape (n,)") from None
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise InputError(f"{name} must be a scalar or have shape ({n},), got {v.shape}")
    if not np.isfinite(v).all():
        rows = np.flatnonzero(~np.isfinite(v))[:10].tolist()
        raise InputError(f"{name} must be finite; non-finite rows: {rows}")
    return np.ascontiguousarray(v)


def as_v_d(v_d: ArrayLike, n: int) -> NDArray[np.float64]:
    """Speed commands of a batch of ``n`` states: a number or an array of
    shape ``(n,)`` [m/s], as ``n`` finite float64 values (:class:`InputError`
    naming the rows otherwise)."""
    return as_per_row("v_d", v_d, n)


def param_rows(params: LipParams, v_d: ArrayLike | None, n: int) -> NDArray[np.float64]:
    """The packed parameters of a batch of ``n`` states: one row for all
    (``v_d=None``: the params' own), or one per state with its own desired
    velocity ``v_d`` (see :func:`as_v_d`) and the ``x_d`` that follows from
    it (eq. Xd), bit for bit as ``LipParams(v_d=...)`` computes them."""
    base = params.as_array()
    if v_d is None:
        return base[None, :]
    if np.ndim(v_d) == 0:  # one speed for all: one row
        v = as_v_d(v_d, 1)
        rows = base[None, :].copy()
    else:
        v = as_v_d(v_d, n)
        rows = np.repeat(base[None, :], n, axis=0)
    Tc = params.T_c
    rows[:, _kernels.XD] = Tc * math.tanh(params.T_sd / (2.0 * Tc)) * v
    rows[:, _kernels.VD] = v
    return rows


def _params(params: LipParams | None) -> LipParams:
    if params is None:
        return LipParams()
    if not isinstance(params, LipParams):
        raise InputError(f"params must be a LipParams, got {type(params).__name__}")
    return params


def _solve_one(holistic: bool, x: Any, xdot: Any, params: LipParams | None,
               t_elapsed: float | None, v_d: float | None, search: Search = "fast",
               push: Push | None = None) -> Plan:
    params = _params(params)
    fast = as_search(search)
    if push is not None:
        # landing after the push: the paper's problem from its end (_push.py);
        # during it: solve_during_push; the better of the two
        if as_push(push, params, 2).duration == 0.0:  # it has ended: the paper's plan
            return _solve_one(True, x, xdot, params, t_elapsed, v_d, search)
        during = solve_during_push(x, xdot, push, params, t_elapsed, v_d=v_d)
        x0, v0 = push.start((float(x), float(xdot)), params.T_c)
        plan = _solve_one(True, x0, v0, params, push.elapsed(t_elapsed), v_d, search)
        plan = dataclasses.replace(plan, T_s0=plan.T_s0 + push.duration)
        return during if during is not None and during.cost < plan.cost else plan
    xf = as_finite("x", x)
    vf = as_finite("xdot", xdot)
    lo0 = T_s0_lower_bound(params, t_elapsed)
    out = np.empty(4)
    if v_d is None:
        prm = params.as_array()
    else:
        prm = param_rows(params, as_finite("v_d", v_d), 1)[0]
    excess, reason = 0.0, ""
    if math.isfinite(prm[_kernels.CONE]):
        out = np.empty(6)
        if holistic:
            _kernels.solve_holistic_cone_kernel(xf, vf, lo0, prm, fast, out)
        else:
            _kernels.solve_sequential_cone_kernel(xf, vf, lo0, prm, _kernels.stage2_grid_of(prm),
                                                  out)
        excess, reason = float(out[4]), CONE_REASONS[int(out[5])]
    elif holistic:
        _kernels.solve_holistic_kernel(xf, vf, lo0, prm, fast, out)
    else:
        _kernels.solve_sequential_kernel(xf, vf, lo0, prm, _kernels.stage2_grid_of(prm), out)
    T_s0, T_s1, p, cost = (float(v) for v in out[:4])
    x1, v1, x2, v2 = _kernels.end_states(xf, vf, T_s0, T_s1, p, prm)
    return Plan(T_s0=T_s0, T_s1=T_s1, p=p, cost=cost, x_end=(x1, v1), x_next=(x2, v2),
                cone_excess=excess, cone_reason=reason)


def _solve_many(holistic: bool, states: ArrayLike, params: LipParams | None,
                t_elapsed: ArrayLike | None, v_d: ArrayLike | None,
                search: Search = "fast") -> PlanBatch:
    params = _params(params)
    fast = as_search(search)
    arr = as_states(states)
    lo0 = T_s0_lower_bounds(params, t_elapsed, arr.shape[0])
    prms = param_rows(params, v_d, arr.shape[0])
    if np.isfinite(prms[:, _kernels.CONE]).any():
        out = np.empty((arr.shape[0], 6))
        if holistic:
            _kernels.solve_holistic_cone_batch_kernel(arr, lo0, prms, fast, out)
        else:
            _kernels.solve_sequential_cone_batch_kernel(arr, lo0, prms, out)
        return PlanBatch(T_s0=out[:, 0].copy(), T_s1=out[:, 1].copy(), p=out[:, 2].copy(),
                         cost=out[:, 3].copy(), cone_excess=out[:, 4].copy(),
                         cone_reason=out[:, 5].astype(np.int8))
    out = np.empty((arr.shape[0], 4))
    if holistic:
        _kernels.solve_holistic_batch_kernel(arr, lo0, prms, fast, out)
    else:
        _kernels.solve_sequential_batch_kernel(arr, lo0, prms, out)
    return PlanBatch(
        T_s0=out[:, 0].copy(), T_s1=out[:, 1].copy(), p=out[:, 2].copy(), cost=out[:, 3].copy()
    )


def solve_holistic(
    x: float, xdot: float, params: LipParams | None = None, t_elapsed: float | None = None,
    *, v_d: float | None = None, search: Search = "fast", push: Push | None = None,
) -> Plan:
    r"""Global minimiser of the holistic problem (paper eq. holistic_opt).

    Parameters
    ----------
    x : float
        CoM position relative to the stance foot [m].
    xdot : float
        CoM velocity [m/s].
    params : LipParams, optional
        Problem parameters; the paper's setup by default.
    t_elapsed : float or None
        Time already spent in the current step [s]. ``None`` uses the paper's
        scan bound :math:`0 \le T_{s0} \le T_{max}`; a number uses
        :math:`\max(T_{min} - t_{elapsed}, 0) \le T_{s0} \le T_{max}`.
    v_d : float or None
        Desired end-of-step velocity [m/s] in place of ``params.v_d`` (the
        same plan as with ``LipParams(v_d=...)``, without building one).
    search : {"fast", "dense"}
        The search over ``T_s1`` (docs/solvers.md). ``"fast"``: 13 grid
        points, denser towards ``T_min``, refined from their Hermite fit.
        ``"dense"``: 29 uniform points and Illinois false position: what
        ``lutgen generate`` stores at each node, bit for bit. Both end
        within 1e-9 relative of the same optimum on the validation states.
    push : Push or None
        A force that still acts (:class:`lutgen.Push`, ``a_y = 0``): the
        plan knows it, whether its swing foot lands after the push (the
        problem from the state the push leaves, ``push.duration`` later,
        with ``t_elapsed`` advanced by it and the bounds counted from there)
        or during it (the push then acts on the next step too); ``T_s0``
        counts from now (docs/solvers.md, "A push that still acts"). None:
        the paper's problem.

    Returns
    -------
    Plan
        The global optimum over the box (see ``docs/solvers.md`` for why it
        is global and how that is tested).

    Raises
    ------
    ValueError
        Non-finite ``x``, ``xdot``, ``t_elapsed`` or ``v_d``, negative
        ``t_elapsed``, or an unknown ``search``.

    Examples
    --------
    >>> plan = solve_holistic(0.04, -0.12)      # paper Table I
    >>> round(plan.T_s0, 3), round(plan.T_s1, 3), round(plan.p, 3)
    (1.891, 0.795, 0.266)
    """
    return _solve_one(True, x, xdot, params, t_elapsed, v_d, search, push)


def solve_sequential(
    x: float, xdot: float, params: LipParams | None = None, t_elapsed: float | None = None,
    *, v_d: float | None = None,
) -> Plan:
    r"""The paper's sequential approach (Alg. 1), each stage solved exactly.

    Stage 1 minimises :math:`|x_1 - x_d|^2_{W1}` over ``T_s0``; stage 2
    minimises :math:`|x_2 - x_d|^2_{W2}` over ``T_s1`` with ``p`` the
    ``Q``-weighted least-squares foothold clipped to :math:`[-L_{max},
    L_{max}]`. Arguments as in :func:`solve_holistic`; ``cost`` is the
    holistic objective of the resulting plan.
    """
    return _solve_one(False, x, xdot, params, t_elapsed, v_d)


def solve_during_push(x: float, xdot: float, push: Push, params: LipParams | None = None,
                      t_elapsed: float | None = None, *, v_d: float | None = None
                      ) -> Plan | None:
    """:func:`lutgen.solve_during_push_3d` in 2-D (``push.a_y = 0``): the best
    plan whose swing foot lands while the push still acts, or None."""
    P = _params(params)
    pu = as_push(push, P, 2)
    lo0 = T_s0_lower_bound(P, t_elapsed)
    prm = P.as_array() if v_d is None else param_rows(P, as_finite("v_d", v_d), 1)[0]
    out = np.empty(13)
    solve_during_kernel(np.array([as_finite("x", x), as_finite("xdot", xdot)]),
                        np.array([pu.a_x, 0.0]), pu.duration, lo0, prm, out)
    if not math.isfinite(out[4]):
        return None
    T0, T1, p, J, x1, v1, x2, v2 = (float(out[k]) for k in (0, 1, 2, 4, 5, 6, 7, 8))
    return Plan(T_s0=T0, T_s1=T1, p=p, cost=J, x_end=(x1, v1), x_next=(x2, v2))


def solve_holistic_batch(
    states: ArrayLike, params: LipParams | None = None, t_elapsed: ArrayLike | None = None,
    *, v_d: ArrayLike | None = None, search: Search = "fast",
) -> PlanBatch:
    """:func:`solve_holistic` for every row of ``states`` (shape ``(n, 2)``).

    ``t_elapsed`` is ``None``, a scalar, or an array of shape ``(n,)``;
    ``v_d`` is ``None`` (the params' desired velocity), a scalar, or one per
    state [m/s], each row then solved as with ``LipParams(v_d=...)``;
    ``search`` as in :func:`solve_holistic`. Results equal the scalar
    solver's to the last bit.
    """
    return _solve_many(True, states, params, t_elapsed, v_d, search)


def solve_sequential_batch(
    states: ArrayLike, params: LipParams | None = None, t_elapsed: ArrayLike | None = None,
    *, v_d: ArrayLike | None = None,
) -> PlanBatch:
    """:func:`solve_sequential` for every row of ``states`` (shape ``(n, 2)``);
    ``t_elapsed`` and ``v_d`` as in :func:`solve_holistic_batch`."""
    return _solve_many(False, states, params, t_elapsed, v_d)


def plan_cost_batch(
    states: ArrayLike, T_s0: ArrayLike, T_s1: ArrayLike, p: ArrayLike,
    params: LipParams | None = None, *, v_d: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Holistic objective of many plans: :func:`plan_cost` of every row.

    ``T_s0``, ``T_s1`` and ``p`` are arrays of shape ``(n,)``, one per state;
    ``v_d`` as in :func:`solve_holistic_batch`.
    """
    P = _params(params)
    st = as_states(states)
    n = st.shape[0]
    cols = []
    for name, a in (("T_s0", T_s0), ("T_s1", T_s1), ("p", p)):
        arr = np.ascontiguousarray(a, dtype=np.float64)
        if arr.shape != (n,):
            raise InputError(f"{name} must have shape ({n},), got {arr.shape}")
        cols.append(arr)
    out = np.empty(n)
    _kernels.plan_cost_batch_kernel(st, cols[0], cols[1], cols[2], param_rows(P, v_d, n), out)
    return out


def plan_cone_excess_batch(
    states: ArrayLike, T_s0: ArrayLike, T_s1: ArrayLike, feet: ArrayLike,
    params: LipParams | None = None, *, mu: ArrayLike | None = None,
) -> NDArray[np.float64]:
    r"""How far plans leave the friction cone [m]: per row, the largest
    :math:`|c - p| - \mu z_c` over the rest of the current step and the
    whole next one, in each plane (the pyramid :math:`|x|, |y| \le \mu
    z_c` in 3-D), 0 inside.

    Over a step the CoM relative to its stance foot is :math:`A e^{t/T_c} +
    B e^{-t/T_c}`, whose magnitude is largest at an end (docs/solvers.md,
    "The friction cone"), so the ends are checked: the state, the touchdown
    :math:`x_1`, the next step's start :math:`-p` and its end :math:`x_2`.
    This is :attr:`Plan.cone_excess` of any plan, a table's included
    (``lutserve.Policy`` keeps a table plan for a query's ``mu`` where this
    is 0).

    Parameters
    ----------
    states : array_like, shape (n, 2) or (n, 4)
        ``(x, xdot)`` or ``(x, xdot, y, ydot)`` relative to the stance foot
        [m, m/s] (either stance: the cone is symmetric).
    T_s0, T_s1 : array_like, shape (n,)
        Remaining and next step durations [s].
    feet : array_like, shape (n,) or (n, 2)
        The next foothold relative to the CoM at touchdown, ``p`` or
        ``(p_x, p_y)`` [m], in the states' frame.
    params : LipParams or LipParams3D, optional
        Its ``z_c``, ``T_c`` and ``mu`` (default: the paper's, no cone).
    mu : float or array_like, shape (n,), optional
        The friction of every row, or one for all, in place of ``params.mu``.

    Returns
    -------
    ndarray, shape (n,)
        The excess [m], 0 where the plan stays inside (an excess below
        1e-12 m, the rounding of the ends, is 0, as in the solvers); 0
        everywhere without a cone.
    """
    P = _params(params)
    st = as_states(states, 4 if np.shape(states)[-1:] == (4,) else 2)
    n = st.shape[0]
    planes = st.shape[1] // 2
    cols = []
    for name, a in (("T_s0", T_s0), ("T_s1", T_s1)):
        arr = np.ascontiguousarray(a, dtype=np.float64)
        if arr.shape != (n,):
            raise InputError(f"{name} must have shape ({n},), got {arr.shape}")
        cols.append(arr)
    f = np.ascontiguousarray(feet, dtype=np.float64)
    if f.shape not in ((n, planes), (n,) if planes == 1 else ()):
        raise InputError(f"feet must have shape ({n}, {planes})"
                         + (f" or ({n},)" if planes == 1 else "") + f", got {f.shape}")
    if mu is None:
        r = np.full(1, P.cone_radius)
    else:
        r = as_per_row("mu", mu, n)
        if not (r > 0.0).all():
            raise InputError(f"mu must be > 0; rows {np.flatnonzero(r <= 0.0)[:10].tolist()}")
        r = r * P.z_c
    out = np.empty(n)
    _cone.cone_excess_rows(st, cols[0], cols[1], f.reshape(n, planes), P.T_c, r, out)
    return out


def plan_cone_excess(
    state: ArrayLike, T_s0: float, T_s1: float, feet: ArrayLike,
    params: LipParams | None = None, *, mu: float | None = None,
) -> float:
    """:func:`plan_cone_excess_batch` of one plan: ``state`` ``(x, xdot)``
    or ``(x, xdot, y, ydot)``, ``feet`` ``p`` or ``(p_x, p_y)`` [m]."""
    P = _params(params)
    sv = _numbers(state)
    fv = _numbers(feet)
    if len(sv) not in (2, 4) or len(fv) != len(sv) // 2:
        raise InputError(f"state must be (x, xdot) with feet p, or (x, xdot, y, ydot) with "
                         f"feet (p_x, p_y); got {len(sv)} and {len(fv)} values")
    if not all(math.isfinite(v) for v in (*sv, *fv)):
        raise InputError("state and feet must be finite")
    radius = P.cone_radius
    if mu is not None:
        m = as_finite("mu", mu)
        if not m > 0.0:
            raise InputError(f"mu must be > 0, got {m}")
        radius = m * P.z_c
    T0, T1 = as_finite("T_s0", T_s0), as_finite("T_s1", T_s1)
    planes = len(fv)
    sv += [0.0] * (4 - len(sv))
    fv += [0.0] * (2 - planes)
    excess = _cone.plan_reach_floats(sv[0], sv[1], sv[2], sv[3], T0, T1, fv[0], fv[1],
                                     planes, P.T_c) - radius
    return excess if excess > _cone._ROUNDING else 0.0


def _numbers(v: Any) -> list[float]:
    """``v`` (a number, or numbers in any array-like) as a flat list of
    floats; a tuple or list of numbers without numpy: a control loop's
    cost."""
    try:
        if isinstance(v, (tuple, list)):
            try:
                return [float(x) for x in v]
            except TypeError:  # nested: numpy flattens it
                pass
        return [float(x) for x in np.ravel(v)]
    except (TypeError, ValueError):
        raise InputError("state and feet must be numbers") from None


def plan_cost(
    x: float, xdot: float, T_s0: float, T_s1: float, p: float, params: LipParams | None = None
) -> float:
    """Holistic objective of an arbitrary plan (for checking other solvers)."""
    return float(_kernels.plan_cost(float(x), float(xdot), float(T_s0), float(T_s1), float(p),
                                    _params(params).as_array()))
