"""The table generator: store layout, crash safety, resume, determinism."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import zarr
from _reference import brute_holistic, holistic_cost

from lutgen import (
    LipParams,
    StoreError,
    TableError,
    generate,
    load_config,
    read_table,
    solve_holistic_batch,
)
from lutgen.cli import main
from lutgen.table._flags import flag_rule

ARRAYS = ("T_s0", "T_s1", "p", "cost", "flag", "centre_cost")


def _arrays(path):
    g = zarr.open_group(str(path), mode="r")
    return {k: np.asarray(g[k][...]) for k in ARRAYS}


def _assert_bit_identical(a, b):
    for k in ARRAYS:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), f"{k} differs"


def test_store_layout_and_values(small_config, tmp_path):
    cfg = load_config(small_config())
    out = tmp_path / "t.zarr"
    s = generate(cfg, out, workers=1, progress=False, version="test")
    assert s.computed == s.chunks and s.resumed == 0 and s.states == 21 * 41
    g = zarr.open_group(str(out), mode="r")
    attrs = dict(g.attrs)
    assert attrs["complete"] is True and attrs["schema_version"] == 1
    assert LipParams.from_dict(attrs["params"]) == cfg.params
    assert attrs["grid"]["x"] == {"min": -0.5, "max": 0.5, "num": 21}
    assert attrs["config_hash"] == cfg.config_hash() and attrs["lutgen_version"] == "test"
    for name in ("T_s0", "T_s1", "p", "cost"):
        assert g[name].metadata.dimension_names == ("x", "xdot")
        assert "units" in g[name].attrs
    assert g["x"].metadata.dimension_names == ("x",)
    # the stored plans are optimal: no better than an independent brute force
    # (tests/_reference.py) on a sample of grid points, and their stored cost
    # is their true cost
    xs, vs = np.asarray(g["x"][:]), np.asarray(g["xdot"][:])
    X, V = np.meshgrid(xs, vs, indexing="ij")
    T0, T1, pp, J = (np.asarray(g[k][...]) for k in ("T_s0", "T_s1", "p", "cost"))
    rng = np.random.default_rng(4)
    for i, j in zip(rng.integers(0, 21, 12), rng.integers(0, 41, 12), strict=True):
        ref = brute_holistic(xs[i], vs[j], cfg.params, n=301)
        assert J[i, j] <= ref * (1 + 1e-9) + 1e-12, (i, j)
        assert J[i, j] == pytest.approx(
            holistic_cost(xs[i], vs[j], T0[i, j], T1[i, j], pp[i, j], cfg.params), rel=1e-12)
    # and bit for bit what the public solver's dense search gives for the grid states
    sol = solve_holistic_batch(np.column_stack([X.ravel(), V.ravel()]), cfg.params,
                               search="dense")
    assert np.array_equal(T0.ravel(), sol.T_s0) and np.array_equal(J.ravel(), sol.cost)
    flag = np.asarray(g["flag"][...])
    assert flag.shape == (20, 40)
    # every cell the critical line x = -T_c xdot crosses is flagged
    Tc = cfg.params.T_c
    side = np.sign(X + Tc * V)
    crossed = (side[:-1, :-1] != side[1:, 1:]) | (side[1:, :-1] != side[:-1, 1:])
    assert np.all(flag[crossed] & 1)




def test_other_config_is_refused_unless_overwrite(small_config, tmp_path):
    out = tmp_path / "t.zarr"
    generate(load_config(small_config()), out, workers=1, progress=False)
    other = load_config(small_config(nx=11, name="o.toml"))
    with pytest.raises(StoreError, match="different config"):
        generate(other, out, workers=1, progress=False)
    assert _arrays(out)["T_s0"].shape == (21, 41)  # untouched
    generate(other, out, workers=1, progress=False, overwrite=True)
    assert _arrays(out)["T_s0"].shape == (11, 41)


def test_a_table_started_with_another_flag_rule_is_not_resumed(small_config, tmp_path):
    out = tmp_path / "t.zarr"
    cfg = load_config(small_config())
    generate(cfg, out, workers=1, progress=False)
    g = zarr.open_group(str(out), mode="r+")
    rule = dict(g.attrs["flag_rule"])
    rule["regret_rel"] = 0.5  # as a table of another lutgen would say
    g.attrs["flag_rule"] = rule
    before = _arrays(out)
    with pytest.raises(StoreError, match="another flag rule.*--overwrite"):
        generate(cfg, out, workers=1, progress=False)
    _assert_bit_identical(_arrays(out), before)  # untouched
    generate(cfg, out, workers=1, progress=False, overwrite=True)
    assert zarr.open_group(str(out), mode="r").attrs["flag_rule"] == flag_rule()


def test_a_foreign_directory_is_refused(small_config, tmp_path):
    out = tmp_path / "t.zarr"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    for overwrite in (False, True):
        with pytest.raises(StoreError, match="not a lutgen table"):
            generate(load_config(small_config()), out, workers=1, progress=False,
                     overwrite=overwrite)
    assert (out / "notes.txt").read_text() == "mine"
    f = tmp_path / "file.zarr"
    f.write_text("x")
    with pytest.raises(StoreError, match="not a lutgen table"):
        generate(load_config(small_config()), f, workers=1, progress=False, overwrite=True)
    assert f.read_text() == "x"


def test_a_creation_cut_before_the_attributes_is_restarted(small_config, tmp_path):
    out = tmp_path / "t.zarr"
    zarr.open_group(str(out), mode="w")  # what a kill right after creation leaves
    s = generate(load_config(small_config()), out, workers=1, progress=False)
    assert s.resumed == 0 and zarr.open_group(str(out), mode="r").attrs["complete"] is True


def _done_count(path):
    try:
        g = zarr.open_group(str(path), mode="r")
        return int((np.asarray(g["done"][...]) == 1).sum())
    except Exception:
        return 0


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_sigkill_then_resume_is_bit_identical(small_config, tmp_path, env, workers):
    cfg_path = small_config(nx=61, nv=121, cx=8, cv=8)
    ref = tmp_path / "ref.zarr"
    generate(load_config(cfg_path), ref, workers=1, progress=False)
    out = tmp_path / "t.zarr"
    cmd = [sys.executable, "-m", "lutgen.cli", "generate", str(cfg_path), "--out", str(out),
           "--workers", str(workers)]
    kills = 0
    for target in (3, 40):
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)
        deadline = time.time() + 60
        while _done_count(out) < target and proc.poll() is None and time.time() < deadline:
            time.sleep(0.005)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, mid-flight
            kills += 1
        proc.wait()
        if kills:
            g = zarr.open_group(str(out), mode="r")
            assert g.attrs["complete"] is False  # a killed table never looks whole
    assert kills >= 1
    done_before = _done_count(out)
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"{done_before} resumed" in r.stdout
    assert zarr.open_group(str(out), mode="r").attrs["complete"] is True
    _assert_bit_identical(_arrays(ref), _arrays(out))


def _children(pid):
    """The PIDs whose parent is ``pid`` (from /proc)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d))
    return out


@pytest.mark.slow
def test_workers_end_with_a_killed_run(small_config, tmp_path, env):
    """SIGKILL on the generating process alone (not its group): its workers
    notice and exit within seconds, instead of writing chunks into a store
    that may be deleted and made again meanwhile; the store says incomplete,
    and the same command finishes it."""
    cfg_path = small_config(nx=61, nv=121, cx=8, cv=8)
    out = tmp_path / "t.zarr"
    cmd = [sys.executable, "-m", "lutgen.cli", "generate", str(cfg_path), "--out", str(out),
           "--workers", "2"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.time() + 90
        workers = []
        while time.time() < deadline and proc.poll() is None:
            # the pool's workers (and its resource tracker) once chunks are done
            workers = _children(proc.pid)
            if len(workers) >= 2 and _done_count(out) >= 2:
                break
            time.sleep(0.01)
        assert proc.poll() is None and len(workers) >= 2, "the run ended before the kill"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 10
        alive = workers
        while alive and time.time() < deadline:
            alive = [w for w in alive if os.path.exists(f"/proc/{w}")
                     and open(f"/proc/{w}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"]
            time.sleep(0.1)
        assert not alive, f"workers {alive} outlived the killed run"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert zarr.open_group(str(out), mode="r").attrs["complete"] is False
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_cli_bad_config_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid.x]\nmin = 1\nmax = 0\nnum = 3\n[grid.xdot]\nmin=0\nmax=1\nnum=3\n")
    out = tmp_path / "t.zarr"
    assert main(["generate", str(bad), "--out", str(out)]) == 2
    assert "grid.x.min" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["--workers", "0"], ["--workers", "two"]])
def test_cli_bad_options(small_config, tmp_path, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["generate", str(small_config()), "--out", str(tmp_path / "t.zarr"), *argv])
    assert exc.value.code == 2
    assert "--workers" in capsys.readouterr().err
    assert not (tmp_path / "t.zarr").exists()


def test_cli_generate_info_and_refusal(small_config, tmp_path, capsys):
    out = tmp_path / "t.zarr"
    assert main(["generate", str(small_config()), "--out", str(out), "--workers", "1"]) == 0
    assert "0 resumed" in capsys.readouterr().out
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "complete" in text and "grid x: 21 points" in text and "cells flagged" in text
    assert "flag rule:" not in text  # a 2-D table's rule has no probe test
    import json

    assert main(["info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["complete"] is True and info["chunks_done"] == info["chunks_total"] == 18
    assert main(["generate", str(small_config(nv=11, name="o.toml")), "--out", str(out)]) == 1
    assert "different config" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "nothing.zarr")]) == 1
    assert "no such table" in capsys.readouterr().err
    (tmp_path / "empty.zarr").mkdir()
    assert main(["info", str(tmp_path / "empty.zarr")]) == 1
    assert "not a zarr group" in capsys.readouterr().err


def test_bad_workers_argument_writes_nothing(small_config, tmp_path):
    out = tmp_path / "t.zarr"
    for bad in (0, -2, True, 1.5, "2"):
        with pytest.raises(ValueError, match="workers must be an integer >= 1"):
            generate(load_config(small_config()), out, workers=bad, progress=False)
    assert not out.exists()


def test_generate_refuses_what_is_not_a_config_and_writes_nothing(tmp_path):
    out = tmp_path / "t.zarr"
    for bad in ({"grid": {}}, "tables/paper.toml", None):
        with pytest.raises(ValueError, match="cfg must be a TableConfig"):
            generate(bad, out, workers=1, progress=False)
    assert not out.exists()


def test_read_table_names_a_missing_array(small_config, tmp_path):
    from lutgen import TableError, read_table

    out = tmp_path / "t.zarr"
    generate(load_config(small_config(nx=5, nv=5)), out, workers=1, progress=False)
    with pytest.raises(TableError, match="damaged"):
        read_table(out, ("T_s0", "no_such_array"))
    assert read_table(out).arrays.keys() == {"x", "xdot", "T_s0", "T_s1", "p", "cost", "flag"}


def test_a_kill_while_the_root_metadata_is_rewritten_is_recovered(small_config, tmp_path,
                                                                   monkeypatch):
    """The last writes of a run rewrite the root zarr.json (complete, then
    consolidated). A kill in the middle leaves it torn: the next run puts
    the copy taken before back and completes the table, bit for bit."""
    cfg = load_config(small_config())
    ref, out = tmp_path / "ref.zarr", tmp_path / "t.zarr"
    generate(cfg, ref, workers=1, progress=False)

    class Killed(BaseException):
        pass

    def torn(store):  # the kill: half of the file written, then nothing
        root = out / "zarr.json"
        root.write_bytes(root.read_bytes()[: root.stat().st_size // 2])
        raise Killed

    monkeypatch.setattr(zarr, "consolidate_metadata", torn)  # _store imports it where used
    with pytest.raises(Killed):
        generate(cfg, out, workers=1, progress=False)
    monkeypatch.undo()
    with pytest.raises(TableError):
        read_table(out)  # torn: not a table a reader would trust
    assert (out / "zarr.json.incomplete").is_file()
    s = generate(cfg, out, workers=1, progress=False)
    assert s.computed == 0 and s.resumed == s.chunks  # only the completion was redone
    assert not (out / "zarr.json.incomplete").exists()
    ga, gb = zarr.open_group(str(ref), mode="r"), zarr.open_group(str(out), mode="r")
    assert gb.attrs["complete"] is True
    for k in ("T_s0", "T_s1", "p", "cost", "flag", "centre_cost"):
        assert np.asarray(ga[k][...]).tobytes() == np.asarray(gb[k][...]).tobytes(), k
    assert read_table(out).complete


# A run killed (a real SIGKILL) at each phase of its life; the kill lands at
# an exact point because the child patches the function there to kill itself.
_KILL_AT = r"""
import os, signal, sys
import zarr
from lutgen import generate, load_config
from lutgen.table import _generate, _store

phase = sys.argv[3]

def die():
    os.kill(os.getpid(), signal.SIGKILL)

def after(fn, when=lambda *a, **k: True):
    def wrapped(*a, **k):
        out = fn(*a, **k)
        if when(*a, **k):
            die()
        return out
    return wrapped

def before(fn):
    def wrapped(*a, **k):
        die()
        return fn(*a, **k)
    return wrapped

if phase == "store_created":
    _generate.create_or_resume = after(_generate.create_or_resume)
elif phase == "first_chunk":
    _generate.write_tile = after(_generate.write_tile)
elif phase == "all_chunks":
    _generate.mark_complete = before(_generate.mark_complete)
elif phase == "root_backed_up":
    _store.os.replace = after(os.replace, lambda src, dst: str(dst).endswith(".incomplete"))
elif phase == "marked_complete":
    zarr.consolidate_metadata = before(zarr.consolidate_metadata)
elif phase == "consolidated":
    zarr.consolidate_metadata = after(zarr.consolidate_metadata)
generate(load_config(sys.argv[1]), sys.argv[2], workers=1, progress=False)
"""


@pytest.mark.slow
@pytest.mark.parametrize("phase", ["store_created", "first_chunk", "all_chunks",
                                   "root_backed_up", "marked_complete", "consolidated"])
def test_sigkill_at_every_phase_then_resume(phase, small_config, tmp_path, env):
    cfg_path = small_config()
    ref = tmp_path / "ref.zarr"
    generate(load_config(cfg_path), ref, workers=1, progress=False)
    out = tmp_path / "t.zarr"
    r = subprocess.run([sys.executable, "-c", _KILL_AT, str(cfg_path), str(out), phase],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == -signal.SIGKILL, r.stderr
    # a killed run never leaves a table that reads as whole unless it is
    try:
        t = read_table(out)
    except TableError:
        pass
    else:
        assert phase in ("marked_complete", "consolidated") and t.complete
        _assert_bit_identical(_arrays(ref), _arrays(out))
    r = subprocess.run([sys.executable, "-m", "lutgen.cli", "generate", str(cfg_path), "--out",
                        str(out), "--workers", "1"], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert read_table(out).complete
    _assert_bit_identical(_arrays(ref), _arrays(out))
    assert not (out / "zarr.json.incomplete").exists()
