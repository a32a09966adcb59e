r"""The control loop: a multibody robot in MuJoCo walking with a
step-timing plan (the policy table, a live holistic solve every tick, or
fixed step times), and push survival by bisection.

Every control tick (``control_hz``) the loop measures the whole-body CoM
(:class:`~._wholebody.WholeBody`), lets the gait (:class:`~._gait.Gait`)
plan and set the tasks, solves the QP for the torques, applies the pushes,
steps the physics, and lets the gait switch the stance on contact.

The LIP is imposed, not tracked: the CoM is let fall over the sole point
exactly as the table's model assumes, and the only feedback on the
horizontal state is the planner's (the steps). That keeps the plan valid
for the robot; a kinematic layer (IK to position servos) that tracked a
LIP reference walked for a median 7 s only (docs/robot.md).

Pure analysis over :class:`lutserve.Policy`: it reads the robot file and the
Menagerie model and writes nothing (the command writes the JSON).
"""

from __future__ import annotations

import csv
import functools
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import InputError, LipParams3D

from ._command import RobotCommand, Steering
from ._floor import Floor
from ._gait import CONTROLLERS, Gait, Planner, sole_point
from ._model import floored_model, model_of, read_model
from ._parse import option_floats
from ._push import PushEstimate, check_prior, floor_force
from ._spec import RobotSpec
from ._video import renderer as _renderer
from ._wholebody import WholeBody

__all__ = ["PUSH_DIRECTIONS", "RobotPush", "RobotRun", "parse_push", "push_survival",
           "simulate_robot"]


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
    vals = option_floats(text, "--push", "ONSET,DURATION,FX,FY", "s, s, N, N")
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
        replaced the plan), ``yaw`` (the pelvis heading [rad]), ``cmd`` (n,
        3: the command ``v_x, v_y, w_z`` in force, NaN without commands),
        ``trim`` (n, 2: the speed trim added to it, :class:`~._command.Steering`),
        ``slip`` (the stance foot's sole point from where it landed [m],
        horizontally; 0 before the weight shift ends), ``push`` (n, 3: the
        push the plan was told of, ``a_x, a_y`` [m/s^2] world and how long
        it lasts yet [s]; NaN when none), ``tick_us`` (the controller's
        time on the tick [us], as in ``tick_us``); per touchdown:
        ``touchdowns`` (m, 4: t, side, x, y of the landed foot) and
        ``planned`` (m, 2, the plan just before).
    frames : list of (float, ndarray)
        With ``video_fps``: ``(t, RGB image)`` a few seconds around each
        push (the whole walk without pushes).
    final_qpos : ndarray
        The model's generalized positions when the walk ended.
    controller : str
        The planner that walked: ``policy``, ``holistic`` or ``fixed-timing``.
    commands : tuple of RobotCommand
        The commands it was given (none: the table's own speed, straight).
    turn_limit : float
        The largest heading change of one step [rad] it was held to.
    speed_limit : tuple of float
        The largest ``|v_x|``, ``|v_y|`` [m/s] its commands were clamped to
        (:func:`~._command.gait_speed_limit`); NaN without commands.
    accel : float or None
        The commands' smoothing [m/s^2] (:class:`~._command.Steering`).
    cone : bool
        Whether the plan had the friction cone (``simulate_robot(cone=)``
        on a laid floor; fixed timing never has it).
    push_model : float or None
        The prior duration of a push [s] the plan was told of
        (``simulate_robot(push_model=)``); None: the paper's plan.
    pushed_share : float
        Share of the walking ticks on which a push was seen (with
        ``push_model``; 0 without).
    pushed_tick_us : dict or None
        ``tick_us`` over those ticks only [us] (``mean``, ``p99``, ``max``):
        the controller's cost while the plan is told of a push, which is
        where the policy solves live; None when no tick was.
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
    final_qpos: np.ndarray | None = None
    controller: str = ""
    commands: tuple[RobotCommand, ...] = ()
    turn_limit: float = math.nan
    speed_limit: tuple[float, float] = (math.nan, math.nan)
    accel: float | None = None
    cone: bool = False
    push_model: float | None = None
    pushed_share: float = 0.0
    pushed_tick_us: dict[str, float] | None = None

    #: The columns of :meth:`trace`, in order.
    TRACE_COLUMNS = ("t", "com_x", "com_y", "com_z", "vx", "vy", "yaw", "stance", "T_s0",
                     "T_s1", "source", "cmd_vx", "cmd_vy", "cmd_wz")

    def trace(self) -> dict[str, np.ndarray]:
        """One row per control tick, by column (:data:`TRACE_COLUMNS`): the
        time [s], the CoM and its horizontal velocity [m, m/s] (world
        frame), the pelvis heading ``yaw`` [rad], the stance foot
        (``right``, ``left``), the plan's ``T_s0`` and ``T_s1`` [s] and
        where it came from (``table``, ``live``: the policy's or the
        holistic planner's live solve; ``fixed``: fixed timing), and the
        command in force (``cmd_vx``, ``cmd_vy`` [m/s] in the heading frame,
        ``cmd_wz`` [rad/s]; NaN for a walk without commands). During the
        weight shift from standing there is no plan: ``T_s0`` and ``T_s1``
        are NaN, ``source`` is ``none``."""
        L = self.log
        if self.controller == "fixed-timing":
            source = np.full(len(L["t"]), "fixed")
        else:
            source = np.where(L["live"] > 0, "live", "table")
        source = np.where(np.isnan(L["T_s0"]), "none", source)
        return {"t": L["t"], "com_x": L["com"][:, 0], "com_y": L["com"][:, 1],
                "com_z": L["com"][:, 2], "vx": L["com_vel"][:, 0], "vy": L["com_vel"][:, 1],
                "yaw": L["yaw"], "stance": np.where(L["stance"] > 0, "left", "right"),
                "T_s0": L["T_s0"], "T_s1": L["T_s1"], "source": source,
                "cmd_vx": L["cmd"][:, 0], "cmd_vy": L["cmd"][:, 1], "cmd_wz": L["cmd"][:, 2]}

    def write_trace(self, path: str | Path) -> Path:
        """:meth:`trace` as CSV with a header row (floats to the bit:
        ``repr``), written whole or not at all."""
        cols = self.trace()
        path = Path(path)
        tmp = path.with_name(path.name + ".partial")
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.TRACE_COLUMNS)
            w.writerows(zip(*(c.tolist() for c in cols.values()), strict=True))
        os.replace(tmp, path)
        return path

    def summary(self) -> dict[str, Any]:
        """The JSON fields of ``lutserve robot --json``."""
        land_err = None
        if len(self.log["touchdowns"]):
            err = np.linalg.norm(self.log["touchdowns"][:, 2:] - self.log["planned"], axis=1)
            land_err = {"mean": float(err.mean()), "max": float(err.max())}
        out: dict[str, Any] = {
            "fell": self.fell, "t_fall": self.t_fall, "seconds": self.seconds,
            "steps": self.steps, "mean_speed": self.mean_speed,
            "live_share": self.live_share, "lead_share": self.lead_share,
            "tick_us": self.tick_us, "realtime_factor": self.realtime_factor,
            "landing_error_m": land_err, "friction_cone": self.cone}
        out["slip_m"] = self.slip()
        if self.push_model is not None:
            out["push_model"] = {"duration": self.push_model, "pushed_share": self.pushed_share,
                                 "tick_us": self.pushed_tick_us}
        if self.commands:
            out["turn_limit"] = self.turn_limit
            out["speed_limit"] = list(self.speed_limit)
            out["accel"] = self.accel
            out["tracking"] = self.tracking()
        return out

    def slip(self) -> dict[str, float] | None:
        """How far each stance foot's sole point travelled from where it
        landed [m], horizontally, the most over its stance: the ``max`` and
        the ``mean`` over the stances since the weight shift (None before
        the first step). A foot that rolls onto its toe moves its sole point
        a few mm without sliding: compare with a walk on a dry floor."""
        st, sl = self.log["stance"], self.log["slip"]
        walking = np.flatnonzero(sl > 0.0)
        if not len(walking):
            return None
        st, sl = st[walking[0]:], sl[walking[0]:]
        cuts = np.flatnonzero(np.diff(st)) + 1
        most = [float(seg.max()) for seg in np.split(sl, cuts) if len(seg)]
        return {"max": max(most), "mean": float(np.mean(most))}

    def heading_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Per tick, the pelvis heading unwrapped [rad] and the CoM's
        horizontal velocity turned into it, shape (n, 2) [m/s]."""
        yw = np.unwrap(self.log["yaw"])
        c, s = np.cos(yw), np.sin(yw)
        v = self.log["com_vel"]
        return yw, np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=1)

    def two_steps(self) -> int:
        """Ticks in two steps (the median step): a mean over them takes out
        the lateral sway."""
        t, td = self.log["t"], self.log["touchdowns"][:, 0]
        cycle = 2.0 * float(np.median(np.diff(td))) if len(td) > 2 else 0.8
        return max(1, int(round(cycle / (t[1] - t[0])))) if len(t) > 1 else 1

    def tracking(self, settle: float = 1.5, window: float = 3.0) -> list[dict[str, Any]]:
        """How each command was followed: over ``window`` seconds from
        ``settle`` after it (shorter if the next command or the walk's end
        comes first; None where less than a step is left), the mean
        velocity in the heading frame (each tick's world velocity turned by
        the pelvis heading) and the mean yaw rate, beside the command; and
        for a stop (all zero), ``stop_s``: how long after it the mean speed
        over the last two steps first fell below 0.05 m/s."""
        L = self.log
        t = L["t"]
        yw, vh = self.heading_frame()
        ends = [cm.t for cm in self.commands[1:]] + [t[-1] if len(t) else 0.0]
        out: list[dict[str, Any]] = []
        k = self.two_steps()
        for cm, end in zip(self.commands, ends, strict=True):
            row: dict[str, Any] = {"t": cm.t, "command": [cm.vx, cm.vy, cm.wz]}
            a, b = cm.t + settle, min(cm.t + settle + window, end)
            sel = (t >= a) & (t < b)
            if b - a >= 0.5 and sel.sum() > 1:
                row["window"] = [a, float(t[sel][-1])]
                row["v"] = [float(vh[sel, 0].mean()), float(vh[sel, 1].mean())]
                row["wz"] = float((yw[sel][-1] - yw[sel][0]) / (t[sel][-1] - t[sel][0]))
                row["trim"] = [float(v) for v in L["trim"][sel][-1]]
            else:
                row["window"] = row["v"] = row["wz"] = row["trim"] = None
            if cm.vx == cm.vy == cm.wz == 0.0:
                row["stop_s"] = None
                for i in np.flatnonzero((t >= cm.t) & (t < end) & (np.arange(len(t)) >= k - 1)):
                    m = vh[i + 1 - k:i + 1].mean(axis=0)
                    if math.hypot(m[0], m[1]) < 0.05:
                        row["stop_s"] = float(t[i] - cm.t)
                        break
            out.append(row)
        return out


def simulate_robot(spec: RobotSpec, controller: str, *, params: LipParams3D,
                   policy: Any = None, seconds: float = 10.0, pushes: tuple[RobotPush, ...] = (),
                   seed: int = 0, video_fps: float | None = None,
                   video_size: tuple[int, int] = (240, 320),
                   commands: tuple[RobotCommand, ...] = (),
                   accel: float | None = None, floor: Floor | None = None,
                   cone: bool = True, push_model: float | None = None) -> RobotRun:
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
    commands : tuple of RobotCommand
        Steering (:func:`parse_command`): the robot steps in place until
        the first, then walks each from its time on, in its heading frame;
        every planner answers the same commands. The policy's table must
        cover each (its ``v_d`` and ``v_y`` axes, or its one value). None:
        the table's own ``v_d``, straight ahead. A speed past the LIP
        gait's limit (:func:`gait_speed_limit`) is clamped to it.
    accel : float, optional
        With commands: the largest change of the commanded speeds per
        second [m/s^2], taken step by step (:class:`Steering`); None: each
        command at once.
    floor : Floor, optional
        The floor's friction and strips of their own (:class:`Floor`); the
        QP is given the friction under the feet in contact each tick. None:
        the scene's floor.
    cone : bool
        On a floor given by ``floor``, the policy's and the holistic plan's
        friction cone: the CoM kept within ``mu z_c`` of the stance foot,
        ``mu`` the share of the floor's friction that the QP may use
        (:data:`~._gait.PLAN_FRICTION`). False: the paper's plan, which
        knows no friction (fixed timing never does). On the scene's own
        floor the plan is the paper's either way, its walks those before
        the cone: a push that throws the CoM past the cone (0.52 m from
        the foot on the G1's floor) would change them, and push survival
        with the cone on a dry floor is not measured yet.
    push_model : float or None
        Tell the policy's and the holistic plan of a push while it acts
        (:class:`~._push.PushEstimate`: the force from the CoM's measured
        acceleration against the one asked for, lasting ``push_model`` [s]
        from when it is first seen), so that they plan from its end
        (:class:`lutgen.Push`). None: the paper's plan; fixed timing, the
        baseline, is never told.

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
    if video_fps is not None and not (math.isfinite(video_fps) and 0 < video_fps <= 100):
        raise InputError(f"video_fps must be in (0, 100], got {video_fps!r}")
    import mujoco

    steer = None
    if accel is not None and not commands:
        raise InputError("accel smooths the commands: give commands too (--command T,VX,VY,WZ)")
    if commands:
        if not all(isinstance(c, RobotCommand) for c in commands):
            raise InputError("commands must be RobotCommand (lutserve.sim.robot.parse_command)")
        steer = Steering(commands, params, math.pi / 2, accel)  # the model's limit below
        if controller == "policy":
            steer.check_range(command_range(policy))
    if floor is not None and not isinstance(floor, Floor):
        raise InputError("floor must be a Floor (lutserve.sim.robot.Floor)")
    if not isinstance(cone, bool):
        raise InputError(f"cone must be True or False, got {cone!r}")
    if push_model is not None:
        check_prior(push_model)
        if push_model > params.T_min:
            raise InputError(f"the push model's duration must be <= T_min = {params.T_min} s "
                             f"(lutgen.Push: a push ends within the next step), got "
                             f"{push_model}")
    base_mu = math.nan
    if floor is None or floor.is_scene:
        m = model_of(spec)
    else:
        m, base_mu = floored_model(spec, floor)
    rm = read_model(m, spec)
    planner = Planner(controller, params, policy)
    if steer is not None:
        steer.turn_limit = rm.turn_limit
    d = mujoco.MjData(m)
    if "keyframe" in spec.model:
        mujoco.mj_resetDataKeyframe(m, d, m.key(spec.model["keyframe"]).id)
    rng = np.random.default_rng(seed)
    for j, q in spec.posture.items():
        d.qpos[m.joint(j).qposadr[0]] = q
    d.qpos[7:] += rng.uniform(-0.01, 0.01, m.nq - 7)
    mujoco.mj_forward(m, d)
    wb = WholeBody(rm, d, d.qpos.copy())
    if not math.isnan(base_mu):  # the floor's own friction governs its contacts
        wb.set_floor_friction(base_mu)
    # on the floor, the lower foot 0.5 mm above it
    d.qpos[2] -= min(sole_point(wb, spec.sole, s)[2] for s in ("left", "right")) - 0.0005
    mujoco.mj_forward(m, d)
    foot_geoms = {s: set(rm.geoms[s]) for s in rm.geoms}

    def touching(side: str) -> bool:
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom2 in foot_geoms[side] and rm.is_floor(c.geom1)) or \
                    (c.geom1 in foot_geoms[side] and rm.is_floor(c.geom2)):
                return True
        return False

    dt = 1.0 / spec.gait["control_hz"]
    n_sub = max(1, int(round(dt / m.opt.timestep)))
    dt = n_sub * m.opt.timestep
    # the friction under a world x: the laid floor's or a strip's (base_mu
    # is NaN on the scene's floor, which keeps the paper's plan)
    with_cone = cone and floor is not None and not math.isnan(base_mu)
    friction = (functools.partial(floor.mu_at, base=base_mu)
                if with_cone and floor is not None else None)
    est = (PushEstimate(dt, push_model, float(m.body_subtreemass[m.jnt_bodyid[0]]))
           if push_model is not None and controller != "fixed-timing" else None)
    gait = Gait(spec, params, wb, planner, dt, steer, friction, est)
    pelvis_id = wb.pelvis
    z_fall = 0.6 * d.qpos[2]
    t = 0.0
    fell, t_fall = False, None
    n_ticks = int(round(seconds / dt))
    L: dict[str, list[Any]] = {k: [] for k in ("t", "com", "com_vel", "stance", "T_s0", "T_s1",
                                               "land", "live", "led", "yaw", "cmd",
                                               "trim", "slip", "push")}
    ticks = np.empty(n_ticks)
    # a first call compiles or loads the planner's kernels (up to a second),
    # which is not the controller's cost per tick
    planner(0.0, 0.0, 0.0, 0.0, 0.0, "right")
    if friction is not None:  # and the cone's, through a plan it binds
        planner(0.0, 0.0, 0.0, 0.0, 0.0, "right", None, 1e-3)
    frames: list[tuple[float, np.ndarray]] = []
    camera: Any = None
    renderer: Any = None
    frame_dt = 0.0
    render_s = next_frame = 0.0
    plain = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
             mujoco.mjtRndFlag.mjRND_SKYBOX)
    windows: list[tuple[float, float]] = []
    if video_fps is not None:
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
        stance = gait.stance
        contact, T0, T1, live, led = gait.tasks(t, c, cv)
        if floor is not None and floor.patches:
            wb.set_floor_friction(min((floor.mu_at(float(gait.foot_point(s)[0]), base_mu)
                                       for s in contact), default=base_mu))
        d.ctrl[:] = wb.solve(contact)
        ticks[tick] = time.perf_counter() - tick0
        L["t"].append(t)
        L["com"].append(c)
        L["com_vel"].append(cv)
        L["stance"].append(0 if stance == "right" else 1)
        L["T_s0"].append(T0)
        L["T_s1"].append(T1)
        L["land"].append(gait.land.copy())
        L["live"].append(live)
        L["led"].append(led)
        L["push"].append(_NO_PUSH if est is None or est.onset is None else
                         (*est.a, est.remaining(t)))
        # how far the stance foot is from where it landed
        L["slip"].append(float(np.hypot(*(gait.foot_point(stance)[:2] - gait.stance_pos[:2])))
                         if t >= gait.SHIFT else 0.0)
        R = d.xmat[pelvis_id]  # row-major 3 x 3, current after wb.begin's forward pass
        L["yaw"].append(math.atan2(R[3], R[0]))
        if steer is None:
            L["cmd"].append(_NO_COMMAND)
            L["trim"].append(_NO_COMMAND[:2])
        else:
            cm = steer.at(t)
            L["cmd"].append((cm.vx, cm.vy, cm.wz))
            L["trim"].append(tuple(steer.trim))
        force = np.zeros(3)
        for push in pushes:
            if push.onset <= t < push.onset + push.duration:
                force[:2] += (push.fx, push.fy)
        d.xfrc_applied[pelvis_id, :3] = force
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
            if est is not None:  # the feet's force sensors
                est.felt(floor_force(m, d, rm.is_floor))
        t += dt
        if not np.isfinite(d.qpos).all() or d.qpos[2] < z_fall:
            fell, t_fall = True, round(t, 9)
            break
        gait.touchdown(t, touching)
    wall = time.perf_counter() - wall0 - render_s
    if renderer is not None:
        renderer.close()
    n = len(L["t"])
    log = {key: np.asarray(v, dtype=float) for key, v in L.items()}
    log["cmd"] = log["cmd"].reshape(-1, 3)
    log["trim"] = log["trim"].reshape(-1, 2)
    log["touchdowns"] = np.asarray(gait.touchdowns, dtype=float).reshape(-1, 4)
    log["planned"] = np.asarray(gait.planned, dtype=float).reshape(-1, 2)
    log["tick_us"] = ticks[:n] * 1e6
    tk = log["tick_us"] if n else np.zeros(1)
    walk = log["t"] >= max(gait.SHIFT, (log["t"][-1] if n else 0.0) - 5.0)
    speed = 0.0
    if walk.sum() > 1:
        tt, cc = log["t"][walk], log["com"][walk]
        speed = float((cc[-1, 0] - cc[0, 0]) / (tt[-1] - tt[0]))
    walking = log["t"] >= gait.SHIFT
    live_share = float(log["live"][walking].mean()) if walking.any() else 0.0
    lead_share = float(log["led"][walking].mean()) if walking.any() else 0.0
    log["push"] = log["push"].reshape(-1, 3)
    seen = np.isfinite(log["push"][:, 2])
    pushed_share = float(seen[walking].mean()) if walking.any() else 0.0
    pushed_tick_us = _tick_stats(tk[seen]) if seen.any() else None
    return RobotRun(fell=fell, t_fall=t_fall, seconds=round(t, 9), steps=gait.steps,
                    mean_speed=speed, live_share=live_share, lead_share=lead_share,
                    tick_us=_tick_stats(tk),
                    realtime_factor=float(t / wall) if wall > 0 else math.inf, log=log,
                    frames=frames, final_qpos=d.qpos.copy(), controller=controller,
                    commands=tuple(sorted(commands, key=lambda c: c.t)),
                    turn_limit=rm.turn_limit,
                    speed_limit=steer.speed_limit if steer is not None else (math.nan, math.nan),
                    accel=accel if steer is not None else None,
                    cone=with_cone and controller != "fixed-timing",
                    push_model=push_model if est is not None else None,
                    pushed_share=pushed_share, pushed_tick_us=pushed_tick_us)


def _tick_stats(tk: np.ndarray) -> dict[str, float]:
    """``mean``, ``p99`` and ``max`` of tick times [us]."""
    return {"mean": float(tk.mean()), "p99": float(np.percentile(tk, 99)),
            "max": float(tk.max())}


_NO_COMMAND = (math.nan, math.nan, math.nan)
_NO_PUSH = (math.nan, math.nan, math.nan)


def command_range(policy: Any) -> dict[str, tuple[float, float]]:
    """The ``v_d`` and ``v_y`` a policy's table answers: its axis' ends, or
    its one value where it has no such axis."""
    dom = policy.domain
    out = {}
    for name in ("v_d", "v_y"):
        if name in dom:
            out[name] = (float(dom[name][0]), float(dom[name][1]))
        else:
            own = float(getattr(policy.params, name, 0.0))
            out[name] = (own, own)
    return out


#: The directions of :func:`push_survival` [deg from forward, towards the
#: stance foot's side positive]: "outward" pushes the CoM away from the
#: stance foot, towards the swing side, where the next step must catch it.
PUSH_DIRECTIONS = {"forward": 0.0, "backward": 180.0, "outward": -90.0, "inward": 90.0,
                   "forward-outward": -45.0, "forward-inward": 45.0}


def push_survival(spec: RobotSpec, controller: str, *, params: LipParams3D, policy: Any = None,
                  direction: float, phase: float, seed: int = 0, after: float = 3.0,
                  duration: float = 0.1, hold: float = 3.0, max_impulse: float = 64.0,
                  tol: float = 1.0, push_model: float | None = None) -> tuple[float, float]:
    """The largest impulse [N s] of a ``duration``-long push on the pelvis
    that the robot walks through, by bisection (``push_model`` as in
    :func:`simulate_robot`, for the pushed walks and the unpushed one).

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
                          seed=seed, push_model=push_model)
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
                           pushes=(RobotPush(onset, duration, F * ux, F * uy),), seed=seed,
                           push_model=push_model)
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
