"""The robot file (``lutserve/sim/robots/NAME.toml``): what the walking
controller needs to know about a robot that its model does not say, read
and checked. Everything the model says (the contact points, the leg
joints, the peak torques, the floor) is read from the model itself
(:mod:`._model`) unless the file overrides it."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import InputError, LipParams3D, LutError, TableError

__all__ = ["GAIT_PARAMS", "RobotError", "RobotSpec", "check_table", "load_robot",
           "robot_names"]

#: The ``[gait]`` keys a table's LIP must match.
GAIT_PARAMS = ("z_c", "T_min", "T_max", "L_max", "Ly_min", "Ly_max", "w_d")
# The [gait] keys of the start and the swing, each a multiple of the
# robot's own scale when the file leaves it out: T_c [s], the swing height
# [m] or the stance width [m]. The multiples are the G1's hand-tuned values
# over its scale (T_c 0.2574 s, swing height 0.07 m, stance width 0.237 m),
# so that a robot twice as tall gets a sqrt(2) times longer weight shift
# than the G1's, not the same 0.8 s; the weight shift's is longer than the
# G1's (3.1 T_c), which left the Unitree H1's CoM moving outward at its end
# and felled it on one start in three (docs/robot.md).
_SCALED = {"shift_time": ("T_c", 4.0, "the G1's 3.1 felled the H1"),
           "lift_time": ("T_c", 0.31, "the G1's"),
           "swing_sink": ("swing_height", 1.0 / 7.0, "the G1's"),
           "min_left": ("T_c", 0.12, "the G1's"),
           "shift_inset": ("stance_width", 0.085, "the G1's")}


class RobotError(LutError):
    """A robot model that cannot be loaded (not in Menagerie, not found
    under ``MENAGERIE_ROOT``, not downloadable here), or one the controller
    cannot walk (no floating base, not two legs, ...)."""


@dataclass(frozen=True)
class RobotSpec:
    """A robot file, checked.

    Attributes
    ----------
    name : str
        The file's name without ``.toml``.
    model : dict
        ``menagerie`` (the Menagerie name) and ``scene`` (its entry point
        with a floor), or ``xml`` (an MJCF scene's path); optional
        ``floor`` (a geom whose friction the QP uses; else every geom that
        is not the robot's is floor) and ``keyframe`` (the keyframe the
        start posture is laid over; else the model's reference pose).
    bodies : dict
        ``pelvis``, ``torso`` (bodies), ``left_foot_body``,
        ``right_foot_body`` (the bodies whose geoms touch the floor);
        optional ``left_foot``, ``right_foot`` (sites: the foot frames;
        without them the foot bodies' frames).
    sole : ndarray, shape (3,)
        The sole point in a foot's frame [m]: the LIP's stance point and
        where a planned foothold puts the foot.
    min_width : float
        The least lateral distance between the feet [m].
    posture : dict of str to float
        Start posture [rad] over the keyframe; the posture task's target.
    torque : dict of str to float
        Peak torque [N m] of the actuators whose names contain a key (an
        override of the model's force ranges; empty: the model's).
    default_torque : float or None
        Peak torque [N m] of the actuators no key names; None: the model's.
    legs : dict of str to tuple of str
        ``left``, ``right``: the leg joints, when the file lists them (else
        empty, and the joints between the feet's common ancestor and each
        foot are the legs).
    gait : dict of str to float
        ``z_c, T_min, T_max, L_max, Ly_min, Ly_max, w_d`` (the LIP a table
        must be built for), ``swing_height`` [m], ``control_hz`` [Hz],
        ``touchdown_lead`` [s] (0 if absent: the least time from now that a
        plan may bring a touchdown forward to), and the start and swing
        timing, each in the robot's scale when absent: ``shift_time`` [s]
        (the weight shift from standing), ``shift_inset`` [m] (the CoM ends
        it this far inside the right sole point), ``lift_time`` [s] (the
        swing foot rises before it moves), ``swing_sink`` [m] (the swing
        bump ends this far below the floor at ``T_s0``), ``min_left`` [s]
        (the swing cubic never aims to arrive sooner).
    """

    name: str
    model: dict[str, str]
    bodies: dict[str, str]
    sole: np.ndarray
    min_width: float
    posture: dict[str, float]
    torque: dict[str, float]
    default_torque: float | None
    gait: dict[str, float] = field(default_factory=dict)
    legs: dict[str, tuple[str, ...]] = field(default_factory=dict)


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


def _read(robot: str | Path) -> tuple[str, str]:
    path = Path(robot)
    if not str(robot).endswith(".toml"):
        if str(robot) not in robot_names():
            raise InputError(f"unknown robot {robot!r}; shipped: {', '.join(robot_names())} "
                             "(or give a robot file NAME.toml; lutserve robot-init writes one)")
        text = resources.files("lutserve.sim").joinpath("robots", f"{robot}.toml").read_text()
        return str(robot), text
    try:
        return path.name[:-5], path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read the robot file {path}: {exc.strerror}") from None


def load_robot(robot: str | Path) -> RobotSpec:
    """Read and check a robot file: a shipped name (:func:`robot_names`) or
    a path to a ``.toml``.

    Raises
    ------
    lutgen.InputError
        An unknown name, an unreadable file, or a key missing or of the
        wrong kind (the message names the key).
    """
    name, text = _read(robot)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"robot file {name}: not valid TOML ({exc})") from None
    where = f"robot file {name}"
    model = _need(raw, "model", where, dict)
    bodies = _need(raw, "bodies", where, dict)
    feet = _need(raw, "feet", where, dict)
    posture = _need(raw, "posture", where, dict)
    act = raw.get("actuators", {})
    if not isinstance(act, dict):
        raise InputError(f"{where}.actuators must be a table, got {act!r}")
    gait = _need(raw, "gait", where, dict)
    if "xml" in model:  # an MJCF file of one's own, not in Menagerie
        m = {"xml": _need(model, "xml", f"{where} [model]", str)}
    else:
        m = {k: _need(model, k, f"{where} [model]", str) for k in ("menagerie", "scene")}
    m.update({k: _need(model, k, f"{where} [model]", str) for k in ("floor", "keyframe")
              if k in model})
    b = {k: _need(bodies, k, f"{where} [bodies]", str)
         for k in ("pelvis", "torso", "left_foot_body", "right_foot_body")}
    sites = [k for k in ("left_foot", "right_foot") if k in bodies]
    if len(sites) == 1:
        raise InputError(f"{where} [bodies]: give both left_foot and right_foot (sites), or "
                         "neither (the foot bodies' frames)")
    b.update({k: _need(bodies, k, f"{where} [bodies]", str) for k in sites})
    sole = _need(feet, "sole", f"{where} [feet]", list)
    if len(sole) != 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 and math.isfinite(v) for v in sole):
        raise InputError(f"{where} [feet].sole must be 3 numbers [m], got {sole!r}")
    for k, v in posture.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{where} [posture].{k} must be an angle [rad], got {v!r}")
    torque = act.get("torque", {})
    if not isinstance(torque, dict):
        raise InputError(f"{where} [actuators].torque must be a table, got {torque!r}")
    torque = {k: _positive(torque, k, f"{where} [actuators].torque") for k in torque}
    default = (_positive(act, "default_torque", f"{where} [actuators]")
               if "default_torque" in act else None)
    legs: dict[str, tuple[str, ...]] = {}
    if "legs" in raw:
        lg = _need(raw, "legs", where, dict)
        for side in ("left", "right"):
            js = _need(lg, side, f"{where} [legs]", list)
            if not (5 <= len(js) <= 7 and all(isinstance(j, str) for j in js)):
                raise InputError(f"{where} [legs].{side} must list 5-7 joint names, got {js!r}")
            legs[side] = tuple(js)
    g = {k: _positive(gait, k, f"{where} [gait]")
         for k in (*GAIT_PARAMS, "swing_height", "control_hz")}
    g["Ly_min"] = float(_need(gait, "Ly_min", f"{where} [gait]", (int, float)))
    if not g["T_min"] < g["T_max"]:
        raise InputError(f"{where} [gait]: T_min must be < T_max")
    lead = float(_need(gait, "touchdown_lead", f"{where} [gait]", (int, float))
                 if "touchdown_lead" in gait else 0.0)
    if not (math.isfinite(lead) and 0.0 <= lead < g["T_min"]):
        raise InputError(f"{where} [gait].touchdown_lead must be in [0, T_min) [s], got "
                         f"{gait['touchdown_lead']!r}")
    g["touchdown_lead"] = lead
    min_width = _positive(feet, "min_width", f"{where} [feet]")
    scale = {"T_c": math.sqrt(g["z_c"] / 9.81), "swing_height": g["swing_height"],
             "stance_width": 2.0 * min_width}
    for k, (unit, ratio, _) in _SCALED.items():
        g[k] = _positive(gait, k, f"{where} [gait]") if k in gait else ratio * scale[unit]
    return RobotSpec(name=name, model=m, bodies=b, sole=np.array(sole, dtype=float),
                     min_width=min_width, posture={k: float(v) for k, v in posture.items()},
                     torque=torque, default_torque=default, gait=g, legs=legs)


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
                         f"'lutgen generate' from a 3-D config (lutserve robot-init writes "
                         f"{spec.name}.table.toml)")
    bad = [f"{k} {getattr(params, k)} != {spec.gait[k]}" for k in GAIT_PARAMS
           if not math.isclose(getattr(params, k), spec.gait[k], rel_tol=1e-9, abs_tol=1e-12)]
    if bad:
        raise TableError(f"the table was built for another robot than {spec.name}: "
                         f"{'; '.join(bad)} (its [params] must be the robot file's [gait])")
