"""The configs of tables/ are package data: listed, printed and named by
`lutgen config` and `lutgen generate NAME`, and inside a built wheel."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from lutgen import ConfigError, config_names, config_text, load_config
from lutgen.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_every_config_in_tables_is_installed():
    shipped = sorted(p.stem for p in (ROOT / "tables").glob("*.toml"))
    assert shipped and config_names() == shipped
    for name in shipped:
        assert config_text(name) == (ROOT / "tables" / f"{name}.toml").read_text()
        assert load_config(name) == load_config(ROOT / "tables" / f"{name}.toml")


def test_lutgen_config_lists_and_prints(capsys):
    assert main(["config"]) == 0
    assert "paper" in capsys.readouterr().out.split()
    assert main(["config", "paper"]) == 0
    text = capsys.readouterr().out
    assert tomllib.loads(text)["grid"]["x"]["num"] == 201


@pytest.mark.parametrize("name", ["nope", "paper.toml", "../paper", ""])
def test_lutgen_config_unknown_name(name, capsys):
    assert main(["config", name]) == 2
    err = capsys.readouterr().err
    assert "no config named" in err and "paper" in err
    with pytest.raises(ConfigError):
        config_text(name)


def test_generate_by_name_writes_the_same_table_as_the_file(tmp_path, monkeypatch, capsys):
    # a file of that name in the working folder wins over the installed config
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text("[grid.x]\nmin = -0.1\nmax = 0.1\nnum = 3\n"
                                    "[grid.xdot]\nmin = -0.1\nmax = 0.1\nnum = 3\n")
    assert load_config("paper").shape == (3, 3)
    (tmp_path / "paper").unlink()
    assert load_config("paper").shape == (201, 401)
    assert main(["generate", "no-such-config", "--out", str(tmp_path / "t.zarr")]) == 2
    err = capsys.readouterr().err
    assert "installed config: " in err and "paper," in err.split("installed config: ")[1]
    assert not (tmp_path / "t.zarr").exists()


def test_the_wheel_carries_the_configs(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "-q", "-w", str(tmp_path), str(ROOT)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = tmp_path.glob("steptiming_lut-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "lutgen/configs/paper.toml" in names
    assert "lutgen/configs/__init__.py" in names
    # the packages' name lists, which lazy_loader reads at import
    assert {"lutgen/__init__.pyi", "lutserve/__init__.pyi"} <= names
    assert not any(".zarr" in n for n in names)
