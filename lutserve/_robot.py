r"""A multibody robot in MuJoCo walking with a step-timing plan: the policy
table, a live holistic solve every tick, or fixed step times.

Every control tick (``control_hz``) the controller

1. measures the whole-body CoM and its velocity relative to the stance
   foot, in the stance foot's heading frame;
2. asks the planner for ``T_s0, T_s1, p_x, p_y`` (3-D, the stance, the
   time spent in the step);
3. moves the swing foot on a cubic that lands it at ``c(T_s0) + p`` at
   ``T_s0`` (retimed every tick), with a vertical bump;
4. asks IK (mink) for joint angles that put the stance foot where it
   landed (a constraint), the swing foot on its curve, the CoM on a LIP
   reference that follows the measured state, at the table's height, the
   pelvis and torso upright, the rest at the posture; the position servos
   get those angles;
5. switches stance when the swing foot touches the floor (contact), not on
   the clock.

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

from ._interp import shift_point

__all__ = ["CONTROLLERS", "Push", "RobotError", "RobotRun", "RobotSpec", "check_table",
           "load_robot", "parse_push", "robot_names", "simulate_robot"]

#: The planners of :func:`simulate_robot`.
CONTROLLERS = ("policy", "holistic", "fixed-timing")
_GAIT_PARAMS = ("z_c", "T_min", "T_max", "L_max", "Ly_min", "Ly_max", "w_d")


class RobotError(LutError):
    """A robot model that cannot be loaded (not in Menagerie, not found
    under ``MENAGERIE_ROOT``, not downloadable here)."""


@dataclass(frozen=True)
class RobotSpec:
    """A robot file (``lutserve/robots/NAME.toml``), checked.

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
    ik_joints : tuple of str
        The joints IK moves.
    posture : dict of str to float
        Start posture [rad], over the model's first keyframe.
    kp, kp_joints, stance_ankle_kp : float, tuple of str, float
        Servo stiffness [N m/rad] for the actuators whose names contain one
        of ``kp_joints``, and for the stance foot's ankle.
    gait : dict of str to float
        ``z_c, T_min, T_max, L_max, Ly_min, Ly_max, w_d`` (the LIP a table
        must be built for), ``swing_height`` [m], ``control_hz`` [Hz].
    """

    name: str
    model: dict[str, str]
    bodies: dict[str, str]
    sole: np.ndarray
    min_width: float
    ik_joints: tuple[str, ...]
    posture: dict[str, float]
    kp: float
    kp_joints: tuple[str, ...]
    stance_ankle_kp: float
    gait: dict[str, float] = field(default_factory=dict)


def robot_names() -> list[str]:
    """The robot files shipped with the package."""
    return sorted(p.name[:-5] for p in resources.files("lutserve").joinpath("robots").iterdir()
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
        text = resources.files("lutserve").joinpath("robots", f"{robot}.toml").read_text()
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
    ik = _need(raw, "ik", where, dict)
    servo = _need(raw, "servo", where, dict)
    gait = _need(raw, "gait", where, dict)
    m = {k: _need(model, k, f"{where} [model]", str) for k in ("menagerie", "scene", "floor")}
    b = {k: _need(bodies, k, f"{where} [bodies]", str)
         for k in ("pelvis", "torso", "left_foot", "right_foot", "left_foot_body",
                   "right_foot_body")}
    sole = _need(feet, "sole", f"{where} [feet]", list)
    if len(sole) != 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 for v in sole):
        raise InputError(f"{where} [feet].sole must be 3 numbers [m], got {sole!r}")
    joints = _need(ik, "joints", f"{where} [ik]", list)
    if not joints or not all(isinstance(j, str) for j in joints):
        raise InputError(f"{where} [ik].joints must be a list of joint names")
    posture = _need(ik, "posture", f"{where} [ik]", dict)
    for k, v in posture.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(f"{where} [ik].posture.{k} must be an angle [rad], got {v!r}")
    kp_joints = _need(servo, "joints", f"{where} [servo]", list)
    g = {k: _positive(gait, k, f"{where} [gait]")
         for k in (*_GAIT_PARAMS, "swing_height", "control_hz")}
    g["Ly_min"] = float(_need(gait, "Ly_min", f"{where} [gait]", (int, float)))
    if not g["T_min"] < g["T_max"]:
        raise InputError(f"{where} [gait]: T_min must be < T_max")
    return RobotSpec(name=name, model=m, bodies=b, sole=np.array(sole, dtype=float),
                     min_width=_positive(feet, "min_width", f"{where} [feet]"),
                     ik_joints=tuple(joints), posture={k: float(v) for k, v in posture.items()},
                     kp=_positive(servo, "kp", f"{where} [servo]"),
                     kp_joints=tuple(str(j) for j in kp_joints),
                     stance_ankle_kp=_positive(servo, "stance_ankle_kp", f"{where} [servo]"),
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
class Push:
    """A force on the pelvis: from ``onset`` for ``duration`` [s], ``fx``
    forward and ``fy`` to the left [N], in the world frame."""

    onset: float
    duration: float
    fx: float
    fy: float


def parse_push(text: str) -> Push:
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
    return Push(*vals)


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
    tick_us : dict
        The controller's own cost per tick (plan + swing + IK) [us]:
        ``mean``, ``p99``, ``max``.
    realtime_factor : float
        Simulated over wall-clock time.
    log : dict of str to ndarray
        Per tick: ``t``, ``com`` (n, 3), ``com_vel`` (n, 3), ``stance`` (0
        right, 1 left), ``T_s0``, ``T_s1``, ``land`` (n, 2, the planned
        landing point, world), ``live``; per touchdown: ``touchdowns`` (m, 4:
        t, side, x, y of the landed foot) and ``planned`` (m, 2, the plan
        just before).
    """

    fell: bool
    t_fall: float | None
    seconds: float
    steps: int
    mean_speed: float
    live_share: float
    tick_us: dict[str, float]
    realtime_factor: float
    log: dict[str, np.ndarray]

    def summary(self) -> dict[str, Any]:
        """The JSON fields of ``lutserve robot --json``."""
        land_err = None
        if len(self.log["touchdowns"]):
            err = np.linalg.norm(self.log["touchdowns"][:, 2:] - self.log["planned"], axis=1)
            land_err = {"mean": float(err.mean()), "max": float(err.max())}
        return {"fell": self.fell, "t_fall": self.t_fall, "seconds": self.seconds,
                "steps": self.steps, "mean_speed": self.mean_speed,
                "live_share": self.live_share, "tick_us": self.tick_us,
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
        s = 1.0 if stance == "right" else -1.0
        v1x = _lip(x, xd, T0, P.T_c)[1]
        v1y = _lip(s * y, s * yd, T0, P.T_c)[1]
        px, py = footholds_3d(v1x, v1y, P.T_sd, P)
        return T0, P.T_sd, px, s * py, False


def simulate_robot(spec: RobotSpec, controller: str, *, params: LipParams3D,
                   policy: Any = None, seconds: float = 10.0, pushes: tuple[Push, ...] = (),
                   seed: int = 0) -> RobotRun:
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
    pushes : tuple of Push
        Forces on the pelvis.
    seed : int
        Seeds the start: joint angles within 0.01 rad of the posture.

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
    import mink
    import mujoco

    m = _load_model(spec)
    planner = _Planner(controller, params, policy)
    names = {m.joint(i).name for i in range(m.njnt)}
    missing = [j for j in (*spec.ik_joints, *spec.posture) if j not in names]
    if missing:
        raise InputError(f"robot file {spec.name}: no joints {missing} in the model")
    for k in ("pelvis", "torso", "left_foot_body", "right_foot_body"):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, spec.bodies[k]) < 0:
            raise InputError(f"robot file {spec.name}: no body {spec.bodies[k]!r} ([bodies].{k})")
    for k in ("left_foot", "right_foot"):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.bodies[k]) < 0:
            raise InputError(f"robot file {spec.name}: no site {spec.bodies[k]!r} ([bodies].{k})")
    # stiffer servos (RobotSpec.kp): the damping ratio is kept, so kv scales
    # with the square root of kp
    for i in range(m.nu):
        if any(k in m.actuator(i).name for k in spec.kp_joints):
            r = spec.kp / m.actuator_gainprm[i, 0]
            m.actuator_gainprm[i, 0] *= r
            m.actuator_biasprm[i, 1] *= r
            m.actuator_biasprm[i, 2] *= math.sqrt(r)
    ankles = {s: [i for i in range(m.nu) if m.actuator(i).name.startswith(f"{s}_ankle")]
              for s in ("left", "right")}
    stiff = {i: m.actuator_gainprm[i, 0] for s in ankles for i in ankles[s]}
    soft_r = {i: spec.stance_ankle_kp / stiff[i] for i in stiff}
    base = {i: (m.actuator_biasprm[i, 1], m.actuator_biasprm[i, 2]) for i in stiff}

    def set_ankles(stance_side: str | None) -> None:
        for s, ids in ankles.items():
            for i in ids:
                r = soft_r[i] if s == stance_side else 1.0
                m.actuator_gainprm[i, 0] = stiff[i] * r
                m.actuator_biasprm[i, 1] = base[i][0] * r
                m.actuator_biasprm[i, 2] = base[i][1] * math.sqrt(r)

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
    q0 = d.qpos.copy()
    cfg = mink.Configuration(m, q0)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, spec.model["floor"])
    foot_geoms = {s: {g for g in range(m.ngeom)
                      if m.geom_bodyid[g] == m.body(spec.bodies[f"{s}_foot_body"]).id}
                  for s in ("left", "right")}
    ik_dofs = {int(m.joint(j).dofadr[0]) for j in spec.ik_joints}
    frozen = [i for i in range(6, m.nv) if i not in ik_dofs]
    com_task = mink.ComTask(cost=np.array([20.0, 20.0, 5.0]))
    pelvis_task = mink.FrameTask(spec.bodies["pelvis"], "body", position_cost=0.0,
                                 orientation_cost=5.0)
    torso_task = mink.FrameTask(spec.bodies["torso"], "body", position_cost=0.0,
                                orientation_cost=2.0)
    foot_task = {s: mink.FrameTask(site[s], "site", position_cost=50.0, orientation_cost=10.0)
                 for s in ("left", "right")}
    posture = mink.PostureTask(m, cost=0.05)
    posture.set_target(q0)
    constraints = [mink.DofFreezingTask(m, frozen)] if frozen else []
    limits = [mink.ConfigurationLimit(m)]

    rotations: dict[float, tuple[Any, np.ndarray]] = {}

    def yaw_rot(psi: float) -> Any:
        # psi changes only at a touchdown; mink builds an SO3 in ~40 us
        if psi not in rotations:
            if len(rotations) > 8:
                rotations.clear()
            R = mink.SO3.from_rpy_radians(0.0, 0.0, psi)
            rotations[psi] = (R, R.as_matrix())
        return rotations[psi][0]

    def site_target(pos: np.ndarray, psi: float) -> Any:
        R = yaw_rot(psi)
        return mink.SE3.from_rotation_and_translation(R, pos - rotations[psi][1] @ sole)

    def upright(psi: float) -> Any:
        return mink.SE3.from_rotation_and_translation(yaw_rot(psi), np.zeros(3))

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
    pelvis_id = m.body(spec.bodies["pelvis"]).id
    z_fall = 0.6 * d.qpos[2]
    stance, swing = "right", "left"
    stance_pos = foot_point("right")
    stance_pos[2] = 0.0
    swing_start = foot_point("left")
    swing_start[2] = 0.0
    swing_pos, swing_vel = swing_start.copy(), np.zeros(3)
    mujoco.mj_subtreeVel(m, d)
    com0 = d.subtree_com[1].copy()
    shift_to = stance_pos + np.array([0.0, 0.04, 0.0])
    SHIFT = 0.8
    psi = 0.0
    cref = vref = None
    t = t_step = 0.0
    steps = 0
    fell, t_fall = False, None
    n_ticks = int(round(seconds / dt))
    L: dict[str, list[Any]] = {k: [] for k in ("t", "com", "com_vel", "stance", "T_s0", "T_s1",
                                               "land", "live")}
    touchdowns: list[tuple[float, float, float, float]] = []
    planned: list[np.ndarray] = []
    ticks = np.empty(n_ticks)
    land = swing_start[:2].copy()
    wall0 = time.perf_counter()
    for tick in range(n_ticks):
        mujoco.mj_subtreeVel(m, d)
        c = d.subtree_com[1].copy()
        cv = d.subtree_linvel[1].copy()
        tick0 = time.perf_counter()
        cfg.update(d.qpos)
        if t < SHIFT:  # weight over the right foot, both feet down
            s = t / SHIFT
            com_des = com0 + (shift_to - com0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
            com_des[2] = com0[2] + (z_c - com0[2]) * min(t / 0.4, 1.0)
            for side, pos in ((stance, stance_pos), (swing, swing_start)):
                foot_task[side].set_target(site_target(pos, 0.0))
            tasks = [com_task, pelvis_task, torso_task, posture]
            cons = [*constraints, foot_task["left"], foot_task["right"]]
            pelvis_task.set_target(upright(0.0))
            torso_task.set_target(upright(0.0))
            if t + dt >= SHIFT:
                set_ankles(stance)
            live = False
            T0 = T1 = math.nan
        else:
            ch, sh = math.cos(psi), math.sin(psi)
            R = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
            rel = R.T @ (c - stance_pos)
            vh = R.T @ cv
            T0, T1, px, py, live = planner(float(rel[0]), float(vh[0]), float(rel[1]),
                                           float(vh[1]), t_step, stance)
            T0 = max(T0, 0.0)
            lh = np.array([_lip(rel[0], vh[0], T0, T_c)[0] + px,
                           _lip(rel[1], vh[1], T0, T_c)[0] + py, 0.0])
            side_sign = 1.0 if swing == "left" else -1.0
            if side_sign * lh[1] < spec.min_width:  # the feet never cross
                lh[1] = side_sign * spec.min_width
            target = stance_pos + R @ lh
            land = target[:2].copy()
            rem = max(T0, dt)
            for a in range(2):  # a cubic from the swing foot's state to the target at T0
                p0, v0, p1 = swing_pos[a], swing_vel[a], target[a]
                a2 = (3 * (p1 - p0) - 2 * v0 * rem) / rem**2
                a3 = (-2 * (p1 - p0) + v0 * rem) / rem**3
                h = min(dt, rem)
                swing_pos[a] = p0 + v0 * h + a2 * h**2 + a3 * h**3
                swing_vel[a] = v0 + 2 * a2 * h + 3 * a3 * h**2
            phase = t_step / (t_step + T0) if t_step + T0 > 0 else 1.0
            swing_pos[2] = (spec.gait["swing_height"] * math.sin(math.pi * phase) if phase < 1.0
                            else max(swing_pos[2] - 0.3 * dt, -0.01))
            # the CoM reference: the LIP from the state measured at the
            # touchdown, over the stance foot. Pulled towards the measured
            # state every tick instead, it follows the robot rather than the
            # robot it, and the CoM drifts quasi-statically over the foot
            if cref is None or vref is None:
                cref, vref = c[:2].copy(), cv[:2].copy()
            r0 = cref - stance_pos[:2]
            nx, ny = _lip(r0[0], vref[0], dt, T_c), _lip(r0[1], vref[1], dt, T_c)
            cref = stance_pos[:2] + np.array([nx[0], ny[0]])
            vref = np.array([nx[1], ny[1]])
            com_des = np.array([cref[0], cref[1], z_c])
            foot_task[stance].set_target(site_target(stance_pos, psi))
            foot_task[swing].set_target(site_target(swing_pos, 0.5 * psi))
            pelvis_task.set_target(upright(0.75 * psi))
            torso_task.set_target(upright(0.75 * psi))
            tasks = [com_task, pelvis_task, torso_task, foot_task[swing], posture]
            cons = [*constraints, foot_task[stance]]
        com_task.set_target(com_des)
        try:
            for _ in range(2):
                vel = mink.solve_ik(cfg, tasks, dt, "daqp", damping=1e-3, limits=limits,
                                    constraints=cons)
                cfg.integrate_inplace(vel, dt)
        except mink.exceptions.MinkError:  # no joint angles reach the targets: it falls
            fell, t_fall = True, t
            break
        d.ctrl[:] = cfg.q[7:]
        ticks[tick] = time.perf_counter() - tick0
        L["t"].append(t)
        L["com"].append(c)
        L["com_vel"].append(cv)
        L["stance"].append(0 if stance == "right" else 1)
        L["T_s0"].append(T0)
        L["T_s1"].append(T1)
        L["land"].append(land.copy())
        L["live"].append(live)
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
            new = foot_point(swing)
            new[2] = 0.0
            touchdowns.append((t, 0.0 if swing == "right" else 1.0, new[0], new[1]))
            planned.append(land.copy())
            swing_start = stance_pos.copy()
            swing_pos, swing_vel = swing_start.copy(), np.zeros(3)
            stance_pos = new
            psi = foot_yaw(swing)
            stance, swing = swing, stance
            set_ankles(stance)
            t_step = 0.0
            cref = vref = None  # the next step's reference starts at the measured state
        elif t < SHIFT + dt:
            t_step = 0.0
    wall = time.perf_counter() - wall0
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
    return RobotRun(fell=fell, t_fall=t_fall, seconds=round(t, 9), steps=steps,
                    mean_speed=speed, live_share=live_share,
                    tick_us={"mean": float(tk.mean()), "p99": float(np.percentile(tk, 99)),
                             "max": float(tk.max())},
                    realtime_factor=float(t / wall) if wall > 0 else math.inf, log=log)
