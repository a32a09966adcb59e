r"""What the controller reads from a MuJoCo model itself: the floating
base, the feet and their support points, the legs, the peak torques and
the floor. Shared by the walk (:mod:`._walk`) and ``robot-init``
(:mod:`._init`), so that both see one robot.

The support points of a foot are the corners of its sole: of every
collision geom of the foot body (sphere, capsule, box, cylinder,
ellipsoid, mesh), the points lowest along the foot's down direction,
within :data:`SOLE_TOL`, reduced to at most four (the extremes towards the
sole's corners). A foot of four spheres keeps its four lowest points; a
box foot gets the box's four bottom corners.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from lutgen import InputError

from ._floor import Floor
from ._spec import RobotError, RobotSpec

__all__ = ["SOLE_TOL", "RobotModel", "body_geoms", "collides", "floored_model",
           "joint_couplings", "leg_joints", "load_model", "model_of", "read_model",
           "support_points", "torque_limits", "turn_limit"]

#: [m] a geom point within this of a foot's lowest is on the sole.
SOLE_TOL = 0.002
_SIDES = ("left", "right")


def load_model(menagerie: str, scene: str) -> Any:
    """The MuJoCo model of a Menagerie robot (``MENAGERIE_ROOT`` for a local
    copy), or of an MJCF file when ``menagerie`` ends with ``.xml``."""
    if menagerie.endswith(".xml"):
        import mujoco

        try:
            return mujoco.MjModel.from_xml_path(menagerie)
        except (ValueError, OSError) as exc:
            raise RobotError(f"cannot load {menagerie}: {exc}") from None
    try:
        import mujoco  # noqa: F401
        import mujoco_menagerie
    except ImportError:
        raise RobotError("the robot needs MuJoCo: pip install 'steptiming-lut[robot]'") from None
    try:
        return mujoco_menagerie.get(menagerie).model(scene)
    except mujoco_menagerie.MenagerieError as exc:
        where = os.environ.get("MENAGERIE_ROOT")
        hint = (f" (MENAGERIE_ROOT={where})" if where else
                "; set MENAGERIE_ROOT to a folder holding the Menagerie models")
        raise RobotError(f"cannot load the model {menagerie!r}: {exc}{hint}") from None
    except (ValueError, OSError) as exc:
        raise RobotError(f"cannot load the model {menagerie!r}: {exc}") from None


def model_of(spec: RobotSpec) -> Any:
    """The model a robot file names."""
    if "xml" in spec.model:
        return load_model(spec.model["xml"], "")
    return load_model(spec.model["menagerie"], spec.model["scene"])


def floored_model(spec: RobotSpec, floor: Floor) -> tuple[Any, float]:
    """The model a robot file names on ``floor`` (not the scene's), and the
    floor's friction between its strips (:meth:`Floor.lay`)."""
    import mujoco

    path = spec.model.get("xml")
    try:
        if path is not None:
            ms = mujoco.MjSpec.from_file(path)
        else:
            import mujoco_menagerie

            ms = mujoco_menagerie.get(spec.model["menagerie"]).spec(spec.model["scene"])
    except Exception as exc:
        model_of(spec)  # the same files: its errors say what to do
        raise RobotError(f"cannot load the model of {spec.name}: {exc}") from None
    base = floor.lay(ms, spec.model.get("floor"))
    return ms.compile(), base


def collides(m: Any, g: int) -> bool:
    """Whether geom ``g`` can touch anything: by its contact bits, or in an
    explicit contact pair (models that list their pairs set the bits to 0)."""
    return bool(m.geom_contype[g] or m.geom_conaffinity[g]) or (
        m.npair > 0 and bool(np.any(m.pair_geom1 == g) or np.any(m.pair_geom2 == g)))


def body_geoms(m: Any, b: int) -> list[int]:
    """The collision geoms of body ``b`` (:func:`collides`)."""
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and collides(m, g)]


def _axis_snap(v: np.ndarray) -> np.ndarray:
    """``v`` (a unit vector), or the body axis within 5 deg of it exactly:
    a foot frame that is meant to be level is level to the bit."""
    k = int(np.argmax(np.abs(v)))
    if abs(v[k]) >= math.cos(math.radians(5.0)):
        out = np.zeros(3)
        out[k] = math.copysign(1.0, v[k])
        return out
    return v / np.linalg.norm(v)


def _geom_points(m: Any, g: int, down: np.ndarray) -> tuple[np.ndarray, bool]:
    """Candidate support points of geom ``g`` in its body's frame: the
    points of its surface that can be lowest along ``down`` (body frame),
    and whether they are the corners of a flat face turned down (a box's
    within 20 deg of ``down``: all four are the sole, even tilted a
    little in the keyframe)."""
    import mujoco

    T = mujoco.mjtGeom
    typ, size, pos = int(m.geom_type[g]), m.geom_size[g], m.geom_pos[g]
    r9 = np.empty(9)
    mujoco.mju_quat2Mat(r9, m.geom_quat[g])
    R = r9.reshape(3, 3)
    if typ == T.mjGEOM_SPHERE:
        return np.array([pos + size[0] * down]), False
    if typ == T.mjGEOM_CAPSULE:
        ax = R[:, 2] * size[1]
        return np.array([pos + ax + size[0] * down, pos - ax + size[0] * down]), False
    if typ == T.mjGEOM_BOX:
        c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = pos + (c * size[:3]) @ R.T
        along = R.T @ down  # the box's axes against down
        k = int(np.argmax(np.abs(along)))
        if abs(along[k]) >= math.cos(math.radians(20.0)):
            return corners[c[:, k] == math.copysign(1.0, along[k])], True
        return corners, False
    if typ == T.mjGEOM_CYLINDER:
        ang = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        rim = np.stack([np.cos(ang), np.sin(ang), np.zeros(16)], axis=1) * size[0]
        ends = [rim + (0.0, 0.0, h) for h in (-size[1], size[1])]
        return pos + np.vstack(ends) @ R.T, False
    if typ == T.mjGEOM_ELLIPSOID:
        dg = R.T @ down
        s = size[:3]
        return np.array([pos + R @ (s * s * dg / np.linalg.norm(s * dg))]), False
    if typ == T.mjGEOM_MESH:
        mid = int(m.geom_dataid[g])
        a, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        return pos + np.asarray(m.mesh_vert[a:a + n], dtype=float) @ R.T, False
    raise InputError(f"geom {m.geom(g).name or g}: a foot geom of type {typ} has no sole "
                     "(use spheres, capsules, boxes, cylinders, ellipsoids or meshes)")


def support_points(m: Any, geoms: list[int], down: np.ndarray) -> np.ndarray:
    """A foot's support points [m] in its body's frame, shape (k, 3), k <= 4:
    the lowest points of its collision geoms along ``down``, at the sole."""
    groups = [_geom_points(m, g, down) for g in geoms]
    # how far down each geom reaches: a face by its centre, else its lowest point
    reach = [float((p @ down).mean() if face else (p @ down).max()) for p, face in groups]
    top = max(reach)
    sole = np.vstack([p if face else p[p @ down >= top - SOLE_TOL]
                      for (p, face), r in zip(groups, reach, strict=True)
                      if r >= top - SOLE_TOL])
    if len(sole) > 4:
        # the sole plane's two in-plane axes: the body's x and the rest
        u = np.array([1.0, 0.0, 0.0]) - down * down[0]
        if np.linalg.norm(u) < 1e-6:
            u = np.array([0.0, 1.0, 0.0]) - down * down[1]
        u /= np.linalg.norm(u)
        w = np.cross(down, u)
        xy = np.stack([sole @ u, sole @ w], axis=1)
        keep = sorted({int(np.argmax(xy @ np.array(c))) for c in
                       ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))})
        sole = sole[keep]
    low = (sole @ down).max()
    # every point onto the sole plane (a point already on it is kept to the bit)
    return np.array([p if p @ down == low else p + (low - p @ down) * down for p in sole])


def leg_joints(m: Any, feet: dict[str, int]) -> dict[str, list[int]]:
    """The joints of each leg: those of the bodies from below the feet's
    common ancestor down to the foot, hip to ankle."""
    def chain(b: int) -> list[int]:
        out = [b]
        while b != 0:
            b = int(m.body_parentid[b])
            out.append(b)
        return out

    up = {s: chain(feet[s]) for s in _SIDES}
    common = next(b for b in up["left"] if b in up["right"])
    legs = {}
    for s in _SIDES:
        bodies = up[s][:up[s].index(common)][::-1]
        legs[s] = [j for b in bodies for j in range(int(m.body_jntadr[b]),
                                                    int(m.body_jntadr[b] + m.body_jntnum[b]))]
    return legs


@dataclass
class RobotModel:
    """A robot file over its model: the ids and numbers the controller uses.

    Attributes
    ----------
    m : mujoco.MjModel
    pelvis, torso : int
        Body ids.
    foot_body : dict of str to int
        ``left``, ``right``: the foot bodies.
    foot_site : dict of str to int or None
        The foot sites, or None: the foot frame is the foot body's.
    geoms : dict of str to list of int
        Each foot body's collision geoms.
    points : dict of str to ndarray
        Each foot's support points in its body's frame [m] (:func:`support_points`).
    legs : dict of str to list of int
        Each leg's joints, hip to ankle.
    act_dof : ndarray of int
        The dof each actuator drives (-1: none; its control stays 0).
    tau_max : ndarray
        Each actuator's peak torque [N m].
    floor_friction : float
        The least sliding friction of the floor and the feet.
    level : dict of str to ndarray or None
        ``pelvis``, ``torso``, ``left``, ``right`` (the foot frames): each
        frame's rotation in the keyframe, where the robot stands upright on
        level feet, or None where that is the identity within 5 deg (the
        frame is level itself). An upright trunk or a level foot is then
        ``yaw @ level``.
    turn_limit : float
        The largest heading change of one step [rad] (:func:`turn_limit`).
    """

    m: Any
    pelvis: int
    torso: int
    foot_body: dict[str, int]
    foot_site: dict[str, int | None]
    geoms: dict[str, list[int]]
    points: dict[str, np.ndarray]
    legs: dict[str, list[int]]
    act_dof: np.ndarray
    tau_max: np.ndarray
    floor_friction: float
    level: dict[str, np.ndarray | None]
    turn_limit: float = math.pi / 2

    def __post_init__(self) -> None:
        # per geom, whether it is not the robot's, once: touching() reads it
        # for every contact every tick
        m = self.m
        self._floor = m.body_rootid[m.geom_bodyid] != m.body_rootid[self.pelvis]

    def is_floor(self, g: int) -> bool:
        """A geom that is not the robot's: the floor, a strip, terrain."""
        return bool(self._floor[g])


def joint_couplings(m: Any) -> list[tuple[int, int, int, np.ndarray]]:
    """The model's joint equalities, ``q1 - q1_0 = poly(q2 - q2_0)``, as
    ``(dof1, qpos adr of 2 or -1, dof2 or -1, poly coefficients)``; the
    checks of a model the controller can walk.

    Raises
    ------
    RobotError
        Ball joints, or an equality that closes a kinematic chain.
    """
    import mujoco

    if m.nq - 7 != m.nv - 6:
        raise RobotError("the model has ball joints; the controller drives hinges and slides "
                         "only")
    out = []
    for i in range(m.neq):
        if not m.eq_active0[i]:
            continue
        if int(m.eq_type[i]) != int(mujoco.mjtEq.mjEQ_JOINT):
            raise RobotError(f"the model's equality {m.equality(i).name or i} is not a joint "
                             "coupling: closed kinematic chains (connect, weld, ...) are not "
                             "walked")
        j1, j2 = int(m.eq_obj1id[i]), int(m.eq_obj2id[i])
        out.append((int(m.jnt_dofadr[j1]), int(m.jnt_qposadr[j2]) if j2 >= 0 else -1,
                    int(m.jnt_dofadr[j2]) if j2 >= 0 else -1,
                    np.array(m.eq_data[i][:5], dtype=float)))
    return out


def _level(R: np.ndarray) -> np.ndarray | None:
    """``R``, or None when it is within 5 deg of the identity."""
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0))))
    return None if angle < math.radians(5.0) else R.copy()


def torque_limits(m: Any, where: str, torque: dict[str, float] | None = None,
                  default: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each actuator's dof (-1: none) and peak torque [N m]: the file's
    override (``torque`` by a part of the name, else ``default``), else the
    actuator's force range, the joint's actuator force range, or a motor's
    control range times its gear.

    Raises
    ------
    RobotError
        An actuator with none of those (``where`` names the robot).
    """
    import mujoco

    dof = np.full(m.nu, -1, dtype=int)
    tau = np.empty(m.nu)
    for i in range(m.nu):
        name = m.actuator(i).name
        j = int(m.actuator_trnid[i, 0])
        single = (int(m.actuator_trntype[i]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                  and int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                             int(mujoco.mjtJoint.mjJNT_SLIDE)))
        if single:
            dof[i] = int(m.jnt_dofadr[j])
        over = next((v for k, v in (torque or {}).items() if k in name), default)
        gear = abs(float(m.actuator_gear[i, 0])) or 1.0
        if over is not None:
            tau[i] = over
        elif m.actuator_forcelimited[i]:
            tau[i] = float(np.abs(m.actuator_forcerange[i]).max())
        elif single and m.jnt_actfrclimited[j]:
            tau[i] = float(np.abs(m.jnt_actfrcrange[j]).max())
        elif (m.actuator_ctrllimited[i] and m.actuator_biastype[i] == 0
              and m.actuator_gaintype[i] == 0):
            tau[i] = float(np.abs(m.actuator_ctrlrange[i]).max()) * gear * \
                abs(float(m.actuator_gainprm[i, 0]))
        else:
            raise RobotError(f"{where}: actuator {name!r} has no force range "
                             "(forcerange, the joint's actuatorfrcrange, or a motor's "
                             "ctrlrange); set [actuators].torque or default_torque [N m]")
    used = dof[dof >= 0].tolist()
    if len(set(used)) < len(used):
        raise RobotError(f"{where}: two actuators drive one joint; the "
                         "controller drives each joint with one torque")
    return dof, tau


def turn_limit(m: Any, d: Any, legs: dict[str, list[int]], points: dict[str, np.ndarray],
               foot_body: dict[str, int], min_width: float) -> float:
    r"""The largest heading change of one step [rad], from the model in its
    keyframe (``d``): the least of

    - the hip yaw range: a leg's hinge whose axis is within 30 deg of the
      vertical, the lesser of its two limits (the feet's relative yaw is
      the turn, and each hip turns at most that far; an unlimited joint
      or a leg without one limits nothing);
    - the toe-in at which the swing foot, turned about its centre beside
      the stance foot at ``min_width``, reaches the stance foot's edge: with
      the footprint's half-length :math:`\ell` and half-width :math:`b`
      (its support points in the keyframe), the largest :math:`\theta`
      with :math:`\ell \sin\theta + b \cos\theta \le w_{min} - b`;
    - and 90 deg.
    """
    lim = math.pi / 2
    up = np.array([0.0, 0.0, 1.0])
    for side in legs:
        for j in legs[side]:
            if int(m.jnt_type[j]) != 3 or not bool(m.jnt_limited[j]):  # a limited hinge
                continue
            axis = d.xmat[m.jnt_bodyid[j]].reshape(3, 3) @ m.jnt_axis[j]
            if abs(float(axis @ up)) >= math.cos(math.radians(30.0)):
                lo, hi = (float(v) for v in m.jnt_range[j])
                lim = min(lim, max(min(-lo, hi), 0.0))
    for side, pts in points.items():
        w = pts @ d.xmat[foot_body[side]].reshape(3, 3).T  # the footprint, world axes
        half_l = 0.5 * float(np.ptp(w[:, 0]))
        half_b = 0.5 * float(np.ptp(w[:, 1]))
        R, room = math.hypot(half_l, half_b), min_width - half_b
        if R > 0.0 and room < R:
            lim = min(lim, max(math.asin(max(room / R, -1.0)) - math.atan2(half_b, half_l),
                               0.0))
    return lim


def read_model(m: Any, spec: RobotSpec) -> RobotModel:
    """Check the robot file's names against the model and read the rest
    from the model.

    Raises
    ------
    lutgen.InputError
        A name of the file the model does not have.
    RobotError
        A model the controller cannot walk: no floating base first, a foot
        without collision geoms.
    """
    import mujoco

    obj = mujoco.mjtObj
    if m.njnt == 0 or int(m.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
        raise RobotError(f"robot file {spec.name}: the model has no floating base (a free "
                         "joint, first) to walk on")
    names = {m.joint(i).name for i in range(m.njnt)}
    missing = [j for j in spec.posture if j not in names]
    if missing:
        raise InputError(f"robot file {spec.name}: no joints {missing} in the model")
    for k in ("pelvis", "torso", "left_foot_body", "right_foot_body"):
        if mujoco.mj_name2id(m, obj.mjOBJ_BODY, spec.bodies[k]) < 0:
            raise InputError(f"robot file {spec.name}: no body {spec.bodies[k]!r} ([bodies].{k})")
    site: dict[str, int | None] = {s: None for s in _SIDES}
    for s in _SIDES:
        if f"{s}_foot" in spec.bodies:
            site[s] = mujoco.mj_name2id(m, obj.mjOBJ_SITE, spec.bodies[f"{s}_foot"])
            if site[s] < 0:  # type: ignore[operator]
                raise InputError(f"robot file {spec.name}: no site {spec.bodies[f'{s}_foot']!r} "
                                 f"([bodies].{s}_foot)")
    if "floor" in spec.model and mujoco.mj_name2id(m, obj.mjOBJ_GEOM, spec.model["floor"]) < 0:
        raise InputError(f"robot file {spec.name}: no geom {spec.model['floor']!r} ([model].floor)")
    if "keyframe" in spec.model and mujoco.mj_name2id(m, obj.mjOBJ_KEY,
                                                      spec.model["keyframe"]) < 0:
        raise InputError(f"robot file {spec.name}: no keyframe {spec.model['keyframe']!r} "
                         "([model].keyframe)")
    body = {s: m.body(spec.bodies[f"{s}_foot_body"]).id for s in _SIDES}
    geoms = {s: body_geoms(m, body[s]) for s in _SIDES}
    if not all(geoms.values()):
        raise RobotError(f"robot file {spec.name}: the foot bodies have no collision geoms")
    # a foot's down direction: the world's in the keyframe (the model's
    # reference pose without one), to the foot frame's axis within 5 deg
    d = mujoco.MjData(m)
    if "keyframe" in spec.model:
        mujoco.mj_resetDataKeyframe(m, d, m.key(spec.model["keyframe"]).id)
    mujoco.mj_kinematics(m, d)
    points = {}
    for s in _SIDES:
        down = _axis_snap(d.xmat[body[s]].reshape(3, 3).T @ np.array([0.0, 0.0, -1.0]))
        points[s] = support_points(m, geoms[s], down)
    if spec.legs:
        legs = {}
        for s in _SIDES:
            bad = [j for j in spec.legs[s] if j not in names]
            if bad:
                raise InputError(f"robot file {spec.name}: no joints {bad} in the model "
                                 f"([legs].{s})")
            legs[s] = [m.joint(j).id for j in spec.legs[s]]
    else:
        legs = leg_joints(m, body)
    dof, tau = torque_limits(m, f"robot file {spec.name}", spec.torque, spec.default_torque)
    floor = ([m.geom(spec.model["floor"]).id] if "floor" in spec.model else
             [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == 0
              and collides(m, g)])
    if not floor:
        raise RobotError(f"robot file {spec.name}: the scene has no floor (a geom that is not "
                         "the robot's)")
    fr = min(*(m.geom_friction[g, 0] for g in floor),
             *(m.geom_friction[g, 0] for s in geoms for g in geoms[s]))
    feet_g = {g for s in geoms for g in geoms[s]}
    pairs = [float(m.pair_friction[i, 0]) for i in range(m.npair)
             if {int(m.pair_geom1[i]), int(m.pair_geom2[i])} & feet_g]
    if pairs:  # a foot's contact pair sets its own friction
        fr = min(pairs)
    pelvis, torso = m.body(spec.bodies["pelvis"]).id, m.body(spec.bodies["torso"]).id
    level = {"pelvis": _level(d.xmat[pelvis].reshape(3, 3)),
             "torso": _level(d.xmat[torso].reshape(3, 3))}
    for s in _SIDES:
        f = site[s]
        level[s] = _level((d.site_xmat[f] if f is not None else d.xmat[body[s]]).reshape(3, 3))
    return RobotModel(m=m, pelvis=pelvis, torso=torso, foot_body=body, foot_site=site,
                      geoms=geoms, points=points, legs=legs, act_dof=dof, tau_max=tau,
                      floor_friction=float(fr), level=level,
                      turn_limit=turn_limit(m, d, legs, points, body, spec.min_width))
