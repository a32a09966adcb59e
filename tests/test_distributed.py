"""lutgen generate --scheduler against a real Dask cluster on loopback:
a scheduler and two worker processes started with the dask CLI."""

import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zarr

from lutgen import ClusterError, generate, load_config

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

distributed = pytest.importorskip("distributed")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def cluster(env, tmp_path):
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    assert dask, "the dask CLI is installed with the dev extras"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen(
            [dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
             "--host", "127.0.0.1"], env=env, cwd=tmp_path,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        # the scheduler's port first, by a plain socket: a Client that fails
        # to connect leaves garbage whose collection can deadlock the next
        # Client's start (lutgen.table._generate collects it at once)
        deadline = time.time() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.5)
        with distributed.Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=30)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_generate_on_a_dask_cluster_matches_local(cluster, small_config, tmp_path):
    cfg = load_config(small_config(nx=21, nv=41, cx=8, cv=8))
    local = tmp_path / "local.zarr"
    remote = tmp_path / "remote.zarr"
    generate(cfg, local, workers=1, progress=False)
    s = generate(cfg, remote, scheduler=cluster, progress=False)
    assert s.computed == s.chunks
    gl, gr = zarr.open_group(str(local), mode="r"), zarr.open_group(str(remote), mode="r")
    assert gr.attrs["complete"] is True
    for k in ("T_s0", "T_s1", "p", "cost", "flag"):
        assert np.asarray(gl[k][...]).tobytes() == np.asarray(gr[k][...]).tobytes(), k


def test_unreachable_scheduler_is_a_clear_error(small_config, tmp_path):
    cfg = load_config(small_config())
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler"):
        generate(cfg, tmp_path / "t.zarr", scheduler=f"tcp://127.0.0.1:{_free_port()}",
                 progress=False)
    assert not (tmp_path / "t.zarr").exists()
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler"):
        generate(cfg, tmp_path / "t.zarr", scheduler="not an address", progress=False)
    assert not (tmp_path / "t.zarr").exists()


def test_a_4d_table_on_a_dask_cluster_matches_local(cluster, tmp_path):
    import tomllib

    from conftest import phase_speed_toml

    from lutgen import parse_config

    cfg = parse_config(tomllib.loads(phase_speed_toml(True)))
    local, remote = tmp_path / "local.zarr", tmp_path / "remote.zarr"
    generate(cfg, local, workers=1, progress=False)
    s = generate(cfg, remote, scheduler=cluster, progress=False)
    assert s.computed == s.chunks
    gl, gr = zarr.open_group(str(local), mode="r"), zarr.open_group(str(remote), mode="r")
    for k in ("T_s0", "T_s1", "p", "cost", "flag", "face_flag"):
        assert np.asarray(gl[k][...]).tobytes() == np.asarray(gr[k][...]).tobytes(), k


@pytest.mark.parametrize("phase", [True, False], ids=["phase", "touchdown"])
def test_a_3d_table_on_a_dask_cluster_matches_local(phase, cluster, tmp_path):
    """With a phase axis; and without one, with the touchdown table and the
    cells' elapsed_from (each Dask worker prices the certificate itself)."""
    import tomllib

    from conftest import table_3d_toml

    from lutgen import parse_config
    from lutgen.table._store import TOUCHDOWN_ARRAYS

    cfg = parse_config(tomllib.loads(table_3d_toml(phase)))
    local, remote = tmp_path / "local.zarr", tmp_path / "remote.zarr"
    generate(cfg, local, workers=1, progress=False)
    s = generate(cfg, remote, scheduler=cluster, progress=False)
    assert s.computed == s.chunks > 1
    gl, gr = zarr.open_group(str(local), mode="r"), zarr.open_group(str(remote), mode="r")
    extra = ("face_flag",) if phase else ("elapsed_from", *TOUCHDOWN_ARRAYS)
    for k in ("T_s0", "T_s1", "p_x", "p_y", "cost", "flag", "centre_cost", *extra):
        assert np.asarray(gl[k][...]).tobytes() == np.asarray(gr[k][...]).tobytes(), k
