"""`lutserve robot`: the Unitree G1 (MuJoCo Menagerie) walking with the plan,
real MuJoCo physics on the real model. With CI=true these never skip."""

import json
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from _cli import error_lines

from lutgen import InputError, TableError

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "menagerie"


def _need_robot():
    try:
        import daqp  # noqa: F401
        import mujoco  # noqa: F401
        import mujoco_menagerie  # noqa: F401
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("the robot extra is installed by scripts/check")
        pytest.skip("pip install 'steptiming-lut[robot]'")
    if not os.environ.get("MENAGERIE_ROOT"):
        if SHARED.is_dir():
            os.environ["MENAGERIE_ROOT"] = str(SHARED)
        elif os.environ.get("CI") == "true":
            pytest.fail("CI needs MENAGERIE_ROOT (scripts/check sets it)")
        else:
            pytest.skip("no local Menagerie copy (MENAGERIE_ROOT)")


# slow: deselected by `bash scripts/check --fast`
pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("robot_ready")]


@pytest.fixture(scope="module")
def robot_ready():
    _need_robot()


@pytest.fixture(scope="module")
def g1_table(tmp_path_factory):
    """A small G1 table: the shipped config's params and box on a coarse grid."""
    from lutgen import generate, parse_config

    raw = tomllib.loads(_small_toml())
    out = tmp_path_factory.mktemp("g1") / "g1.zarr"
    generate(parse_config(raw), out, workers=1, progress=False)
    return out


def _small_toml(config: Path = ROOT / "tables" / "g1.toml") -> str:
    raw = tomllib.loads(config.read_text())
    for key, num in (("x", 13), ("xdot", 19), ("y", 10), ("ydot", 14)):
        raw["grid"][key]["num"] = num
    raw["store"]["chunks"] = [13, 19, 10, 14]
    raw["touchdown"]["num"] = [101, 101]
    lines = []
    for section, body in (("params", raw["params"]),
                          *((f"grid.{k}", v) for k, v in raw["grid"].items()),
                          ("store", raw["store"]), ("touchdown", raw["touchdown"])):
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def _cli(*argv, env=None, timeout=600):
    e = dict(os.environ if env is None else env)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "lutserve.cli", "robot", *argv], env=e,
                          capture_output=True, text=True, timeout=timeout)


def _one_line(r, code, *words):
    assert r.returncode == code, (r.stdout, r.stderr)
    lines = error_lines(r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


# --- the robot file ------------------------------------------------------------

def test_the_shipped_robot_file_reads():
    from lutserve.sim.robot import load_robot, robot_names

    assert "unitree_g1" in robot_names()
    spec = load_robot("unitree_g1")
    assert spec.model["menagerie"] == "unitree_g1" and len(spec.posture) == 6
    assert spec.torque["knee"] == 139.0 and spec.default_torque == 25.0
    assert spec.gait["z_c"] == 0.65 and spec.sole.shape == (3,)


def _robot_file(tmp_path, edit):
    text = (ROOT / "lutserve" / "sim" / "robots" / "unitree_g1.toml").read_text()
    p = tmp_path / "bad.toml"
    p.write_text(edit(text))
    return p


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.replace('pelvis = "pelvis"', ""), "missing key 'pelvis'"),
    (lambda s: s.replace("knee = 139.0", 'knee = "strong"'), "knee must be"),
    (lambda s: s.replace("default_torque = 25.0", "default_torque = -1.0"),
     "default_torque must be a positive"),
    (lambda s: s.replace("left_knee_joint = 0.7", "left_knee_joint = nan"),
     "left_knee_joint must be an angle"),
    (lambda s: s.replace('keyframe = "stand"', "keyframe = 3"), "keyframe must be str"),
    (lambda s: s.replace('right_foot = "right_foot"', ""), "give both left_foot and right_foot"),
    (lambda s: s.replace("shift_time = 0.8 ", "shift_time = -0.8 "),
     "shift_time must be a positive"),
    (lambda s: s.replace("min_left = 0.03 ", "min_left = inf "), "min_left must be a positive"),
    (lambda s: s.replace("sole = [0.035, 0.0, -0.035]", "sole = [0.035, nan, -0.035]"),
     "sole must be"),
    (lambda s: s + '[legs]\nleft = ["a", "b"]\nright = []\n', "[legs].left must list 5-7"),
    (lambda s: "actuators = 3\n" + s.replace("[actuators]", "[motors]"),
     "actuators must be a table"),
    (lambda s: s.replace("z_c = 0.65", "z_c = -1.0"), "z_c must be a positive"),
    (lambda s: s.replace("T_min = 0.3 ", "T_min = 0.9 "), "T_min must be < T_max"),
    (lambda s: s.replace("[gait]", "[gait"), "not valid TOML"),
    (lambda s: s.replace("sole = [0.035, 0.0, -0.035]", "sole = [0.0, -0.035]"), "sole must be"),
    (lambda s: s.replace("touchdown_lead = 0.06 ", "touchdown_lead = -0.01 "),
     "touchdown_lead must be in [0, T_min)"),
    (lambda s: s.replace("touchdown_lead = 0.06 ", "touchdown_lead = 0.3 "),
     "touchdown_lead must be in [0, T_min)"),
    (lambda s: s.replace("touchdown_lead = 0.06 ", "touchdown_lead = nan "),
     "touchdown_lead must be in [0, T_min)"),
    (lambda s: s.replace("touchdown_lead = 0.06 ", 'touchdown_lead = "soon" '),
     "touchdown_lead must be"),
])
def test_bad_robot_files_are_refused(tmp_path, edit, words):
    from lutserve.sim.robot import load_robot

    with pytest.raises(InputError, match=re.escape(words)):
        load_robot(_robot_file(tmp_path, edit))


def test_bad_robot_file_on_the_command_line_is_one_line(tmp_path, g1_table):
    bad = _robot_file(tmp_path, lambda s: s.replace('torso = "torso_link"', ""))
    _one_line(_cli("--robot", str(bad), "--table", str(g1_table)), 2, "missing key 'torso'")
    _one_line(_cli("--robot", "no_such_robot", "--table", str(g1_table)), 2, "unknown robot")
    nojoint = _robot_file(tmp_path, lambda s: s.replace("right_knee_joint =", "tail_joint ="))
    _one_line(_cli("--robot", str(nojoint), "--table", str(g1_table), "--seconds", "0.1"), 2,
              "no joints ['tail_joint']")


@pytest.mark.parametrize("argv, words", [
    (["--seconds", "0"], "--seconds"), (["--seconds", "nan"], "--seconds"),
    (["--controller", "dcm"], "--controller"), (["--seed", "x"], "--seed")])
def test_bad_options_are_refused(argv, words, g1_table):
    r = _cli("--table", str(g1_table), *argv)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_json_it_cannot_write_is_one_line(g1_table):
    _one_line(_cli("--table", str(g1_table), "--seconds", "0.2", "--json", "/proc/x/run.json"),
              1, "/proc/x/run.json", "No such file or directory")


@pytest.mark.parametrize("push", ["1,0.1,200", "1,0,200,0", "x,0.1,1,1", "1,0.1,nan,0",
                                  "-1,0.1,1,1"])
def test_bad_pushes_are_refused(push, g1_table):
    _one_line(_cli("--table", str(g1_table), f"--push={push}"), 2, "--push")


def test_a_missing_model_is_one_line(tmp_path, g1_table):
    env = dict(os.environ, MENAGERIE_ROOT=str(tmp_path))
    _one_line(_cli("--table", str(g1_table), "--seconds", "0.1", env=env), 1,
              "cannot load the model 'unitree_g1'", str(tmp_path))


def test_a_table_for_another_robot_is_refused(table_3d, paper_small_table):
    _one_line(_cli("--table", str(table_3d)), 1, "built for another robot", "z_c 1.0 != 0.65")
    _one_line(_cli("--table", str(paper_small_table)), 1, "needs a 3-D table")


# --- the walk ------------------------------------------------------------------

def _run(g1_table, controller="holistic", **kw):
    from lutserve import Policy
    from lutserve.sim.robot import load_robot, simulate_robot

    pol = Policy.open(g1_table)
    return simulate_robot(load_robot("unitree_g1"), controller, params=pol.params,
                          policy=pol if controller == "policy" else None, **kw)


def test_the_same_seed_walks_the_same_and_stance_switches_on_contact(g1_table):
    a = _run(g1_table, seconds=2.4, seed=3)
    b = _run(g1_table, seconds=2.4, seed=3)
    c = _run(g1_table, seconds=2.4, seed=4)
    for k in ("com", "com_vel", "stance", "land", "touchdowns"):
        assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k
    assert not np.array_equal(a.log["com"][:100], c.log["com"][:100])
    assert a.steps >= 2
    # every stance switch is a touchdown the contacts reported, at its tick
    st = a.log["stance"]
    switch_t = a.log["t"][1:][np.diff(st) != 0]
    td = a.log["touchdowns"]
    assert len(switch_t) == len(td) or len(switch_t) == len(td) - (a.fell or 0)
    np.testing.assert_allclose(switch_t, td[:len(switch_t), 0], atol=0.0041)
    # and not on the clock: at some touchdowns the plan still had time left
    before = np.searchsorted(a.log["t"], td[:, 0]) - 1
    assert (a.log["T_s0"][before] > 0.01).any(), a.log["T_s0"][before]
    summary = a.summary()
    json.dumps(summary)
    assert set(summary) >= {"fell", "t_fall", "mean_speed", "steps", "live_share", "lead_share",
                            "tick_us", "realtime_factor"}


def test_the_policy_controller_answers_from_the_table(g1_table):
    r = _run(g1_table, "policy", seconds=2.4)
    assert 0.0 <= r.live_share < 1.0 and r.steps >= 2
    assert r.tick_us["mean"] > 0


def test_a_push_it_cannot_survive_is_reported_not_raised(g1_table, tmp_path):
    out = tmp_path / "run.json"
    r = _cli("--table", str(g1_table), "--controller", "fixed-timing", "--seconds", "3",
             "--push", "1.0,0.1,1500,0", "--json", str(out))
    assert r.returncode == 0, r.stderr
    got = json.loads(out.read_text())
    assert got["fell"] is True and 1.0 < got["t_fall"] <= 3.0
    assert math.isfinite(got["mean_speed"]) and got["tick_us"]["max"] > 0


def test_the_trace_has_its_columns_one_row_a_tick(g1_table, tmp_path):
    import csv

    out = tmp_path / "trace.csv"
    r = _cli("--table", str(g1_table), "--seconds", "2.4", "--trace", str(out),
             "--push", "1.6,0.1,0,-60")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["trace"] == str(out)
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["t", "com_x", "com_y", "com_z", "vx", "vy", "yaw", "stance", "T_s0",
                       "T_s1", "source", "cmd_vx", "cmd_vy", "cmd_wz"]
    assert {row[11] for row in rows[1:]} == {"nan"}  # no commands: none in force
    body = rows[1:]
    assert len(body) == 600  # 2.4 s at 250 Hz
    t = np.array([float(row[0]) for row in body])
    assert t[0] == 0.0 and np.allclose(np.diff(t), 0.004)
    num = np.array([[float(v) for v in row[1:7] + row[8:10]] for row in body])
    assert np.isfinite(num[:, :6]).all() and (num[:, 2] > 0.4).all()  # the CoM stays up
    assert abs(num[:, 5]).max() < 0.1  # walking straight ahead: the heading stays near 0
    assert {row[7] for row in body} == {"right", "left"}  # it stepped
    # no plan during the weight shift (NaN, "none"), the table's after it
    planned = np.isfinite(num[:, 6])
    assert 0 < planned.sum() < len(body) and planned[-1]
    assert all((row[10] == "none") != p for row, p in zip(body, planned, strict=True))
    assert {row[10] for row in body} <= {"none", "table", "live"}
    assert "table" in {row[10] for row in body}
    # the same as the run's own log (Python's simulate_robot, the same walk)
    from lutserve.sim.robot import RobotPush

    run = _run(g1_table, "policy", seconds=2.4, pushes=(RobotPush(1.6, 0.1, 0.0, -60.0),))
    tr = run.trace()
    assert list(tr) == list(run.TRACE_COLUMNS)
    assert np.array_equal(tr["com_y"], num[:, 1])
    assert np.array_equal(tr["T_s0"], num[:, 6], equal_nan=True)


@pytest.mark.parametrize("trace, words", [("trace.txt", "give OUT.csv"),
                                          ("nowhere/trace.csv", "no such folder")])
def test_a_bad_trace_path_is_one_line_before_the_walk(g1_table, tmp_path, trace, words):
    _one_line(_cli("--table", str(g1_table), "--trace", str(tmp_path / trace)), 2, words)


def test_no_nan_in_the_log_before_a_fall(g1_table):
    from lutserve.sim.robot import RobotPush

    r = _run(g1_table, seconds=2.5, pushes=(RobotPush(1.0, 0.1, 0.0, -1500.0),))
    assert r.fell
    for k in ("com", "com_vel", "land"):
        assert np.isfinite(r.log[k]).all(), k


def test_unknown_controller_and_bad_seconds_are_refused(g1_table):
    with pytest.raises(InputError, match="controller must be"):
        _run(g1_table, "dcm")
    with pytest.raises(InputError, match="seconds must be"):
        _run(g1_table, seconds=float("nan"))
    with pytest.raises(TableError):
        from lutgen import LipParams3D
        from lutserve.sim.robot import check_table, load_robot
        check_table(load_robot("unitree_g1"), LipParams3D())


def test_figures_are_written(g1_table, tmp_path):
    pytest.importorskip("matplotlib")
    r = _cli("--table", str(g1_table), "--seconds", "1.5", "--figures", str(tmp_path / "f"))
    assert r.returncode == 0, r.stderr
    png = tmp_path / "f" / "robot_policy.png"
    assert json.loads(r.stdout)["figure"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_policy_walks_10_s_at_the_tables_speed_landing_on_the_plan(g1_table):
    r = _run(g1_table, "policy", seconds=10.0, seed=0)
    assert not r.fell, r.t_fall
    # 2.5 steps a second at T_sd = 0.4 s, less the 0.8 s weight shift
    assert r.steps >= 20
    # the LIP's own mean speed at v_d = 0.3 m/s is 0.25 m/s (2 x_d / T_sd):
    # within 15% of v_d either way
    assert 0.85 * 0.3 <= r.mean_speed <= 1.15 * 0.3, r.mean_speed
    err = np.linalg.norm(r.log["touchdowns"][:, 2:] - r.log["planned"], axis=1)
    assert err.max() < 0.03, err.max()
    # the stance foot is where the LIP was told it is: no slip
    assert np.isfinite(r.log["com"]).all() and r.live_share < 0.5


def test_a_video_is_a_gif_of_the_walk(g1_table, tmp_path):
    out = tmp_path / "walk.gif"
    r = _cli("--table", str(g1_table), "--controller", "fixed-timing", "--seconds", "0.4",
             "--video", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["video"] == str(out)
    from PIL import Image

    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (320, 240)
        assert im.n_frames == 10  # 0.4 s at 25 frames/s
        im.seek(5)
        # a robot on a floor, not a blank frame
        assert np.asarray(im.convert("L")).std() > 10


def test_a_bad_video_path_is_one_line(g1_table, tmp_path):
    _one_line(_cli("--table", str(g1_table), "--seconds", "0.2", "--video",
                   str(tmp_path / "walk.mp4")), 2, "--video writes a GIF")


def test_push_survival_refuses_bad_arguments(g1_table):
    from lutserve import Policy
    from lutserve.sim.robot import load_robot, push_survival

    pol = Policy.open(g1_table)
    for phase in (-0.1, 1.0, float("nan")):
        with pytest.raises(InputError, match="phase must be"):
            push_survival(load_robot("unitree_g1"), "policy", params=pol.params, policy=pol,
                          direction=0.0, phase=phase)
    for kw, words in (({"direction": float("nan")}, "direction must be"),
                      ({"tol": 0.0}, "tol must be"), ({"max_impulse": -1.0}, "max_impulse"),
                      ({"duration": float("inf")}, "duration must be")):
        args = {"direction": 0.0, **kw}
        with pytest.raises(InputError, match=words):
            push_survival(load_robot("unitree_g1"), "policy", params=pol.params, policy=pol,
                          phase=0.2, **args)


@pytest.mark.parametrize("direction, impulse", [("forward", 26.5), ("outward", 26.5)])
def test_the_policy_walks_through_a_push_that_fells_fixed_timing(g1_table, direction, impulse):
    """A 0.1 s push at 20% of a left stance. On this table the policy walks
    through 25 and 28 N s forward and outward; fixed timing falls from
    25 N s in both (benchmarks/robot_push.py maps the whole range on
    tables/g1.zarr)."""
    from lutserve import Policy
    from lutserve.sim.robot import PUSH_DIRECTIONS, load_robot, push_survival

    pol = Policy.open(g1_table)
    got = {}
    for ctrl in ("policy", "fixed-timing"):
        # the bisection on [0, impulse] to a tolerance of impulse is one
        # trial: impulse when the robot walks through it, else 0
        got[ctrl], _ = push_survival(load_robot("unitree_g1"), ctrl, params=pol.params,
                                     policy=pol if ctrl == "policy" else None,
                                     direction=PUSH_DIRECTIONS[direction], phase=0.2,
                                     max_impulse=impulse, tol=impulse)
    assert got == {"policy": impulse, "fixed-timing": 0.0}


def _late_outward_push(g1_table, spec, controller):
    """A walk with a 15 N s push outward at 80% of its first left stance
    after 3 s (the cell of benchmarks/robot_push.py where a plan brings the
    touchdown forward most)."""
    from lutserve import Policy
    from lutserve.sim.robot import RobotPush, simulate_robot

    pol = Policy.open(g1_table)
    kw = {"params": pol.params, "policy": pol if controller == "policy" else None}
    td = simulate_robot(spec, controller, seconds=4.2, **kw).log["touchdowns"]
    k = np.nonzero((td[:, 0] >= 3.0) & (td[:, 1] == 1.0))[0][0]
    onset = td[k, 0] + 0.8 * (td[k + 1, 0] - td[k, 0])
    return simulate_robot(spec, controller, seconds=onset + 0.6,
                          pushes=(RobotPush(onset, 0.1, 0.0, -150.0),), **kw)


def _brought_forward(r, lead):
    """Ticks whose T_s0 is below both the last tick's less a tick and the
    lead: a touchdown brought forward to less than the lead from now."""
    t, T0, st = r.log["t"], r.log["T_s0"], r.log["stance"]
    dt = t[1] - t[0]
    same = (st[1:] == st[:-1]) & np.isfinite(T0[:-1])
    return same & (T0[1:] < np.minimum(T0[:-1] - dt, lead) - 1e-9)


def test_the_touchdown_lead_holds_off_a_touchdown_a_plan_brings_forward(g1_table, tmp_path):
    from lutserve.sim.robot import load_robot

    spec = load_robot("unitree_g1")
    lead = spec.gait["touchdown_lead"]
    off = load_robot(_robot_file(tmp_path, lambda s: s.replace("touchdown_lead = 0.06 ",
                                                               "touchdown_lead = 0.0 ")))
    assert lead == 0.06 and off.gait["touchdown_lead"] == 0.0
    free = _late_outward_push(g1_table, off, "policy")
    held = _late_outward_push(g1_table, spec, "policy")
    # without the lead the plan lands the foot sooner than 0.06 s from now
    assert _brought_forward(free, lead).any() and free.lead_share == 0.0
    # with it, never: the ticks it replaced are the ones it reports
    assert not _brought_forward(held, lead).any()
    assert held.log["led"].any() and held.lead_share == held.log["led"][
        held.log["t"] >= 0.8].mean()
    # fixed timing never brings a touchdown forward: the lead changes no bit
    a = _late_outward_push(g1_table, off, "fixed-timing")
    b = _late_outward_push(g1_table, spec, "fixed-timing")
    assert b.lead_share == 0.0
    for k in ("com", "com_vel", "T_s0", "land", "touchdowns"):
        assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k


def test_a_bad_video_rate_is_refused(g1_table, tmp_path):
    r = _cli("--table", str(g1_table), "--video", str(tmp_path / "w.gif"), "--video-fps", "0")
    assert r.returncode == 2 and "--video-fps" in r.stderr, r.stderr
    _one_line(_cli("--table", str(g1_table), "--seconds", "0.2", "--video",
                   str(tmp_path / "w.gif"), "--video-fps", "500"), 2, "video_fps must be")


# --- the push the plan is told of (--push-model) -------------------------------

def test_the_push_model_sees_no_push_in_an_unpushed_walk(g1_table):
    """Unpushed, the estimate never crosses its threshold (the touchdowns'
    jolts are skipped), so the walk is the paper's plan's, tick for tick."""
    a = _run(g1_table, "policy", seconds=5.0, seed=2)
    b = _run(g1_table, "policy", seconds=5.0, seed=2, push_model=0.1)
    assert b.pushed_share == 0.0 and b.push_model == 0.1 and a.push_model is None
    assert np.isnan(b.log["push"]).all() and b.log["push"].shape == (len(b.log["t"]), 3)
    for k in ("com", "com_vel", "T_s0", "land", "touchdowns"):
        assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k
    assert b.summary()["push_model"] == {"duration": 0.1, "pushed_share": 0.0, "tick_us": None}
    assert "push_model" not in a.summary()


def test_a_told_plan_sees_the_push_and_lands_after_it(g1_table):
    """A late 15 N s outward push: the estimate is the push's force per
    unit mass within a tick or two of its start, and the plan told of it
    is not the paper's."""
    from lutserve import Policy
    from lutserve.sim.robot import RobotPush, load_robot, simulate_robot
    from lutserve.sim.robot._model import model_of

    spec = load_robot("unitree_g1")
    m = model_of(spec)
    mass = float(m.body_subtreemass[m.jnt_bodyid[0]])
    pol = Policy.open(g1_table)
    onset = 3.3
    r = simulate_robot(spec, "policy", params=pol.params, policy=pol, seconds=onset + 1.0,
                       pushes=(RobotPush(onset, 0.1, 0.0, -150.0),), push_model=0.1)
    t, push = r.log["t"], r.log["push"]
    seen = np.isfinite(push[:, 2])
    first = t[seen][0]
    assert onset <= first <= onset + 0.0081
    during = seen & (t > first + 0.01) & (t < onset + 0.095)
    assert during.any()
    # the floor's force explains the rest of the CoM's acceleration
    assert np.abs(push[during, 1] + 150.0 / mass).max() < 0.2
    assert np.abs(push[during, 0]).max() < 0.2
    assert 0 < r.pushed_share < 0.2
    # the cost of the told ticks is of those ticks: within the walk's range
    told = r.pushed_tick_us
    assert told is not None and told.keys() == r.tick_us.keys()
    assert 0 < told["mean"] <= told["max"] <= r.tick_us["max"]
    # until the push is seen the walk is the paper plan's; then the plan differs
    r0 = simulate_robot(spec, "policy", params=pol.params, policy=pol, seconds=onset + 1.0,
                        pushes=(RobotPush(onset, 0.1, 0.0, -150.0),))
    k = int(np.argmax(seen))
    assert np.array_equal(r.log["T_s0"][:k], r0.log["T_s0"][:k], equal_nan=True)
    assert r.log["T_s0"][k] != r0.log["T_s0"][k]


@pytest.mark.parametrize("value", ["0", "-0.1", "nan", "x", "1.5", "0.35"])
def test_a_bad_push_model_is_refused(value, g1_table):
    r = _cli("--table", str(g1_table), "--seconds", "0.2", f"--push-model={value}")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "--push-model" in r.stderr or "push model's duration must be" in \
        error_lines(r.stderr)[-1], r.stderr


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, 2.0, "0.1", 0.35])
def test_simulate_robot_refuses_a_bad_push_model(value, g1_table):
    from lutgen import InputError

    with pytest.raises(InputError, match="push model's duration"):
        _run(g1_table, seconds=0.2, push_model=value)


@pytest.mark.parametrize("value", [0.0, math.nan, 0.35])
def test_push_survival_refuses_a_bad_push_model(value, g1_table):
    from lutgen import InputError
    from lutserve import Policy
    from lutserve.sim.robot import load_robot, push_survival

    pol = Policy.open(g1_table)
    with pytest.raises(InputError, match="push model's duration"):
        push_survival(load_robot("unitree_g1"), "policy", params=pol.params, policy=pol,
                      direction=0.0, phase=0.5, push_model=value)
