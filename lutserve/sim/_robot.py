r"""A multibody robot in MuJoCo walking with a step-timing plan: the policy
table, a live holistic solve every tick, or fixed step times.

Every control tick (``control_hz``) the controller

1. measures the whole-body CoM and its velocity relative to the stance
   foot, in the stance foot's heading frame;
2. asks the planner for ``T_s0, T_s1, p_x, p_y`` (3-D, the stance, the
   time spent in the step);
3. moves the swing foot on a cubic that lands it at ``c(T_s0) + p`` at
   ``T_s0`` (retimed every tick), after lifting it, with a vertical bump
   that reaches the floor at ``T_s0``;
4. solves a task-space inverse-dynamics QP (:class:`_WholeBody`) for the
   joint accelerations, the stance foot's contact forces (friction
   pyramid, unilateral) and the joint torques (within the motors'
   limits): the CoM accelerates as the LIP over the stance foot's sole
   point, ``c_xy'' = (c_xy - p) / T_c**2``, at the table's height; the
   stance foot does not move, the swing foot follows its curve, the pelvis
   and torso stay upright, the arms and waist at the posture. The motors
   get those torques;
5. switches stance when the swing foot touches the floor (contact), not on
   the clock.

The LIP is imposed, not tracked: the CoM is let fall over the sole point
exactly as the table's model assumes, and the only feedback on the
horizontal state is the planner's (the steps). That keeps the plan valid
for the robot; a kinematic layer (IK to position servos) that tracked a
LIP reference walked for a median 7 s only (docs/robot.md).

Pure analysis over :class:`lutserve.Policy`: it reads the robot file and the
Menagerie model and writes nothing (the command writes the JSON).
"""

from __future__ import annotations

import math
import os
import time
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import (
    InputError,
    LipParams3D,
    LutError,
    TableError,
    footholds_3d,
    solve_holistic_3d,
)

from ..policy._interp import shift_point

__all__ = ["CONTROLLERS", "PUSH_DIRECTIONS", "RobotPush", "RobotError", "RobotRun", "RobotSpec",
           "check_table", "load_robot", "parse_push", "push_survival", "robot_names",
           "simulate_robot", "write_gif"]

#: The planners of :func:`simulate_robot`.
CONTROLLERS = ("policy", "holistic", "fixed-timing")
_GAIT_PARAMS = ("z_c", "T_min", "T_max", "L_max", "Ly_min", "Ly_max", "w_d")


class RobotError(LutError):
    """A robot model that cannot be loaded (not in Menagerie, not found
    under ``MENAGERIE_ROOT``, not downloadable here)."""


@dataclass(frozen=True)
class RobotSpec:
    """A robot file (``lutserve/sim/robots/NAME.toml``), checked.

    Attributes
    ----------
    name : str
        The file's name without ``.toml``.
    model : dict
        ``menagerie`` (the Menagerie name), ``scene`` (its entry point with a
        floor), ``floor`` (the floor geom).
    bodies : dict
        ``pelvis``, ``torso`` (bodies), ``left_foot``, ``right_foot``
        (sites), ``left_foot_body``, ``right_foot_body`` (the bodies whose
        geoms touch the floor).
    sole : ndarray, shape (3,)
        The sole point below a foot site, in the site's frame [m].
    min_width : float
        The least lateral distance between the feet [m].
    posture : dict of str to float
        Start posture [rad], over the model's first keyframe; the posture
        task's target.
    torque : dict of str to float
        Peak torque [N m] of the actuators whose names contain a key.
    default_torque : float
        Peak torque [N m] of the others.
    gait : dict of str to float
        ``z_c, T_min, T_max, L_max, Ly_min, Ly_max, w_d`` (the LIP a table
        must be built for), ``swing_height`` [m], ``control_hz`` [Hz],
        ``touchdown_lead`` [s] (optional, 0 if absent: the least time from
        now that a plan may bring a touchdown forward to).
    """

    name: str
    model: dict[str, str]
    bodies: dict[str, str]
    sole: np.ndarray
    min_width: float
    posture: dict[str, float]
    torque: dict[str, float]
    default_torque: float
    gait: dict[str, float] = field(default_factory=dict)


def robot_names() -> list[str]:
    """The robot files shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files("lutserve.sim").joinpath("robots").iterdir()
                  if p.name.endswith(".toml"))


def _need(table: dict[str, Any], key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if key not in table:
        raise InputError(f"{where}: missing key {key!r}")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, kind):
        raise InputError(f"{where}.{key} must be {getattr(kind, '__name__', 'a number')}, got "
                         f"{value!r}")
    return value


def _positive(table: dict[str, Any], key: str, where: str) -> float:
    value = float(_need(table, key, where, (int, float)))
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{where}.{key} must be a positive number, got {value!r}")
    return value


def load_robot(robot: str | Path) -> RobotSpec:
    """Read and check a robot file: a shipped name (:func:`robot_names`) or
    a path to a ``.toml``.

    Raises
    ------
    lutgen.InputError
        An unknown name, an unreadable file, or a key missing or of the
        wrong kind (the message names the key).
    """
    path = Path(robot)
    if not str(robot).endswith(".toml"):
        if str(robot) not in robot_names():
            raise InputError(f"unknown robot {robot!r}; shipped: {', '.join(robot_names())} "
                             "(or give a robot file NAME.toml)")
        text = resources.files("lutserve.sim").joinpath("robots", f"{robot}.toml").read_text()
        name = str(robot)
    else:
        try:
            text = path.read_text()
        except OSError as exc:
            raise InputError(f"cannot read the robot file {path}: {exc.strerror}") from None
        name = path.name[:-5]
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"robot file {name}: not valid TOML ({exc})") from None
    where = f"robot file {name}"
    model = _need(raw, "model", where, dict)
    bodies = _need(raw, "bodies", where, dict)
    feet = _need(raw, "feet", where, dict)
    posture = _need(raw, "posture", where, dict)
    act = _need(raw, "actuators", where, dict)
    gait = _need(raw, "gait", where, dict)
    m = {k: _need(model, k, f"{where} [model]", str) for k in ("menagerie", "scene", "floor")}
    b = {k: _need(bodies, k, f"{where} [bodies]", str)
         for k in ("pelvis", "torso", "left_foot", "right_foot", "left_foot_body",
                   "right_foot_body")}
    sole = _need(feet, "sole", f"{where} [feet]", list)
    if len(sole) != 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 for v in sole):
        raise InputError(f"{where} [feet].sole must be 3 numbers [m], got {sole!r}")
    for k, v in posture.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{where} [posture].{k} must be an angle [rad], got {v!r}")
    torque = _need(act, "torque", f"{where} [actuators]", dict)
    torque = {k: _positive(torque, k, f"{where} [actuators].torque") for k in torque}
    g = {k: _positive(gait, k, f"{where} [gait]")
         for k in (*_GAIT_PARAMS, "swing_height", "control_hz")}
    g["Ly_min"] = float(_need(gait, "Ly_min", f"{where} [gait]", (int, float)))
    if not g["T_min"] < g["T_max"]:
        raise InputError(f"{where} [gait]: T_min must be < T_max")
    lead = float(_need(gait, "touchdown_lead", f"{where} [gait]", (int, float))
                 if "touchdown_lead" in gait else 0.0)
    if not (math.isfinite(lead) and 0.0 <= lead < g["T_min"]):
        raise InputError(f"{where} [gait].touchdown_lead must be in [0, T_min) [s], got "
                         f"{gait['touchdown_lead']!r}")
    g["touchdown_lead"] = lead
    return RobotSpec(name=name, model=m, bodies=b, sole=np.array(sole, dtype=float),
                     min_width=_positive(feet, "min_width", f"{where} [feet]"),
                     posture={k: float(v) for k, v in posture.items()}, torque=torque,
                     default_torque=_positive(act, "default_torque", f"{where} [actuators]"),
                     gait=g)


def check_table(spec: RobotSpec, params: LipParams3D) -> None:
    """Refuse a table built for another robot: its LIP must be the robot's
    ``[gait]`` (``z_c``, step-time and foothold bounds, step width).

    Raises
    ------
    lutgen.TableError
        A 2-D table, or one whose parameters differ (the message lists them).
    """
    if not isinstance(params, LipParams3D):
        raise TableError(f"the robot needs a 3-D table (x, xdot, y, ydot); build one with "
                         f"'lutgen generate tables/{spec.name.split('_')[-1]}.toml'")
    bad = [f"{k} {getattr(params, k)} != {spec.gait[k]}" for k in _GAIT_PARAMS
           if not math.isclose(getattr(params, k), spec.gait[k], rel_tol=1e-9, abs_tol=1e-12)]
    if bad:
        raise TableError(f"the table was built for another robot than {spec.name}: "
                         f"{'; '.join(bad)} (its [params] must be the robot file's [gait])")


@dataclass(frozen=True)
class RobotPush:
    """A force on the pelvis: from ``onset`` for ``duration`` [s], ``fx``
    forward and ``fy`` to the left [N], in the world frame."""

    onset: float
    duration: float
    fx: float
    fy: float


def parse_push(text: str) -> RobotPush:
    """``ONSET,DURATION,FX,FY`` [s, s, N, N]."""
    parts = text.split(",")
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        raise InputError(f"--push takes ONSET,DURATION,FX,FY (s, s, N, N), got {text!r}") \
            from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"--push takes four finite numbers ONSET,DURATION,FX,FY, got {text!r}")
    if vals[0] < 0 or vals[1] <= 0:
        raise InputError(f"--push: onset must be >= 0 and duration > 0, got {text!r}")
    return RobotPush(*vals)


@dataclass
class RobotRun:
    """What :func:`simulate_robot` measured.

    Attributes
    ----------
    fell : bool
        Whether the pelvis dropped below 60% of its start height (or the
        state stopped being finite).
    t_fall : float or None
        When [s].
    seconds : float
        Simulated time [s] (up to the fall).
    steps : int
        Touchdowns.
    mean_speed : float
        Forward CoM speed over the last 5 s [m/s] (the whole walk if shorter).
    live_share : float
        Share of the planner's answers solved live (the policy), 1 for the
        holistic controller, 0 for fixed timing.
    lead_share : float
        Share of the ticks whose plan brought the touchdown forward to less
        than the robot's ``touchdown_lead`` from now, and so was replaced
        (the touchdown at the lead, the footholds the exact optimum for it).
    tick_us : dict
        The controller's own cost per tick (kinematics, plan, swing, QP)
        [us]:
        ``mean``, ``p99``, ``max``.
    realtime_factor : float
        Simulated over wall-clock time.
    log : dict of str to ndarray
        Per tick: ``t``, ``com`` (n, 3), ``com_vel`` (n, 3), ``stance`` (0
        right, 1 left), ``T_s0``, ``T_s1``, ``land`` (n, 2, the planned
        landing point, world), ``live``, ``led`` (the touchdown lead
        replaced the plan); per touchdown: ``touchdowns`` (m, 4:
        t, side, x, y of the landed foot) and ``planned`` (m, 2, the plan
        just before).
    frames : list of (float, ndarray)
        With ``video_fps``: ``(t, RGB image)`` a few seconds around each
        push (the whole walk without pushes).
    """

    fell: bool
    t_fall: float | None
    seconds: float
    steps: int
    mean_speed: float
    live_share: float
    lead_share: float
    tick_us: dict[str, float]
    realtime_factor: float
    log: dict[str, np.ndarray]
    frames: list[tuple[float, np.ndarray]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """The JSON fields of ``lutserve robot --json``."""
        land_err = None
        if len(self.log["touchdowns"]):
            err = np.linalg.norm(self.log["touchdowns"][:, 2:] - self.log["planned"], axis=1)
            land_err = {"mean": float(err.mean()), "max": float(err.max())}
        return {"fell": self.fell, "t_fall": self.t_fall, "seconds": self.seconds,
                "steps": self.steps, "mean_speed": self.mean_speed,
                "live_share": self.live_share, "lead_share": self.lead_share,
                "tick_us": self.tick_us,
                "realtime_factor": self.realtime_factor, "landing_error_m": land_err}


def _load_model(spec: RobotSpec) -> Any:
    try:
        import mujoco  # noqa: F401
        import mujoco_menagerie
    except ImportError:
        raise RobotError("the robot needs MuJoCo: pip install 'steptiming-lut[robot]'") from None
    try:
        return mujoco_menagerie.get(spec.model["menagerie"]).model(spec.model["scene"])
    except mujoco_menagerie.MenagerieError as exc:
        where = os.environ.get("MENAGERIE_ROOT")
        hint = (f" (MENAGERIE_ROOT={where})" if where else
                "; set MENAGERIE_ROOT to a folder holding the Menagerie models")
        raise RobotError(f"cannot load the model {spec.model['menagerie']!r}: {exc}{hint}") \
            from None
    except (ValueError, OSError) as exc:
        raise RobotError(f"cannot load the model {spec.model['menagerie']!r}: {exc}") from None


def _lip(x: float, v: float, t: float, T_c: float) -> tuple[float, ...]:
    """One plane's ``(x, xdot)`` ``t`` seconds later on the LIP."""
    return shift_point((x, v), t, T_c)


class _Planner:
    """``(T_s0, T_s1, p_x, p_y, live)`` of a CoM state in the stance frame."""

    def __init__(self, controller: str, params: LipParams3D, policy: Any) -> None:
        self.kind = controller
        self.P = params
        self.policy = policy

    def __call__(self, x: float, xd: float, y: float, yd: float, t_el: float,
                 stance: str) -> tuple[float, float, float, float, bool]:
        if self.kind == "policy":
            p = self.policy.query(x, xd, t_el, y=y, ydot=yd, stance=stance)
            return p.T_s0, p.T_s1, p.p_x, p.p_y, p.source == "live"
        if self.kind == "holistic":
            h = solve_holistic_3d(x, xd, y, yd, self.P, t_el, stance)
            return h.T_s0, h.T_s1, h.p_x, h.p_y, True
        # fixed timing: both durations the nominal T_sd, the footholds the
        # exact optimum for them (what a fixed-timing DCM stepper does)
        P = self.P
        T0 = max(P.T_sd - t_el, 0.0)
        px, py = _footholds_at(x, xd, y, yd, T0, P.T_sd, stance, P)
        return T0, P.T_sd, px, py, False


def _footholds_at(x: float, xd: float, y: float, yd: float, T_s0: float, T_s1: float,
                  stance: str, params: LipParams3D) -> tuple[float, float]:
    """The exact footholds ``(p_x, p_y)`` for fixed step durations, from a
    CoM state in the stance frame (``y`` to the left for either stance)."""
    s = 1.0 if stance == "right" else -1.0
    v1x = _lip(x, xd, T_s0, params.T_c)[1]
    v1y = _lip(s * y, s * yd, T_s0, params.T_c)[1]
    px, py = footholds_3d(v1x, v1y, T_s1, params)
    return px, s * py


# The whole-body layer's gains are task-space PD gains on accelerations
# [1/s^2] (critically damped); the weights rank the tasks in the QP. They
# are the robot-independent part of the controller: a task error of 1 cm
# asks 3-4 m/s^2 of the swing foot, 1 m/s^2 of the CoM height.
_K_COM_Z = 100.0
_K_SWING = 400.0
_K_UPRIGHT = 200.0
_K_POSTURE = 100.0
_W_STANCE = 1e3     # the stance foot does not accelerate (its contact holds it)
_W_COM = 300.0      # the LIP's CoM acceleration: the plan holds only if it does
_W_SWING = 100.0
_W_PELVIS = 50.0    # the trunk gives way first: its rotation buffers a push
_W_TORSO = 25.0
_W_POSTURE_LEG = 1e-4   # the legs are set by the feet and the CoM
_W_POSTURE = 1e-3       # arms and waist: at the posture unless needed
_REG = 1e-6         # on accelerations and forces, so the QP is strictly convex
_LIFT = 0.08        # [s] the swing foot rises before it moves: a foot dragged
#                     along the floor pushes the CoM forward, off the LIP
_SINK = 0.01        # [m] the bump ends this far below the floor at T_s0, so
#                     the foot touches at the planned time, not after it
_MIN_LEFT = 0.03    # [s] the cubic never aims to arrive sooner (a late foot
#                     would be asked for an impulse)
_FRICTION = 0.8     # share of the floor's friction the QP may use


class _WholeBody:
    """One tick's task-space inverse dynamics on a floating-base MuJoCo
    model, a QP in ``x = (qdd, f)``:

    * equalities: the floating base's rows of ``M qdd + h = J_c^T f``
      (``h`` gravity and Coriolis, ``f`` the 3-D forces at the contact
      points of the feet on the floor);
    * bounds: ``f_z >= 0`` and ``|f_x|, |f_y| <= mu f_z`` per point; the
      joint torques ``tau = M_a qdd + h_a - J_c,a^T f`` within the motors'
      peak torques;
    * cost: sum of ``w ||J qdd + Jdot qd - a_des||^2`` over the tasks.

    ``solve`` returns ``tau`` [N m], which the motors apply until the next
    tick.
    """

    def __init__(self, m: Any, d: Any, spec: RobotSpec, q0: np.ndarray) -> None:
        import daqp
        import mujoco

        self.mj, self.daqp, self.m, self.d = mujoco, daqp, m, d
        nv, nu = m.nv, m.nu
        self.nv, self.nu = nv, nu
        dofs = [int(m.jnt_dofadr[m.actuator_trnid[i, 0]]) for i in range(nu)]
        if dofs != list(range(6, nv)) or m.actuator_trntype.any():
            raise InputError(f"robot file {spec.name}: the model must have a floating base and "
                             "one joint actuator per joint, in joint order")
        self.tau_max = np.array([next((v for k, v in spec.torque.items()
                                       if k in m.actuator(i).name), spec.default_torque)
                                 for i in range(nu)])
        # every actuator becomes a torque source: force = ctrl [N m]
        m.actuator_gainprm[:] = 0.0
        m.actuator_gainprm[:, 0] = 1.0
        m.actuator_biasprm[:] = 0.0
        m.actuator_ctrlrange[:, 0] = -self.tau_max
        m.actuator_ctrlrange[:, 1] = self.tau_max
        m.actuator_ctrllimited[:] = 1
        leg = ("hip", "knee", "ankle")
        self.w_posture = np.array([_W_POSTURE_LEG if any(k in m.joint(int(m.dof_jntid[i])).name
                                                         for k in leg) else _W_POSTURE
                                   for i in range(6, nv)])
        self.q0 = q0[7:].copy()
        self.pelvis = m.body(spec.bodies["pelvis"]).id
        self.torso = m.body(spec.bodies["torso"]).id
        self.site = {s: m.site(spec.bodies[f"{s}_foot"]).id for s in ("left", "right")}
        self.body = {s: m.body(spec.bodies[f"{s}_foot_body"]).id for s in ("left", "right")}
        floor = m.geom(spec.model["floor"]).id
        self.geoms = {s: [g for g in range(m.ngeom) if m.geom_bodyid[g] == self.body[s]
                          and m.geom_contype[g]] for s in self.body}
        # a foot's contact points: its collision spheres' lowest points,
        # in the foot body's frame
        self.points = {s: np.array([m.geom_pos[g] - (0.0, 0.0, m.geom_size[g][0])
                                    for g in self.geoms[s]]) for s in self.body}
        if not all(len(v) for v in self.points.values()):
            raise InputError(f"robot file {spec.name}: the foot bodies have no collision geoms")
        fr = min(m.geom_friction[floor, 0], *(m.geom_friction[g, 0]
                                               for s in self.geoms for g in self.geoms[s]))
        self.mu = _FRICTION * fr
        self.M = np.zeros((nv, nv))
        self.jp, self.jr = np.zeros((3, nv)), np.zeros((3, nv))
        self.jdp, self.jdr = np.zeros((3, nv)), np.zeros((3, nv))
        self.Jcom = np.zeros((3, nv))
        self.Jcom_prev: np.ndarray | None = None
        self._pyramids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.rows: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.wts: list[float] = []

    def begin(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Kinematics and dynamics of the measured state; the CoM and its
        velocity [m, m/s]."""
        mj, m, d = self.mj, self.m, self.d
        mj.mj_forward(m, d)
        mj.mj_subtreeVel(m, d)
        mj.mj_fullM(m, d, self.M)
        mj.mj_jacSubtreeCom(m, d, self.Jcom, self.pelvis)
        # d/dt J_com qd by a difference over the tick (MuJoCo has no
        # subtree-CoM Jacobian derivative)
        self.dJcom = (np.zeros(3) if self.Jcom_prev is None else
                      (self.Jcom - self.Jcom_prev) @ d.qvel / dt)
        self.Jcom_prev = self.Jcom.copy()
        self.rows, self.rhs, self.wts = [], [], []
        return d.subtree_com[self.pelvis].copy(), d.subtree_linvel[self.pelvis].copy()

    def _task(self, J: np.ndarray, b: np.ndarray, w: float) -> None:
        self.rows.append(J)
        self.rhs.append(b)
        self.wts.append(w)

    def _site6(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        mj, m, d = self.mj, self.m, self.d
        mj.mj_jacSite(m, d, self.jp, self.jr, self.site[side])
        mj.mj_jacDot(m, d, self.jdp, self.jdr, d.site_xpos[self.site[side]], self.body[side])
        J = np.vstack([self.jp, self.jr])
        return J, np.concatenate([self.jdp @ d.qvel, self.jdr @ d.qvel])

    @staticmethod
    def _rot_err(R_des: np.ndarray, R: np.ndarray) -> np.ndarray:
        # the rotation vector from R to R_des, world frame [rad]
        E = R_des @ R.T
        v = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        s = np.linalg.norm(v)
        c = 0.5 * (np.trace(E) - 1.0)
        return v if s < 1e-12 else v * (math.atan2(s, c) / s)

    def com(self, a: np.ndarray) -> None:
        self._task(self.Jcom, a - self.dJcom, _W_COM)

    def foot_still(self, side: str) -> None:
        J, dJ = self._site6(side)
        self._task(J, -dJ, _W_STANCE)

    def foot_to(self, side: str, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                R_des: np.ndarray) -> None:
        """The foot site to ``pos`` [m] moving at ``vel``, flat, ``R_des``."""
        J, dJ = self._site6(side)
        d, k, kr = self.d, _K_SWING, _K_UPRIGHT
        v = J @ d.qvel
        a_lin = acc + k * (pos - d.site_xpos[self.site[side]]) + 2 * math.sqrt(k) * (vel - v[:3])
        a_ang = (kr * self._rot_err(R_des, d.site_xmat[self.site[side]].reshape(3, 3))
                 - 2 * math.sqrt(kr) * v[3:])
        self._task(J, np.concatenate([a_lin, a_ang]) - dJ, _W_SWING)

    def upright(self, R_des: np.ndarray) -> None:
        """Pelvis and torso to ``R_des``, at rest."""
        mj, m, d, k = self.mj, self.m, self.d, _K_UPRIGHT
        for b, w in ((self.pelvis, _W_PELVIS), (self.torso, _W_TORSO)):
            mj.mj_jacBody(m, d, None, self.jr, b)
            a = k * self._rot_err(R_des, d.xmat[b].reshape(3, 3)) \
                - 2 * math.sqrt(k) * (self.jr @ d.qvel)
            self._task(self.jr.copy(), a, w)

    def _friction(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The rows of ``k`` contact points' friction pyramids (``f_z >= 0``,
        ``|f_x|, |f_y| <= mu f_z``) over their forces, their bounds, and the
        QP's constraint senses: the same every tick with as many points, so
        built once per ``k``."""
        if k not in self._pyramids:
            mu = self.mu
            Cf = np.zeros((5 * k, 3 * k))
            lof = np.empty(5 * k)
            hif = np.empty(5 * k)
            for j in range(k):
                r, o = 5 * j, 3 * j
                Cf[r, o + 2] = 1.0
                Cf[r + 1, [o, o + 2]] = (1.0, -mu)
                Cf[r + 2, [o, o + 2]] = (-1.0, -mu)
                Cf[r + 3, [o + 1, o + 2]] = (1.0, -mu)
                Cf[r + 4, [o + 1, o + 2]] = (-1.0, -mu)
                lof[r], hif[r] = 0.0, 1e9
                lof[r + 1:r + 5], hif[r + 1:r + 5] = -1e9, 0.0
            sense = np.zeros(6 + self.nu + 5 * k, dtype=np.int32)
            sense[:6] = 5  # the floating base's equations
            self._pyramids[k] = (Cf, lof, hif, sense)
        return self._pyramids[k]

    def solve(self, contact: tuple[str, ...]) -> np.ndarray:
        """The torques [N m] for the tasks set since :meth:`begin`, the feet
        in ``contact`` carrying the robot."""
        mj, m, d, nv, nu = self.mj, self.m, self.d, self.nv, self.nu
        Jc = []
        for s in contact:
            R = d.xmat[self.body[s]].reshape(3, 3)
            for pt in self.points[s]:
                J = np.zeros((3, nv))
                mj.mj_jac(m, d, J, None, d.xpos[self.body[s]] + R @ pt, self.body[s])
                Jc.append(J)
        Jc_ = np.vstack(Jc)
        nf = Jc_.shape[0]
        nx = nv + nf
        A = np.vstack(self.rows)
        W = np.concatenate([np.full(r.shape[0], w)
                            for r, w in zip(self.rows, self.wts, strict=True)])
        b = np.concatenate(self.rhs)
        AW = A.T * W
        H = np.zeros((nx, nx))
        H[:nv, :nv] = 2.0 * AW @ A
        f = np.zeros(nx)
        f[:nv] = -2.0 * AW @ b
        # posture: the identity rows of the actuated joints, added in place
        qd = d.qvel
        a_post = _K_POSTURE * (self.q0 - d.qpos[7:]) - 2 * math.sqrt(_K_POSTURE) * qd[6:]
        i = np.arange(6, nv)
        H[i, i] += 2.0 * self.w_posture
        f[6:nv] -= 2.0 * self.w_posture * a_post
        H[np.arange(nx), np.arange(nx)] += _REG
        h = d.qfrc_bias
        k = nf // 3
        C = np.zeros((6 + nu + 5 * k, nx))
        lo = np.empty(6 + nu + 5 * k)
        hi = np.empty(6 + nu + 5 * k)
        C[:6, :nv] = self.M[:6]
        C[:6, nv:] = -Jc_[:, :6].T
        lo[:6] = hi[:6] = -h[:6]
        C[6:6 + nu, :nv] = self.M[6:]
        C[6:6 + nu, nv:] = -Jc_[:, 6:].T
        lo[6:6 + nu] = -self.tau_max - h[6:]
        hi[6:6 + nu] = self.tau_max - h[6:]
        Cf, lof, hif, sense = self._friction(k)
        C[6 + nu:, nv:] = Cf
        lo[6 + nu:] = lof
        hi[6 + nu:] = hif
        x, _, flag, _ = self.daqp.solve(H, f, C, hi, lo, sense)
        if flag < 1:  # no feasible torques: the best unconstrained ones, clipped
            x = np.linalg.solve(H, -f)
        tau = self.M[6:] @ x[:nv] + h[6:] - Jc_[:, 6:].T @ x[nv:]
        return np.clip(tau, -self.tau_max, self.tau_max)


def _renderer(m: Any, size: tuple[int, int]) -> tuple[Any, Any]:
    """An offscreen renderer and a camera that follows the pelvis."""
    import mujoco

    try:
        renderer = mujoco.Renderer(m, int(size[0]), int(size[1]))
    except Exception as exc:  # noqa: BLE001 - GL errors come from several libraries
        gl = os.environ.get("MUJOCO_GL", "unset")
        raise RobotError(f"cannot render offscreen (MUJOCO_GL={gl}): {exc}; set MUJOCO_GL=egl "
                         "and install EGL (apt-get install libegl1 libgl1-mesa-dri)") from None
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 2.6, 135.0, -12.0
    return renderer, cam


def write_gif(frames: list[tuple[float, np.ndarray]], path: str | Path) -> Path:
    """Frames (:attr:`RobotRun.frames`) as an animated GIF at their own
    pace (Pillow); a gap between two pushes' windows is kept as one frame."""
    from PIL import Image

    if not frames:
        raise InputError("no frames to write (the walk ended before the first one)")
    ts = [f[0] for f in frames]
    ms = [max(20, int(round(1000 * min(b - a, 0.2))))
          for a, b in zip(ts, ts[1:], strict=False)] + [500]
    imgs = [Image.fromarray(f[1]) for f in frames]
    out = Path(path)
    imgs[0].save(out, save_all=True, append_images=imgs[1:], duration=ms, loop=0,
                 optimize=False)
    return out


def _yaw(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def simulate_robot(spec: RobotSpec, controller: str, *, params: LipParams3D,
                   policy: Any = None, seconds: float = 10.0, pushes: tuple[RobotPush, ...] = (),
                   seed: int = 0, video_fps: float | None = None,
                   video_size: tuple[int, int] = (240, 320)) -> RobotRun:
    """Walk the robot from standing for ``seconds`` with a planner.

    Parameters
    ----------
    spec : RobotSpec
        The robot (:func:`load_robot`).
    controller : {"policy", "holistic", "fixed-timing"}
        The table (``policy``, a 3-D :class:`lutserve.Policy` checked with
        :func:`check_table`), a live :func:`lutgen.solve_holistic_3d` every
        tick, or both step durations held at ``T_sd``.
    params : lutgen.LipParams3D
        The LIP (the table's, for the policy).
    seconds : float
        Simulated time [s], 0.8 s of it the weight shift from standing.
    pushes : tuple of RobotPush
        Forces on the pelvis.
    seed : int
        Seeds the start: joint angles within 0.01 rad of the posture.
    video_fps : float, optional
        Render frames offscreen (MuJoCo's renderer: ``MUJOCO_GL=egl`` on a
        machine without a display) from 1 s before each push to 2 s after
        it, or over the whole walk without pushes; a camera follows the
        pelvis. Rendering is left out of ``tick_us`` and
        ``realtime_factor``.
    video_size : (int, int)
        Frame height and width [px].

    Returns
    -------
    RobotRun
        A fall is reported there, never raised.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                         f"{controller!r}")
    if controller == "policy" and policy is None:
        raise InputError("the policy controller needs a table (--table T.zarr)")
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 600):
        raise InputError(f"seconds must be in (0, 600], got {seconds!r}")
    import mujoco

    m = _load_model(spec)
    planner = _Planner(controller, params, policy)
    names = {m.joint(i).name for i in range(m.njnt)}
    missing = [j for j in spec.posture if j not in names]
    if missing:
        raise InputError(f"robot file {spec.name}: no joints {missing} in the model")
    for k in ("pelvis", "torso", "left_foot_body", "right_foot_body"):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, spec.bodies[k]) < 0:
            raise InputError(f"robot file {spec.name}: no body {spec.bodies[k]!r} ([bodies].{k})")
    for k in ("left_foot", "right_foot"):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.bodies[k]) < 0:
            raise InputError(f"robot file {spec.name}: no site {spec.bodies[k]!r} ([bodies].{k})")
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, spec.model["floor"]) < 0:
        raise InputError(f"robot file {spec.name}: no geom {spec.model['floor']!r} ([model].floor)")
    d = mujoco.MjData(m)
    if m.nkey:
        mujoco.mj_resetDataKeyframe(m, d, 0)
    rng = np.random.default_rng(seed)
    for j, q in spec.posture.items():
        d.qpos[m.joint(j).qposadr[0]] = q
    d.qpos[7:] += rng.uniform(-0.01, 0.01, m.nq - 7)
    mujoco.mj_forward(m, d)
    sole = spec.sole
    site = {s: spec.bodies[f"{s}_foot"] for s in ("left", "right")}

    def foot_point(side: str) -> np.ndarray:
        st = d.site(site[side])
        return np.asarray(st.xpos + st.xmat.reshape(3, 3) @ sole)

    d.qpos[2] -= min(foot_point(s)[2] for s in ("left", "right")) - 0.0005
    mujoco.mj_forward(m, d)
    wb = _WholeBody(m, d, spec, d.qpos.copy())
    floor = m.geom(spec.model["floor"]).id
    foot_geoms = {s: set(wb.geoms[s]) for s in wb.geoms}

    def touching(side: str) -> bool:
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 == floor and c.geom2 in foot_geoms[side]) or \
                    (c.geom2 == floor and c.geom1 in foot_geoms[side]):
                return True
        return False

    def foot_yaw(side: str) -> float:
        xm = d.site(site[side]).xmat.reshape(3, 3)
        return math.atan2(xm[1, 0], xm[0, 0])

    dt = 1.0 / spec.gait["control_hz"]
    n_sub = max(1, int(round(dt / m.opt.timestep)))
    dt = n_sub * m.opt.timestep
    T_c = params.T_c
    z_c = params.z_c
    H_swing = spec.gait["swing_height"]
    pelvis_id = wb.pelvis
    z_fall = 0.6 * d.qpos[2]
    stance, swing = "right", "left"
    stance_pos = foot_point("right")
    stance_pos[2] = 0.0
    swing_pos = foot_point("left")
    swing_vel = np.zeros(3)
    com0 = d.subtree_com[pelvis_id].copy()
    # the weight shift: the CoM over the right foot, 2 cm in from its sole
    # point, on a quintic, to the table's height
    shift_to = stance_pos + np.array([0.0, 0.02, 0.0]) - com0
    shift_to[2] = 0.0
    SHIFT = 0.8
    psi = 0.0
    t = t_step = 0.0
    steps = 0
    fell, t_fall = False, None
    n_ticks = int(round(seconds / dt))
    L: dict[str, list[Any]] = {k: [] for k in ("t", "com", "com_vel", "stance", "T_s0", "T_s1",
                                               "land", "live", "led")}
    touchdowns: list[tuple[float, float, float, float]] = []
    planned: list[np.ndarray] = []
    ticks = np.empty(n_ticks)
    land = swing_pos[:2].copy()
    w2 = 1.0 / T_c**2
    kz = _K_COM_Z
    lead = spec.gait["touchdown_lead"]
    T0_prev = math.inf  # the touchdown the last tick planned, from then [s]
    # a first call compiles or loads the planner's kernels (up to a second),
    # which is not the controller's cost per tick
    planner(0.0, 0.0, 0.0, 0.0, 0.0, "right")
    frames: list[tuple[float, np.ndarray]] = []
    camera: Any = None
    renderer: Any = None
    frame_dt = 0.0
    render_s = next_frame = 0.0
    plain = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
             mujoco.mjtRndFlag.mjRND_SKYBOX)
    windows: list[tuple[float, float]] = []
    if video_fps is not None:
        if not (math.isfinite(video_fps) and 0 < video_fps <= 100):
            raise InputError(f"video_fps must be in (0, 100], got {video_fps!r}")
        renderer, camera = _renderer(m, video_size)
        frame_dt = 1.0 / video_fps
        windows = ([(p.onset - 1.0, p.onset + p.duration + 2.0) for p in pushes]
                   or [(0.0, seconds)])
    wall0 = time.perf_counter()
    for tick in range(n_ticks):
        if renderer is not None and t >= next_frame - 1e-9 and \
                any(a <= t <= b for a, b in windows):
            r0 = time.perf_counter()
            camera.lookat[:] = d.xpos[pelvis_id]
            renderer.update_scene(d, camera)
            for flag in plain:  # software GL: shadows and reflections double the cost
                renderer.scene.flags[flag] = 0
            frames.append((t, renderer.render().copy()))
            next_frame = t + frame_dt
            render_s += time.perf_counter() - r0
        tick0 = time.perf_counter()
        c, cv = wb.begin(dt)
        if t < SHIFT:  # weight over the right foot, both feet down
            s = t / SHIFT
            sh = 10 * s**3 - 15 * s**4 + 6 * s**5
            dsh = (30 * s**2 - 60 * s**3 + 30 * s**4) / SHIFT
            ddsh = (60 * s - 180 * s**2 + 120 * s**3) / SHIFT**2
            c_ref = com0 + shift_to * sh
            c_ref[2] = z_c
            a_com = shift_to * ddsh + kz * (c_ref - c) + 2 * math.sqrt(kz) * (shift_to * dsh - cv)
            wb.com(a_com)
            wb.foot_still("left")
            wb.foot_still("right")
            wb.upright(_yaw(0.0))
            contact: tuple[str, ...] = ("left", "right")
            live = led = False
            T0 = T1 = math.nan
        else:
            R = _yaw(psi)
            rel = R.T @ (c - stance_pos)
            vh = R.T @ cv
            T0, T1, px, py, live = planner(float(rel[0]), float(vh[0]), float(rel[1]),
                                           float(vh[1]), t_step, stance)
            T0 = max(T0, 0.0)
            # A swing foot in the air cannot land at once where it is asked
            # to: a plan may bring the touchdown forward to no less than the
            # lead from now (one that was due sooner keeps its time). Fixed
            # timing never brings it forward: its touchdown stays where the
            # clock puts it, to the rounding the 1e-9 allows for.
            earliest = min(T0_prev - dt, lead)
            led = T0 < earliest - 1e-9
            if led:
                T0 = earliest
                px, py = _footholds_at(float(rel[0]), float(vh[0]), float(rel[1]), float(vh[1]),
                                       T0, T1, stance, params)
            T0_prev = T0
            lh = np.array([_lip(rel[0], vh[0], T0, T_c)[0] + px,
                           _lip(rel[1], vh[1], T0, T_c)[0] + py, 0.0])
            side_sign = 1.0 if swing == "left" else -1.0
            if side_sign * lh[1] < spec.min_width:  # the feet never cross
                lh[1] = side_sign * spec.min_width
            target = stance_pos + R @ lh
            land = target[:2].copy()
            acc = np.zeros(3)
            if t_step >= _LIFT:
                rem = max(T0, _MIN_LEFT)
                h = min(dt, rem)
                for a in range(2):  # a cubic from the reference's state to the target
                    p0, v0, p1 = swing_pos[a], swing_vel[a], target[a]
                    a2 = (3 * (p1 - p0) - 2 * v0 * rem) / rem**2
                    a3 = (-2 * (p1 - p0) + v0 * rem) / rem**3
                    swing_pos[a] = p0 + v0 * h + a2 * h**2 + a3 * h**3
                    swing_vel[a] = v0 + 2 * a2 * h + 3 * a3 * h**2
                    acc[a] = 2 * a2 + 6 * a3 * h
            T = t_step + T0
            phase = t_step / T if T > 0 else 1.0
            if phase < 1.0:
                swing_pos[2] = H_swing * math.sin(math.pi * phase) - _SINK * phase**2
                swing_vel[2] = (H_swing * math.pi * math.cos(math.pi * phase)
                                - 2 * _SINK * phase) / T
            else:  # late: keep going down until it touches
                swing_pos[2] = max(swing_pos[2] - 0.3 * dt, -0.03)
                swing_vel[2] = -0.3
            # the LIP over the stance foot's sole point, at the table's height
            wb.com(np.array([w2 * (c[0] - stance_pos[0]), w2 * (c[1] - stance_pos[1]),
                             kz * (z_c - c[2]) - 2 * math.sqrt(kz) * cv[2]]))
            wb.foot_still(stance)
            wb.foot_to(swing, swing_pos - R @ sole, swing_vel, acc, R)
            wb.upright(_yaw(0.75 * psi))
            contact = (stance,)
        d.ctrl[:] = wb.solve(contact)
        ticks[tick] = time.perf_counter() - tick0
        L["t"].append(t)
        L["com"].append(c)
        L["com_vel"].append(cv)
        L["stance"].append(0 if stance == "right" else 1)
        L["T_s0"].append(T0)
        L["T_s1"].append(T1)
        L["land"].append(land.copy())
        L["live"].append(live)
        L["led"].append(led)
        force = np.zeros(3)
        for push in pushes:
            if push.onset <= t < push.onset + push.duration:
                force[:2] += (push.fx, push.fy)
        d.xfrc_applied[pelvis_id, :3] = force
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
        t += dt
        t_step += dt
        if not np.isfinite(d.qpos).all() or d.qpos[2] < z_fall:
            fell, t_fall = True, round(t, 9)
            break
        if t >= SHIFT + dt and t_step > 0.5 * params.T_min and touching(swing):
            steps += 1
            mujoco.mj_kinematics(m, d)
            new = foot_point(swing)
            new[2] = 0.0
            touchdowns.append((t, 0.0 if swing == "right" else 1.0, new[0], new[1]))
            planned.append(land.copy())
            swing_pos, swing_vel = foot_point(stance), np.zeros(3)
            stance_pos = new
            psi = foot_yaw(swing)
            stance, swing = swing, stance
            t_step = 0.0
            T0_prev = math.inf
        elif t < SHIFT + dt:
            t_step = 0.0
    wall = time.perf_counter() - wall0 - render_s
    if renderer is not None:
        renderer.close()
    n = len(L["t"])
    log = {key: np.asarray(v, dtype=float) for key, v in L.items()}
    log["touchdowns"] = np.asarray(touchdowns, dtype=float).reshape(-1, 4)
    log["planned"] = np.asarray(planned, dtype=float).reshape(-1, 2)
    tk = ticks[:n] * 1e6 if n else np.zeros(1)
    walk = log["t"] >= max(SHIFT, (log["t"][-1] if n else 0.0) - 5.0)
    speed = 0.0
    if walk.sum() > 1:
        tt, cc = log["t"][walk], log["com"][walk]
        speed = float((cc[-1, 0] - cc[0, 0]) / (tt[-1] - tt[0]))
    walking = log["t"] >= SHIFT
    live_share = float(log["live"][walking].mean()) if walking.any() else 0.0
    lead_share = float(log["led"][walking].mean()) if walking.any() else 0.0
    return RobotRun(fell=fell, t_fall=t_fall, seconds=round(t, 9), steps=steps,
                    mean_speed=speed, live_share=live_share, lead_share=lead_share,
                    tick_us={"mean": float(tk.mean()), "p99": float(np.percentile(tk, 99)),
                             "max": float(tk.max())},
                    realtime_factor=float(t / wall) if wall > 0 else math.inf, log=log,
                    frames=frames)


#: The directions of :func:`push_survival` [deg from forward, towards the
#: stance foot's side positive]: "outward" pushes the CoM away from the
#: stance foot, towards the swing side, where the next step must catch it.
PUSH_DIRECTIONS = {"forward": 0.0, "backward": 180.0, "outward": -90.0, "inward": 90.0,
                   "forward-outward": -45.0, "forward-inward": 45.0}


def push_survival(spec: RobotSpec, controller: str, *, params: LipParams3D, policy: Any = None,
                  direction: float, phase: float, seed: int = 0, after: float = 3.0,
                  duration: float = 0.1, hold: float = 3.0, max_impulse: float = 64.0,
                  tol: float = 1.0) -> tuple[float, float]:
    """The largest impulse [N s] of a ``duration``-long push on the pelvis
    that the robot walks through, by bisection.

    The push comes in the first step after ``after`` seconds of the
    unpushed walk whose stance is the left foot, at ``phase`` (0 at its
    touchdown, 1 at the next) of that walk's step; ``direction`` is in
    :data:`PUSH_DIRECTIONS`' convention. A push is survived when the robot
    has not fallen ``hold`` seconds after it ends. The walk is chaotic
    enough that survival need not be monotonic in the impulse: this is the
    bisection's answer to ``tol``, in ``[0, max_impulse]``.

    Returns
    -------
    impulse, onset : float
        [N s], and the push's start [s].
    """
    if not (isinstance(phase, (int, float)) and 0.0 <= phase < 1.0):
        raise InputError(f"phase must be in [0, 1), got {phase!r}")
    if not (isinstance(direction, (int, float)) and math.isfinite(direction)):
        raise InputError(f"direction must be a finite angle [deg], got {direction!r}")
    for name, v in (("after", after), ("duration", duration), ("hold", hold),
                    ("max_impulse", max_impulse), ("tol", tol)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive number, got {v!r}")
    base = simulate_robot(spec, controller, params=params, policy=policy, seconds=after + 3.0,
                          seed=seed)
    td = base.log["touchdowns"]
    # the touchdown that starts a left stance is the left foot's (side 1)
    k = np.nonzero((td[:, 0] >= after) & (td[:, 1] == 1.0))[0]
    if base.fell or len(k) == 0 or k[0] + 1 >= len(td):
        raise InputError(f"{controller} does not walk {after + 3.0:g} s unpushed (seed {seed})")
    t0, t1 = td[k[0], 0], td[k[0] + 1, 0]
    onset = float(t0 + phase * (t1 - t0))
    # the stance foot is the left: its side is +y
    ang = math.radians(direction)
    ux, uy = math.cos(ang), math.sin(ang)

    def survives(impulse: float) -> bool:
        F = impulse / duration
        r = simulate_robot(spec, controller, params=params, policy=policy,
                           seconds=onset + duration + hold,
                           pushes=(RobotPush(onset, duration, F * ux, F * uy),), seed=seed)
        return not r.fell

    lo, hi = 0.0, max_impulse
    if survives(hi):
        return hi, onset
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return lo, onset
