import json
import subprocess
import sys

import pytest

from lutgen.cli import main


def test_solve_prints_the_plan(capsys):
    assert main(["solve", "0.04", "-0.12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["T_s0"] == pytest.approx(1.891, abs=1e-3)


def test_solve_sequential_with_elapsed(capsys):
    assert main(["solve", "0.35", "-1.9", "--approach", "sequential", "--t-elapsed", "0.1"]) == 0
    assert "sequential plan" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [["solve", "nan", "0"], ["solve", "0", "abc"], ["solve", "0", "0", "--t-elapsed", "inf"],
     ["solve", "0", "0", "--approach", "greedy"], ["solve", "0"],
     ["solve", "0", "0", "--mu", "0"], ["solve", "0", "0", "--mu", "-0.3"],
     ["solve", "0", "0", "--mu", "ice"], ["solve", "0", "0", "--mu", "inf"]],
)
def test_solve_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_negative_t_elapsed_is_a_clear_error(capsys):
    assert main(["solve", "0", "0", "--t-elapsed", "-1"]) == 2
    assert "t_elapsed must be >= 0" in capsys.readouterr().err


def test_help_explains():
    out = subprocess.run([sys.executable, "-m", "lutgen.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "lutgen solve" in out and "generate" in out


def test_solve_with_a_config(tmp_path, capsys):
    good = tmp_path / "c.toml"
    good.write_text("[params]\nL_max = 0.3\n[grid.x]\nmin=-1\nmax=1\nnum=3\n"
                    "[grid.xdot]\nmin=-1\nmax=1\nnum=3\n")
    assert main(["solve", "0.35", "-1.9", "--config", str(good), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["p"] == pytest.approx(-0.3)
    bad = tmp_path / "bad.toml"
    bad.write_text("[params]\nL_max = -1\n")
    assert main(["solve", "0", "0", "--config", str(bad)]) == 2
    assert "params.L_max" in capsys.readouterr().err
    assert main(["solve", "0", "0", "--config", str(tmp_path / "none.toml")]) == 2
    assert "cannot read config" in capsys.readouterr().err


def test_solve_3d(capsys):
    assert main(["solve", "-0.2711", "1.0", "--y", "0.1", "--ydot", "-0.2659", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stance"] == "right" and out["p_y"] == pytest.approx(0.1, abs=1e-3)
    assert main(["solve", "0.1", "0.3", "--y", "-0.05", "--ydot", "0.2", "--stance", "left",
                 "--approach", "sequential"]) == 0
    text = capsys.readouterr().out
    assert "sequential 3-D plan" in text and "left stance" in text and "p_y" in text


@pytest.mark.parametrize("argv,words", [
    (["solve", "0", "0", "--y", "0.1"], "give both --y and --ydot"),
    (["solve", "0", "0", "--stance", "left"], "--stance needs --y and --ydot"),
])
def test_solve_3d_bad_options(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["solve", "0", "0", "--y", "nan", "--ydot", "0"],
                                  ["solve", "0", "0", "--y", "0", "--ydot", "0",
                                   "--stance", "middle"]])
def test_solve_3d_bad_values_are_usage_errors(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_solve_with_a_friction_cone(capsys):
    """--mu: the plan inside the cone, and how far outside when none is."""
    import lutgen

    assert main(["solve", "0.1", "1.2", "--mu", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = lutgen.solve_holistic(0.1, 1.2, lutgen.LipParams(mu=0.3))
    assert (out["T_s0"], out["p"], out["cone_excess"]) == (ref.T_s0, ref.p, ref.cone_excess)
    assert main(["solve", "0.45", "0.5", "--mu", "0.2"]) == 0
    assert "0.2500 m outside (no plan stays inside" in capsys.readouterr().out
    assert main(["solve", "0.1", "0.3", "--y", "0.05", "--ydot", "0", "--mu", "0.5"]) == 0
    assert "friction cone mu = 0.5: inside" in capsys.readouterr().out
