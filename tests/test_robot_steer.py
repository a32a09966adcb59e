"""Steering (`lutserve robot --command`): the commands, their schedule and
heading, the speed conversion against the LIP itself, and the G1 in MuJoCo
following them on a small steered table (real physics, the real model)."""

import csv
import json
import math
import tomllib

import numpy as np
import pytest
from test_robot import _cli, _need_robot, _one_line, _small_toml

from lutgen import InputError, LipParams3D, solve_holistic_3d
from lutserve.sim.robot import RobotCommand, Steering, gait_speed_limit, parse_command, v_d_for

G1 = LipParams3D(z_c=0.65, T_sd=0.4, v_d=0.3, T_min=0.3, T_max=0.8, L_max=0.3, w_d=0.22,
                 Ly_min=0.06, Ly_max=0.3)


# --- the commands, without a robot ----------------------------------------------

@pytest.mark.parametrize("text, words", [
    ("1,0.2,0", "four finite numbers"), ("1,0.2,0,0,0", "four finite numbers"),
    ("1,nan,0,0", "four finite numbers"), ("1,0.2,inf,0", "four finite numbers"),
    ("x,0.2,0,0", "T,VX,VY,WZ"), ("-1,0.2,0,0", "must be >= 0"), ("", "T,VX,VY,WZ")])
def test_a_bad_command_is_refused(text, words):
    with pytest.raises(InputError, match=words):
        parse_command(text)


def test_the_speed_command_is_the_lip_gaits_mean_speed():
    """v_d_for against the LIP walked from plan to plan: at the v_d it gives,
    the nominal gait's CoM moves at the commanded mean speed."""
    for vx in (-0.2, 0.1, 0.45):
        P = G1.replace(v_d=v_d_for(vx, G1))
        x, xd, travelled = -P.x_d[0], P.x_d[1], 0.0
        for _ in range(8):
            plan = solve_holistic_3d(x, xd, P.y_L[0] + P.w_d, P.y_L[1], P)
            assert plan.cost < 1e-12
            x1, xd1 = plan.x_end
            travelled += x1 - x
            x, xd = -plan.p_x, xd1
        assert travelled / (8 * P.T_sd) == pytest.approx(vx, abs=1e-9)


def test_the_schedule_steps_in_place_first_then_holds_each_command():
    cmds = [RobotCommand(5.0, 0.0, 0.0, 0.0), RobotCommand(1.0, 0.3, 0.1, 0.5)]
    s = Steering(cmds, G1, turn_limit=0.2)
    s.start = 0.8
    assert s.at(0.5) == RobotCommand(0.0, 0.0, 0.0, 0.0)  # in place before the first
    assert s.targets(0.5) == (0.0, 0.0)
    assert s.at(1.0) == cmds[1] and s.targets(2.0) == pytest.approx((v_d_for(0.3, G1), 0.1))
    assert s.at(7.0) == cmds[0]
    # the heading integrates the yaw rate from the start of walking
    assert s.heading(0.9) == 0.0
    assert s.heading(3.0) == pytest.approx(0.5 * 2.0)
    assert s.heading(9.0) == pytest.approx(0.5 * 4.0)
    # a step's turn is clamped to the limit, either way
    s2 = Steering([RobotCommand(0.0, 0.0, 0.0, 3.0)], G1, turn_limit=0.2)
    assert s2.turn(2.0, 0.2, 0.4, 0.0) == 0.2
    s3 = Steering([RobotCommand(0.0, 0.0, 0.0, -3.0)], G1, turn_limit=0.2)
    assert s3.turn(2.0, 0.2, 0.4, 0.0) == -0.2
    with pytest.raises(InputError, match="same time"):
        Steering([RobotCommand(1.0, 0, 0, 0), RobotCommand(1.0, 0.1, 0, 0)], G1, 0.2)


def test_the_speed_trim_integrates_the_error_of_two_steps_of_one_command():
    s = Steering([RobotCommand(0.0, 0.2, 0.0, 0.0)], G1, turn_limit=0.2)
    for k in range(3):  # walking 0.05 m/s too fast, and 0.02 to the left
        s.step_done(1.0 + 0.4 * k, (0.25, 0.02))
    assert s.trim == pytest.approx([-0.3 * 0.05, -0.3 * 0.02])
    assert s.targets(2.5) == pytest.approx((v_d_for(0.2 - 0.015, G1), -0.006))
    for k in range(200):  # clamped
        s.step_done(2.5 + 0.4 * k, (1.5, 0.0))
    assert s.trim[0] == -Steering.TRIM_MAX


def test_a_command_outside_the_tables_range_names_it():
    s = Steering([RobotCommand(2.0, 0.6, 0.0, 0.0)], G1, turn_limit=0.2)
    with pytest.raises(InputError, match=r"VX 0.6 asks for v_d 0.71.*axis \[-0.3, 0.6\]"):
        s.check_range({"v_d": (-0.3, 0.6), "v_y": (-0.2, 0.2)})
    s = Steering([RobotCommand(2.0, 0.1, 0.1, 0.0)], G1, turn_limit=0.2)
    with pytest.raises(InputError, match="the table's one v_y = 0"):
        s.check_range({"v_d": (-0.3, 0.6), "v_y": (0.0, 0.0)})
    s.check_range({"v_d": (-0.3, 0.6), "v_y": (-0.1, 0.1)})  # both signs in it
    # checked as clamped to the gait's limit (0.25 m/s sideways): the table need not cover more
    s = Steering([RobotCommand(2.0, 0.1, -0.5, 0.0)], G1, turn_limit=0.2)
    s.check_range({"v_d": (-0.3, 0.6), "v_y": (-0.25, 0.25)})
    with pytest.raises(InputError, match=r"VY -0.5 asks for v_y -0.25 and 0.25"):
        s.check_range({"v_d": (-0.3, 0.6), "v_y": (-0.1, 0.1)})


def test_the_speeds_are_held_to_the_lip_gaits_limit():
    """The limit against the gait itself, walked from plan to plan: at it the
    narrow lateral step's foothold is on Ly_min (from the CoM at touchdown),
    and at the sagittal limit the foothold is on L_max."""
    lx, ly = gait_speed_limit(G1)
    assert (lx, ly) == pytest.approx((2 * 0.3 / 0.4, (0.22 - 2 * 0.06) / 0.4))
    for vy in (ly, -ly):  # a right stance: the left foot lands (w_d + v_y T_sd) / 2 over
        P = G1.replace(v_y=vy)
        u = vy * P.T_sd
        plan = solve_holistic_3d(-P.x_d[0], P.x_d[1], P.y_L[0] + P.w_d - u, P.y_L[1], P)
        assert plan.cost < 1e-12
        assert plan.p_y == pytest.approx((0.22 + u) / 2, abs=1e-9)
    P = G1.replace(v_y=-ly)  # the narrow step on the bound
    assert (P.w_d + (-ly) * P.T_sd) / 2 == pytest.approx(P.Ly_min)
    P = G1.replace(v_d=v_d_for(lx, G1))
    assert P.x_d[0] == pytest.approx(P.L_max)
    s = Steering([RobotCommand(0.0, 1.9, -0.35, 0.0)], G1, turn_limit=0.2)
    assert s.speed(1.9, -0.35) == (lx, -ly)
    assert s.targets(0.0) == pytest.approx((v_d_for(lx, G1), -ly))
    assert s.speed(0.1, 0.05) == (0.1, 0.05)  # within: the command's own bits
    wide = G1.replace(w_d=0.5)  # nearer 2 Ly_max (0.6) than 2 Ly_min
    assert gait_speed_limit(wide)[1] == pytest.approx(0.1 / 0.4)


def test_the_smoothed_command_moves_step_by_step_and_the_trim_waits():
    s = Steering([RobotCommand(0.0, 0.3, -0.1, 0.0)], G1, turn_limit=0.2, accel=0.25)
    s.start = 0.8
    assert s.targets(0.9) == (0.0, 0.0)  # nothing moves until a step ends
    t, seen = 0.8, []
    for _ in range(6):  # steps of 0.4 s: 0.1 m/s each, v_y reached in one
        t += 0.4
        s.step_done(t, (0.0, 0.0))
        seen.append(s.targets(t))
    # 0.1 m/s a step to 0.3; then the trim waits for two whole steps at it (the 5th
    # step's end is the first to see them), each adding 0.3 of the error
    want = [(0.1, -0.1), (0.2, -0.1), (0.3, -0.1), (0.3, -0.1), (0.39, -0.13), (0.48, -0.16)]
    for got, (vx, vy) in zip(seen, want, strict=True):
        assert got == pytest.approx((v_d_for(vx, G1), vy))
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InputError, match="acceleration limit must be > 0"):
            Steering([RobotCommand(0.0, 0.3, 0.0, 0.0)], G1, turn_limit=0.2, accel=bad)


# --- the G1 in MuJoCo ----------------------------------------------------------------

def _steer_toml() -> str:
    raw = _small_toml()
    return raw.replace("[store]", "[grid.v_d]\nmin = -0.45\nmax = 0.63\nnum = 3\n"
                       "[grid.v_y]\nmin = -0.25\nmax = 0.25\nnum = 3\n[store]").replace(
        "chunks = [13, 19, 10, 14]", "chunks = [13, 19, 10, 14, 1, 1]").split("[touchdown]")[0]


@pytest.fixture(scope="module")
def steer_table(tmp_path_factory):
    """A small steered G1 table: the shipped config's params and box on a
    coarse grid, with v_d and v_y axes of 3 nodes each."""
    _need_robot()
    from lutgen import generate, parse_config

    out = tmp_path_factory.mktemp("g1s") / "g1s.zarr"
    generate(parse_config(tomllib.loads(_steer_toml())), out, workers=1, progress=False)
    return out


SCHEDULE = ("0,0.3,0,0", "4,0,0.15,0", "8,0.2,0,0.4", "12,0,0,0")


@pytest.mark.slow
def test_the_g1_follows_the_commands_from_the_cli(steer_table, tmp_path):
    """Forward, sideways, a forward turn, a stop, each over 1.5-4 s after its
    change: mean velocity in the heading frame within max(0.05, 10%) of the
    command, the yaw rate too, and the stop within 2 s; the trace has the
    commands beside the walk."""
    trace = tmp_path / "steer.csv"
    r = _cli("--table", str(steer_table), "--seconds", "15",
             *[f"--command={c}" for c in SCHEDULE], "--trace", str(trace))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert not out["fell"]
    assert out["turn_limit"] == pytest.approx(1.176, abs=1e-3)
    for row in out["tracking"]:
        vx, vy, wz = row["command"]
        (mx, my), mw = row["v"], row["wz"]
        for want, got in ((vx, mx), (vy, my), (wz, mw)):
            assert abs(got - want) <= max(0.05, 0.1 * abs(want)), row
        if vx == vy == wz == 0.0:
            assert row["stop_s"] is not None and row["stop_s"] <= 2.0, row
    rows = list(csv.reader(trace.open()))
    assert rows[0][-3:] == ["cmd_vx", "cmd_vy", "cmd_wz"]
    cmd = np.array([[float(v) for v in row[-3:]] for row in rows[1:]])
    t = np.array([float(row[0]) for row in rows[1:]])
    assert (cmd[t < 4.0] == [0.3, 0.0, 0.0]).all() and (cmd[t >= 12.0] == 0.0).all()
    yaw = np.unwrap([float(row[6]) for row in rows[1:]])
    assert yaw[-1] - yaw[0] == pytest.approx(0.4 * 4.0, abs=0.3)  # the turn, in the trace


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["holistic", "fixed-timing"])
def test_every_controller_takes_the_commands(steer_table, controller, tmp_path):
    from lutserve import Policy
    from lutserve.sim.robot import load_robot, simulate_robot

    P = Policy.open(steer_table).params
    cmds = tuple(parse_command(c) for c in ("0,0,0,0", "2,-0.15,-0.1,0"))
    run = simulate_robot(load_robot("unitree_g1"), controller, params=P, seconds=7.0,
                         commands=cmds)
    assert not run.fell
    back = run.tracking()[1]
    assert back["v"][0] == pytest.approx(-0.15, abs=0.05)
    assert back["v"][1] == pytest.approx(-0.1, abs=0.05)
    pytest.importorskip("matplotlib")
    from lutserve.sim._figures import steer_figure

    png = steer_figure(run, tmp_path / "fig" / f"{controller}.png")
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    assert img.shape[0] > 1000 and len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 50


@pytest.mark.slow
def test_a_turn_past_the_limit_is_clamped_per_step(steer_table):
    """1.5 rad/s asks for 0.6 rad a step; a 0.1 rad limit holds each foot's
    heading change to 0.1, and the walk's yaw rate to at most 0.1 / T_sd: it
    walks on, turning (at 0.12 rad/s: a foot lands short of its heading,
    which a clamped step cannot make up)."""
    from lutserve import Policy
    from lutserve.sim.robot import _walk, load_robot, simulate_robot

    P = Policy.open(steer_table).params
    real = _walk.read_model

    def limited(m, spec):
        rm = real(m, spec)
        rm.turn_limit = 0.1
        return rm

    _walk.read_model = limited
    try:
        run = simulate_robot(load_robot("unitree_g1"), "holistic", params=P, seconds=6.0,
                             commands=(parse_command("0,0,0,1.5"),))
    finally:
        _walk.read_model = real
    assert not run.fell and run.turn_limit == 0.1
    yaw = np.unwrap(run.log["yaw"])
    t = run.log["t"]
    sel = t >= 3.0
    rate = (yaw[sel][-1] - yaw[sel][0]) / (t[sel][-1] - t[sel][0])
    assert 0.3 * 0.1 / 0.4 <= rate <= 1.1 * 0.1 / 0.4, rate
    td = run.log["touchdowns"]
    feet = np.unwrap(np.interp(td[:, 0], t, run.log["yaw"]))
    assert np.abs(np.diff(feet[3:])).max() <= 0.1 + 0.03  # each step's turn, as the pelvis saw it


@pytest.mark.slow
@pytest.mark.parametrize("command, words", [
    ("1,0.2,0", "four finite numbers"), ("1,nan,0,0", "four finite numbers"),
    ("-2,0.1,0,0", "must be >= 0"), ("1,0.9,0,0", "VX 0.9 asks for v_d 1.074")])
def test_a_bad_command_on_the_cli_is_one_line(steer_table, command, words):
    _one_line(_cli("--table", str(steer_table), f"--command={command}"), 2, words)


@pytest.mark.slow
def test_a_smoothed_command_is_followed_over_its_ramp(steer_table, tmp_path):
    """0.3 m/s at 0.1 m/s^2 takes 3 s: the walk speeds up over it, then holds
    the command; the JSON says what the commands were held to."""
    r = _cli("--table", str(steer_table), "--seconds", "9", "--command=0,0.3,0,0",
             "--accel", "0.1", "--trace", str(tmp_path / "ramp.csv"))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert not out["fell"] and out["accel"] == 0.1
    assert out["speed_limit"] == pytest.approx([1.5, 0.25])
    rows = list(csv.DictReader((tmp_path / "ramp.csv").open()))
    t = np.array([float(row["t"]) for row in rows])
    vx = np.array([float(row["vx"]) for row in rows])
    early, late = vx[(t > 1.0) & (t < 2.6)].mean(), vx[(t > 5.0)].mean()
    assert early < 0.2 < late, (early, late)
    assert abs(late - 0.3) <= 0.05


@pytest.mark.slow
@pytest.mark.parametrize("args, words", [
    (["--accel", "0.2"], "accel smooths the commands: give commands too"),
    (["--command=0,0.1,0,0", "--accel", "0"], "must be a finite number > 0"),
    (["--command=0,0.1,0,0", "--accel", "inf"], "must be a finite number > 0"),
    (["--command=0,0.1,0,0", "--accel", "fast"], "not a number")])
def test_a_bad_accel_on_the_cli_is_refused(steer_table, args, words):
    r = _cli("--table", str(steer_table), *args)
    if "--command=0,0.1,0,0" in args:  # argparse's: the usage, then the error
        assert r.returncode == 2 and f"--accel: {words}" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
    else:
        _one_line(r, 2, words)


@pytest.mark.slow
def test_a_table_without_the_axes_takes_only_its_own_commands(tmp_path_factory):
    """The shipped G1 table's kind (no command axes): its own v_d straight
    ahead, nothing else."""
    from lutgen import generate, parse_config

    out = tmp_path_factory.mktemp("g1p") / "g1.zarr"
    generate(parse_config(tomllib.loads(_small_toml())), out, workers=1, progress=False)
    _one_line(_cli("--table", str(out), "--command=0,0.1,0.05,0"), 2,
              "the table's one v_d = 0.3")
    own = 0.3 * 2 * math.sqrt(0.65 / 9.81) * math.tanh(0.4 / (2 * math.sqrt(0.65 / 9.81))) / 0.4
    r = _cli("--table", str(out), "--seconds", "1", f"--command=0,{own!r},0,0.3")
    assert r.returncode == 0, r.stderr
