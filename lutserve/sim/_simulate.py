r"""Push-recovery simulation of the LIP walking under a step-timing controller.

Pure numerics: no I/O (the CLI writes the files and figures).

The plant is the LIP with an extra CoM acceleration during the push,
:math:`\ddot x = x / T_c^2 + a_{push}(t)`, propagated exactly (the closed-form
solution for a constant acceleration) in steps of ``dt`` (1 ms by default),
split exactly at touchdowns and at the push's start and end. The controller
re-plans every ``tick`` (10 ms by default) and at every touchdown, from the
current state relative to the stance foot and the time spent in the step;
a step ends when the latest plan's remaining duration ``T_s0`` has passed,
and the stance switches to the planned foothold (``p`` is foot minus CoM at
touchdown). The walk starts from the nominal gait, ``(-x_d, v_d)`` at the
start of a step. A fall is ``|x| > fall_x`` relative to the stance foot.

A :class:`SpeedChange` steps the speed command (the ``v_d`` every plan asks
for) mid-walk; the walk then starts from the nominal gait of the first
speed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lutgen import InputError, LipParams, solve_holistic, solve_sequential

from ..policy._policy import Policy

__all__ = ["PRESETS", "SPEED_PRESETS", "Push", "SimResult", "SpeedChange", "WalkResult",
           "check_push",
           "check_settings",
           "simulate", "make_controller", "max_survivable_push"]


@dataclass(frozen=True)
class Push:
    """A push: a constant CoM acceleration ``accel`` [m/s^2] from ``onset``
    [s] for ``duration`` [s]; positive is forward."""

    onset: float
    duration: float
    accel: float

    def __post_init__(self) -> None:
        check_push(self, ("accel",))


def check_push(push: Any, accels: tuple[str, ...]) -> None:
    """:class:`lutgen.InputError` naming the first bad field of a push: every
    field a finite number (not a bool), ``onset >= 0``, ``duration > 0``."""
    for name in ("onset", "duration", *accels):
        v = getattr(push, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"push {name} must be a finite number, got {v!r}")
    if push.onset < 0:
        raise InputError(f"push onset must be >= 0, got {push.onset}")
    if push.duration <= 0:
        raise InputError(f"push duration must be > 0, got {push.duration}")


# The paper's pushes (Sec. IV-A).
PRESETS = {
    "paper-backward": Push(3.0, 0.3, -3.0),
    "paper-forward": Push(3.3, 0.3, 2.5),
}


@dataclass(frozen=True)
class SpeedChange:
    """A step of the speed command: ``v_from`` [m/s] until ``at`` [s], then
    ``v_to``."""

    at: float
    v_from: float
    v_to: float

    def __post_init__(self) -> None:
        for name in ("at", "v_from", "v_to"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"speed change {name} must be a finite number, got {v!r}")
        if self.at < 0:
            raise InputError(f"speed change time must be >= 0, got {self.at}")

    def v_d(self, t: float) -> float:
        """The command at time ``t``."""
        return self.v_from if t < self.at else self.v_to


# A walk that speeds up from 0.6 to 1.2 m/s mid-walk, a quarter into a step
# (the nominal gait touches down every T_sd = 0.8 s).
SPEED_PRESETS = {"speed-change": SpeedChange(4.2, 0.6, 1.2)}


@dataclass
class WalkResult:
    """What a simulated walk records, planar or 3-D (:class:`SimResult`,
    :class:`lutserve.sim.SimResult3D`).

    Attributes
    ----------
    controller : str
        The controller's name.
    t, com, com_v, foot : ndarray
        Plant samples every ``dt``: time [s], CoM position in the world [m],
        CoM velocity [m/s], stance foot position in the world [m] (in 3-D
        shape ``(n, 2)``: ``x``, ``y``).
    ticks : dict of ndarray
        One entry per plan: ``t``, ``t_elapsed``, the plan's fields,
        ``compute_us`` (time of the controller call), ``source`` and
        ``reason`` (``"live"`` for the solvers); in 3-D also ``stance``, in
        2-D ``v_d``.
    steps : list of dict
        One per touchdown: ``t``, the new foot (``foot``, or ``foot_x``,
        ``foot_y``), the ``duration`` of the step that ended and the CoM
        velocity at touchdown (``v``, or ``vx``, ``vy``, with ``stance`` and
        the lateral ``y``).
    fell : bool
        Whether the CoM left ``fall_x`` (and ``fall_y``) of the stance foot;
        ``fall_t`` when.
    settle_time : float or None
        Seconds from the end of the push (or from a speed change) to the
        first touchdown after which every step ends on the gait (within
        ``settle_tol``); None if never.
    """

    controller: str
    t: np.ndarray
    com: np.ndarray
    com_v: np.ndarray
    foot: np.ndarray
    ticks: dict[str, np.ndarray]
    steps: list[dict[str, Any]]
    fell: bool
    fall_t: float | None
    settle_time: float | None

    @property
    def recovered(self) -> bool:
        """Whether it did not fall and settled."""
        return not self.fell and self.settle_time is not None


@dataclass
class SimResult(WalkResult):
    """A simulated planar walk (:class:`WalkResult`), with its ``push``, its
    ``params`` and ``speed``, the speed command's step, if any. For a speed
    change, settled means within ``settle_tol`` times the new speed."""

    push: Push | None
    params: LipParams = field(repr=False)
    speed: SpeedChange | None = None


Controller = Callable[[float, float, float, float | None],
                      tuple[float, float, float, str, str]]


def make_controller(kind: str, params: LipParams, policy: Policy | None = None) -> Controller:
    """A controller ``(x, xdot, t_elapsed, v_d) -> (T_s0, T_s1, p, source,
    reason)``; ``v_d`` None is the params' own speed."""
    if kind == "policy":
        if policy is None:
            raise InputError("the policy controller needs a table")
        pol = policy

        def ctl(x: float, v: float, te: float,
                v_d: float | None) -> tuple[float, float, float, str, str]:
            q = pol.query(x, v, t_elapsed=te, v_d=v_d)
            return q.T_s0, q.T_s1, q.p, q.source, q.reason

        return ctl
    if kind in ("holistic", "sequential"):
        solve = solve_holistic if kind == "holistic" else solve_sequential

        def ctl2(x: float, v: float, te: float,
                 v_d: float | None) -> tuple[float, float, float, str, str]:
            s = solve(x, v, params, t_elapsed=te, v_d=v_d)
            return s.T_s0, s.T_s1, s.p, "live", kind

        return ctl2
    raise InputError(f"controller must be policy, holistic or sequential, got {kind!r}")


def check_settings(*, t_end: float, dt: float, tick: float, fall_x: float) -> None:
    """:class:`lutgen.InputError` naming the first bad simulation setting."""
    for label, value in (("t_end", t_end), ("dt", dt), ("tick", tick), ("fall_x", fall_x)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value <= 0:
            raise InputError(f"{label} must be a finite number > 0, got {value!r}")
    if dt > tick:
        raise InputError(f"dt must be <= tick, got dt={dt} > tick={tick}")


def next_event(t: float, t_sample: float, t_td: float, push: Push | Any | None) -> float:
    """The next instant the plant stops at: the sample, the touchdown or an
    edge of the push (``push`` has ``onset`` and ``duration``)."""
    events = [t_sample, t_td]
    if push is not None:
        events += [e for e in (push.onset, push.onset + push.duration) if e > t + 1e-12]
    return min(e for e in events if e > t - 1e-12)


def pushing(push: Push | Any, t: float) -> bool:
    """Whether the push acts on the interval that starts at ``t``."""
    return bool(push.onset - 1e-12 <= t < push.onset + push.duration - 1e-12)


def _propagate(x: float, v: float, a: float, dt: float, Tc: float) -> tuple[float, float]:
    # exact: y = x + a Tc^2 follows the free LIP
    c, s = math.cosh(dt / Tc), math.sinh(dt / Tc)
    y = x + a * Tc * Tc
    return c * y + Tc * s * v - a * Tc * Tc, s * y / Tc + c * v


#: ``(t, t_elapsed, stance, state) -> (T_s0, p)``: the plan of :func:`walk`'s
#: controller, ``p`` one foothold per plane (foot minus CoM at touchdown).
Planner = Callable[[float, float, str, list[list[float]]], tuple[float, tuple[float, ...]]]


@dataclass
class Walk:
    """The record of :func:`walk`, one entry per plane in each tuple."""

    t: list[float]
    com: list[tuple[float, ...]]
    com_v: list[tuple[float, ...]]
    foot: list[tuple[float, ...]]
    steps: list[dict[str, Any]]
    fell: bool
    fall_t: float | None


def walk(state: list[list[float]], T_c: float, planner: Planner, *,
         accel: Callable[[float], tuple[float, ...]], push: Any, t_end: float, dt: float,
         tick: float, falls: tuple[float, ...],
         touchdown: Callable[[float, tuple[float, ...], float, str, list[list[float]]],
                             dict[str, Any]]) -> Walk:
    """The walk shared by the planar and the 3-D simulation, any number of
    planes with one step timing.

    ``state`` is ``[q, qdot]`` per plane relative to the stance foot, which
    starts at the origin in a right stance; ``accel(t)`` is the push's CoM
    acceleration per plane on the interval that starts at ``t``; a plane's
    fall is ``|q| > falls[i]``. ``planner`` is called at the start, every
    ``tick`` and at every touchdown; ``touchdown(t, new_foot, duration,
    stance, state)`` makes the record of a step that ends, before the
    stance switches.
    """
    n = len(state)
    foot = (0.0,) * n
    t = t_step0 = 0.0
    stance = "right"
    T: list[float] = [0.0]
    C: list[tuple[float, ...]] = [tuple(foot[i] + state[i][0] for i in range(n))]
    V: list[tuple[float, ...]] = [tuple(q[1] for q in state)]
    F: list[tuple[float, ...]] = [foot]
    steps: list[dict[str, Any]] = []
    fell = False
    fall_t = None

    def sample() -> None:
        T.append(t)
        C.append(tuple(foot[i] + state[i][0] for i in range(n)))
        V.append(tuple(q[1] for q in state))
        F.append(foot)

    T_s0, p_plan = planner(t, 0.0, stance, state)
    t_td = t + T_s0
    next_tick = tick
    n_samples = round(t_end / dt)
    k = 0
    while k < n_samples:
        t_sample = (k + 1) * dt
        t_next = next_event(t, t_sample, t_td, push)
        if t_next > t:
            a = accel(t)
            for i in range(n):
                state[i][0], state[i][1] = _propagate(state[i][0], state[i][1], a[i],
                                                      t_next - t, T_c)
            t = t_next
        if any(abs(state[i][0]) > falls[i] for i in range(n)):
            fell, fall_t = True, t
            sample()
            break
        if t >= t_td - 1e-12:
            new_foot = tuple(foot[i] + state[i][0] + p_plan[i] for i in range(n))
            steps.append(touchdown(t, new_foot, t - t_step0, stance, state))
            foot = new_foot
            for i in range(n):
                state[i][0] = -p_plan[i]
            stance = "left" if stance == "right" else "right"
            t_step0 = t
            T_s0, p_plan = planner(t, 0.0, stance, state)
            t_td = t + T_s0
        if t >= t_sample - 1e-12:
            k += 1
            sample()
            if t >= next_tick - 1e-12:
                T_s0, p_plan = planner(t, t - t_step0, stance, state)
                t_td = t + T_s0
                next_tick += tick
    return Walk(t=T, com=C, com_v=V, foot=F, steps=steps, fell=fell, fall_t=fall_t)


def simulate(params: LipParams, controller: Controller, *, push: Push | None = None,
             t_end: float = 8.0, dt: float = 1e-3, tick: float = 0.01, fall_x: float = 1.0,
             settle_tol: float = 0.01, name: str = "controller",
             speed: SpeedChange | None = None) -> SimResult:
    """Simulate a walk; see the module docstring for the model."""
    check_settings(t_end=t_end, dt=dt, tick=tick, fall_x=fall_x)
    Tc = params.T_c
    x, v = -params.x_d[0], params.x_d[1]  # nominal gait, start of a step
    if speed is not None:  # the nominal gait of the first speed (eq. Xd)
        v = speed.v_from
        x = -Tc * math.tanh(params.T_sd / (2.0 * Tc)) * v
    ticks: dict[str, list] = {k: [] for k in ("t", "T_s0", "T_s1", "p", "t_elapsed", "v_d",
                                              "compute_us", "source", "reason")}

    def planner(t: float, te: float, stance: str,
                state: list[list[float]]) -> tuple[float, tuple[float, ...]]:
        cmd = None if speed is None else speed.v_d(t)
        t0 = time.perf_counter()
        T0, T1, p, src, why = controller(state[0][0], state[0][1], te, cmd)
        us = (time.perf_counter() - t0) * 1e6
        for k, val in (("t", t), ("T_s0", T0), ("T_s1", T1), ("p", p), ("t_elapsed", te),
                       ("v_d", params.v_d if cmd is None else cmd), ("compute_us", us),
                       ("source", src), ("reason", why)):
            ticks[k].append(val)
        return T0, (p,)

    def touchdown(t: float, new_foot: tuple[float, ...], duration: float, stance: str,
                  state: list[list[float]]) -> dict[str, Any]:
        return {"t": t, "foot": new_foot[0], "duration": duration, "v": state[0][1]}

    def accel(t: float) -> tuple[float, ...]:
        return (push.accel if push is not None and pushing(push, t) else 0.0,)

    w = walk([[x, v]], Tc, planner, accel=accel, push=push, t_end=t_end, dt=dt, tick=tick,
             falls=(fall_x,), touchdown=touchdown)
    steps = w.steps
    settle = None
    if not w.fell and (push is not None or speed is not None):
        if push is not None:
            end, target, tol = push.onset + push.duration, params.v_d, settle_tol
            if speed is not None:
                target = speed.v_d(end)
        else:
            assert speed is not None
            end, target, tol = speed.at, speed.v_to, settle_tol * abs(speed.v_to)
        settle = settle_time(steps, end, lambda s: abs(s["v"] - target) <= tol)
    tick_arrays = {k: np.asarray(vals) for k, vals in ticks.items()}
    return SimResult(controller=name, t=np.asarray(w.t), com=np.asarray(w.com)[:, 0],
                     com_v=np.asarray(w.com_v)[:, 0], foot=np.asarray(w.foot)[:, 0],
                     ticks=tick_arrays, steps=steps, fell=w.fell, fall_t=w.fall_t,
                     settle_time=settle, push=push, params=params, speed=speed)


def settle_time(steps: list[dict[str, Any]], end: float,
                on_target: Callable[[dict[str, Any]], bool]) -> float | None:
    """Seconds from ``end`` to the first touchdown after it from which every
    step (two at least) is ``on_target``; None if there is none."""
    after = [s for s in steps if float(s["t"]) > end]
    for i in range(len(after)):
        if len(after) - i >= 2 and all(on_target(s) for s in after[i:]):
            return float(after[i]["t"]) - end
    return None


def max_survivable_push(params: LipParams, controller: Controller, onset: float,
                        duration: float, direction: float, *, a_max: float = 30.0,
                        iters: int = 10, horizon: float = 6.0, tick: float = 0.01,
                        dt: float = 1e-3, fall_x: float = 1.0) -> float:
    """Largest push magnitude [m/s^2] (bisection to ``a_max / 2**iters``)
    after which the walk does not fall within ``horizon`` seconds."""

    def survives(a: float) -> bool:
        push = Push(onset, duration, direction * a)
        r = simulate(params, controller, push=push, t_end=onset + duration + horizon,
                     tick=tick, dt=dt, fall_x=fall_x)
        return not r.fell

    return largest_survived(survives, a_max, iters)


def largest_survived(survives: Callable[[float], bool], a_max: float, iters: int) -> float:
    """The largest ``a`` in ``[0, a_max]`` with ``survives(a)``, by bisection
    to ``a_max / 2**iters`` (falls are assumed to grow with ``a``)."""
    lo, hi = 0.0, a_max
    if survives(hi):
        return hi
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return lo
