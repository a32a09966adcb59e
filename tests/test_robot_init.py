"""``lutserve robot-init`` and what the robot layer reads from a model
itself: the G1 derived back, the Booster T1 shipped as derived and walking,
a robot no file describes (tests/_biped.py), and each missing piece a
one-line error. Real MuJoCo on the Menagerie models in ../shared/menagerie."""

import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from _biped import biped
from test_robot import ROOT, _need_robot, _one_line

from lutgen import InputError

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("robot_ready")]


@pytest.fixture(scope="module")
def robot_ready():
    _need_robot()


def _cli(*argv):
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "lutserve.cli", "robot-init", *argv], env=e,
                          capture_output=True, text=True, timeout=300)


# --- the G1 back from its model ----------------------------------------------

# robot-init's rules against the hand-written G1 file: the names exactly,
# the sole to 1 mm, the posture to 0.03 rad, the times to 5 ms (but the
# weight shift's, below), the lengths to 2 cm (L_max 0.32 against 0.30: the rule is 30 deg of the
# 0.641 m hip-to-ankle leg, the file's 0.6 m was rounded)
_TOL = {"z_c": 0.0, "T_min": 0.0, "T_max": 0.0, "L_max": 0.02, "Ly_min": 0.0,
        "Ly_max": 0.02, "w_d": 0.01, "swing_height": 0.0, "touchdown_lead": 0.0,
        "control_hz": 0.0, "shift_inset": 0.001, "lift_time": 0.005,
        "swing_sink": 0.001, "min_left": 0.005}


def test_robot_init_on_the_g1_gives_its_robot_file_within_tolerances():
    from lutserve.sim.robot import load_robot, robot_init

    got = robot_init("unitree_g1")
    g1 = load_robot("unitree_g1")
    v = got.values
    assert (v["pelvis"], v["torso"]) == (g1.bodies["pelvis"], g1.bodies["torso"])
    for s in ("left", "right"):
        assert v[f"{s}_foot_body"] == g1.bodies[f"{s}_foot_body"]
    assert v["keyframe"] == g1.model["keyframe"] == "stand"
    # the G1's foot sites sit at the foot bodies' origins: the same frame
    assert np.allclose(v["sole"], g1.sole, atol=1e-3)
    assert v["posture"].keys() == g1.posture.keys()
    assert max(abs(v["posture"][j] - g1.posture[j]) for j in g1.posture) < 0.03
    assert v["min_width"] == g1.min_width
    for k, tol in _TOL.items():
        assert abs(v[k] - g1.gait[k]) <= tol + 1e-12, (k, v[k], g1.gait[k])
    # the weight shift is longer than the G1's hand-tuned 0.8 s on purpose:
    # 4 T_c, as 3.1 T_c felled the H1
    assert v["shift_time"] == round(4.0 * math.sqrt(0.65 / 9.81), 3) > g1.gait["shift_time"]
    # and its table config matches tables/g1.toml's [params] as closely
    cfg = tomllib.loads(got.table_file)["params"]
    ref = tomllib.loads((ROOT / "tables" / "g1.toml").read_text())["params"]
    for k in ("z_c", "T_sd", "v_d", "T_min", "T_max"):
        assert cfg[k] == ref[k], k


def test_the_model_reading_gives_the_g1_what_its_file_named_by_hand():
    """The leg joints from the tree are the ones the names "hip", "knee",
    "ankle" picked; the torques the file overrides are its own."""
    from lutserve.sim.robot import load_robot
    from lutserve.sim.robot._model import model_of, read_model

    spec = load_robot("unitree_g1")
    m = model_of(spec)
    rm = read_model(m, spec)
    legs = {m.joint(j).name for s in rm.legs for j in rm.legs[s]}
    named = {m.joint(j).name for j in range(1, m.njnt)
             if any(k in m.joint(j).name for k in ("hip", "knee", "ankle"))}
    assert legs == named and len(legs) == 12
    assert rm.act_dof.tolist() == list(range(6, m.nv))
    knee = m.actuator("left_knee_joint").id
    assert rm.tau_max[knee] == 139.0 and rm.tau_max.min() == 25.0
    # four sole points a foot, 5 mm under the contact spheres' centres
    for s in ("left", "right"):
        assert rm.points[s].shape == (4, 3) and np.allclose(rm.points[s][:, 2], -0.035)


# --- the Booster T1, shipped as robot-init writes it -------------------------

def test_the_shipped_t1_files_are_exactly_what_robot_init_writes(tmp_path):
    r = _cli("booster_t1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "z_c" in r.stdout and "where" not in r.stderr
    shipped = ROOT / "lutserve" / "sim" / "robots" / "booster_t1.toml"
    assert (tmp_path / "booster_t1.toml").read_text() == shipped.read_text()
    assert (tmp_path / "booster_t1.table.toml").read_text() == \
        (ROOT / "tables" / "t1.toml").read_text()


def test_the_t1_reads_its_torques_and_box_soles_from_its_model():
    from lutserve.sim.robot import load_robot
    from lutserve.sim.robot._model import model_of, read_model

    spec = load_robot("booster_t1")
    assert spec.torque == {} and spec.default_torque is None
    m = model_of(spec)
    rm = read_model(m, spec)
    # actuatorfrcrange in t1.xml: knees 60, ankle pitch 20, ankle roll 15 N m
    assert rm.tau_max[m.actuator("Left_Knee_Pitch").id] == 60.0
    assert rm.tau_max[m.actuator("Left_Ankle_Roll").id] == 15.0
    # the foot box (0.1115 x 0.05 x 0.015 at x 0.01, z -0.015): its bottom corners
    pts = rm.points["left"]
    assert pts.shape == (4, 3) and np.allclose(pts[:, 2], -0.03)
    assert np.allclose(sorted(set(np.round(pts[:, 0], 4))), [0.01 - 0.1115, 0.01 + 0.1115])
    assert [m.joint(j).name for j in rm.legs["left"]] == [
        "Left_Hip_Pitch", "Left_Hip_Roll", "Left_Hip_Yaw", "Left_Knee_Pitch",
        "Left_Ankle_Pitch", "Left_Ankle_Roll"]


@pytest.fixture(scope="module")
def t1_table(tmp_path_factory):
    """tables/t1.toml on a coarse grid (as test_robot's G1 table)."""
    from test_robot import _small_toml

    from lutgen import generate, parse_config

    raw = tomllib.loads(_small_toml(ROOT / "tables" / "t1.toml"))
    out = tmp_path_factory.mktemp("t1") / "t1.zarr"
    generate(parse_config(raw), out, workers=1, progress=False)
    return out


def test_the_t1_walks_10_s_from_its_derived_files(t1_table):
    from lutserve import Policy
    from lutserve.sim.robot import check_table, load_robot, simulate_robot

    spec = load_robot("booster_t1")
    pol = Policy.open(t1_table)
    check_table(spec, pol.params)
    r = simulate_robot(spec, "policy", params=pol.params, policy=pol, seconds=10.0)
    assert not r.fell and r.steps >= 20
    err = np.linalg.norm(r.log["touchdowns"][:, 2:] - r.log["planned"], axis=1)
    assert err.max() < 0.03
    # the LIP's own mean speed on the gait, 2 x_d / T_sd, within 15%
    lip = 2 * pol.params.x_d[0] / pol.params.T_sd
    assert abs(r.mean_speed - lip) < 0.15 * lip, (r.mean_speed, lip)


# --- a robot no file describes ----------------------------------------------

def test_an_unseen_biped_with_a_passive_hand_walks(tmp_path):
    """Written for this test: box soles, an unactuated wrist with a finger
    coupled to it by an equality, its floor named "ground", joint names no
    shipped robot uses."""
    from lutgen import parse_config
    from lutserve.sim.robot import load_robot, robot_init, simulate_robot
    from lutserve.sim.robot._model import model_of, read_model

    res = robot_init(biped(tmp_path, passive_hand=True, coupled="joint"))
    rf, tf = res.write(tmp_path / "out")
    spec = load_robot(rf)
    rm = read_model(model_of(spec), spec)
    m = rm.m
    assert m.joint("wrist").dofadr[0] not in rm.act_dof
    cfg = parse_config(tomllib.loads(tf.read_text()))
    r = simulate_robot(spec, "holistic", params=cfg.params, seconds=4.0)
    assert not r.fell and r.steps >= 8, r.summary()
    # the finger followed its wrist at half the angle
    d = r.final_qpos
    w, k = m.joint("wrist").qposadr[0], m.joint("knuckle").qposadr[0]
    assert abs(d[k] - 0.5 * d[w]) < 1e-3, (d[k], d[w])


def test_five_joint_legs_and_capsule_soles_are_read(tmp_path):
    from lutserve.sim.robot import load_robot, robot_init
    from lutserve.sim.robot._model import model_of, read_model

    rf, _ = robot_init(biped(tmp_path, joints=5, foot="capsule")).write(tmp_path / "out")
    spec = load_robot(rf)
    rm = read_model(model_of(spec), spec)
    assert [rm.m.joint(j).name for j in rm.legs["left"]] == [
        "LHipYaw", "LHipRoll", "LHipPitch", "LKnee", "LAnklePitch"]
    # the capsules' lowest points: toe and heel along x, the heel bar's ends
    pts = rm.points["left"]
    assert np.allclose(pts[:, 2], -0.042)
    assert np.allclose(sorted(map(tuple, np.round(pts[:, :2], 4))),
                       [(-0.06, -0.03), (-0.06, 0.0), (-0.06, 0.03), (0.11, 0.0)])


def test_soles_that_collide_only_in_explicit_pairs_are_found(tmp_path):
    """A model whose geoms have no contact bits and list their floor contacts
    as pairs (as Menagerie's Apptronik Apollo does): the pair's friction is
    the sole's."""
    from lutserve.sim.robot import load_robot, robot_init
    from lutserve.sim.robot._model import model_of, read_model

    rf, _ = robot_init(biped(tmp_path, pairs=True)).write(tmp_path / "out")
    spec = load_robot(rf)
    rm = read_model(model_of(spec), spec)
    assert rm.points["left"].shape == (4, 3) and rm.floor_friction == 0.9
    assert spec.bodies["left_foot_body"] == "left_foot"


# --- what a model cannot give -------------------------------------------------

@pytest.mark.parametrize("kw, words", [
    ({"free": False}, "no floating base"),
    ({"legs": 1}, "no two feet"),
    ({"joints": 4}, "a leg must be 5-7 hinge joints"),
    ({"foot": "none"}, "no two feet"),
    ({"ranges": False}, "has no force range"),
    ({"passive_hand": True, "coupled": "connect"}, "closed kinematic chains"),
])
def test_a_model_missing_a_piece_is_one_line_naming_it(tmp_path, kw, words):
    xml = biped(tmp_path, **kw)
    _one_line(_cli(xml, "--out", str(tmp_path / "out")), 1, words)
    assert not (tmp_path / "out").exists()


def test_the_missing_pieces_name_the_key_to_set(tmp_path):
    from lutserve.sim.robot import RobotError, robot_init

    with pytest.raises(RobotError, match=r"\[actuators\]\.torque"):
        robot_init(biped(tmp_path, ranges=False))
    with pytest.raises(RobotError, match=r"\[bodies\]\.left_foot_body"):
        robot_init(biped(tmp_path, legs=1))


def test_a_robot_file_with_a_bad_xml_model_is_refused(tmp_path):
    from lutserve.sim.robot import RobotError, load_robot
    from lutserve.sim.robot._model import model_of

    text = (ROOT / "lutserve" / "sim" / "robots" / "booster_t1.toml").read_text()
    p = tmp_path / "t1.toml"
    p.write_text(text.replace('menagerie = "booster_t1"', f'xml = "{tmp_path / "no.xml"}"'))
    with pytest.raises(RobotError, match="cannot load .*no.xml"):
        model_of(load_robot(p))
    p.write_text(text.replace('menagerie = "booster_t1"', "xml = 3"))
    with pytest.raises(InputError, match="xml must be str"):
        load_robot(p)


def test_bad_robot_init_options_are_refused(tmp_path):
    r = _cli("booster_t1", "--out", str(tmp_path), "--v-d", "-1")
    assert r.returncode == 2 and "--v-d" in r.stderr
    r = _cli("booster_t1", "--out", str(tmp_path), "--v-d", "nan")
    assert r.returncode == 2 and "--v-d" in r.stderr
    r = _cli("booster_t1")
    assert r.returncode == 2 and "--out" in r.stderr
    _one_line(_cli("no_such_robot", "--out", str(tmp_path)), 1, "no_such_robot")
    _one_line(_cli("booster_t1", "--out", str(tmp_path), "--scene", "moon"), 1, "moon")
    _one_line(_cli(str(tmp_path / "missing.xml"), "--out", str(tmp_path)), 1, "missing.xml")
    blocked = tmp_path / "file"
    blocked.write_text("")
    _one_line(_cli("booster_t1", "--out", str(blocked)), 2, "cannot write")
    from lutserve.sim.robot import robot_init

    with pytest.raises(InputError, match="v-d must be"):
        robot_init("booster_t1", v_d=math.inf)


def test_a_robot_file_naming_what_the_model_lacks_is_refused(tmp_path):
    from lutserve.sim.robot import load_robot
    from lutserve.sim.robot._model import model_of, read_model

    text = (ROOT / "lutserve" / "sim" / "robots" / "booster_t1.toml").read_text()
    for old, new, words in (('keyframe = "home"', 'keyframe = "crouch"', "no keyframe 'crouch'"),
                            ('scene = "scene"', 'scene = "scene"\nfloor = "ice"', "no geom 'ice'"),
                            ('torso = "Trunk"', 'torso = "Chest"', "no body 'Chest'"),
                            ("[gait]", '[legs]\nleft = ["Left_Hip_Pitch", "a", "b", "c", "d"]\n'
                             'right = ["Left_Hip_Pitch", "a", "b", "c", "d"]\n[gait]',
                             "no joints ['a', 'b', 'c', 'd']")):
        p = tmp_path / "t1.toml"
        p.write_text(text.replace(old, new))
        spec = load_robot(p)
        with pytest.raises(InputError, match=words.replace("[", r"\[")):
            read_model(model_of(spec), spec)


def test_dampers_that_stop_a_joint_within_five_ticks_are_cancelled(tmp_path):
    """The Apptronik Apollo's rule (lutserve/sim/robot/_wholebody.py): a
    damper whose M_ii / D_i is under 5 control ticks is cancelled by its
    motor, a slower one is left to act, and a robot with neither (the G1)
    takes the QP's path without any."""
    import mujoco

    from lutserve.sim.robot import load_robot
    from lutserve.sim.robot._model import model_of, read_model
    from lutserve.sim.robot._wholebody import WholeBody, _stiff_dampers

    dt = 0.004
    for damping, cancelled in ((1e-4, False), (200.0, True)):
        m = mujoco.MjModel.from_xml_path(biped(tmp_path, damping=damping))
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        dofs = np.arange(6, m.nv)
        c = _stiff_dampers(m, M, dofs, dt)
        assert c.shape == (m.nv - 6,)
        assert np.all(c == (damping if cancelled else 0.0)), (damping, c)
    # the G1 has no dampers: nothing is cancelled, and the QP never adds one
    spec = load_robot("unitree_g1")
    rm = read_model(model_of(spec), spec)
    d = mujoco.MjData(rm.m)
    mujoco.mj_resetDataKeyframe(rm.m, d, 0)
    wb = WholeBody(rm, d, d.qpos.copy())
    wb.begin(dt)
    assert wb.cancel is None
