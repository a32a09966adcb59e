"""Table reload without downtime: SIGHUP (one worker and several) and
POST /v1/admin/reload; broken tables keep the old one."""

import os
import shutil
import signal
import threading
import time

import httpx
import pytest
import zarr
from _server import serving, start_serve
from conftest import _build, paper_toml, shifted_state

from lutserve import Policy, create_app

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

TOKEN = "reload-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
OTHER_TOML = paper_toml(31, 61)


@pytest.fixture(scope="module")
def other_table(tmp_path_factory):
    """A second table of the same problem on another grid (another hash)."""
    return _build(tmp_path_factory, OTHER_TOML, "other.zarr")


def _swap(link, target):
    """Point the served path at ``target`` atomically (a symlink renamed over)."""
    tmp = link.with_name(link.name + ".new")
    if tmp.is_symlink():
        tmp.unlink()
    tmp.symlink_to(target)
    os.replace(tmp, link)


def _hash(table):
    return Policy.open(table, warm=False).table.attrs["table_hash"]


def _broken(kind, good, tmp_path):
    p = tmp_path / f"broken_{kind}.zarr"
    if kind == "missing":
        return p
    if kind == "junk":
        p.mkdir()
        (p / "zarr.json").write_text("{not json")
        return p
    shutil.copytree(good, p)
    g = zarr.open_group(str(p), mode="r+")
    if kind == "incomplete":
        g.attrs["complete"] = False
    elif kind == "schema":
        g.attrs["schema_version"] = 99
    elif kind == "nan":
        g["T_s0"][0, 0] = float("nan")
    zarr.consolidate_metadata(str(p))
    return p


def test_admin_reload_swaps_and_broken_tables_keep_the_old(paper_small_table, other_table,
                                                            tmp_path):
    link = tmp_path / "served.zarr"
    _swap(link, paper_small_table)
    h_paper, h_other = _hash(paper_small_table), _hash(other_table)
    assert h_paper != h_other
    with serving(create_app(link, token=TOKEN)) as url:
        assert httpx.get(f"{url}/v1/table", headers=AUTH).json()["table_hash"] == h_paper
        ready = httpx.get(f"{url}/readyz").json()
        assert ready["table_hash"] == h_paper and ready["reloads"] == {"ok": 0, "failed": 0}
        _swap(link, other_table)
        r = httpx.post(f"{url}/v1/admin/reload", headers=AUTH)
        assert r.status_code == 200 and r.json()["table_hash"] == h_other
        assert httpx.get(f"{url}/v1/table", headers=AUTH).json()["table_hash"] == h_other
        q = httpx.post(f"{url}/v1/query", json={"x": 0.05, "xdot": 0.3}, headers=AUTH).json()
        ref = Policy.open(other_table).query(0.05, 0.3)
        assert (q["T_s0"], q["T_s1"], q["p"]) == (ref.T_s0, ref.T_s1, ref.p)
        for k, kind in enumerate(["missing", "junk", "incomplete", "schema", "nan"]):
            _swap(link, _broken(kind, paper_small_table, tmp_path))
            r = httpx.post(f"{url}/v1/admin/reload", headers=AUTH)
            assert r.status_code == 409, kind
            assert h_other in r.json()["detail"]  # still serving it, and says so
            ready = httpx.get(f"{url}/readyz").json()
            assert ready["status"] == "ready" and ready["table_hash"] == h_other
            assert ready["reloads"] == {"ok": 1, "failed": k + 1}
            assert ready["last_reload_error"], kind
            assert httpx.post(f"{url}/v1/query", json={"x": 0.05, "xdot": 0.3},
                              headers=AUTH).json()["T_s0"] == ref.T_s0
        # the admin endpoint needs the token like the rest of /v1
        assert httpx.post(f"{url}/v1/admin/reload").status_code == 401


def test_reload_keeps_the_time_shift(paper_small_table, other_table, tmp_path):
    link = tmp_path / "served.zarr"
    _swap(link, paper_small_table)
    with serving(create_app(link, token=TOKEN, time_shift=True)) as url:
        assert httpx.get(f"{url}/v1/table", headers=AUTH).json()["time_shift"] is True
        _swap(link, other_table)
        assert httpx.post(f"{url}/v1/admin/reload", headers=AUTH).status_code == 200
        assert httpx.get(f"{url}/v1/table", headers=AUTH).json()["time_shift"] is True
        xs, vs = shifted_state(other_table)
        q = httpx.post(f"{url}/v1/query", json={"x": xs, "xdot": vs, "t_elapsed": 0.3},
                       headers=AUTH).json()
        ref = Policy.open(other_table, time_shift=True).query(xs, vs, 0.3)
        assert (q["T_s0"], q["source"]) == (ref.T_s0, "table")


def test_no_admin_endpoint_without_a_token(paper_small_table):
    with serving(create_app(paper_small_table)) as url:
        assert httpx.post(f"{url}/v1/admin/reload").status_code == 404


def _wait_hash(url, want, timeout=30, probes=1):
    """Seconds until ``probes`` fresh connections in a row report ``want``."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        got = [httpx.get(f"{url}/readyz", timeout=5).json()["table_hash"]
               for _ in range(probes)]
        if all(g == want for g in got):
            return time.time() - t0
        time.sleep(0.02)
    raise AssertionError(f"still not serving {want}")


class _Load:
    """Threads sending single queries until stopped; counts every failure."""

    def __init__(self, url, threads=4):
        self.url, self.stop, self.ok, self.failed = url, threading.Event(), 0, []
        self.lock = threading.Lock()
        self.threads = [threading.Thread(target=self.run) for _ in range(threads)]

    def run(self):
        with httpx.Client(timeout=10) as c:
            while not self.stop.is_set():
                try:
                    r = c.post(f"{self.url}/v1/query", json={"x": 0.05, "xdot": 0.3})
                    good = r.status_code == 200
                except httpx.HTTPError as exc:
                    good, r = False, exc
                with self.lock:
                    if good:
                        self.ok += 1
                    else:
                        self.failed.append(repr(r))

    def __enter__(self):
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        for t in self.threads:
            t.join()


@pytest.mark.parametrize("workers", [1, 2])
def test_sighup_under_load_drops_nothing(paper_small_table, other_table, tmp_path, env,
                                         workers):
    link = tmp_path / "served.zarr"
    _swap(link, paper_small_table)
    hashes = {paper_small_table: _hash(paper_small_table), other_table: _hash(other_table)}
    proc, url = start_serve(link, env, "--workers", str(workers))
    try:
        with _Load(url) as load:
            latencies = []
            for k in range(6):
                target = other_table if k % 2 == 0 else paper_small_table
                _swap(link, target)
                proc.send_signal(signal.SIGHUP)
                latencies.append(_wait_hash(url, hashes[target], probes=2 * workers))
            # a broken table at the path: every worker keeps the one it serves
            _swap(link, _broken("incomplete", paper_small_table, tmp_path))
            proc.send_signal(signal.SIGHUP)
            time.sleep(2.0)
            for _ in range(4 * workers):
                ready = httpx.get(f"{url}/readyz").json()
                assert ready["table_hash"] == hashes[paper_small_table]
                assert ready["reloads"]["failed"] >= 1 or workers > 1
        assert proc.poll() is None  # SIGHUP no longer kills the server
        assert load.failed == [], load.failed[:3]
        assert load.ok > 100
        print(f"reload latency ({workers} workers): "
              + ", ".join(f"{s * 1000:.0f} ms" for s in latencies))
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_admin_reload_with_workers_signals_every_worker(paper_small_table, other_table,
                                                        tmp_path, env):
    link = tmp_path / "served.zarr"
    _swap(link, paper_small_table)
    token = tmp_path / "token"
    token.write_text(TOKEN)
    proc, url = start_serve(link, env, "--workers", "2", "--token-file", str(token))
    try:
        _wait_hash(url, _hash(paper_small_table), probes=4)
        _swap(link, other_table)
        r = httpx.post(f"{url}/v1/admin/reload", headers=AUTH)
        assert r.status_code == 202 and r.json()["status"] == "signalled"
        _wait_hash(url, _hash(other_table), probes=8)  # fresh connections: both workers
    finally:
        proc.terminate()
        proc.wait(timeout=30)
