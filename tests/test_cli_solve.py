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
     ["solve", "0", "0", "--approach", "greedy"], ["solve", "0"]],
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
