r"""Push-recovery simulation in 3-D: the LIP in the sagittal and the lateral
plane, one step timing, the stance foot alternating.

Pure numerics: no I/O. Each plane follows
:math:`\ddot q = q / T_c^2 + a_q(t)` relative to the stance foot
(:math:`q = x` or :math:`y`, :math:`y` positive to the left), propagated
exactly as in :mod:`lutserve.sim._simulate`. The walk starts from the periodic
gait at the start of a right-stance step, :math:`(x, \dot x) = (-x_d,
v_d)`, :math:`(y, \dot y) = (y_{R}, -\dot y_{R})`. The controller re-plans
every tick and at every touchdown from the state relative to the stance
foot, the time spent in the step and the stance; at touchdown the swing
foot lands at the CoM plus ``(p_x, p_y)`` and becomes the stance foot. A
fall is ``|x| > fall_x`` or ``|y| > fall_y`` relative to the stance foot.

The walk is back on the periodic gait when every later step ends within
``settle_tol`` of it in both planes: the sagittal velocity within
``settle_tol`` [m/s] of ``v_d``, the lateral velocity within ``settle_tol``
[m/s] and the lateral position within ``settle_tol`` [m] of the gait's
(mirrored for left stances).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lutgen import InputError, LipParams3D, solve_holistic_3d, solve_sequential_3d

from ..policy._policy import Policy
from ._simulate import (
    WalkResult,
    check_push,
    check_settings,
    largest_survived,
    pushing,
    settle_time,
    walk,
)

__all__ = ["PRESETS_3D", "Controller3D", "Push3D", "SimResult3D", "make_controller_3d",
           "max_survivable_push_3d", "simulate_3d"]


@dataclass(frozen=True)
class Push3D:
    """A push: a constant CoM acceleration ``(ax, ay)`` [m/s^2] from ``onset``
    [s] for ``duration`` [s]; ``ax`` positive forward, ``ay`` positive to
    the left."""

    onset: float
    duration: float
    ax: float
    ay: float

    def __post_init__(self) -> None:
        check_push(self, ("ax", "ay"))


# The nominal gait touches down every T_sd = 0.8 s: the fourth step (2.4 to
# 3.2 s) is a left stance, so a push to the right (ay < 0) is outward, away
# from the stance foot, towards the swing side.
PRESETS_3D = {
    "paper-backward": Push3D(3.0, 0.3, -3.0, 0.0),
    "paper-forward": Push3D(3.3, 0.3, 2.5, 0.0),
    "lateral-outward": Push3D(2.6, 0.3, 0.0, -1.5),
    "diagonal": Push3D(2.6, 0.3, 2.0, -1.0),
}

#: ``(x, xdot, y, ydot, t_elapsed, stance, v_d) -> (T_s0, T_s1, p_x, p_y,
#: source, reason)``; the state relative to the stance foot, ``y`` positive
#: to the left whatever the stance.
Controller3D = Callable[[float, float, float, float, float, str, float | None],
                        tuple[float, float, float, float, str, str]]


def make_controller_3d(kind: str, params: LipParams3D,
                       policy: Policy | None = None) -> Controller3D:
    """A 3-D controller (see :data:`Controller3D`): ``"policy"`` over a 3-D
    table, or the live ``"holistic"`` / ``"sequential"`` 3-D solver."""
    if kind == "policy":
        if policy is None or not policy.is_3d:
            raise InputError("the 3-D policy controller needs a 3-D table")
        pol = policy

        def ctl(x: float, v: float, y: float, w: float, te: float, stance: str,
                v_d: float | None) -> tuple[float, float, float, float, str, str]:
            q = pol.query(x, v, te, y=y, ydot=w, stance=stance, v_d=v_d)
            return q.T_s0, q.T_s1, q.p_x, q.p_y, q.source, q.reason

        return ctl
    if kind in ("holistic", "sequential"):
        solve = solve_holistic_3d if kind == "holistic" else solve_sequential_3d

        def ctl2(x: float, v: float, y: float, w: float, te: float, stance: str,
                 v_d: float | None) -> tuple[float, float, float, float, str, str]:
            s = solve(x, v, y, w, params, te, stance, v_d=v_d)
            return s.T_s0, s.T_s1, s.p_x, s.p_y, "live", kind

        return ctl2
    raise InputError(f"controller must be policy, holistic or sequential, got {kind!r}")


@dataclass
class SimResult3D(WalkResult):
    """A simulated 3-D walk (:class:`lutserve.sim._simulate.WalkResult`: both
    planes, the stance alternating), with its ``push`` and ``params``."""

    push: Push3D | None
    params: LipParams3D = field(repr=False)


def simulate_3d(params: LipParams3D, controller: Controller3D, *, push: Push3D | None = None,
                t_end: float = 8.0, dt: float = 1e-3, tick: float = 0.01,
                fall_x: float = 1.0, fall_y: float = 1.0, settle_tol: float = 0.01,
                name: str = "controller") -> SimResult3D:
    """Simulate a 3-D walk; see the module docstring for the model."""
    check_settings(t_end=t_end, dt=dt, tick=tick, fall_x=fall_x)
    check_settings(t_end=t_end, dt=dt, tick=tick, fall_x=fall_y)
    keys = ("t", "t_elapsed", "stance", "T_s0", "T_s1", "p_x", "p_y", "source", "reason",
            "compute_us")
    ticks: dict[str, list] = {k: [] for k in keys}

    def planner(t: float, te: float, stance: str,
                state: list[list[float]]) -> tuple[float, tuple[float, ...]]:
        (x, v), (y, w) = state
        t0 = time.perf_counter()
        T0, T1, px, py, src, why = controller(x, v, y, w, te, stance, None)
        us = (time.perf_counter() - t0) * 1e6
        for k, val in zip(keys, (t, te, stance, T0, T1, px, py, src, why, us), strict=True):
            ticks[k].append(val)
        return T0, (px, py)

    def touchdown(t: float, new_foot: tuple[float, ...], duration: float, stance: str,
                  state: list[list[float]]) -> dict[str, Any]:
        return {"t": t, "foot_x": new_foot[0], "foot_y": new_foot[1], "duration": duration,
                "stance": stance, "vx": state[0][1], "vy": state[1][1], "y": state[1][0]}

    def accel(t: float) -> tuple[float, ...]:
        return (push.ax, push.ay) if push is not None and pushing(push, t) else (0.0, 0.0)

    start = [[-params.x_d[0], params.x_d[1]], [params.y_R[0], -params.y_R[1]]]
    r = walk(start, params.T_c, planner, accel=accel, push=push, t_end=t_end, dt=dt,
             tick=tick, falls=(fall_x, fall_y), touchdown=touchdown)
    settle = None
    if not r.fell and push is not None:

        def on_gait(s: dict[str, Any]) -> bool:
            m = 1.0 if s["stance"] == "right" else -1.0  # mirror a left stance
            return (abs(float(s["vx"]) - params.v_d) <= settle_tol
                    and abs(m * float(s["vy"]) - params.y_R[1]) <= settle_tol
                    and abs(m * float(s["y"]) - params.y_R[0]) <= settle_tol)

        settle = settle_time(r.steps, push.onset + push.duration, on_gait)
    return SimResult3D(controller=name, t=np.asarray(r.t), com=np.asarray(r.com),
                       com_v=np.asarray(r.com_v), foot=np.asarray(r.foot),
                       ticks={k: np.asarray(vals) for k, vals in ticks.items()},
                       steps=r.steps, fell=r.fell, fall_t=r.fall_t, settle_time=settle,
                       push=push, params=params)


def max_survivable_push_3d(params: LipParams3D, controller: Controller3D, onset: float,
                           duration: float, direction: tuple[float, float], *,
                           a_max: float = 20.0, iters: int = 8, horizon: float = 4.0,
                           tick: float = 0.01, dt: float = 1e-3) -> float:
    """Largest push magnitude [m/s^2] along the unit ``direction`` ``(dx,
    dy)`` (bisection to ``a_max / 2**iters``) after which the walk does not
    fall within ``horizon`` seconds."""
    n = math.hypot(*direction)
    if not n > 0:
        raise InputError(f"direction must be a non-zero vector, got {direction}")
    dx, dy = direction[0] / n, direction[1] / n

    def survives(a: float) -> bool:
        r = simulate_3d(params, controller, push=Push3D(onset, duration, a * dx, a * dy),
                        t_end=onset + duration + horizon, tick=tick, dt=dt)
        return not r.fell

    return largest_survived(survives, a_max, iters)
