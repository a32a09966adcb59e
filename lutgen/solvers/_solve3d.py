r"""The 3-D solvers: sagittal and lateral planes with one shared step timing.

Pure numerics: no I/O. The model (docs/solvers.md): for a right stance,

.. math::

    J = \lVert x_1 - x_d \rVert^2_{W_1} + \lVert x_2 - x_d \rVert^2_{W_2}
      + \lVert y_1 - y_R \rVert^2_{W_{1y}} + \lVert y_2 - y_L \rVert^2_{W_{2y}},

with each plane propagated as the 2-D LIP (eq. X1, X2) over the same
:math:`T_{s0}`, :math:`T_{s1}`, the lateral targets :math:`y_R` (end of the
right-stance step) and :math:`y_L` (:math:`-y_R` at :math:`v_y = 0`;
docs/solvers.md), and the bounds
:math:`\max(T_{min} - t_{elapsed}, 0) \le T_{s0} \le T_{max}`,
:math:`T_{min} \le T_{s1} \le T_{max}`, :math:`|p_x| \le L_{max}`,
:math:`L_{y,min} \le p_y \le L_{y,max}`. A left stance is the mirror image:
``y``, ``ydot`` and ``p_y`` negated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._errors import InputError
from . import _kernels
from ._during import solve_during_kernel
from ._lip import VY, VYL, VYR, YL, YR
from ._params import LipParams3D
from ._push import Push, as_push
from ._solve import (
    CONE_REASONS,
    Search,
    T_s0_lower_bound,
    T_s0_lower_bounds,
    as_finite,
    as_search,
    as_states,
    no_cone,
    param_rows,
)

__all__ = ["Plan3D", "PlanBatch3D", "Stances", "as_stances", "footholds_3d", "plan_cost_3d",
           "plan_cost_3d_batch", "solve_holistic_3d",
           "solve_holistic_3d_batch", "solve_sequential_3d", "solve_sequential_3d_batch"]

_STANCES = ("right", "left")

#: A stance, or one per state: ``"right"``/``"left"``, a sequence or an array of them.
Stances = str | Sequence[str] | NDArray[Any]


@dataclass(frozen=True)
class Plan3D:
    """One 3-D step-timing plan.

    Attributes
    ----------
    T_s0, T_s1 : float
        Remaining duration of the current step, duration of the next [s].
    p_x, p_y : float
        Next foothold relative to the CoM at touchdown, sagittal and lateral
        (positive to the left) [m].
    cost : float
        The 3-D holistic objective of this plan, for either solver.
    x_end, x_next : tuple of float
        ``(x, xdot)`` at the end of the current and of the next step [m, m/s].
    y_end, y_next : tuple of float
        ``(y, ydot)`` at the same instants, each in its own stance frame.
    stance : str
        ``"right"`` or ``"left"``: the current stance foot.
    cone_excess, cone_reason : float, str
        As in :class:`lutgen.Plan`, for the friction pyramid ``|x|, |y| <=
        mu z_c`` of both planes (docs/solvers.md).
    """

    T_s0: float
    T_s1: float
    p_x: float
    p_y: float
    cost: float
    x_end: tuple[float, float]
    x_next: tuple[float, float]
    y_end: tuple[float, float]
    y_next: tuple[float, float]
    stance: str
    cone_excess: float = 0.0
    cone_reason: str = ""


@dataclass(frozen=True)
class PlanBatch3D:
    """3-D plans for many states; every attribute is an array of shape ``(n,)``.

    Attributes
    ----------
    T_s0, T_s1, p_x, p_y, cost, cone_excess : ndarray
        As in :class:`Plan3D` (``cone_excess`` all 0 without a cone).
    cone_reason : ndarray of int8
        :attr:`Plan3D.cone_reason` as its index in
        :data:`lutgen.solvers._solve.CONE_REASONS`.
    """

    T_s0: NDArray[np.float64]
    T_s1: NDArray[np.float64]
    p_x: NDArray[np.float64]
    p_y: NDArray[np.float64]
    cost: NDArray[np.float64]
    cone_excess: NDArray[np.float64] = None  # type: ignore[assignment]
    cone_reason: NDArray[np.int8] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        no_cone(self)


    def __len__(self) -> int:
        return int(self.T_s0.shape[0])


def _params3d(params: LipParams3D | None) -> LipParams3D:
    if params is None:
        return LipParams3D()
    if not isinstance(params, LipParams3D):
        raise InputError(f"params must be a LipParams3D, got {type(params).__name__}")
    return params


def _sign(stance: Any) -> float:
    if stance not in _STANCES:
        raise InputError(f"stance must be 'right' or 'left', got {stance!r}")
    return 1.0 if stance == "right" else -1.0


def as_stances(stance: Stances | ArrayLike, n: int) -> NDArray[np.float64]:
    """The mirror sign of each of ``n`` states: +1 for ``"right"``, -1 for
    ``"left"``; ``stance`` is one string or one per state (:class:`InputError`
    naming the rows otherwise)."""
    if isinstance(stance, str):
        return np.full(n, _sign(stance))
    try:
        arr = np.asarray(stance)
        if arr.dtype.kind != "U":  # compared element by element, as Python objects
            arr = np.asarray(stance, dtype=object)
    except (TypeError, ValueError):
        raise InputError("stance must be 'right', 'left' or one of them per state") from None
    if arr.shape != (n,):
        raise InputError(f"stance must be a string or have shape ({n},), got {arr.shape}")
    right = arr == "right"
    left = arr == "left"
    bad = np.flatnonzero(~(right | left))
    if bad.size:
        raise InputError(f"stance must be 'right' or 'left'; bad rows: {bad[:10].tolist()}")
    return np.where(right, 1.0, -1.0)


def stance_rows(P: LipParams3D, v_d: ArrayLike | None,
                sign: NDArray[np.float64]) -> NDArray[np.float64]:
    """The packed parameters of a batch of mirrored states, one row for all
    or one per state (:func:`lutgen.solvers._solve.param_rows`): a left
    stance's rows (``sign`` -1) get the lateral targets of
    :meth:`LipParams3D.mirrored`. With ``v_y = 0`` those are the right
    stance's own, so the rows are ``param_rows``' to the bit."""
    n = sign.shape[0]
    prms = param_rows(P, v_d, n)
    left = sign < 0
    if P.v_y == 0.0 or not left.any():
        return prms
    M = P.mirrored().as_array()
    if prms.shape[0] != n:
        prms = np.repeat(prms, n, axis=0)
    for k in (YR, VYR, YL, VYL, VY):
        prms[left, k] = M[k]
    return prms


def _solve_one(holistic: bool, x: Any, xdot: Any, y: Any, ydot: Any,
               params: LipParams3D | None, t_elapsed: float | None, stance: str,
               v_d: float | None, search: Search = "fast", push: Push | None = None) -> Plan3D:
    P = _params3d(params)
    fast = as_search(search)
    s = _sign(stance)
    if push is not None:
        # landing after the push: the paper's problem from its end (_push.py);
        # during it: solve_during_push_3d; the better of the two
        if as_push(push, P, 3).duration == 0.0:  # it has ended: the paper's plan
            return _solve_one(True, x, xdot, y, ydot, P, t_elapsed, stance, v_d, search)
        during = solve_during_push_3d(x, xdot, y, ydot, push, P, t_elapsed, stance, v_d=v_d)
        x1, v1, y1, w1 = push.start((float(x), float(xdot), float(y), float(ydot)), P.T_c)
        plan = _solve_one(True, x1, v1, y1, w1, P, push.elapsed(t_elapsed), stance, v_d, search)
        plan = dataclasses.replace(plan, T_s0=plan.T_s0 + push.duration)
        return during if during is not None and during.cost < plan.cost else plan
    st = np.array([as_finite("x", x), as_finite("xdot", xdot), s * as_finite("y", y),
                   s * as_finite("ydot", ydot)])
    lo0 = T_s0_lower_bound(P, t_elapsed)
    Ps = P if s > 0 else P.mirrored()
    prm = Ps.as_array() if v_d is None else param_rows(Ps, as_finite("v_d", v_d), 1)[0]
    excess, reason = 0.0, ""
    if math.isfinite(prm[_kernels.CONE]):
        out = np.empty(15)
        _kernels.solve_3d_cone_one_kernel(st, lo0, prm, holistic, fast,
                                          _kernels.stage2_grid_of(prm), out)
        excess, reason = float(out[5]), CONE_REASONS[int(out[6])]
        out = np.concatenate([out[:5], out[7:]])
    elif holistic:
        out = np.empty(13)
        _kernels.solve_holistic_3d_one_kernel(st, lo0, prm, fast, out)
    else:
        out = np.empty(13)
        _kernels.solve_sequential_3d_one_kernel(st, lo0, prm, _kernels.stage2_grid_of(prm), out)
    T0, T1, px, py, J, x1, v1, x2, v2, y1, w1, y2, w2 = out.tolist()
    return Plan3D(T_s0=T0, T_s1=T1, p_x=px, p_y=s * py, cost=J, x_end=(x1, v1),
                  x_next=(x2, v2), y_end=(s * y1, s * w1), y_next=(s * y2, s * w2),
                  stance=stance, cone_excess=excess, cone_reason=reason)


def _solve_many(holistic: bool, states: ArrayLike, params: LipParams3D | None,
                t_elapsed: ArrayLike | None, stance: Stances,
                v_d: ArrayLike | None, search: Search = "fast") -> PlanBatch3D:
    P = _params3d(params)
    fast = as_search(search)
    arr = as_states(states, dims=4).copy()
    n = arr.shape[0]
    sign = as_stances(stance, n)
    arr[:, 2:] *= sign[:, None]
    lo0 = T_s0_lower_bounds(P, t_elapsed, n)
    prms = stance_rows(P, v_d, sign)
    if np.isfinite(prms[:, _kernels.CONE]).any():
        out = np.empty((n, 7))
        if holistic:
            _kernels.solve_holistic_cone_batch_kernel(arr, lo0, prms, fast, out)
        else:
            _kernels.solve_sequential_cone_batch_kernel(arr, lo0, prms, out)
        return PlanBatch3D(T_s0=out[:, 0].copy(), T_s1=out[:, 1].copy(), p_x=out[:, 2].copy(),
                           p_y=out[:, 3] * sign, cost=out[:, 4].copy(),
                           cone_excess=out[:, 5].copy(), cone_reason=out[:, 6].astype(np.int8))
    out = np.empty((n, 5))
    if holistic:
        _kernels.solve_holistic_3d_batch_kernel(arr, lo0, prms, fast, out)
    else:
        _kernels.solve_sequential_3d_batch_kernel(arr, lo0, prms, out)
    return PlanBatch3D(T_s0=out[:, 0].copy(), T_s1=out[:, 1].copy(), p_x=out[:, 2].copy(),
                       p_y=out[:, 3] * sign, cost=out[:, 4].copy())


def solve_holistic_3d(x: float, xdot: float, y: float, ydot: float,
                      params: LipParams3D | None = None, t_elapsed: float | None = None,
                      stance: str = "right", *, v_d: float | None = None,
                      search: Search = "fast", push: Push | None = None) -> Plan3D:
    r"""Global minimiser of the 3-D holistic problem (module docstring).

    Parameters
    ----------
    x, xdot : float
        Sagittal CoM position relative to the stance foot [m] and velocity [m/s].
    y, ydot : float
        Lateral CoM position relative to the stance foot (positive to the
        left) [m] and velocity [m/s].
    params : LipParams3D, optional
        Problem parameters; the paper's robot with the lateral defaults.
    t_elapsed : float or None
        Time already spent in the current step [s]; as in
        :func:`lutgen.solve_holistic`.
    stance : {"right", "left"}
        The current stance foot; a left stance is solved as the mirror image
        of a right one.
    v_d : float or None
        Desired end-of-step sagittal velocity [m/s] in place of
        ``params.v_d`` (as with ``dataclasses.replace(params, v_d=...)``).
    search : {"fast", "dense"}
        The search over ``T_s1``, as in :func:`lutgen.solve_holistic`
        (``"dense"``: the tables').
    push : Push or None
        A force that still acts (:class:`lutgen.Push`, in the frame of the
        state), as in :func:`lutgen.solve_holistic`.

    Returns
    -------
    Plan3D
        The global optimum over the box (docs/solvers.md: why, and how it is
        checked against a brute force).

    Raises
    ------
    InputError
        Non-finite state or ``t_elapsed``, negative ``t_elapsed``, an
        unknown stance or ``search``.

    Examples
    --------
    >>> P = LipParams3D()  # the nominal gait: the start of a right-stance step
    >>> plan = solve_holistic_3d(-P.x_d[0], P.x_d[1], P.y_R[0], -P.y_R[1], P)
    >>> round(plan.T_s0, 3), round(plan.p_x, 3), round(plan.p_y, 3)
    (0.8, 0.271, 0.1)
    """
    return _solve_one(True, x, xdot, y, ydot, params, t_elapsed, stance, v_d, search, push)


def solve_sequential_3d(x: float, xdot: float, y: float, ydot: float,
                        params: LipParams3D | None = None, t_elapsed: float | None = None,
                        stance: str = "right", *, v_d: float | None = None) -> Plan3D:
    """The sequential approach in 3-D, each stage exact: stage 1 ``T_s0``
    minimises both planes' first-step error; stage 2 ``T_s1`` both planes'
    second-step error with each foothold the ``Q`` / ``Qy``-weighted least
    squares clipped to its bounds. Arguments as in :func:`solve_holistic_3d`;
    ``cost`` is the 3-D holistic objective of the plan."""
    return _solve_one(False, x, xdot, y, ydot, params, t_elapsed, stance, v_d)


def solve_during_push_3d(x: float, xdot: float, y: float, ydot: float, push: Push,
                         params: LipParams3D | None = None, t_elapsed: float | None = None,
                         stance: str = "right", *, v_d: float | None = None) -> Plan3D | None:
    r"""The best plan whose swing foot lands while ``push`` still acts
    (``T_s0 <= push.duration``), the push then acting on the next step too;
    None when no touchdown may come that soon (``T_s0``'s lower bound past
    the push). Arguments as in :func:`solve_holistic_3d`, which takes the
    better of this and the plan that lands after the push (docs/solvers.md,
    "A push that still acts"): exact in ``T_s0`` and the footholds for each
    ``T_s1`` (lutgen/solvers/_during.py), ``T_s1`` searched on a 41-point
    grid refined by golden section."""
    P = _params3d(params)
    s = _sign(stance)
    pu = as_push(push, P, 3)
    lo0 = T_s0_lower_bound(P, t_elapsed)
    st = np.array([as_finite("x", x), as_finite("xdot", xdot), s * as_finite("y", y),
                   s * as_finite("ydot", ydot)])
    Ps = P if s > 0 else P.mirrored()
    prm = Ps.as_array() if v_d is None else param_rows(Ps, as_finite("v_d", v_d), 1)[0]
    out = np.empty(13)
    solve_during_kernel(st, np.array([pu.a_x, s * pu.a_y]), pu.duration, lo0, prm, out)
    if not math.isfinite(out[4]):
        return None
    T0, T1, px, py, J, x1, v1, x2, v2, y1, w1, y2, w2 = out.tolist()
    return Plan3D(T_s0=T0, T_s1=T1, p_x=px, p_y=s * py, cost=J, x_end=(x1, v1),
                  x_next=(x2, v2), y_end=(s * y1, s * w1), y_next=(s * y2, s * w2),
                  stance=stance)


def solve_holistic_3d_batch(states: ArrayLike, params: LipParams3D | None = None,
                            t_elapsed: ArrayLike | None = None,
                            stance: Stances = "right", *,
                            v_d: ArrayLike | None = None,
                            search: Search = "fast") -> PlanBatch3D:
    """:func:`solve_holistic_3d` for every row of ``states`` (shape ``(n, 4)``:
    ``x, xdot, y, ydot``); ``t_elapsed`` and ``v_d`` None, a scalar or one
    per state; ``stance`` one string or one per state; ``search`` as in
    :func:`lutgen.solve_holistic`. Equal to the scalar solver to the last
    bit."""
    return _solve_many(True, states, params, t_elapsed, stance, v_d, search)


def solve_sequential_3d_batch(states: ArrayLike, params: LipParams3D | None = None,
                              t_elapsed: ArrayLike | None = None,
                              stance: Stances = "right", *,
                              v_d: ArrayLike | None = None) -> PlanBatch3D:
    """:func:`solve_sequential_3d` for every row of ``states`` (shape ``(n, 4)``)."""
    return _solve_many(False, states, params, t_elapsed, stance, v_d)


def footholds_3d(xdot_1: float, ydot_1: float, T_s1: float,
                 params: LipParams3D | None = None,
                 stance: str = "right") -> tuple[float, float]:
    r"""The exact footholds ``(p_x, p_y)`` for a fixed next-step duration
    ``T_s1`` [s] from the end-of-step velocities ``xdot_1, ydot_1`` [m/s]
    (in the ``stance`` foot's frame, ``y`` to the left either way): each
    plane's second-step error :math:`|x_2 - x_d|^2_{W_2}` (eq. X2) is a
    convex quadratic in its foothold, so the weighted least squares clipped to
    :math:`|p_x| \le L_{max}`, :math:`L_{y,min} \le p_y \le L_{y,max}` is
    the exact optimum. What a fixed-timing stepping controller places. With
    a friction cone (``params.mu``) each foothold also keeps ``|p|`` and the
    next step's end within ``mu z_c`` (the nearest such bound where none
    does)."""
    P = _params3d(params)
    v1x, v1y = as_finite("xdot_1", xdot_1), as_finite("ydot_1", ydot_1)
    T = as_finite("T_s1", T_s1)
    if T <= 0:
        raise InputError(f"T_s1 must be > 0 [s], got {T}")
    s = _sign(stance)
    Ps = P if s > 0 else P.mirrored()
    C1, S1 = math.cosh(T / P.T_c), math.sinh(T / P.T_c)
    prm = Ps.as_array()
    if math.isfinite(prm[_kernels.CONE]):
        px, py = _kernels.cone_footholds_3d(v1x, s * v1y, C1, S1, prm)
    else:
        px, py = _kernels.footholds_3d(v1x, s * v1y, C1, S1, prm, False)
    return float(px), s * float(py)


def plan_cost_3d(x: float, xdot: float, y: float, ydot: float, T_s0: float, T_s1: float,
                 p_x: float, p_y: float, params: LipParams3D | None = None,
                 stance: str = "right") -> float:
    """The 3-D holistic objective of an arbitrary plan (for checking solvers)."""
    P = _params3d(params)
    s = _sign(stance)
    st = np.array([float(x), float(xdot), s * float(y), s * float(ydot)])
    Ps = P if s > 0 else P.mirrored()
    return float(_kernels.plan_cost_3d(st, float(T_s0), float(T_s1), float(p_x),
                                       s * float(p_y), Ps.as_array()))


def plan_cost_3d_batch(states: ArrayLike, T_s0: ArrayLike, T_s1: ArrayLike, p_x: ArrayLike,
                       p_y: ArrayLike, params: LipParams3D | None = None,
                       stance: Stances = "right", *,
                       v_d: ArrayLike | None = None) -> NDArray[np.float64]:
    """:func:`plan_cost_3d` of every row of ``states`` (shape ``(n, 4)``) with
    its plan (each of ``T_s0, T_s1, p_x, p_y`` of shape ``(n,)``); ``stance``
    and ``v_d`` as in :func:`solve_holistic_3d_batch`."""
    P = _params3d(params)
    arr = as_states(states, dims=4).copy()
    n = arr.shape[0]
    sign = as_stances(stance, n)
    arr[:, 2:] *= sign[:, None]
    plans = np.empty((n, 4))
    for j, (name, col) in enumerate((("T_s0", T_s0), ("T_s1", T_s1), ("p_x", p_x),
                                     ("p_y", p_y))):
        a = np.asarray(col, dtype=np.float64)
        if a.shape != (n,):
            raise InputError(f"{name} must have shape ({n},), got {a.shape}")
        plans[:, j] = a
    plans[:, 3] *= sign
    out = np.empty(n)
    _kernels.plan_cost_3d_batch_kernel(arr, plans, stance_rows(P, v_d, sign), out)
    return out
