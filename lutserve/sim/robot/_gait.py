r"""The gait: the planner that answers a CoM state, and the walking state
the control loop ticks (the weight shift from standing, the stance and
swing feet, the swing curve, the touchdown lead, the touchdown on contact).

Each tick :meth:`Gait.tasks` asks the planner for ``T_s0, T_s1, p`` and
sets the whole-body layer's tasks: the CoM falling as the LIP over the
stance foot's sole point, the stance foot still, the swing foot on a cubic
that lands it at ``c(T_s0) + p`` at ``T_s0`` (retimed every tick), the
trunk upright. After the physics step :meth:`Gait.touchdown` switches the
stance when the swing foot touches the floor.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from lutgen import LipParams3D, Push, footholds_3d, solve_holistic_3d

from ...policy._interp import shift_point
from ._command import Steering
from ._push import PushEstimate
from ._spec import RobotSpec
from ._wholebody import _FRICTION, K_COM_Z, WholeBody

__all__ = ["CONTROLLERS", "PLAN_FRICTION", "Gait", "Planner", "footholds_at", "sole_point",
           "yaw"]

#: The plan's friction as a share of the floor's: the whole-body QP's
#: (its contact forces stay within 0.8 of the floor's friction), so that the
#: LIP's horizontal force m g |c - p| / z_c is one the QP may apply.
PLAN_FRICTION = _FRICTION

#: The planners of :func:`lutserve.sim.simulate_robot`.
CONTROLLERS = ("policy", "holistic", "fixed-timing")


def _lip(x: float, v: float, t: float, T_c: float) -> tuple[float, ...]:
    """One plane's ``(x, xdot)`` ``t`` seconds later on the LIP."""
    return shift_point((x, v), t, T_c)


def yaw(psi: float) -> np.ndarray:
    """The rotation by ``psi`` [rad] about the vertical."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def footholds_at(x: float, xd: float, y: float, yd: float, T_s0: float, T_s1: float,
                 stance: str, params: LipParams3D) -> tuple[float, float]:
    """The exact footholds ``(p_x, p_y)`` for fixed step durations, from a
    CoM state in the stance frame (``y`` to the left for either stance)."""
    v1x = _lip(x, xd, T_s0, params.T_c)[1]
    v1y = _lip(y, yd, T_s0, params.T_c)[1]
    return footholds_3d(v1x, v1y, T_s1, params, stance)


def sole_point(wb: WholeBody, sole: np.ndarray, side: str) -> np.ndarray:
    """A foot's sole point [m], world: ``sole`` in the foot's frame."""
    p, R = wb.foot_frame(side)
    return np.asarray(p + R @ sole)


class Planner:
    """``(T_s0, T_s1, p_x, p_y, live)`` of a CoM state in the stance frame:
    the table (``policy``), a live holistic solve, or fixed timing; with a
    command ``(v_d, v_y)`` [m/s] each answers for it (the policy as a
    query's commands, the others with :meth:`params` of it). With a
    friction ``mu`` the policy and the holistic plan keep the CoM within
    ``mu z_c`` of the stance foot (the friction cone); fixed timing, the
    baseline, knows no friction."""

    def __init__(self, controller: str, params: LipParams3D, policy: Any) -> None:
        self.kind = controller
        self.P = params
        self.policy = policy
        self._key: tuple[Any, ...] | None = None
        self._P_cmd = params

    def params(self, cmd: tuple[float, float] | None, mu: float | None = None) -> LipParams3D:
        """The LIP for a command ``(v_d, v_y)`` (None: the table's own) and,
        but for fixed timing, a friction ``mu`` (None: no cone)."""
        if self.kind == "fixed-timing":
            mu = None
        if cmd is None and mu is None:
            return self.P
        if (cmd, mu) != self._key:  # the command and the floor change at most once a step
            self._key = (cmd, mu)
            P = self.P if cmd is None else self.P.replace(v_d=cmd[0], v_y=cmd[1])
            self._P_cmd = P if mu is None else P.replace(mu=mu)
        return self._P_cmd

    def __call__(self, x: float, xd: float, y: float, yd: float, t_el: float,
                 stance: str, cmd: tuple[float, float] | None = None,
                 mu: float | None = None, push: Push | None = None
                 ) -> tuple[float, float, float, float, bool]:
        if self.kind == "policy":
            if cmd is None and mu is None:
                p = self.policy.query(x, xd, t_el, y=y, ydot=yd, stance=stance, push=push)
            else:
                given = {} if cmd is None else {"v_d": cmd[0], "v_y": cmd[1]}
                if mu is not None:
                    given["mu"] = mu
                p = self.policy.query(x, xd, t_el, y=y, ydot=yd, stance=stance,
                                      commands=given, push=push)
            return p.T_s0, p.T_s1, p.p_x, p.p_y, p.source == "live"
        P = self.params(cmd, mu)
        if self.kind == "holistic":
            h = solve_holistic_3d(x, xd, y, yd, P, t_el, stance, push=push)
            return h.T_s0, h.T_s1, h.p_x, h.p_y, True
        # fixed timing: both durations the nominal T_sd, the footholds the
        # exact optimum for them (what a fixed-timing DCM stepper does); it
        # is the baseline, told of no push
        T0 = max(P.T_sd - t_el, 0.0)
        px, py = footholds_at(x, xd, y, yd, T0, P.T_sd, stance, P)
        return T0, P.T_sd, px, py, False


class Gait:
    """The walking state, from standing on both feet: the weight goes over
    the right foot for ``shift_time``, then the left foot swings first.

    Attributes
    ----------
    stance, swing : {"right", "left"}
    stance_pos : ndarray, shape (3,)
        The stance foot's sole point on the floor [m], world.
    psi : float
        The stance foot's heading [rad]: the frame plans are measured in.
    steer : Steering or None
        The commands (:class:`~._command.Steering`); None walks the table's
        own ``v_d`` straight ahead.
    t_step : float
        Time since the touchdown that began this step [s].
    land : ndarray, shape (2,)
        The swing foot's planned landing point [m], world.
    steps : int
        Touchdowns so far.
    friction : callable or None
        The floor's sliding friction at a world ``x`` [m] (the model's,
        :meth:`lutserve.sim.robot.Floor.mu_at`); the plan's friction cone
        is :meth:`plan_friction`. None: no cone.
    pushes : PushEstimate or None
        The push the plan is told of (:class:`~._push.PushEstimate`); None:
        the paper's plan, which knows the state only.
    """

    def __init__(self, spec: RobotSpec, params: LipParams3D, wb: WholeBody, planner: Planner,
                 dt: float, steer: Steering | None = None,
                 friction: Callable[[float], float] | None = None,
                 pushes: PushEstimate | None = None) -> None:
        self.spec, self.P, self.wb, self.plan, self.dt = spec, params, wb, planner, dt
        self.steer = steer
        self.friction = friction
        self.pushes = pushes
        # the floor the two planned steps may reach, ahead along the heading
        self._ahead = 2.0 * params.L_max * np.linspace(0.25, 1.0, 4)
        if steer is not None:
            steer.start = spec.gait["shift_time"]
        self._v_sum, self._v_n = np.zeros(2), 0  # this step's heading-frame velocity
        g = spec.gait
        self.SHIFT, self.lead = g["shift_time"], g["touchdown_lead"]
        self.H_swing, self.lift, self.sink = g["swing_height"], g["lift_time"], g["swing_sink"]
        self.min_left = g["min_left"]
        self.T_c, self.z_c = params.T_c, params.z_c
        self.w2 = 1.0 / self.T_c**2
        self.sole = spec.sole
        # the sole point from each foot frame in a level, heading-aligned foot
        self.sole_level = {side: spec.sole if wb.rm.level[side] is None
                           else wb.rm.level[side] @ spec.sole for side in ("left", "right")}
        self.stance, self.swing = "right", "left"
        self.stance_pos = self.foot_point("right")
        self.stance_pos[2] = 0.0
        self.swing_pos = self.foot_point("left")
        self.swing_vel = np.zeros(3)
        self.com0 = wb.d.subtree_com[wb.pelvis].copy()
        # the weight shift: the CoM over the right foot, inset from its sole
        # point towards the left, on a quintic, to the table's height
        self.shift_to = self.stance_pos + np.array([0.0, g["shift_inset"], 0.0]) - self.com0
        self.shift_to[2] = 0.0
        self.psi = 0.0
        self.t_step = 0.0
        self.steps = 0
        self.land = self.swing_pos[:2].copy()
        self.T0_prev = math.inf  # the touchdown the last tick planned, from then [s]
        self.touchdowns: list[tuple[float, float, float, float]] = []
        self.planned: list[np.ndarray] = []

    def plan_friction(self) -> float:
        """The friction the plan keeps its cone for: :data:`PLAN_FRICTION`
        (the QP's share: the plan asks for no more force than it may apply)
        of the least floor friction under the stance foot, where the swing
        foot is to land, and ahead of the stance foot as far as the two
        planned steps reach (``2 L_max`` along the heading). The plan has one
        friction for both steps; one that meets a slippery strip only when a
        foot is on it comes too fast to stop on it."""
        assert self.friction is not None
        x0, c = float(self.stance_pos[0]), math.cos(self.psi)
        return PLAN_FRICTION * min(self.friction(x0), self.friction(float(self.land[0])),
                                   *(self.friction(x0 + c * float(d)) for d in self._ahead))

    def foot_point(self, side: str) -> np.ndarray:
        """A foot's sole point [m], world."""
        return sole_point(self.wb, self.sole, side)

    def _foot_yaw(self, side: str) -> float:
        xm = self.wb.foot_frame(side)[1]
        lv = self.wb.rm.level[side]
        if lv is not None:  # the heading of the level foot, not of its frame
            xm = xm @ lv.T
        return math.atan2(xm[1, 0], xm[0, 0])

    def tasks(self, t: float, c: np.ndarray, cv: np.ndarray
              ) -> tuple[tuple[str, ...], float, float, bool, bool]:
        """Set this tick's whole-body tasks from the measured CoM ``c`` and
        its velocity ``cv``.

        Returns
        -------
        contact : tuple of str
            The feet that carry the robot.
        T_s0, T_s1 : float
            The plan (nan during the weight shift) [s].
        live, led : bool
            Solved live; replaced by the touchdown lead.
        """
        wb, kz = self.wb, K_COM_Z
        est = self.pushes
        if est is not None:
            est.update(t, cv)
        if t < self.SHIFT:  # weight over the right foot, both feet down
            SHIFT, shift_to = self.SHIFT, self.shift_to
            s = t / SHIFT
            sh = 10 * s**3 - 15 * s**4 + 6 * s**5
            dsh = (30 * s**2 - 60 * s**3 + 30 * s**4) / SHIFT
            ddsh = (60 * s - 180 * s**2 + 120 * s**3) / SHIFT**2
            c_ref = self.com0 + shift_to * sh
            c_ref[2] = self.z_c
            a_com = shift_to * ddsh + kz * (c_ref - c) + 2 * math.sqrt(kz) * (shift_to * dsh - cv)
            wb.com(a_com)
            wb.foot_still("left")
            wb.foot_still("right")
            wb.upright(yaw(0.0))
            return ("left", "right"), math.nan, math.nan, False, False
        dt, stance, swing = self.dt, self.stance, self.swing
        R = yaw(self.psi)
        rel = R.T @ (c - self.stance_pos)
        vh = R.T @ cv
        cmd = None if self.steer is None else self.steer.targets(t)
        mu = None if self.friction is None else self.plan_friction()
        push = None if est is None else est.push(t, R)
        x, xd, y, yd = float(rel[0]), float(vh[0]), float(rel[1]), float(vh[1])
        T0, T1, px, py, live = self.plan(x, xd, y, yd, self.t_step, stance, cmd, mu, push)
        T0 = max(T0, 0.0)
        # A swing foot in the air cannot land at once where it is asked to:
        # a plan may bring the touchdown forward to no less than the lead
        # from now (one that was due sooner keeps its time). Fixed timing
        # never brings it forward: its touchdown stays where the clock puts
        # it, to the rounding the 1e-9 allows for.
        earliest = min(self.T0_prev - dt, self.lead)
        led = T0 < earliest - 1e-9
        if led:
            T0 = earliest
        T_free = T0
        if push is not None:  # the CoM pushed until the touchdown or the push's end
            pushed = Push(push.a_x, push.a_y, min(push.duration, T0))
            x, xd, y, yd = pushed.start((x, xd, y, yd), self.T_c)
            T_free = max(T0 - pushed.duration, 0.0)
        if led:
            px, py = footholds_at(x, xd, y, yd, T_free, T1, stance, self.plan.params(cmd, mu))
        self.T0_prev = T0
        lh = np.array([_lip(x, xd, T_free, self.T_c)[0] + px,
                       _lip(y, yd, T_free, self.T_c)[0] + py, 0.0])
        side_sign = 1.0 if swing == "left" else -1.0
        if side_sign * lh[1] < self.spec.min_width:  # the feet never cross
            lh[1] = side_sign * self.spec.min_width
        target = self.stance_pos + R @ lh
        self.land = target[:2].copy()
        acc = np.zeros(3)
        swing_pos, swing_vel = self.swing_pos, self.swing_vel
        if self.t_step >= self.lift:
            rem = max(T0, self.min_left)
            h = min(dt, rem)
            for a in range(2):  # a cubic from the reference's state to the target
                p0, v0, p1 = swing_pos[a], swing_vel[a], target[a]
                a2 = (3 * (p1 - p0) - 2 * v0 * rem) / rem**2
                a3 = (-2 * (p1 - p0) + v0 * rem) / rem**3
                swing_pos[a] = p0 + v0 * h + a2 * h**2 + a3 * h**3
                swing_vel[a] = v0 + 2 * a2 * h + 3 * a3 * h**2
                acc[a] = 2 * a2 + 6 * a3 * h
        T = self.t_step + T0
        phase = self.t_step / T if T > 0 else 1.0
        R_swing, heading = R, None
        if self.steer is not None:
            # the next foot turns to its heading over the swing; the trunk
            # follows the commanded heading (_command: the feet straddle it)
            turn = self.steer.turn(t, T0, T, self.psi)
            ph = min(phase, 1.0)
            R_swing = yaw(self.psi + turn * (3 * ph**2 - 2 * ph**3))
            lim = self.steer.turn_limit
            lead = math.remainder(self.steer.heading(t) - self.psi, 2.0 * math.pi)
            heading = yaw(self.psi + min(max(lead, -lim), lim))
            Rp = wb.d.xmat[wb.pelvis]  # row-major: the pelvis heading, for the trim
            h = math.atan2(Rp[3], Rp[0])
            ch, sh = math.cos(h), math.sin(h)
            self._v_sum += (ch * cv[0] + sh * cv[1], -sh * cv[0] + ch * cv[1])
            self._v_n += 1
        H, sink = self.H_swing, self.sink
        if phase < 1.0:
            swing_pos[2] = H * math.sin(math.pi * phase) - sink * phase**2
            swing_vel[2] = (H * math.pi * math.cos(math.pi * phase) - 2 * sink * phase) / T
        else:  # late: keep going down until it touches
            swing_pos[2] = max(swing_pos[2] - 0.3 * dt, -0.03)
            swing_vel[2] = -0.3
        # the LIP over the stance foot's sole point, at the table's height
        w2, sp = self.w2, self.stance_pos
        wb.com(np.array([w2 * (c[0] - sp[0]), w2 * (c[1] - sp[1]),
                         kz * (self.z_c - c[2]) - 2 * math.sqrt(kz) * cv[2]]))
        wb.foot_still(stance)
        wb.foot_to(swing, swing_pos - R_swing @ self.sole_level[swing], swing_vel, acc,
                   R_swing)
        wb.upright(yaw(0.75 * self.psi) if heading is None else heading)
        return (stance,), T0, T1, live, led

    def touchdown(self, t: float, touching: Callable[[str], bool]) -> None:
        """After the physics step to ``t``: count the time, and switch the
        stance when the swing foot touches the floor (``touching(side)``)
        at least ``T_min / 2`` into a step."""
        dt = self.dt
        self.t_step += dt
        if t >= self.SHIFT + dt and self.t_step > 0.5 * self.P.T_min and touching(self.swing):
            import mujoco

            self.steps += 1
            mujoco.mj_kinematics(self.wb.m, self.wb.d)
            swing, stance = self.swing, self.stance
            new = self.foot_point(swing)
            new[2] = 0.0
            self.touchdowns.append((t, 0.0 if swing == "right" else 1.0, new[0], new[1]))
            self.planned.append(self.land.copy())
            self.swing_pos, self.swing_vel = self.foot_point(stance), np.zeros(3)
            self.stance_pos = new
            self.psi = self._foot_yaw(swing)
            self.stance, self.swing = swing, stance
            self.t_step = 0.0
            self.T0_prev = math.inf
            if self.steer is not None and self._v_n:
                v = self._v_sum / self._v_n
                self.steer.step_done(t, (float(v[0]), float(v[1])))
                self._v_sum, self._v_n = np.zeros(2), 0
        elif t < self.SHIFT + dt:
            self.t_step = 0.0
