"""Push-recovery simulation in 3-D: both planes, one timing, stance alternating."""

import json

import numpy as np
import pytest

from lutgen import LipParams3D
from lutserve import Policy
from lutserve.cli import main
from lutserve.sim._simulate3d import (
    PRESETS_3D,
    Push3D,
    make_controller_3d,
    max_survivable_push_3d,
    simulate_3d,
)

P = LipParams3D()


@pytest.fixture(scope="module")
def policy(table_3d):
    return Policy.open(table_3d)


@pytest.mark.parametrize("kind", ["holistic", "sequential", "policy"])
def test_nominal_gait_is_periodic_in_both_planes(kind, policy):
    r = simulate_3d(P, make_controller_3d(kind, P, policy), t_end=4.0)
    assert not r.fell and len(r.steps) >= 4
    for i, s in enumerate(r.steps):
        m = 1.0 if s["stance"] == "right" else -1.0
        assert s["stance"] == ("right" if i % 2 == 0 else "left")
        assert abs(s["vx"] - P.v_d) < 0.02 and abs(m * s["vy"] - P.y_R[1]) < 0.02
        assert abs(m * s["y"] - P.y_R[0]) < 0.01
    # the feet alternate sides: left feet to the left of the right ones
    ys = [s["foot_y"] for s in r.steps]
    assert all(a > b for a, b in zip(ys[0::2], ys[1::2], strict=False))


@pytest.mark.parametrize("preset", sorted(PRESETS_3D))
@pytest.mark.parametrize("kind", ["holistic", "policy"])
def test_pushes_are_recovered_within_3_s(preset, kind, policy):
    r = simulate_3d(P, make_controller_3d(kind, P, policy), push=PRESETS_3D[preset],
                    t_end=8.0, name=kind)
    assert r.recovered and r.settle_time is not None and r.settle_time < 3.0, (preset, kind)


def test_a_lateral_push_moves_the_lateral_velocity_by_its_impulse():
    push = Push3D(1.0, 0.2, 0.0, -2.0)
    a = simulate_3d(P, make_controller_3d("holistic", P), push=push, t_end=1.3)
    b = simulate_3d(P, make_controller_3d("holistic", P), push=None, t_end=1.3)
    # the push falls in the second step (touchdowns near 0.8 and 1.6 s), so
    # until its end both walks stand on the same foot and the difference of
    # their lateral velocities is the LIP's response to the push alone:
    # a Tc sinh(t / Tc) for a constant acceleration a from rest
    i = int(np.searchsorted(a.t, 1.2 - 1e-9))
    assert a.steps[0]["foot_y"] == b.steps[0]["foot_y"]
    assert not any(1.0 < s["t"] <= a.t[i] for s in a.steps)
    dv = a.com_v[i, 1] - b.com_v[i, 1]
    expect = -2.0 * P.T_c * np.sinh((a.t[i] - 1.0) / P.T_c)
    assert abs(dv - expect) < 1e-9


def test_an_inward_push_too_large_is_a_fall():
    r = simulate_3d(P, make_controller_3d("holistic", P), push=Push3D(2.6, 0.3, 0.0, 15.0),
                    t_end=6.0)
    assert r.fell and r.settle_time is None


def test_max_survivable_push_3d_brackets_the_fall():
    ctl = make_controller_3d("holistic", P)
    a = max_survivable_push_3d(P, ctl, 2.6, 0.3, (0.0, -1.0), a_max=20.0, iters=5,
                               horizon=3.0)
    assert 0 < a < 20
    assert not simulate_3d(P, ctl, push=Push3D(2.6, 0.3, 0.0, -a), t_end=5.9).fell
    worse = min(a + 20.0 / 2**5 + 1e-9, 20.0)
    assert simulate_3d(P, ctl, push=Push3D(2.6, 0.3, 0.0, -worse), t_end=5.9).fell
    with pytest.raises(ValueError, match="non-zero"):
        max_survivable_push_3d(P, ctl, 2.6, 0.3, (0.0, 0.0))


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
        make_controller_3d("policy", P, Policy.open(paper_small_table))
    with pytest.raises(ValueError, match="controller must be"):
        make_controller_3d("mpc", P)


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
