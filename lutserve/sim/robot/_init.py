r"""``robot-init``: a robot file and a table config from a MuJoCo model
alone, each number with where it came from.

From the model:

* the floating base (the free joint) and the torso (the heaviest body
  that is no leg's);
* the feet: the lowest collision bodies left and right of the base in the
  model's first keyframe (its reference pose without one), and the legs,
  the joints between the feet's common ancestor and each foot
  (:func:`~._model.leg_joints`), 5 to 7 hinges each;
* each foot's sole (:func:`~._model.support_points`) and its centre, the
  stance point;
* the knees bent: of each leg's three joints about the lateral axis (hip,
  knee, ankle pitch), the knee flexed until the hip-to-ankle distance is
  :data:`KNEE_SHORTEN` of the straight leg's, the hip so that the ankle
  stays under it, the ankle so that the foot stays level;
* the leg length, hip pitch axis to knee to ankle pitch axis; in the
  posture, feet on the floor, the CoM height and the stance width (sole
  points apart).

The gait follows from those in the robot's own scale, each rule the G1's
hand-tuned value over its scale (docs/robot.md lists them), so that the G1
gets back its own numbers within a centimetre or a hundredth of a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import InputError

from ._model import (
    _axis_snap,
    body_geoms,
    joint_couplings,
    leg_joints,
    support_points,
    torque_limits,
)
from ._spec import _SCALED, RobotError

__all__ = ["KNEE_SHORTEN", "RobotInit", "robot_init"]

#: The bent leg's hip-to-ankle distance over the straight leg's: 0.94 bends
#: a leg of equal thigh and shank by 0.70 rad at the knee (the G1's posture).
KNEE_SHORTEN = 0.94
_G = 9.81
# The G1's table grid (tables/g1.toml) in units of its L_max, L_max / T_c
# and Ly_max, and its resolution: 474,525 states, about 45 s on 2 cores
_GRID = {"x": ((-1.0, 1.0), "L", 25), "xdot": ((-1.03, 1.29), "V", 37),
         "y": ((-0.5, 1.0), "Ly", 19), "ydot": ((-0.86, 0.86), "V", 27)}


@dataclass
class RobotInit:
    """What :func:`robot_init` derived.

    Attributes
    ----------
    name : str
        The robot's name (the Menagerie name, or the XML file's stem).
    values : dict
        Every derived number and name, by the robot file's key.
    sources : dict of str to str
        Where each came from, by the same keys.
    robot_file, table_file : str
        The robot file's and the table config's text.
    """

    name: str
    values: dict[str, Any] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)
    robot_file: str = ""
    table_file: str = ""

    def note(self, key: str, value: Any, source: str) -> Any:
        self.values[key] = value
        self.sources[key] = source
        return value

    def write(self, out: str | Path) -> tuple[Path, Path]:
        """Write ``OUT/NAME.toml`` and ``OUT/NAME.table.toml``."""
        d = Path(out)
        try:
            d.mkdir(parents=True, exist_ok=True)
            rf, tf = d / f"{self.name}.toml", d / f"{self.name}.table.toml"
            rf.write_text(self.robot_file)
            tf.write_text(self.table_file)
        except OSError as exc:
            raise InputError(f"cannot write to {d}: {exc.strerror}") from None
        return rf, tf


def _cm_down(v: float) -> float:
    return math.floor(v * 100.0 + 1e-9) / 100.0


def _r2(v: float) -> float:
    return round(v, 2)


def _pitch(m: Any, d: Any, leg: list[int], where: str) -> list[int]:
    """The leg's joints about the lateral axis, hip to ankle (3 of them)."""
    import mujoco

    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    bad = [m.joint(j).name for j in leg if int(m.jnt_type[j]) != hinge]
    if bad or not 5 <= len(leg) <= 7:
        raise RobotError(f"{where}: a leg must be 5-7 hinge joints from the hip to the foot, "
                         f"got {[m.joint(j).name for j in leg]}; list them in [legs]")
    pitch = [j for j in leg if abs(d.xaxis[j][1]) > 0.9]
    if len(pitch) != 3:
        raise RobotError(f"{where}: a leg needs a hip, a knee and an ankle about the lateral "
                         f"axis, found {[m.joint(j).name for j in pitch]}; write [posture] "
                         "by hand")
    return pitch


def _find_feet(m: Any, d: Any, base: int, where: str) -> dict[str, int]:
    """The lowest collision body on each side of the base."""
    low: dict[str, tuple[float, int]] = {}
    R0 = d.xmat[base].reshape(3, 3)
    for b in range(1, m.nbody):
        if int(m.body_rootid[b]) != base:
            continue
        geoms = body_geoms(m, b)
        if not geoms:
            continue
        R = d.xmat[b].reshape(3, 3)
        pts = d.xpos[b] + support_points(m, geoms, R.T @ np.array([0.0, 0.0, -1.0])) @ R.T
        z = float(pts[:, 2].min())
        side = "left" if (R0.T @ (d.xpos[b] - d.xpos[base]))[1] > 0 else "right"
        if side not in low or z < low[side][0] - 1e-9:
            low[side] = (z, b)
    if len(low) < 2 or abs(low["left"][0] - low["right"][0]) > 0.02:
        raise RobotError(f"{where}: no two feet (the lowest collision bodies left and right of "
                         "the base, level within 2 cm); set [bodies].left_foot_body and "
                         "right_foot_body by hand")
    return {s: low[s][1] for s in ("left", "right")}


def robot_init(model: str, *, scene: str = "scene", v_d: float | None = None) -> RobotInit:
    """Derive a robot file and a table config from a model.

    Parameters
    ----------
    model : str
        A Menagerie name (``MENAGERIE_ROOT`` for a local copy), or a path to
        an MJCF scene (``.xml``) with a floor.
    scene : str
        The Menagerie entry point with a floor.
    v_d : float, optional
        The table's forward speed [m/s]; default 0.125 sqrt(g l), l the leg
        length (a Froude number of 0.016: the G1's 0.3 m/s).

    Raises
    ------
    RobotError
        A model the controller cannot walk; the message names what is
        missing and the key to set by hand.
    """
    import mujoco

    from ._model import load_model

    if v_d is not None and not (math.isfinite(v_d) and 0.0 < v_d <= 2.0):
        raise InputError(f"--v-d must be in (0, 2] m/s, got {v_d!r}")
    if model.endswith(".xml"):
        m = load_model(model, "")
        name, src = Path(model).stem, {"xml": str(Path(model).resolve())}
    else:
        m = load_model(model, scene)
        name, src = model, {"menagerie": model, "scene": scene}
    where = f"model {model!r}"
    res = RobotInit(name=name)
    if m.njnt == 0 or int(m.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
        raise RobotError(f"{where}: no floating base (a free joint, first): the controller "
                         "walks a free-standing robot")
    if m.nu == 0:
        raise RobotError(f"{where}: no actuators to walk with")
    try:
        joint_couplings(m)
    except RobotError as exc:
        raise RobotError(f"{where}: {exc}") from None
    base = int(m.jnt_bodyid[0])
    d = mujoco.MjData(m)
    # a keyframe the robot file can name (an unnamed one it cannot)
    key = next((k for k in range(m.nkey) if m.key_qpos[k][2] > 0 and m.key(k).name), None)
    if key is not None:
        mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_kinematics(m, d)
    feet = _find_feet(m, d, base, where)
    legs = leg_joints(m, feet)
    in_leg = {int(m.jnt_bodyid[j]) for s in legs for j in legs[s]}
    torso = max((b for b in range(1, m.nbody) if b not in in_leg
                 and int(m.body_rootid[b]) == base), key=lambda b: m.body_mass[b])
    res.note("pelvis", m.body(base).name, "the body of the free joint")
    res.note("torso", m.body(torso).name, "the heaviest body that is no leg's")
    for s in ("left", "right"):
        res.note(f"{s}_foot_body", m.body(feet[s]).name,
                 f"the lowest collision body {s} of the base")
    res.note("keyframe", m.key(key).name if key is not None else None,
             "the model's first named keyframe above the floor" if key is not None
             else "none: the model's reference pose")
    # the reference pose (the keyframe, standing: its feet are level)
    pitch = {s: _pitch(m, d, legs[s], where) for s in legs}
    down = {s: _axis_snap(d.xmat[feet[s]].reshape(3, 3).T @ np.array([0.0, 0.0, -1.0]))
            for s in feet}
    geoms = {s: body_geoms(m, feet[s]) for s in feet}
    pts = {s: support_points(m, geoms[s], down[s]) for s in feet}
    lo, hi = pts["left"].min(axis=0), pts["left"].max(axis=0)
    sole = [round(float(0.5 * (lo[0] + hi[0])), 4), round(float(0.5 * (lo[1] + hi[1])), 4),
            round(float(pts["left"][:, 2].mean()), 4)]
    res.note("sole", sole, f"the centre of the left sole's {len(pts['left'])} support points "
             "(corners of its collision geoms), in the foot body's frame")
    R0 = d.xmat[base].reshape(3, 3)
    anchors = {s: [R0.T @ d.xanchor[j] for j in pitch[s]] for s in pitch}
    l1 = float(np.linalg.norm(anchors["left"][1] - anchors["left"][0]))
    l2 = float(np.linalg.norm(anchors["left"][2] - anchors["left"][1]))
    leg_len = res.note("leg_length", round(l1 + l2, 3),
                       "hip pitch axis to knee to ankle pitch axis [m]")
    # the knee: the hip-to-ankle distance shortened to KNEE_SHORTEN; the
    # thigh then leans forward by beta, the shank back by theta - beta
    dist = KNEE_SHORTEN * (l1 + l2)
    theta = math.acos(max(-1.0, min(1.0, (dist**2 - l1**2 - l2**2) / (2 * l1 * l2))))
    beta = math.asin(l2 * math.sin(theta) / dist)
    posture: dict[str, float] = {}
    for s in pitch:
        a0, a1, a2 = anchors[s]
        # each segment's lean forward from the vertical in the reference [rad]
        lean = [math.atan2(v[0], -v[2]) for v in (a1 - a0, a2 - a1)]
        # a turn by phi about +y leans what is below the joint back by phi
        d_hip = lean[0] - beta
        d_knee = lean[1] - d_hip - (beta - theta)
        for j, phi in zip(pitch[s], (d_hip, d_knee, -(d_hip + d_knee)), strict=True):
            sign = math.copysign(1.0, float((R0.T @ d.xaxis[j])[1]))
            q = round(float(d.qpos[m.jnt_qposadr[j]]) + sign * phi, 4)
            lim = m.jnt_range[j]
            if m.jnt_limited[j] and not lim[0] <= q <= lim[1]:
                raise RobotError(f"{where}: the knees-bent posture puts {m.joint(j).name} at "
                                 f"{q:.2f} rad, outside its range; write [posture] by hand")
            posture[m.joint(j).name] = q
    res.note("posture", posture, f"the knees bent until hip to ankle is {KNEE_SHORTEN} of the "
             "straight leg, the ankle under the hip, the foot as level as in the keyframe")
    # the posture on the floor: the CoM height and the stance width
    for j_name, q in posture.items():
        d.qpos[m.joint(j_name).qposadr[0]] = q
    mujoco.mj_kinematics(m, d)
    sole_pts = {s: d.xpos[feet[s]] + d.xmat[feet[s]].reshape(3, 3) @ np.array(sole)
                for s in feet}
    floor_z = min(p[2] for p in sole_pts.values())
    mujoco.mj_comPos(m, d)
    com_h = float(d.subtree_com[base][2] - floor_z)
    width = float(abs(sole_pts["left"][1] - sole_pts["right"][1]))
    res.note("com_height", round(com_h, 3), "the CoM above the soles in the posture [m]")
    res.note("stance_width", round(width, 3), "the sole points apart in the posture [m]")
    res.note("mass", round(float(m.body_subtreemass[base]), 2), "the model's [kg]")
    z_c = res.note("z_c", _cm_down(com_h - 0.01),
                   "the CoM height, 1 cm lower, to the cm below (the weight shift lowers it)")
    T_c = math.sqrt(z_c / _G)
    res.note("T_c", round(T_c, 4), "sqrt(z_c / g) [s]")
    res.note("T_min", _r2(1.15 * T_c), "1.15 T_c (the G1: 0.30 s)")
    res.note("T_max", _r2(3.1 * T_c), "3.1 T_c (the G1: 0.80 s)")
    res.note("T_sd", _r2(1.55 * T_c), "1.55 T_c (the G1: 0.40 s)")
    L_max = res.note("L_max", _r2(0.5 * leg_len), "the leg length x sin 30 deg")
    res.note("Ly_max", L_max, "L_max")
    res.note("Ly_min", _r2(0.1 * leg_len), "0.1 x the leg length")
    res.note("w_d", _cm_down(width), "the stance width, to the cm below")
    res.note("min_width", _r2(0.5 * width), "half the stance width")
    res.note("swing_height", _r2(0.115 * leg_len), "0.115 x the leg length")
    res.note("touchdown_lead", _r2(0.2 * res.values["T_min"]), "0.2 T_min")
    n_sub = max(1, round(1.0 / (250.0 * m.opt.timestep)))
    res.note("control_hz", round(1.0 / (n_sub * m.opt.timestep)),
             f"250 Hz to a whole number of the model's {m.opt.timestep * 1e3:g} ms steps")
    scale = {"T_c": T_c, "swing_height": res.values["swing_height"], "stance_width": width}
    for k, (unit, ratio, why) in _SCALED.items():
        res.note(k, round(ratio * scale[unit], 3), f"{ratio:.3g} x {unit} ({why})")
    if v_d is None:
        v_d = round(0.125 * math.sqrt(_G * leg_len) * 20.0) / 20.0
        res.note("v_d", v_d, "0.125 sqrt(g x leg length), to 0.05 m/s (the G1: 0.3)")
    else:
        res.note("v_d", v_d, "--v-d")
    torque_limits(m, where)  # every actuator has a force range the controller reads
    res.robot_file = _robot_toml(res, src)
    res.table_file = _table_toml(res)
    return res


def _robot_toml(r: RobotInit, src: dict[str, str]) -> str:
    v, s = r.values, r.sources
    model = "\n".join(f"{k} = {_q(x)}" for k, x in src.items())
    key = (f'keyframe = {_q(v["keyframe"])}   # {s["keyframe"]}\n' if v["keyframe"] else "")
    posture = "\n".join(f"{k} = {x}" for k, x in v["posture"].items())
    gait_keys = ("z_c", "T_min", "T_max", "L_max", "Ly_min", "Ly_max", "w_d", "swing_height",
                 "touchdown_lead", "control_hz", *_SCALED)
    gait = "\n".join(f"{k} = {v[k]}   # {s[k]}" for k in gait_keys)
    return f"""# {r.name}: written by `lutserve robot-init` from the model alone (docs/robot.md).
# Derived: mass {v['mass']} kg, leg length {v['leg_length']} m, CoM height {v['com_height']} m
# in the posture, stance width {v['stance_width']} m, T_c {v['T_c']} s. The peak torques,
# the contact points and the leg joints are read from the model when it is loaded.
[model]
{model}
{key}
[bodies]
pelvis = {_q(v['pelvis'])}   # {s['pelvis']}
torso = {_q(v['torso'])}   # {s['torso']}
left_foot_body = {_q(v['left_foot_body'])}   # {s['left_foot_body']}
right_foot_body = {_q(v['right_foot_body'])}   # {s['right_foot_body']}

[feet]
sole = {v['sole']}   # {s['sole']}
min_width = {v['min_width']}   # {s['min_width']}

[posture]
# {s['posture']}
{posture}

[gait]
{gait}
"""


def _table_toml(r: RobotInit) -> str:
    v = r.values
    unit = {"L": v["L_max"], "V": v["L_max"] / v["T_c"], "Ly": v["Ly_max"]}
    grid = "\n\n".join(f"[grid.{k}]\nmin = {_r2(lo * unit[u])}\nmax = {_r2(hi * unit[u])}\n"
                       f"num = {n}" for k, ((lo, hi), u, n) in _GRID.items())
    params = "\n".join(f"{k} = {v[k]}" for k in ("z_c", "T_sd", "v_d", "T_min", "T_max",
                                                 "L_max", "w_d", "Ly_min", "Ly_max"))
    return f"""# {r.name}: the table for its robot file (lutserve robot-init); [params] are its
# [gait], the weights the paper's identity, the grid the G1's scaled by L_max and
# L_max / T_c (474,525 states: about a minute on 2 cores).
[params]
g = {_G}
{params}
W1 = [1.0, 1.0]
W2 = [1.0, 1.0]
W1y = [1.0, 1.0]
W2y = [1.0, 1.0]

{grid}

[store]
chunks = [12, 12, 12, 12]

[touchdown]
num = [401, 401]
"""


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
