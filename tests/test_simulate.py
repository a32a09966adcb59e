"""Push-recovery simulation."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lutgen import LipParams, LipParams3D
from lutserve import Policy
from lutserve.cli import main
from lutserve.sim._simulate import (
    PRESETS,
    Push,
    _propagate,
    make_controller,
    max_survivable_push,
    simulate,
)
from lutserve.sim._simulate3d import (
    PRESETS_3D,
    Push3D,
    make_controller_3d,
    max_survivable_push_3d,
    simulate_3d,
)

P = LipParams()
P3 = LipParams3D()


@pytest.fixture(scope="module")
def policy(paper_small_table):
    return Policy.open(paper_small_table)


def test_plant_propagation_is_exact():
    Tc, a = P.T_c, 2.5

    def rhs(t, y):
        return [y[1], y[0] / Tc**2 + a]

    ref = solve_ivp(rhs, (0, 0.4), [-0.2, 0.7], rtol=1e-12, atol=1e-12).y[:, -1]
    x, v = -0.2, 0.7
    for _ in range(400):
        x, v = _propagate(x, v, a, 1e-3, Tc)
    assert (x, v) == pytest.approx(tuple(ref), abs=1e-9)


@pytest.mark.parametrize("kind", ["policy", "holistic", "sequential"])
def test_nominal_gait_is_periodic(kind, policy):
    r = simulate(P, make_controller(kind, P, policy), t_end=4.1, name=kind)
    # the solvers are exact; the policy interpolates a coarse 41 x 81 table
    tol = 1e-6 if kind != "policy" else 2e-3
    assert not r.fell and len(r.steps) == 5
    for s in r.steps:
        assert s["duration"] == pytest.approx(P.T_sd, abs=tol)
        assert s["v"] == pytest.approx(P.v_d, abs=tol)
    assert np.diff([s["foot"] for s in r.steps]) == pytest.approx(2 * P.x_d[0], abs=tol)


@pytest.mark.parametrize("preset", ["paper-backward", "paper-forward"])
@pytest.mark.parametrize("kind", ["policy", "holistic", "sequential"])
def test_the_papers_pushes_are_recovered(preset, kind, policy):
    r = simulate(P, make_controller(kind, P, policy), push=PRESETS[preset], name=kind)
    assert r.recovered
    assert 0 < r.settle_time < 3.0  # the paper: about 2 s
    # every plan respected the bounds, t_elapsed included
    t = r.ticks
    lo0 = np.maximum(P.T_min - t["t_elapsed"], 0.0)
    assert np.all(t["T_s0"] >= lo0 - 1e-9)
    assert np.all((t["T_s1"] >= P.T_min - 1e-12) & (t["T_s1"] <= P.T_max + 1e-12))
    assert np.all(np.abs(t["p"]) <= P.L_max + 1e-12)


def test_the_push_changes_the_velocity_by_its_impulse(policy):
    push = Push(1.0, 0.2, 2.0)
    ctl = make_controller("holistic", P, policy)
    a = simulate(P, ctl, push=push, t_end=1.3)
    b = simulate(P, ctl, push=None, t_end=1.3)
    # up to the push the walks agree; just after it they differ
    i = np.searchsorted(a.t, 0.999)
    assert a.com_v[i] == b.com_v[i]
    j = np.searchsorted(a.t, 1.2)
    assert a.com_v[j] - b.com_v[j] > 0.3


def test_a_large_push_is_a_fall():
    ctl = make_controller("sequential", P)
    r = simulate(P, ctl, push=Push(1.0, 0.3, 15.0), t_end=5.0)
    assert r.fell and r.fall_t is not None and not r.recovered
    assert abs(r.com[-1] - r.foot[-1]) > 1.0


def test_max_survivable_push_brackets_the_fall():
    ctl = make_controller("sequential", P)
    a = max_survivable_push(P, ctl, 2.6, 0.3, 1.0, a_max=20.0, iters=6, horizon=3.0)
    assert 0 < a < 20
    ok = simulate(P, ctl, push=Push(2.6, 0.3, a), t_end=6.0)
    bad = simulate(P, ctl, push=Push(2.6, 0.3, a + 20.0 / 2**6 + 1e-6), t_end=6.0)
    assert not ok.fell and bad.fell


@pytest.mark.parametrize("kwargs, words", [
    ({"t_end": 0.0}, "t_end"), ({"dt": -1.0}, "dt"), ({"tick": math.nan}, "tick"),
    ({"dt": 0.02, "tick": 0.01}, "dt must be <= tick"), ({"fall_x": 0.0}, "fall_x")])
def test_bad_simulation_settings(kwargs, words):
    with pytest.raises(ValueError, match=words):
        simulate(P, make_controller("sequential", P), **kwargs)


@pytest.mark.parametrize("args, words", [((1.0, 0.0, 1.0), "duration"), ((-1.0, 0.1, 1.0), "onset"),
                                         ((1.0, 0.1, math.inf), "accel")])
def test_bad_push(args, words):
    with pytest.raises(ValueError, match=words):
        Push(*args)


def test_make_controller_needs_a_known_kind():
    with pytest.raises(ValueError, match="controller must be"):
        make_controller("mpc", P)
    with pytest.raises(ValueError, match="needs a table"):
        make_controller("policy", P)


def test_cli_simulate_writes_files_and_figures(paper_small_table, tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--table", str(paper_small_table), "--controller",
                 "policy,sequential", "--push", "2.8,0.2,-3", "--t-end", "8", "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "recovered" in text
    summary = json.loads((out / "summary.json").read_text())
    assert [r["controller"] for r in summary["results"]] == ["policy", "sequential"]
    for name in ("trajectory_policy.csv", "plans_sequential.csv", "steps_policy.json",
                 "com_and_footholds.png", "walking_parameters.png", "com_velocity.png",
                 "compute_time.png"):
        assert (out / name).stat().st_size > 0, name


@pytest.mark.parametrize("argv", [
    ["--preset", "paper-forward", "--push", "1,1,1"], ["--push", "1,2"], ["--push", "a,b,c"],
    ["--controller", "mpc"], ["--controller", "policy,policy"], ["--tick", "0"],
    ["--t-end", "-1"], ["--preset", "sideways"]])
def test_cli_simulate_bad_options(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", *argv])
    assert exc.value.code == 2 and "error" in capsys.readouterr().err


def test_cli_simulate_bad_push_values(paper_small_table, tmp_path, capsys):
    assert main(["simulate", "--table", str(paper_small_table), "--push", "1,-0.1,2",
                 "--out", str(tmp_path / "s"), "--no-figures"]) == 2
    assert "duration must be > 0" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
    assert main(["simulate", "--table", str(tmp_path / "missing.zarr"), "--out",
                 str(tmp_path / "s")]) == 1
    assert "no such table" in capsys.readouterr().err
    assert main(["simulate", "--table", str(paper_small_table), "--dt", "0.05", "--out",
                 str(tmp_path / "s")]) == 2
    assert "dt must be <= tick" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("kind", ["policy", "holistic"])
def test_speed_change_tracks_the_new_speed(kind, speed_table):
    from lutserve.sim._simulate import SPEED_PRESETS

    pol = Policy.open(speed_table)
    change = SPEED_PRESETS["speed-change"]
    r = simulate(pol.params, make_controller(kind, pol.params, pol), speed=change, t_end=9.0,
                 name=kind, settle_tol=0.02)
    assert not r.fell
    # the walk starts in the nominal gait of 0.6 m/s and keeps it until 4 s
    before = [s for s in r.steps if s["t"] < change.at]
    assert before and all(abs(s["v"] - 0.6) < 0.6 * 0.02 for s in before)
    assert set(r.ticks["v_d"][r.ticks["t"] < change.at]) == {0.6}
    assert set(r.ticks["v_d"][r.ticks["t"] >= change.at]) == {1.2}
    # then every step from within 3 s of the change ends within 2% of 1.2 m/s
    assert r.settle_time is not None and r.settle_time <= 3.0
    after = [s for s in r.steps if s["t"] > change.at + r.settle_time - 1e-9]
    assert len(after) >= 2 and all(abs(s["v"] - 1.2) <= 0.024 for s in after)


def test_cli_speed_change(speed_table, tmp_path, capsys):
    assert main(["simulate", "--table", str(speed_table), "--preset", "speed-change",
                 "--controller", "policy,sequential", "--t-end", "9", "--out",
                 str(tmp_path / "s"), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert out.count("tracks the new speed 1.2 m/s") == 2, out
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["speed_change"] == {"at": 4.2, "v_from": 0.6, "v_to": 1.2}


def test_speed_change_on_a_table_without_a_v_d_axis_says_so(paper_small_table, tmp_path,
                                                            capsys):
    assert main(["simulate", "--table", str(paper_small_table), "--preset", "speed-change",
                 "--t-end", "6", "--out", str(tmp_path / "s"), "--no-figures"]) == 0
    assert "has no v_d axis" in capsys.readouterr().out


def test_bad_speed_change():
    from lutserve.sim._simulate import SpeedChange

    for bad in ((float("nan"), 0.6, 1.2), (-1.0, 0.6, 1.2), (1.0, "fast", 1.2)):
        with pytest.raises(ValueError, match="speed change"):
            SpeedChange(*bad)


# --- 3-D: both planes, one timing, stance alternating ---------------------------

@pytest.fixture(scope="module")
def policy_3d(table_3d):
    return Policy.open(table_3d)


@pytest.mark.parametrize("kind", ["holistic", "sequential", "policy"])
def test_nominal_gait_is_periodic_in_both_planes(kind, policy_3d):
    r = simulate_3d(P3, make_controller_3d(kind, P3, policy_3d), t_end=4.0)
    assert not r.fell and len(r.steps) >= 4
    for i, s in enumerate(r.steps):
        m = 1.0 if s["stance"] == "right" else -1.0
        assert s["stance"] == ("right" if i % 2 == 0 else "left")
        assert abs(s["vx"] - P3.v_d) < 0.02 and abs(m * s["vy"] - P3.y_R[1]) < 0.02
        assert abs(m * s["y"] - P3.y_R[0]) < 0.01
    # the feet alternate sides: left feet to the left of the right ones
    ys = [s["foot_y"] for s in r.steps]
    assert all(a > b for a, b in zip(ys[0::2], ys[1::2], strict=False))


@pytest.mark.parametrize("preset", sorted(PRESETS_3D))
@pytest.mark.parametrize("kind", ["holistic", "policy"])
def test_pushes_are_recovered_within_3_s(preset, kind, policy_3d):
    r = simulate_3d(P3, make_controller_3d(kind, P3, policy_3d), push=PRESETS_3D[preset],
                    t_end=8.0, name=kind)
    assert r.recovered and r.settle_time is not None and r.settle_time < 3.0, (preset, kind)


def test_a_lateral_push_moves_the_lateral_velocity_by_its_impulse():
    push = Push3D(1.0, 0.2, 0.0, -2.0)
    a = simulate_3d(P3, make_controller_3d("holistic", P3), push=push, t_end=1.3)
    b = simulate_3d(P3, make_controller_3d("holistic", P3), push=None, t_end=1.3)
    # the push falls in the second step (touchdowns near 0.8 and 1.6 s), so
    # until its end both walks stand on the same foot and the difference of
    # their lateral velocities is the LIP's response to the push alone:
    # a Tc sinh(t / Tc) for a constant acceleration a from rest
    i = int(np.searchsorted(a.t, 1.2 - 1e-9))
    assert a.steps[0]["foot_y"] == b.steps[0]["foot_y"]
    assert not any(1.0 < s["t"] <= a.t[i] for s in a.steps)
    dv = a.com_v[i, 1] - b.com_v[i, 1]
    expect = -2.0 * P3.T_c * np.sinh((a.t[i] - 1.0) / P3.T_c)
    assert abs(dv - expect) < 1e-9


def test_an_inward_push_too_large_is_a_fall():
    r = simulate_3d(P3, make_controller_3d("holistic", P3), push=Push3D(2.6, 0.3, 0.0, 15.0),
                    t_end=6.0)
    assert r.fell and r.settle_time is None


def test_max_survivable_push_3d_brackets_the_fall():
    ctl = make_controller_3d("holistic", P3)
    a = max_survivable_push_3d(P3, ctl, 2.6, 0.3, (0.0, -1.0), a_max=20.0, iters=5,
                               horizon=3.0)
    assert 0 < a < 20
    assert not simulate_3d(P3, ctl, push=Push3D(2.6, 0.3, 0.0, -a), t_end=5.9).fell
    worse = min(a + 20.0 / 2**5 + 1e-9, 20.0)
    assert simulate_3d(P3, ctl, push=Push3D(2.6, 0.3, 0.0, -worse), t_end=5.9).fell
    with pytest.raises(ValueError, match="non-zero"):
        max_survivable_push_3d(P3, ctl, 2.6, 0.3, (0.0, 0.0))


@pytest.mark.parametrize(
    "args, words",
    [
        ((1.0, 0.3, 1.0, float("nan")), "ay must be a finite number"),
        ((-1.0, 0.3, 1.0, 0.0), "onset must be >= 0"),
        ((1.0, 0.0, 1.0, 0.0), "duration must be > 0"),
        ((1.0, 0.3, True, 0.0), "ax must be a finite number"),
    ],
)
def test_bad_3d_push(args, words):
    with pytest.raises(ValueError, match=words):
        Push3D(*args)


def test_controllers_need_a_3d_table(paper_small_table):
    with pytest.raises(ValueError, match="needs a 3-D table"):
        make_controller_3d("policy", P3, Policy.open(paper_small_table))
    with pytest.raises(ValueError, match="controller must be"):
        make_controller_3d("mpc", P3)


def test_cli_simulate_3d_writes_files_and_figures(table_3d, tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--table", str(table_3d), "--push", "2.6,0.3,1.0,-1.5",
                 "--controller", "policy,holistic", "--out", str(out), "--t-end", "6"]) == 0
    text = capsys.readouterr().out
    assert "3-D" in text and text.count("recovered") == 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["push"] == {"onset": 2.6, "duration": 0.3, "ax": 1.0, "ay": -1.5}
    for f in ("footsteps_top_view.png", "com_and_footholds.png", "walking_parameters.png",
              "com_velocity.png", "trajectory_policy.csv", "plans_holistic.csv"):
        assert (out / f).stat().st_size > 500, f
    header = (out / "trajectory_policy.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,com_x_m,com_y_m")
    assert main(["simulate", "--table", str(table_3d), "--preset", "lateral-outward",
                 "--out", str(out), "--no-figures"]) == 0


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--preset", "speed-change"], "preset speed-change is for 2-D tables"),
        (["--push", "1,0.3,1,nan"], "ay must be a finite number"),
        (["--fall-y", "0"], "must be a finite number > 0"),
    ],
)
def test_cli_simulate_3d_bad_options(table_3d, tmp_path, capsys, argv, words):
    code = None
    try:
        code = main(["simulate", "--table", str(table_3d), "--out", str(tmp_path / "s"), *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "s" / "summary.json").exists()


def test_cli_lateral_push_on_a_2d_table_is_refused(paper_small_table, tmp_path, capsys):
    for argv in (["--push", "3,0.3,1,1"], ["--preset", "diagonal"]):
        assert main(["simulate", "--table", str(paper_small_table), "--out",
                     str(tmp_path / "s"), *argv]) == 2
        assert "3-D" in capsys.readouterr().err
