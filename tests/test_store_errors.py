"""``lutgen generate`` on a store it cannot write: a real full file system (a
small tmpfs, mounted for the test), a read-only one, and paths under no
writable folder. Each is one line and exit 1, and a full disk leaves the
store resumable: once there is room the same command finishes it, equal bit
for bit to a clean build."""

import os
import shutil
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import zarr
from _cli import error_lines
from conftest import PAPER_SMALL_TOML

from lutgen import generate, parse_config

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

needs_mount = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("mount") is None,
    reason="mounting a tmpfs needs root (CI runs as root)")


def _cli(cfg, out, env, *extra):
    return subprocess.run([sys.executable, "-m", "lutgen.cli", "generate", str(cfg), "--out",
                           str(out), *extra], env=env, capture_output=True, text=True,
                          timeout=600)


def _one_line(r, *words):
    assert r.returncode == 1, (r.stdout, r.stderr)
    lines = error_lines(r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture
def tmpfs(tmp_path):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    mounted = []

    def mount(size: str, *opts: str) -> "os.PathLike[str]":
        if mounted:
            subprocess.run(["mount", "-o", ",".join(("remount", f"size={size}", *opts)),
                            str(mnt)], check=True)
        else:
            subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join((f"size={size}", *opts)),
                            "tmpfs", str(mnt)], check=True)
            mounted.append(mnt)
        return mnt

    yield mount
    if mounted:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.zarr"
    generate(parse_config(tomllib.loads(PAPER_SMALL_TOML)), out, workers=1, progress=False)
    return out


def _same_table(a, b):
    ga, gb = zarr.open_group(str(a), mode="r"), zarr.open_group(str(b), mode="r")
    assert sorted(ga.array_keys()) == sorted(gb.array_keys())
    for k in ga.array_keys():
        assert np.asarray(ga[k][...]).tobytes() == np.asarray(gb[k][...]).tobytes(), k
    for k in ("complete", "config_hash", "table_hash", "grid", "params"):
        assert ga.attrs[k] == gb.attrs[k], k


@needs_mount
@pytest.mark.parametrize("size, workers", [("12k", 1), ("96k", 1), ("200k", 2)])
def test_a_full_disk_is_one_line_and_the_same_command_finishes(size, workers, tmpfs,
                                                               reference, tmp_path, env):
    cfg = tmp_path / "c.toml"
    cfg.write_text(PAPER_SMALL_TOML)
    out = tmpfs(size) / "t.zarr"
    r = _cli(cfg, out, env, "--workers", str(workers))
    _one_line(r, str(out), "No space left on device", "run the same command again")
    tmpfs("16m")  # space freed
    r = _cli(cfg, out, env, "--workers", str(workers))
    assert r.returncode == 0, r.stderr
    _same_table(reference, out)


@needs_mount
def test_a_read_only_file_system_is_one_line_and_changes_nothing(tmpfs, tmp_path, env):
    cfg = tmp_path / "c.toml"
    cfg.write_text(PAPER_SMALL_TOML)
    mnt = tmpfs("4m", "ro")
    r = _cli(cfg, mnt / "t.zarr", env)
    _one_line(r, "Read-only file system", "make the folder writable")
    assert os.listdir(mnt) == []


@pytest.mark.parametrize("where, words", [("/proc/x.zarr", "No such file or directory"),
                                          ("FILE/x.zarr", "Not a directory")])
def test_an_unwritable_path_is_one_line(where, words, tmp_path, env):
    cfg = tmp_path / "c.toml"
    cfg.write_text(PAPER_SMALL_TOML)
    (tmp_path / "FILE").write_text("a file, not a folder")
    out = where.replace("FILE", str(tmp_path / "FILE"))
    _one_line(_cli(cfg, out, env), out, words, "choose an --out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into any folder")
def test_a_folder_without_write_permission_is_one_line(tmp_path, env):
    cfg = tmp_path / "c.toml"
    cfg.write_text(PAPER_SMALL_TOML)
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    _one_line(_cli(cfg, locked / "t.zarr", env), "Permission denied")


@pytest.mark.parametrize("argv", [["lutgen.cli", "plot", "TABLE", "--out", "/proc/x"],
                                  ["lutserve.cli", "evaluate", "TABLE", "--samples", "50",
                                   "--map", "/proc/x/map.png"]])
def test_other_outputs_it_cannot_write_are_one_line(argv, reference, env):
    argv = [str(reference) if a == "TABLE" else a for a in argv]
    r = subprocess.run([sys.executable, "-m", *argv], env=env, capture_output=True, text=True,
                       timeout=600)
    _one_line(r, "/proc/x", "No such file or directory")
