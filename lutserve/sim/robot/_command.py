r"""Steering: the velocity and turning commands of a walk, and what they ask
of the plan.

A command ``(v_x, v_y, w_z)`` holds from its time on: the mean forward and
lateral CoM velocity [m/s] in the robot's heading frame and the yaw rate
[rad/s]. The LIP's own commands are end-of-step and mean velocities
(docs/solvers.md): ``v_y`` is the mean lateral velocity, and the sagittal
end-of-step velocity ``v_d`` that walks at a mean ``v_x`` follows from the
periodic gait, whose step length is :math:`2 T_c \tanh(T_{sd}/2T_c)\, v_d`,

.. math::

    v_d = \frac{T_{sd}}{2 T_c \tanh(T_{sd} / 2 T_c)}\; v_x .

A turn is not in the plan (the LIP is the same in any heading). The
commanded heading :math:`\psi_{ref}(t) = \int w_z\, dt` is the trunk's; each
next foot lands at the heading :math:`\psi_{ref}` will have at its
touchdown plus half a step's turn, :math:`w_z T / 2`, so that the two feet
straddle the trunk's heading; that turns the frame the next plan is
measured in. A step's turn is clamped to the robot's turn limit
(:func:`lutserve.sim.robot._model.turn_limit`), and so the yaw rate to the
limit over a nominal step. The reference is absolute, so a foot that lands
short of its heading does not lose the turn; the trunk is held within the
turn limit of the stance foot, so a reference the feet cannot follow (a
push that spins the robot) does not twist it.

The robot is not its LIP: stepping in place on its model, the G1 drifts
forward at 0.1 m/s (its landing error is 1 mm; docs/robot.md). A speed
trim, the same for every planner, takes the drift out: after each step the
mean heading-frame velocity of the last two steps is compared with the
command, and a share of the difference is added to the command the planner
is given (an integral of the error, per step, clamped).

What limits the speeds is the LIP's own gait (:func:`gait_speed_limit`):
its footholds must stay within their bounds (the G1 walks at most 0.25 m/s
sideways, where its narrow step reaches ``Ly_min``; the T1 0.30), so a
faster command is clamped to the limit, as a yaw rate is to the turn limit.
A command can also be smoothed (``accel``): a change of speed is then taken
over several steps. To the plan a change of command is a push; taken whole,
random schedules felled the T1 on most starts, smoothed on few
(docs/robot.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from lutgen import InputError, LipParams3D

from ._parse import option_floats

__all__ = ["RobotCommand", "Steering", "gait_speed_limit", "parse_command", "v_d_for"]


@dataclass(frozen=True)
class RobotCommand:
    """From time ``t`` [s] on: walk at ``vx`` forward and ``vy`` to the left
    [m/s] (means, in the heading frame) while turning at ``wz`` [rad/s]
    (positive to the left)."""

    t: float
    vx: float
    vy: float
    wz: float


def parse_command(text: str) -> RobotCommand:
    """``T,VX,VY,WZ`` [s, m/s, m/s, rad/s] (``lutserve robot --command``)."""
    vals = option_floats(text, "--command", "T,VX,VY,WZ", "s, m/s, m/s, rad/s")
    if vals[0] < 0:
        raise InputError(f"--command: its time T must be >= 0 [s], got {text!r}")
    return RobotCommand(*vals)


def v_d_for(v_x: float, params: LipParams3D) -> float:
    """The end-of-step velocity ``v_d`` [m/s] of the periodic gait whose
    mean velocity is ``v_x`` [m/s] (module docstring)."""
    Tc, T = params.T_c, params.T_sd
    return v_x * T / (2.0 * Tc * math.tanh(T / (2.0 * Tc)))


def gait_speed_limit(params: LipParams3D) -> tuple[float, float]:
    r"""The largest mean speeds ``(v_x, v_y)`` [m/s] of the LIP's periodic
    gait within its foothold bounds (docs/solvers.md). The bounds hold the
    next foothold relative to the CoM at touchdown: in the gait it lands
    :math:`x_d = T_c \tanh(T_{sd}/2T_c)\, v_d` ahead of the CoM, half the
    step :math:`v_x T_{sd}`, at most :math:`L_{max}`; and beside it
    :math:`(w_d \pm v_y T_{sd})/2`, the wide and the narrow step's half,
    within :math:`[L_{y,min}, L_{y,max}]`. So

    .. math::

        |v_x| \le \frac{2 L_{max}}{T_{sd}}, \qquad
        |v_y| \le \frac{\min(2 L_{y,max} - w_d,\; w_d - 2 L_{y,min})}{T_{sd}} .

    A faster command asks for a gait with its feet on the bounds, which
    leaves the plan nothing to recover with."""
    T = params.T_sd
    return (2.0 * params.L_max / T,
            max(min(2.0 * params.Ly_max - params.w_d, params.w_d - 2.0 * params.Ly_min), 0.0) / T)


class Steering:
    """A walk's command schedule: zero (stepping in place) until the first
    command, then each command from its time on.

    Parameters
    ----------
    commands : sequence of RobotCommand
        In any order; two at the same time are refused.
    params : lutgen.LipParams3D
        The LIP the planner answers (its ``T_c``, ``T_sd``).
    turn_limit : float
        The largest heading change of one step [rad].
    accel : float or None
        The largest change of the commanded speeds per second [m/s^2], each
        axis: at each step's end the speeds the planner is given move toward
        the command by at most ``accel`` times the step's duration (a
        joystick's smoothing). None (the default): a command is taken whole
        at once.

    Attributes
    ----------
    start : float
        When the heading starts to follow the commands [s] (the end of the
        weight shift: the robot cannot turn on both feet).
    trim : list of float
        The speed trim ``[v_x, v_y]`` [m/s] added to the command.
    """

    #: The share of a step's speed error added to the trim.
    TRIM_GAIN = 0.3
    #: The trim's bound [m/s].
    TRIM_MAX = 0.3

    def __init__(self, commands: Sequence[RobotCommand], params: LipParams3D,
                 turn_limit: float, accel: float | None = None) -> None:
        cmds = sorted(commands, key=lambda c: c.t)
        times = [c.t for c in cmds]
        if len(set(times)) != len(times):
            raise InputError(f"two commands at the same time: {sorted(times)}")
        if not cmds:
            raise InputError("steering needs at least one command")
        if accel is not None and not (math.isfinite(accel) and accel > 0.0):
            raise InputError(f"the command's acceleration limit must be > 0 [m/s^2], got {accel!r}")
        self.accel = accel
        self.commands = tuple(cmds)
        self.params = params
        self.turn_limit = float(turn_limit)
        self._k = -1
        self._t_next = cmds[0].t
        self._now = RobotCommand(0.0, 0.0, 0.0, 0.0)
        self._v = (0.0, 0.0)
        self.start = 0.0
        self.trim = [0.0, 0.0]
        self._given = [0.0, 0.0]  # the speeds the planner is given, before the trim
        self._t_ramp = 0.0
        self._steps: list[tuple[float, float, float]] = []  # (t_end, mean vx, mean vy)
        self._changed = -math.inf

    def at(self, t: float) -> RobotCommand:
        """The command in force at ``t`` [s] (``t`` never decreasing)."""
        while t >= self._t_next:
            self._k += 1
            self._now = self.commands[self._k]
            self._changed = self._now.t
            self._retarget()
            k = self._k + 1
            self._t_next = self.commands[k].t if k < len(self.commands) else math.inf
        return self._now

    def _ramp(self, t: float) -> bool:
        """Move the speeds the planner is given toward the command, by at
        most :attr:`accel` times the time since the last move; True if they
        moved."""
        dv = self.accel * (t - max(self._t_ramp, self.start))  # type: ignore[operator]
        self._t_ramp = t
        c = self.at(t)
        goal = self.speed(c.vx, c.vy)
        moved = False
        for i in (0, 1):
            g = self._given[i] + min(max(goal[i] - self._given[i], -dv), dv)
            moved |= g != self._given[i]
            self._given[i] = g
        if moved:
            self._changed = t
            self._retarget()
        return moved

    def _retarget(self) -> None:
        c = self._now
        if self.accel is None:
            self._given = list(self.speed(c.vx, c.vy))
        vx, vy = self._given
        # a tuple the planner's caches are keyed by: made once per change
        self._v = (v_d_for(vx + self.trim[0], self.params), vy + self.trim[1])

    def targets(self, t: float) -> tuple[float, float]:
        """The planner's commands ``(v_d, v_y)`` [m/s] at ``t``, trimmed."""
        self.at(t)
        return self._v

    @property
    def speed_limit(self) -> tuple[float, float]:
        """The largest ``|v_x|``, ``|v_y|`` [m/s] the LIP's periodic gait
        walks at within its foothold bounds."""
        return gait_speed_limit(self.params)

    def speed(self, vx: float, vy: float) -> tuple[float, float]:
        """The speeds [m/s] a command ``(vx, vy)`` walks at: each clamped to
        :attr:`speed_limit`."""
        lx, ly = self.speed_limit
        return min(max(vx, -lx), lx), min(max(vy, -ly), ly)

    def rate(self, wz: float) -> float:
        """The yaw rate [rad/s] a command ``wz`` turns at: clamped to the
        turn limit over a nominal step, the fastest the feet can follow."""
        top = self.turn_limit / self.params.T_sd
        return min(max(wz, -top), top)

    def heading(self, t: float) -> float:
        r"""The commanded heading :math:`\psi_{ref}(t)` [rad]: the yaw rates
        (:meth:`rate`) integrated from :attr:`start` (0 there)."""
        psi = 0.0
        for k, c in enumerate(self.commands):
            end = self.commands[k + 1].t if k + 1 < len(self.commands) else math.inf
            a, b = max(c.t, self.start), min(end, t)
            if b > a:
                psi += self.rate(c.wz) * (b - a)
        return psi

    def turn(self, t: float, T0: float, T_step: float, psi: float) -> float:
        """The heading change [rad] from the stance foot's heading ``psi`` to
        the next foot's, for a touchdown ``T0`` from ``t`` of a step of
        duration ``T_step`` [s] (module docstring), clamped to the turn
        limit."""
        want = self.heading(t + T0) + 0.5 * self.rate(self.at(t).wz) * T_step - psi
        want = math.remainder(want, 2.0 * math.pi)
        lim = self.turn_limit
        return min(max(want, -lim), lim)

    def step_done(self, t: float, v_mean: tuple[float, float]) -> None:
        """A step ended at ``t`` [s] with the mean heading-frame velocity
        ``v_mean`` [m/s]: once two steps have passed under one command, add
        :data:`TRIM_GAIN` of the two steps' error to the trim. With
        :attr:`accel`, first move the speeds the planner is given toward
        the command; the trim waits while they move."""
        self._steps.append((t, v_mean[0], v_mean[1]))
        del self._steps[:-3]
        if self.accel is not None and self._ramp(t):
            return  # the trim learns once two steps have passed at the speeds
        if len(self._steps) < 3 or self._steps[0][0] < max(self._changed, self.start):
            return  # the two steps (from the first's end) must be the command's
        self.at(t)
        for i in (0, 1):
            cmd = self._given[i]
            meas = 0.5 * (self._steps[1][1 + i] + self._steps[2][1 + i])
            tr = self.trim[i] + self.TRIM_GAIN * (cmd - meas)
            self.trim[i] = min(max(tr, -self.TRIM_MAX), self.TRIM_MAX)
        self._retarget()

    def check_range(self, lo_hi: dict[str, tuple[float, float]]) -> None:
        """Refuse a command the table cannot answer: ``lo_hi`` maps ``v_d``
        and ``v_y`` to the range the table covers (its axis, or its one
        value). The command is checked as clamped (:meth:`speed`). An
        :class:`InputError` naming the command."""
        for c in self.commands:
            vx, vy = self.speed(c.vx, c.vy)  # past the gait's limit it is never asked
            for name, v, shown in (("v_d", v_d_for(vx, self.params), f"VX {c.vx:g}"),
                                   ("v_y", vy, f"VY {c.vy:g}")):
                lo, hi = lo_hi[name]
                # a left stance reads v_y mirrored: both signs must be there
                vals = (v, -v) if name == "v_y" else (v,)
                if not all(lo - 1e-12 <= u <= hi + 1e-12 for u in vals):
                    where = (f"the table's {name} axis [{lo:g}, {hi:g}]" if lo < hi
                             else f"the table's one {name} = {lo:g} (it has no {name} axis)")
                    what = f"v_d {v:.4g}" if name == "v_d" else f"v_y {v:g} and {-v:g}"
                    raise InputError(
                        f"--command {c.t:g},{c.vx:g},{c.vy:g},{c.wz:g}: {shown} asks for "
                        f"{what}, outside {where}; build a table with that command axis "
                        "(tables/g1-steer.toml) or command within it")
